"""Every node ends cleanly on Ctrl-C and on SIGTERM (what scripts/run and `ros2 launch`
send), however many come: exit code 0, no traceback (no KeyboardInterrupt in destroy_node, no callback publishing
on an invalidated context), while the lockstep is running and messages flow."""
import pstats
import signal
import subprocess
import sys
import time

import pytest
from arena_sim import pose_file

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
    # and again every 10 ms until each has exited, as launch's own signal comes after a
    # terminal's: one in the last ~0.1 s of the exit killed the node with -2 / -15
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and any(p.poll() is None for p in nodes):
        time.sleep(0.01)
        for p in nodes:
            if p.poll() is None:
                processes.kill(p, sig)
    for p in nodes:
        out, _ = p.communicate(timeout=30)
        assert p.returncode == 0, out
        assert not [b for b in BAD if b in out], out


def test_profiled_nodes_write_their_profiles_on_stop(processes, tmp_path):
    """DPSO_PROFILE=DIR (scripts/bench run --profile): a node stopped by Ctrl-C leaves a
    pstats file and its text top in DIR, named by namespace and node, that hold its callbacks."""
    prof = tmp_path / 'prof'
    env = dict(processes.env, DPSO_PROFILE=str(prof))
    sim = processes.start([sys.executable, '-m', 'arena_sim.sim_node', '--ros-args', '-p',
                           'robots:=1', '-p', f'pose_log:={tmp_path}/p.f64'], env=env,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    robot = processes.start([sys.executable, '-m', 'dpso_robot.robot_node', '--ros-args',
                             '-p', 'robot_id:=0', '-p', 'robots:=1', '-p', 'particles:=1',
                             '-p', 'use_sim_time:=true', '-p', f'state_dir:={tmp_path}',
                             '-r', '__ns:=/robot_0'], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    pose, deadline = tmp_path / 'p.f64', time.monotonic() + 60
    while time.monotonic() < deadline and (not pose.exists() or pose.stat().st_size < 20000):
        assert sim.poll() is None and robot.poll() is None
        time.sleep(0.2)
    assert pose.exists() and pose.stat().st_size >= 20000, 'the lockstep never ran'
    for p in (sim, robot):
        processes.kill(p, signal.SIGINT)
    for p in (sim, robot):
        out, _ = p.communicate(timeout=30)
        assert p.returncode == 0, out
    steps = sum(len(t) for t, _, _ in pose_file.read(pose))     # steps the world took
    calls = {}
    for name in ('arena_sim', 'robot_0.dpso_robot'):
        assert (prof / f'{name}.txt').read_text().count('\n') > 30
        stats = pstats.Stats(str(prof / f'{name}.prof')).stats
        calls[name] = {func: v[1] for (_, _, func), v in stats.items()}
    # every step the simulator published once and the robot answered once (a few steps at
    # the start and the end aside)
    assert calls['arena_sim']['publish_step'] >= 0.9 * steps
    assert calls['robot_0.dpso_robot']['on_ir'] >= 0.9 * steps


_STUCK = '''
import sys, time
from rclpy.node import Node
from dpso_common.spin import run_node

def ready():
    node = Node('stuck')
    print('ready', flush=True)
    return node

def last_write_that_hangs(node):
    time.sleep(%s)

run_node(ready, on_exit=last_write_that_hangs)
'''


@pytest.mark.parametrize('hang', [30.0, 0.0], ids=['hangs', 'prompt'])
def test_a_stop_that_hangs_shows_where(processes, hang):
    """A node still running STOP_REPORT s after SIGTERM (here: a last write that hangs) writes
    every thread's stack to its log, naming the function it hangs in, before scripts/run's
    SIGKILL at 5 s; a prompt stop writes none."""
    from dpso_common.spin import STOP_REPORT
    p = processes.start([sys.executable, '-c', _STUCK % hang], stdout=subprocess.PIPE,
                        stderr=subprocess.STDOUT, text=True)
    assert p.stdout.readline().strip() == 'ready'
    processes.kill(p, signal.SIGTERM)
    t0 = time.monotonic()
    try:
        out, _ = p.communicate(timeout=STOP_REPORT + 2.0)
    except subprocess.TimeoutExpired:       # still hanging: what it wrote so far
        processes.kill(p, signal.SIGKILL)
        out, _ = p.communicate(timeout=10)
    if hang:
        assert time.monotonic() - t0 >= STOP_REPORT and p.returncode != 0
        assert 'Timeout (' in out and 'last_write_that_hangs' in out, out
    else:
        assert p.returncode == 0 and 'Timeout' not in out, out


_BUSY = '''
import os, signal
from rclpy.node import Node
from dpso_common.spin import run_node

calls = []

def busy():
    node = Node('busy')
    def tick():
        calls.append(1)
        if len(calls) == 3:
            os.kill(os.getpid(), signal.SIGINT)     # as from outside, within a callback
    node.create_timer(0.001, tick)
    return node

run_node(busy, on_exit=lambda node: print('callbacks', len(calls), flush=True))
'''


@pytest.mark.parametrize('executor', ['events', 'single'])
def test_a_stop_ends_the_spin_after_the_callback_it_interrupted(processes, executor):
    """A stop signal that comes during a callback ends the spin when that callback returns:
    none of the events that keep coming (a 1 ms timer here) runs after it, although the
    EventsExecutor dispatches them in batches of up to POLL s (0.2 s: some 200 of them)."""
    env = dict(processes.env, DPSO_EXECUTOR='single' if executor == 'single' else '')
    p = processes.start([sys.executable, '-c', _BUSY], stdout=subprocess.PIPE,
                        stderr=subprocess.STDOUT, text=True, env=env)
    out, _ = p.communicate(timeout=30)
    assert p.returncode == 0 and 'callbacks 3\n' in out, out
