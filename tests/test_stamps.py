"""A robot's judgement of its readings' stamps (dpso_robot.stamps), without processes."""
from dpso_robot.stamps import OLD, REPEAT, STAND_STILL, STEP, StampGuard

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
