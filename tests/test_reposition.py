"""A robot's random reposition (shuffle 'reposition') is never skipped: it answers the step that
starts the shuffle only once the simulator has taken its request, also when the simulator's
service was not there yet when the shuffle began. (It used to be skipped then, silently: with
30 robot processes starting on two cores, some robots had not discovered the service by their
first shuffle, and the run differed from the engine's for its seed while its lockstep counted
as held.)"""
import json
import sys

STEPS = 16          # the first evaluation ends, and its shuffle starts, at step 10


def test_the_step_that_starts_a_shuffle_waits_for_the_late_service(tmp_path, processes):
    out = tmp_path / 'sim.json'
    sim = processes.start_helper('late_service.py', STEPS, out,
                                 log_path=str(tmp_path / 'sim.log'))
    processes.start(
        [sys.executable, '-m', 'dpso_robot.robot_node', '--ros-args', '-r', '__ns:=/robot_0',
         '-p', 'robot_id:=0', '-p', 'robots:=1', '-p', 'particles:=1', '-p', 'iterations:=1',
         '-p', 'eval_seconds:=0.64', '-p', 'shuffle_seconds:=0.32', '-p', 'shuffle:=reposition'],
        log_path=str(tmp_path / 'robot.log'))
    assert sim.wait(timeout=120) == 0, (tmp_path / 'sim.log').read_text()
    r = json.loads(out.read_text())
    log = (tmp_path / 'robot.log').read_text()
    assert len(r['latency']) == STEPS and None not in r['latency'], (r, log)
    # the shuffle's first step waited for the service, which was then asked before that step
    # was answered, once (the repeats of its reading meanwhile were not answered either)
    assert r['service_at'] == 10, (r, log)
    assert r['requests'] == [dict(step=10, robot_id=0, answered=False)], (r, log)
    assert r['latency'][10] > 1.5
    assert 'randomize_pose is not available (yet)' in log
