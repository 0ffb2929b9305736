"""The simulator's lockstep protocol (arena_sim.lockstep), without processes: the world steps
exactly when every active, live robot has answered the current step; silence, comebacks,
start-up and pauses as sim_node.py documents them."""
import numpy as np

from arena_sim.lockstep import ACCEPTED, FUTURE, STALE, Lockstep

DT = 64_000_000     # one control step [ns]
ALL = np.ones(3, dtype=bool)


def started(n=3, now=0.0):
    lk = Lockstep(n, step_timeout=1.0, startup_timeout=60.0, now=now)
    lk.started = True
    return lk


def test_steps_only_when_every_active_live_robot_answered_this_step():
    lk = started()
    assert lk.command(0, 0, 0.1) == (ACCEPTED, False)
    assert lk.command(1, 0, 0.1) == (ACCEPTED, False)
    assert not lk.may_step(ALL)                      # robot 2 still owed
    assert lk.may_step(np.array([True, True, False]))   # unless it is inactive
    assert lk.command(2, 0, 0.1)[0] == ACCEPTED and lk.may_step(ALL)
    lk.stepped(DT, 0.11)
    assert not lk.may_step(ALL)                      # a new step: everyone owed again
    assert lk.command(0, 0, 0.12) == (STALE, False)  # last step's answer does not count
    assert lk.command(0, 2 * DT, 0.12) == (FUTURE, False)
    assert lk.stale_commands == 1 and not lk.answered[0]


def test_a_silent_robot_is_not_waited_for_until_it_commands_again():
    lk = started()
    lk.stepped(DT, 10.0)
    lk.command(0, DT, 10.1)
    lk.command(1, DT, 10.1)
    assert lk.tick(10.9, ALL).silenced == []         # not yet step_timeout
    t = lk.tick(11.0, ALL)
    assert t.silenced == [2] and lk.may_step(ALL)    # silent: treated as stopped, step on
    assert list(~lk.live) == [False, False, True]
    lk.stepped(2 * DT, 11.0)
    lk.command(0, 2 * DT, 11.1)
    lk.command(1, 2 * DT, 11.1)
    assert lk.may_step(ALL)                          # robot 2 is still not waited for
    assert lk.command(2, DT, 11.2) == (STALE, True)  # any command: alive again ...
    assert not lk.may_step(ALL)                      # ... and owed the current step


def test_start_up_republishes_then_starts_without_the_missing_after_the_timeout():
    lk = Lockstep(3, step_timeout=1.0, startup_timeout=5.0, now=0.0, startup_republish=0.1)
    assert not lk.may_step(ALL)                      # not started
    assert lk.tick(0.05, ALL).republish is False
    assert lk.tick(0.1, ALL).republish is True and lk.tick(0.15, ALL).republish is False
    lk.command(0, 0, 1.0)
    assert not lk.everyone_answered(ALL)
    t = lk.tick(5.0, ALL)
    assert t.start_missing == [1, 2] and list(lk.live) == [True, False, False]
    lk.started = True
    assert lk.may_step(ALL)                          # robot 0 answered, the others silent


def test_nobody_live_pauses_the_world_and_reminds_everyone():
    lk = started()
    lk.stepped(DT, 0.0)
    assert lk.tick(1.0, ALL).silenced == [0, 1, 2]
    assert not lk.may_step(ALL)                      # nobody to drive the world: paused
    assert lk.tick(1.2, ALL).republish is False      # reminders every paused_republish s
    assert lk.tick(1.5, ALL).republish is True


def test_realtime_silences_robots_whose_commands_stopped():
    lk = Lockstep(2, step_timeout=10.0, startup_timeout=60.0, now=0.0, started=True,
                  cmd_timeout=1.0)                   # realtime: step_timeout plays no part
    lk.realtime_command(0, 0.5)
    assert lk.realtime_silenced(1.2) == [1]          # robot 1 never commanded
    assert lk.realtime_silenced(1.6) == [0]
    assert lk.realtime_command(1, 1.7) is True and lk.live[1]


def test_a_robot_still_owed_gets_its_reading_again_until_it_answers_or_is_silenced():
    lk = Lockstep(3, step_timeout=2.0, startup_timeout=60.0, now=0.0, started=True)
    lk.stepped(DT, 10.0)
    lk.command(0, DT, 10.1)
    assert lk.tick(10.4, ALL).remind == []           # not late yet
    assert lk.tick(10.5, ALL).remind == [1, 2]       # every owed_republish s: the owed ones
    assert lk.tick(10.7, ALL).remind == []
    lk.command(1, DT, 10.8)
    assert lk.tick(11.0, ALL).remind == [2]
    assert lk.tick(11.5, np.array([True, True, False])).remind == []   # inactive: not owed
    t = lk.tick(12.0, ALL)
    assert t.silenced == [2] and t.remind == []      # step_timeout: no more reminders
    lk.stepped(2 * DT, 12.0)                         # a new step: late counts from it
    assert lk.tick(12.4, ALL).remind == [] and lk.tick(12.5, ALL).remind == [0, 1]


def test_the_counted_answers_agree_with_the_flags_through_any_history():
    """may_step counts the owed robots once per step and then counts answers down; through a
    random history of commands (this step's, stale, repeated, future), activations, silences,
    comebacks and steps it must say exactly what the flags say."""
    rng = np.random.default_rng(2)
    n = 6
    lk = started(n)
    active = np.ones(n, dtype=bool)
    now, k = 0.0, 0
    for _ in range(5000):
        now += 0.05
        r = rng.random()
        i = int(rng.integers(n))
        if r < 0.6:
            lk.command(i, (k - int(rng.random() < 0.1) + int(rng.random() < 0.05)) * DT, now)
        elif r < 0.7:
            active[i] = not active[i]           # set_active flips a robot (in place)
        elif r < 0.8:
            lk.tick(now + rng.uniform(0, 2.0), active)      # may silence the late ones
        driving = active & lk.live
        expect = bool(driving.any()) and not (driving & ~lk.answered).any()
        assert lk.may_step(active) == expect
        if expect and rng.random() < 0.9:
            k += 1
            lk.stepped(k * DT, now)
