"""Every node ends cleanly on Ctrl-C and on SIGTERM (what scripts/run and `ros2 launch`
send): exit code 0, no traceback (no KeyboardInterrupt in destroy_node, no callback publishing
on an invalidated context), while the lockstep is running and messages flow."""
import signal
import subprocess
import sys
import time

import pytest

BAD = ('Traceback', 'KeyboardInterrupt', 'context is invalid', 'Exception in',
       'terminate called', 'Fatal Python error')


def _start(processes, module, *args, ns=None):
    argv = [sys.executable, '-m', module, '--ros-args', *[x for a in args for x in ('-p', a)]]
    if ns:
        argv += ['-r', f'__ns:={ns}']
    return processes.start(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_every_node_stops_cleanly_mid_run(processes, tmp_path, sig):
    sim = _start(processes, 'arena_sim.sim_node', 'robots:=2', f'pose_log:={tmp_path}/p.f64')
    relpos = _start(processes, 'relpos_emulator.relpos_node', 'robots:=2', 'use_sim_time:=true')
    robots = [_start(processes, 'dpso_robot.robot_node', f'robot_id:={r}', 'robots:=2',
                     'particles:=2', 'neighborhood:=model_a', 'eval_seconds:=1.0',
                     'shuffle_seconds:=0.5', 'use_sim_time:=true', f'state_dir:={tmp_path}',
                     ns=f'/robot_{r}') for r in range(2)]
    nodes = [sim, relpos] + robots
    # running: the simulator has stepped for a while (the pose file grows every step)
    deadline = time.monotonic() + 60
    pose = tmp_path / 'p.f64'
    while time.monotonic() < deadline and (not pose.exists() or pose.stat().st_size < 20000):
        assert all(p.poll() is None for p in nodes), [p.returncode for p in nodes]
        time.sleep(0.2)
    assert pose.exists() and pose.stat().st_size >= 20000, 'the lockstep never ran'
    for p in nodes:                 # all at once, as a terminal's Ctrl-C does
        processes.kill(p, sig)
    for p in nodes:
        out, _ = p.communicate(timeout=30)
        assert p.returncode == 0, out
        assert not [b for b in BAD if b in out], out
