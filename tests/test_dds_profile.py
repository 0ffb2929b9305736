"""config/fastdds.xml: scripts/run gives it to every process of a run (unless the user set a
profile of their own), and Fast DDS reads it without complaint (it prints XMLPARSER errors for a
profile it cannot read, as the bad one here shows)."""
import subprocess
import sys

from dpso_experiments import run, run_nodes

NODE = ('import rclpy; rclpy.init(); n = rclpy.create_node("profile_check"); '
        'n.destroy_node(); rclpy.shutdown(); print("up")')


def participant(env, profile):
    p = subprocess.run([sys.executable, '-c', NODE], env=dict(env, **{run_nodes.DDS_PROFILES: profile}),
                       capture_output=True, text=True, timeout=60)
    return p.returncode, p.stdout + p.stderr


def test_scripts_run_gives_its_profile_unless_one_is_set(monkeypatch):
    monkeypatch.delenv(run_nodes.DDS_PROFILES, raising=False)
    assert run.ros_env()[run_nodes.DDS_PROFILES] == run_nodes.dds_profiles()
    monkeypatch.setenv(run_nodes.DDS_PROFILES, '/etc/mine.xml')
    assert run.ros_env()[run_nodes.DDS_PROFILES] == '/etc/mine.xml'


def test_fast_dds_reads_the_profile(ros_env, tmp_path):
    bad = tmp_path / 'bad.xml'
    bad.write_text(open(run_nodes.dds_profiles()).read().replace('<count>30</count>',
                                                           '<count>thirty</count>'))
    code, out = participant(ros_env, str(bad))
    assert code == 0 and 'XMLPARSER' in out, out           # the check sees a bad profile
    code, out = participant(ros_env, run_nodes.dds_profiles())
    assert code == 0 and out.strip() == 'up', out
