"""Robots started up to 2 s apart, in real time, still exchange their bests within the 3 s
shuffle window (Sec. 6.1: loose synchronisation is enough)."""
import json
import subprocess
import sys

ROBOTS = 4


def test_staggered_robots_in_real_time_still_exchange(ros_env, tmp_path):
    cfg = tmp_path / 'run.yaml'
    # robot r starts learning 0.6 r s after robot 0 (parameter start_time): the first and the
    # last are 1.8 s apart, as robots that were switched on by hand would be
    cfg.write_text('mode: realtime\nrealtime_factor: 1.0\nstagger: 0.6\ncmd_timeout: 5.0\n')
    out = tmp_path / 'out'
    cmd = [sys.executable, '-m', 'dpso_experiments.run', '--config', str(cfg),
           '--robots', str(ROBOTS), '--particles', str(ROBOTS), '--iterations', '2',
           '--eval-seconds', '2.0', '--skip-final', '--seed', '3', '--out', str(out)]
    p = subprocess.run(cmd, env=ros_env, capture_output=True, text=True, timeout=180,
                       start_new_session=True)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['iterations_completed'] == 2
    for r in range(ROBOTS):
        state = json.loads((out / 'state' / f'robot_{r}.json').read_text())['payload']
        known = {b['particle_id']: b['iteration'] for b in state['learner']['known_bests']}
        # every robot heard every other robot's best of the last iteration
        assert known == {pid: 2 for pid in range(ROBOTS)}, (r, known)
