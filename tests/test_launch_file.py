"""The launch path (swarm.launch.py, dpso_experiments/launch_run.py) where launch and
launch_ros are installed (a ROS 2 Jazzy install; they have no wheels on PyPI): every argument
described from the spec; a run gives scripts/run's results and ends by itself; a robot that
dies is respawned and resumes from its checkpoint, a simulator that dies starts a new clock
that the results count (on_child_exit:=stop: the run ends); robots run on the CPUs scripts/run
gives them; Ctrl-C ends everything cleanly."""
import csv
import json
import os
import py_compile
import signal
import subprocess
import sys
import time

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LAUNCH_FILE = os.path.join(ROOT, 'src', 'dpso_experiments', 'launch', 'swarm.launch.py')
REASON = 'launch / launch_ros are not on PyPI; present on a real ROS 2 Jazzy install'
BAD = ('Traceback', 'KeyboardInterrupt', 'context is invalid', 'terminate called')
SMALL = dict(robots=2, particles=2, iterations=1, eval_seconds=2.0, final_select_repeats=1,
             final_test_repeats=2, seed=3)
ROS2 = [sys.executable, '-c', 'import sys; from ros2cli.cli import main; sys.exit(main())']


def test_launch_file_compiles():
    py_compile.compile(LAUNCH_FILE, doraise=True)


def test_every_argument_is_the_specs_with_its_description():
    pytest.importorskip('launch_ros', reason=REASON)
    from launch.actions import DeclareLaunchArgument
    from dpso_experiments.launch_run import generate_launch_description
    from dpso_experiments.spec import LAUNCH
    declared = [a for a in generate_launch_description().entities
                if isinstance(a, DeclareLaunchArgument)]
    assert [a.name for a in declared] == LAUNCH.names()
    for a in declared:
        p = LAUNCH[a.name]
        assert a.description == p.describe() and 'no description' not in a.description
        assert p.parse(''.join(s.perform(None) for s in a.default_value)) == p.default


