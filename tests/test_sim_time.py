"""SimTime: the simulated time a run covered, across phases and simulator restarts."""
import json

from dpso_experiments.sim_time import SimTime


def test_a_restarted_simulators_time_adds_to_the_old_ones():
    st = SimTime()
    for t in (0.0, 12.5, 12.4, 30.0):           # messages of several robots, a little out of order
        st.stamp('learn', t)
    st.new_time_base('learn')                   # the simulator died at 30 s and starts again
    assert st.last == 0.0 and st.of('learn') == 30.0
    st.stamp('learn', 30.0)                     # the dead one's, still on its way: nothing
    st.stamp('learn', 29.9)                     # (a stamp below its last is the new clock's)
    assert st.of('learn') == 30.0 + 29.9
    st.stamp('learn', 40.0)                     # the new one passes the old one's last stamp
    assert st.of('learn') == 70.0
    st.stamp('alone', 8.0)                      # the next phase, its own simulator
    assert st.by_phase() == {'alone': 8.0, 'learn': 70.0}


def test_without_restarts_it_is_the_latest_stamp():
    st = SimTime()
    for t in (1.0, 3.0, 2.0):
        st.stamp('learn', t)
    assert st.by_phase() == {'learn': 3.0} and st.last == 2.0


def test_a_restart_before_any_stamp_loses_nothing():
    st = SimTime()
    st.new_time_base('learn')                   # the simulator died before anyone heard it
    st.stamp('learn', 0.0)
    st.stamp('learn', 5.0)
    assert st.of('learn') == 5.0


def test_a_restart_late_in_a_phase_does_not_hold_back_the_next():
    st = SimTime()
    st.stamp('learn', 50.0)
    st.new_time_base('learn')                   # restarted; the phase ends before it is heard
    st.stamp('alone', 60.0)                     # the next phase's own simulator
    assert st.of('alone') == 60.0


def test_the_launch_paths_respawn_count_tells_of_each_new_time_base(tmp_path):
    from dpso_experiments.results_node import SimRestarts
    path = tmp_path / 'restarts.json'
    path.write_text(json.dumps({'arena_sim': 1}))   # an earlier phase's simulator
    sr = SimRestarts(str(path))
    assert sr.new() == 0
    path.write_text(json.dumps({'arena_sim': 1, 'robot_0': 1}))
    assert sr.new() == 0                            # a robot's respawn: the same clock
    path.write_text(json.dumps({'arena_sim': 3, 'robot_0': 1}))
    assert sr.new() == 2 and sr.new() == 0          # two respawns, each counted once
    for bad in ('{"arena_sim": "x"}', '[1]', 'not json', '{"arena_sim": 2}'):
        path.write_text(bad)                        # broken, or lower: nothing new
        assert sr.new() == 0, bad
    path.unlink()
    assert sr.new() == 0
    assert SimRestarts(str(tmp_path / 'none.json')).new() == 0
