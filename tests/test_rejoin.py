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
    heard = {'robot_0': 120.0, 'robot_1': 125.0, 'robot_2': 99.0}   # robot_2: before it
    assert w.overdue(129.9, heard) == []           # not yet overdue
    assert w.overdue(130.0, heard) == ['robot_2']  # the others' statuses do not count
    heard['robot_2'] = 131.0
    assert w.overdue(140.0, heard) == [] and w.pending == {}


def test_the_simulator_rejoins_with_any_robot_status_and_a_deaf_robot_goes_first():
    w = RejoinWatch(timeout=30.0, sim_grace=60.0)
    w.restarted('arena_sim', 100.0)
    w.restarted('robot_1', 101.0)
    heard = {'robot_0': 90.0, 'robot_1': 90.0}
    # nobody is heard: the simulator may be waiting for the deaf robot, which goes first
    assert w.overdue(131.0, heard) == ['robot_1']
    w.restarted('robot_1', 131.0)               # started again
    assert w.overdue(140.0, heard) == []
    heard['robot_1'] = 141.0      # it answers: the simulator's readings got out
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
    assert w.overdue(69.9, {'robot_0': -1.0, 'robot_1': -2.0}) == []
    assert w.overdue(70.0, {'robot_0': -1.0, 'robot_1': -2.0}) == ['arena_sim']


def test_the_emulator_rejoins_with_a_new_round_once_nobody_else_is_owed():
    w = RejoinWatch(timeout=5.0, sim_grace=60.0)
    w.restarted('arena_sim', 100.0)
    w.restarted('relpos_emulator', 100.5)
    heard = {'relpos_emulator': 99.0}           # its last round before the restart
    # the simulator waits for the robots: no poses, no rounds; the emulator's time waits too
    assert w.overdue(150.0, heard) == []
    heard['robot_0'] = 151.0                    # the simulator has rejoined at 151 s
    assert w.overdue(152.0, heard) == [] and set(w.pending) == {'relpos_emulator'}
    # its 5 s count from the last look that found the simulator still owed a rejoin
    assert w.overdue(154.9, heard) == []
    assert w.overdue(155.0, heard) == ['relpos_emulator']
    w.restarted('relpos_emulator', 155.0)       # started again; it reports a new round
    heard['relpos_emulator'] = 156.0
    assert w.overdue(170.0, heard) == [] and w.pending == {}
    # a robot's status says nothing about the emulator
    w.restarted('relpos_emulator', 200.0)
    assert w.overdue(205.0, {'robot_0': 204.0, 'robot_1': 204.5}) == ['relpos_emulator']


def test_retries_are_bounded_and_only_run_children_are_watched():
    w = RejoinWatch(timeout=5.0, max_retries=2)
    w.restarted('recorder', 0.0)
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


def test_the_monitor_hears_the_emulator_working_when_its_round_count_moves(monkeypatch):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from dpso_experiments import monitor
    m = monitor.SwarmMonitor.__new__(monitor.SwarmMonitor)     # its bookkeeping only, no ROS
    m.heard, m.emulator_rounds = {}, None
    clock = iter(range(100, 200))
    monkeypatch.setattr(monitor.time, 'monotonic', lambda: float(next(clock)))

    def diag(name, rounds):
        values = [KeyValue(key='rejected_total', value='0')]
        if rounds is not None:
            values.append(KeyValue(key='rounds', value=str(rounds)))
        m.on_diagnostics(DiagnosticArray(status=[
            DiagnosticStatus(name='arena_sim', values=[KeyValue(key='rounds', value='7')]),
            DiagnosticStatus(name=name, values=values)]))
        return m.heard.get('relpos_emulator')

    assert diag('relpos_emulator', 0) is None       # up, but it has measured nothing
    assert diag('relpos_emulator', 12) == 100.0     # rounds measured: it hears the poses
    assert diag('relpos_emulator', 12) == 100.0     # the world stands still: no news
    assert diag('relpos_emulator', 0) == 100.0      # restarted, deaf: still the old time
    assert diag('relpos_emulator', 'x') == 100.0    # not a count: ignored
    assert diag('relpos_emulator', None) == 100.0   # no count at all
    assert diag('dpso_monitor', 30) == 100.0        # another node's status says nothing
    assert diag('relpos_emulator', 3) == 101.0      # the restarted one measures
