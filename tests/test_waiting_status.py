"""A robot standing still before its start_time still says so: a learning status with
PHASE_WAITING every status_every readings (scripts/run's rejoin watch takes a restarted robot
that sends none for a deaf one), then the statuses of its learning."""
import json
import sys

from dpso_interfaces.msg import LearningStatus

STEPS, EVERY = 24, 4        # readings at 64 ms .. 1.536 s; a status every 4


def test_statuses_while_standing_still_then_learning(tmp_path, processes):
    out = tmp_path / 'statuses.json'
    drv = processes.start_helper('status_driver.py', STEPS, out,
                                 log_path=str(tmp_path / 'driver.log'))
    processes.start(
        [sys.executable, '-m', 'dpso_robot.robot_node', '--ros-args', '-r', '__ns:=/robot_0',
         '-p', 'robot_id:=0', '-p', 'robots:=1', '-p', 'particles:=1', '-p', 'iterations:=1',
         '-p', 'start_time:=1.0', '-p', f'status_every:={EVERY}'],
        log_path=str(tmp_path / 'robot.log'))
    assert drv.wait(timeout=120) == 0, (tmp_path / 'driver.log').read_text()
    statuses = json.loads(out.read_text())
    ms = 1_000_000
    # 15 readings (64 .. 960 ms) come before 1 s: the 4th, 8th and 12th stand-still ones
    waiting = [s for s, phase in statuses if phase == LearningStatus.PHASE_WAITING]
    assert waiting == [4 * 64 * ms, 8 * 64 * ms, 12 * 64 * ms], statuses
    after = [(s, phase) for s, phase in statuses if s >= 1000 * ms]
    assert after and all(phase == LearningStatus.PHASE_EVALUATING for _, phase in after), \
        statuses
