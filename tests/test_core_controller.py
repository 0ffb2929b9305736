import numpy as np
from scipy.special import expit

from dpso_common.khepera import MAX_WHEEL_SPEED
from dpso_robot.controller import NUM_WEIGHTS, ControllerBank, ann_step, wheel_speeds


def one(w):
    """One robot's controller: a bank of size 1."""
    return ControllerBank(np.asarray(w, dtype=float).reshape(1, -1))


def step(bank, ir):
    """ir (9,) -> (v_left, v_right) [m/s] of a bank of size 1."""
    v = bank.step(np.asarray(ir, dtype=float).reshape(1, 9))
    return float(v[0, 0]), float(v[0, 1])


def test_zero_weights_stand_still():
    c = one(np.zeros(NUM_WEIGHTS))
    for _ in range(3):
        assert step(c, np.random.default_rng(0).random(9)) == (0.0, 0.0)


def test_layout_single_sensor_weight_drives_left_only():
    w = np.zeros(24)
    w[3] = 2.0
    ir = np.zeros(9)
    ir[3] = 0.5
    vl, vr = step(one(w), ir)
    assert np.isclose(vl, MAX_WHEEL_SPEED * (2 * expit(1.0) - 1))
    assert vr == 0.0
    ir2 = np.zeros(9)
    ir2[4] = 1.0                      # another sensor has no effect
    assert step(one(w), ir2) == (0.0, 0.0)


def test_layout_right_neuron_and_biases():
    w = np.zeros(24)
    w[10 + 8] = -3.0                  # right <- ds8
    w[9] = 0.7                        # left bias
    ir = np.zeros(9)
    ir[8] = 1.0
    vl, vr = step(one(w), ir)
    assert np.isclose(vl, 0.25 * (2 * expit(0.7) - 1))
    assert np.isclose(vr, 0.25 * (2 * expit(-3.0) - 1))
    w = np.zeros(24)
    w[19] = -1.0
    vl, vr = step(one(w), np.zeros(9))
    assert vl == 0.0 and np.isclose(vr, 0.25 * (2 * expit(-1.0) - 1))


def test_recurrent_weights_matter_from_second_step():
    w = np.zeros(24)
    w[9] = 1.0                        # left bias
    w[22] = 4.0                       # right <- left (lateral)
    c = one(w)
    # step 1: prev = (0.5, 0.5) -> right act = 4*0.5 = 2
    vl1, vr1 = step(c, np.zeros(9))
    s_l1 = expit(1.0)
    assert np.isclose(vr1, 0.25 * (2 * expit(2.0) - 1))
    vl2, vr2 = step(c, np.zeros(9))
    assert np.isclose(vl2, vl1)
    assert np.isclose(vr2, 0.25 * (2 * expit(4.0 * s_l1) - 1))
    c.reset()
    assert np.isclose(step(c, np.zeros(9))[1], vr1)


def test_recurrent_self_weight_uses_previous_output():
    # with prev = 0.5 a recurrent weight r shifts the first activation by r/2,
    # then by r * s(previous): the second step differs from the first
    w = np.zeros(24)
    w[23] = -2.0
    w[19] = 1.0
    c = one(w)
    v1 = step(c, np.zeros(9))[1]
    v2 = step(c, np.zeros(9))[1]
    assert np.isclose(v1, 0.25 * (2 * expit(0.0) - 1))
    assert np.isclose(v2, 0.25 * (2 * expit(1.0 - 2.0 * 0.5) - 1))
    v3 = step(c, np.zeros(9))[1]
    assert np.isclose(v3, v2)         # fixed point at s = 0.5


def test_bank_matches_single_controllers_and_no_overflow():
    rng = np.random.default_rng(1)
    W = rng.uniform(-20, 20, (4, 24))
    W[0] *= 1e3                       # huge activations must not overflow
    bank = ControllerBank(W)
    singles = [one(w) for w in W]
    for _ in range(5):
        ir = rng.random((4, 9))
        v = bank.step(ir)
        assert np.all(np.isfinite(v)) and np.all(np.abs(v) <= MAX_WHEEL_SPEED)
        for i, c in enumerate(singles):
            assert np.allclose(v[i], step(c, ir[i]))
    bank.set_weights(2, np.zeros(24))
    bank.reset(2)
    assert np.all(bank.step(rng.random((4, 9)))[2] == 0.0)


def test_ann_step_pure_and_out():
    rng = np.random.default_rng(2)
    W, ir, prev = rng.normal(size=(3, 24)), rng.random((3, 9)), rng.random((3, 2))
    prev0 = prev.copy()
    s = ann_step(W, ir, prev)
    assert np.array_equal(prev, prev0)
    act_l = (W[:, :9] * ir).sum(1) + W[:, 9] + W[:, 20] * prev[:, 0] + W[:, 21] * prev[:, 1]
    act_r = (W[:, 10:19] * ir).sum(1) + W[:, 19] + W[:, 22] * prev[:, 0] + W[:, 23] * prev[:, 1]
    assert np.allclose(s, expit(np.stack([act_l, act_r], 1)))
    out = prev.copy()
    ann_step(W, ir, out, out=out)     # in place on prev is allowed
    assert np.allclose(out, s)
    assert np.allclose(wheel_speeds(np.array([[0.0, 1.0]]), 0.25), [[-0.25, 0.25]])


def test_small_and_batched_logistic_give_the_same_bits():
    """A robot node (one controller, libm's exp) and the batched engine (scipy's expit) must
    compute the same outputs to the bit, or the ROS path and the engine drift apart."""
    rng = np.random.default_rng(5)
    w = rng.normal(0, 2, (64, 24))
    w[32:] *= 100                                # huge weights: saturated and overflowing
    ir = rng.uniform(0, 1, (64, 9))
    prev = rng.uniform(0, 1, (64, 2))
    batched = ann_step(w, ir, prev)
    one_by_one = np.vstack([ann_step(w[i:i + 1], ir[i:i + 1], prev[i:i + 1]) for i in range(64)])
    assert np.array_equal(batched, one_by_one)
    assert np.any(batched == 0.0) and np.any(batched == 1.0)   # the tails were exercised


def test_one_controller_bank_steps_the_batched_bits():
    """A robot node's bank (n = 1: floats around one einsum) and a row of the engine's batched
    bank give the same wheel speeds and states to the bit, step after step, saturated and
    overflowing weights included, across new weights and resets."""
    rng = np.random.default_rng(11)
    team = 12
    w = rng.normal(0, 2, (team, 24))
    w[6:] *= 100
    batched = ControllerBank(w, 0.25)
    single = [ControllerBank(w[i], 0.25) for i in range(team)]
    for k in range(300):
        if k % 50 == 49:                        # a new evaluation: new weights, reset state
            i = int(rng.integers(team))
            w_new = rng.normal(0, 5, 24)
            batched.set_weights(i, w_new)
            batched.reset(i)
            single[i].set_weights(0, w_new)
            single[i].reset()
        ir = rng.uniform(0, 1, (team, 9)) * (rng.random((team, 9)) < 0.5)
        v = batched.step(ir)
        for i in range(team):
            assert np.array_equal(single[i].step(ir[i:i + 1]), v[i:i + 1])
            assert np.array_equal(single[i].prev, batched.prev[i:i + 1])
    assert np.any(np.abs(v) == 0.25)            # saturated outputs were exercised
