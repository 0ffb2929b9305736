"""The rejoin watch of scripts/run (dpso_experiments.rejoin): which restarted child is started
again, when, and how often."""
from dpso_experiments.rejoin import RejoinWatch, robot_of


def test_robot_names():
    assert robot_of('robot_12') == 12 and robot_of('robot_0') == 0
    assert robot_of('arena_sim') is None and robot_of('relpos_emulator') is None
    assert robot_of('robot_') is None and robot_of('robots_1') is None


def test_a_robot_rejoins_with_its_own_status_after_its_restart():
    w = RejoinWatch(timeout=30.0)
    w.restarted('robot_2', 100.0)
    heard = {0: 120.0, 1: 125.0, 2: 99.0}          # robot 2 last heard before its restart
    assert w.overdue(129.9, heard) == []           # not yet overdue
    assert w.overdue(130.0, heard) == ['robot_2']  # the others' statuses do not count
    heard[2] = 131.0
    assert w.overdue(140.0, heard) == [] and w.pending == {}


def test_the_simulator_rejoins_with_any_robot_status_and_a_deaf_robot_goes_first():
    w = RejoinWatch(timeout=30.0, sim_grace=60.0)
    w.restarted('arena_sim', 100.0)
    w.restarted('robot_1', 101.0)
    heard = {0: 90.0, 1: 90.0}
    # nobody is heard: the simulator may be waiting for the deaf robot, which goes first
    assert w.overdue(131.0, heard) == ['robot_1']
    w.restarted('robot_1', 131.0)               # started again
    assert w.overdue(140.0, heard) == []
    heard[1] = 141.0                            # it answers: the simulator's readings got out
    assert w.overdue(200.0, heard) == [] and w.pending == {}


def test_a_deaf_simulator_is_started_again_though_robots_it_keeps_silent_are_owed():
    w = RejoinWatch(timeout=30.0, sim_grace=60.0)
    w.restarted('robot_3', 99.0)
    w.restarted('arena_sim', 100.0)
    assert w.overdue(129.0, {}) == ['robot_3']
    w.restarted('robot_3', 129.0)
    assert w.overdue(159.0, {}) == ['robot_3']
    w.restarted('robot_3', 159.0)
    assert w.overdue(190.0, {}) == ['arena_sim', 'robot_3']


def test_a_deaf_simulator_alone_is_overdue_after_its_own_startup_wait_too():
    w = RejoinWatch(timeout=10.0, sim_grace=60.0)   # it waits 60 s for every robot to answer
    w.restarted('arena_sim', 0.0)
    assert w.overdue(69.9, {0: -1.0, 1: -2.0}) == []
    assert w.overdue(70.0, {0: -1.0, 1: -2.0}) == ['arena_sim']


def test_retries_are_bounded_and_the_emulator_is_not_watched():
    w = RejoinWatch(timeout=5.0, max_retries=2)
    w.restarted('relpos_emulator', 0.0)
    assert w.pending == {}
    assert w.retry('robot_0') and w.retry('robot_0') and not w.retry('robot_0')
    assert w.retries == {'robot_0': 2}


def test_off_and_cleared():
    off = RejoinWatch(timeout=0.0)
    off.restarted('robot_0', 0.0)
    assert off.overdue(1e6, {}) == []
    w = RejoinWatch(timeout=1.0)
    w.restarted('robot_0', 0.0)
    w.clear()                                   # the phase ended: its children are gone
    assert w.overdue(10.0, {}) == []
