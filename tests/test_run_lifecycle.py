"""scripts/run stops cleanly: on Ctrl-C (exit 130) and when a child dies under the default
--on-child-exit stop policy (exit 3); no process it started is left behind."""
import json
import os
import signal
import subprocess
import sys
import time


def start_run(env, out):
    cmd = [sys.executable, '-m', 'dpso_experiments.run', '--robots', '2', '--particles', '2',
           '--iterations', '50', '--eval-seconds', '30', '--skip-final', '--out', str(out),
           '--neighborhood', 'model_b']     # every kind of child, the emulator included
    return subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


def wait_for_pids(out, names, timeout=60):
    end = time.time() + timeout
    while time.time() < end:
        try:
            pids = json.loads((out / 'pids.json').read_text())
            if all(n in pids for n in names):
                return pids
        except (OSError, ValueError):
            pass
        time.sleep(0.2)
    raise AssertionError('children never started')


def alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f'/proc/{pid}/stat') as f:        # a zombie is not running
        return f.read().split(')')[-1].split()[0] != 'Z'


def finish(p, timeout=30):
    try:
        return p.wait(timeout=timeout)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)


NAMES = ['arena_sim', 'relpos_emulator', 'robot_0', 'robot_1']


def test_ctrl_c_stops_every_process_and_exits_130(ros_env, tmp_path):
    p = start_run(ros_env, tmp_path)
    pids = wait_for_pids(tmp_path, NAMES)
    time.sleep(3.0)
    p.send_signal(signal.SIGINT)
    assert finish(p) == 130
    assert not [n for n, pid in pids.items() if alive(pid)]
    assert json.loads((tmp_path / 'summary.json').read_text())['status'] == 'interrupted'


def test_a_crashed_child_stops_the_run_with_exit_3(ros_env, tmp_path):
    p = start_run(ros_env, tmp_path)
    pids = wait_for_pids(tmp_path, NAMES)
    time.sleep(3.0)
    os.killpg(pids['robot_1'], signal.SIGKILL)
    assert finish(p) == 3
    assert not [n for n, pid in pids.items() if alive(pid)]
    s = json.loads((tmp_path / 'summary.json').read_text())
    assert s['status'].startswith('child failed') and 'robot_1' in s['status']