def _launch(processes, out, **args):
    pytest.importorskip('launch_ros', reason=REASON)
    pytest.importorskip('ros2launch', reason=REASON)
    argv = ROS2 + ['launch', 'dpso_experiments', 'swarm.launch.py', f'out:={out}'] + \
        [f'{k}:={v}' for k, v in args.items()]
    return processes.start(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _evaluations(out):
    with open(os.path.join(out, 'evaluations.csv')) as f:
        return sorted(tuple(row[:6]) for row in csv.reader(f))


def test_a_launch_run_gives_scripts_runs_results_and_ends_by_itself(processes, tmp_path):
    launched = _launch(processes, tmp_path / 'launch', **SMALL)
    text, _ = launched.communicate(timeout=300)
    assert launched.returncode == 0, text
    assert not [b for b in BAD if b in text], text
    assert 'learning: 8/8 evaluations' in text and 'run completed' in text, text
    ran = processes.start([sys.executable, '-m', 'dpso_experiments.run', '--out',
                           str(tmp_path / 'run')] + [x for k, v in SMALL.items() for x in (
                               '--' + k.replace('_', '-'), str(v))],
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    out, _ = ran.communicate(timeout=300)
    assert ran.returncode == 0, out
    a, b = (json.loads((tmp_path / d / 'summary.json').read_text()) for d in ('launch', 'run'))
    assert a['status'] == b['status'] == 'completed'
    for key in ('iterations_completed', 'best_performance', 'best_weights', 'history', 'final',
                'evaluations'):
        assert a[key] == b[key], key
    assert _evaluations(tmp_path / 'launch') == _evaluations(tmp_path / 'run')
    assert a['startup_seconds'] > 0 and a['restarts'] == {}
    for name in ('history.csv', 'learning_curve.png', 'trajectories.png', 'arena.gif'):
        assert (tmp_path / 'launch' / name).exists(), name
    again = _launch(processes, tmp_path / 'launch', **SMALL)    # a new run: the first moves
    text, _ = again.communicate(timeout=300)
    assert again.returncode == 0, text
    assert f"{tmp_path / 'launch'} held an earlier run: moved to {tmp_path / 'launch'}.1" in text
    c = json.loads((tmp_path / 'launch' / 'summary.json').read_text())
    assert json.loads((tmp_path / 'launch.1' / 'summary.json').read_text()) == a
    for key in ('iterations_completed', 'best_performance', 'best_weights', 'evaluations'):
        assert c[key] == a[key], key


def _wait_for(p, marker, lines, timeout):
    end = time.monotonic() + timeout
    for line in p.stdout:
        lines.append(line)
        if marker in line or time.monotonic() > end:
            return marker in line
    return False


def _child_pid(launched, pattern):
    pids = subprocess.run(['pgrep', '-P', str(launched.pid), '-f', pattern],
                          capture_output=True, text=True).stdout.split()
    assert len(pids) == 1, (pattern, pids)
    return int(pids[0])


def _kill_child(launched, pattern):
    os.kill(_child_pid(launched, pattern), signal.SIGKILL)


def _pinned_as_scripts_run_pins(launched, robots):
    """pin_robots: robot r on CPU r mod N of the CPUs the launch may use, every thread."""
    from dpso_experiments import run_nodes
    for r in range(robots):
        pid = _child_pid(launched, f'__ns:=/robot_{r}')
        want = set(run_nodes.robot_cpus({'pin_robots': True}, r))
        got = [os.sched_getaffinity(int(t)) for t in os.listdir(f'/proc/{pid}/task')]
        assert len(got) > 1 and all(g == want for g in got), (r, want, got)


def test_dead_nodes_respawn_and_ctrl_c_ends_all_cleanly(processes, tmp_path):
    """A robot resumes from its checkpoint; the simulator starts again at sim time 0, and the
    results node counts the time of both clocks."""
    out = tmp_path / 'launch'
    launched = _launch(processes, out, robots=2, particles=2, iterations=50,
                       eval_seconds=30.0, seed=1)
    lines = []
    assert _wait_for(launched, 'iteration 2/50', lines, 120), ''.join(lines)
    _pinned_as_scripts_run_pins(launched, 2)
    _kill_child(launched, '__ns:=/robot_1')
    assert _wait_for(launched, 'resumed from checkpoint', lines, 60), ''.join(lines)
    _pinned_as_scripts_run_pins(launched, 2)       # the respawned one too
    assert _wait_for(launched, 'iteration', lines, 60), ''.join(lines)   # learning goes on
    _kill_child(launched, 'arena_sim --ros-args')
    assert _wait_for(launched, 'a new time base', lines, 60), ''.join(lines)
    for _ in range(2):      # two iterations on the new clock: 2 x 30 s, more than the old
        assert _wait_for(launched, 'iteration', lines, 60), ''.join(lines)   # clock's lead
    processes.kill(launched, signal.SIGINT)     # a terminal's Ctrl-C: the whole group
    rest, _ = launched.communicate(timeout=120)
    text = ''.join(lines) + rest
    assert launched.returncode == 0, text
    assert 'robot_1 exited with code -9: respawning it from its checkpoint' in text
    assert 'arena_sim exited with code -9: respawning it with the same parameters' in text
    assert not [b for b in BAD if b in text], text
    assert text.count('has died') == 2, text       # the two killed, nothing at Ctrl-C
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['status'] == 'interrupted'
    assert summary['restarts'] == {'robot_1': 1, 'arena_sim': 1}
    assert summary['iterations_completed'] >= 4
    # each robot evaluates one controller after another: the run covered at least its
    # evaluations' sim time (the old clock's lead alone would be less)
    with open(out / 'evaluations.csv') as f:
        robots = [row[1] for row in csv.reader(f) if row[0] == 'learn']
    assert summary['sim_seconds'] >= 30.0 * max(robots.count(r) for r in set(robots)), summary


@pytest.mark.parametrize('victim, match, neighborhood, timeout', [
    ('robot_1', '__ns:=/robot_1', 'lbest', 4.0),
    ('relpos_emulator', 'relpos_emulator/relpos_emulator', 'model_b', 8.0)])
def test_a_respawned_child_that_stays_deaf_is_respawned_again(processes, tmp_path, victim, match,
                                                             neighborhood, timeout):
    """As scripts/run's rejoin watch (test_faults.py): a respawn made deaf to the simulator on
    purpose is killed after rejoin_timeout, respawned, and the run completes."""
    out, starts = tmp_path / 'launch', tmp_path / 'starts'
    starts.mkdir()
    helper = os.path.join(ROOT, 'tests', 'ros_helpers', 'deaf_restart.py')
    launched = _launch(processes, out, robots=2, particles=2, iterations=10, eval_seconds=2.0,
                       skip_final='true', seed=2, rejoin_timeout=timeout,
                       neighborhood=neighborhood,
                       prefix=f'{sys.executable} {helper} {starts} {victim} {{name}}')
    lines = []
    # the first progress line that names an iteration (at 20 x a line can skip one)
    assert _wait_for(launched, 'iteration ', lines, 120), ''.join(lines)
    _kill_child(launched, match)
    rest, _ = launched.communicate(timeout=180)
    text = ''.join(lines) + rest
    assert launched.returncode == 0, text
    assert f'{victim} has not rejoined the run' in text and 'run completed' in text, text
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['status'] == 'completed' and summary['iterations_completed'] == 10
    assert summary['restarts'] == {victim: 2}
    assert summary['rejoin_retries'] == {victim: 1}
    assert (starts / f'starts_{victim}').read_text() == '3'


def test_with_on_child_exit_stop_a_dead_robot_ends_the_run(processes, tmp_path):
    out = tmp_path / 'launch'
    launched = _launch(processes, out, robots=2, particles=2, iterations=50,
                       eval_seconds=30.0, on_child_exit='stop')
    lines = []
    assert _wait_for(launched, 'iteration 1/50', lines, 120), ''.join(lines)
    robot = subprocess.run(['pgrep', '-P', str(launched.pid), '-f', '__ns:=/robot_1'],
                           capture_output=True, text=True).stdout.split()
    os.kill(int(robot[0]), signal.SIGKILL)
    rest, _ = launched.communicate(timeout=120)      # it ends by itself, failed: exit 1
    text = ''.join(lines) + rest
    assert launched.returncode == 1, text
    assert 'robot_1 exited with code -9: stopping the run' in text and 'respawning' not in text
    assert 'Caught exception in launch (see debug for traceback): robot_1 exited' in text
    assert text.count('has died') == 1 and not [b for b in BAD if b in text], text
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['status'] == 'child failed: robot_1 exited with code -9'


def test_keys_inside_an_out_whose_earlier_run_moves_aside_are_refused(tmp_path):
    pytest.importorskip('launch_ros', reason=REASON)
    from dpso_common.config import ConfigError
    from dpso_experiments.launch_run import LaunchRun
    from dpso_experiments.spec import LAUNCH
    out = tmp_path / 'launch'
    (out / 'keys').mkdir(parents=True)           # an earlier run's, with its keys
    o = dict({p.name: p.default for p in LAUNCH}, out=str(out), key_dir=str(out / 'keys'))
    with pytest.raises(ConfigError, match='lies in out'):
        LaunchRun(o)
    assert (out / 'keys').is_dir() and not (tmp_path / 'launch.1').exists()
