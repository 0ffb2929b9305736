"""A robot's judgement of its readings' stamps (dpso_robot.stamps), without processes."""
from dpso_robot.stamps import (FUTURE, OLD, REPEAT, STAND_STILL, STEP, StampGuard, Verdict,
                             in_future)

DT = 64_000_000     # [ns]


def test_in_order_readings_step_and_a_repeat_is_answered_again():
    g = StampGuard(0.064)
    assert [g.check(k * DT).action for k in range(3)] == [STEP] * 3
    assert g.check(2 * DT).action == REPEAT
    assert g.check(3 * DT).restart == ''


def test_a_small_step_back_is_rejected_and_does_not_move_the_last_stamp():
    g = StampGuard(0.064)
    for k in range(10):
        g.check(k * DT)
    assert g.check(7 * DT).action == OLD              # 2 steps back: out of order
    assert g.check(10 * DT).restart == ''             # and the next one is still in sequence


def test_a_big_step_back_is_a_new_time_base_and_a_gap_restarts_the_evaluation():
    g = StampGuard(0.064)
    for k in range(100):
        g.check(k * DT)
    v = g.check(0)                                    # the simulator restarted at t = 0
    assert (v.action, v.restart) == (STEP, 'time_base') and abs(v.seconds - 99 * 0.064) < 1e-9
    assert g.check(2 * DT).restart == ''              # 2 steps: no gap yet (limit 2.5)
    v = g.check(5 * DT)                               # 3 steps: readings were lost
    assert v.restart == 'gap' and abs(v.seconds - 0.192) < 1e-9


def test_readings_before_the_start_time_stand_still():
    g = StampGuard(0.064, start_time=1.0)
    assert g.check(15 * DT).action == STAND_STILL     # 0.96 s
    assert g.check(16 * DT).action == STEP            # 1.024 s


def test_a_short_gap_is_bridged_and_a_long_one_restarts():
    g = StampGuard(0.064, max_gap=1.0)
    g.check(0)
    v = g.check(10 * DT)                              # 9 readings lost, 0.64 s: bridged
    assert (v.action, v.restart, v.bridged) == (STEP, '', 9) and abs(v.seconds - 0.64) < 1e-9
    assert g.check(11 * DT).bridged == 0              # back in sequence
    v = g.check(11 * DT + 1_000_000_001)              # just over max_gap: restarts
    assert (v.restart, v.bridged) == ('gap', 0)
    assert StampGuard(0.064, max_gap=0.0).check(0) == Verdict(STEP)


def test_a_stamp_far_ahead_of_the_clock_is_rejected_and_changes_nothing():
    g = StampGuard(0.064, max_gap=1.0, future_tolerance=5.0)
    now = 100 * 10**9
    assert g.check(now, now).action == STEP
    v = g.check(now + 6 * 10**9, now)                 # 6 s ahead of the receiver's clock
    assert v.action == FUTURE and abs(v.seconds - 6.0) < 1e-9
    assert g.check(now + DT, now).restart == ''       # the last stamp did not move
    assert g.check(now + 2 * DT + 4 * 10**9, now + DT).action == STEP   # 4 s ahead: tolerated
    # no clock yet (sim time before the first /clock is 0): nothing is in the future
    assert not in_future(10**18, 0, 5.0) and not in_future(10**18, None, 5.0)
    assert in_future(6 * 10**9 + 1, 10**9, 5.0) and not in_future(6 * 10**9, 10**9, 5.0)
