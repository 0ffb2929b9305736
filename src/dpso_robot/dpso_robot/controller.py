"""Recurrent two-neuron ANN of the paper's Fig. 3 (one neuron per wheel).

Weight layout (REFERENCE.md, Pugh's lab code), 24 weights:
  w[0..8]   left neuron  <- ds0..ds8      w[9]  left bias
  w[10..18] right neuron <- ds0..ds8      w[19] right bias
  w[20] left<-left (recurrent)            w[21] left<-right (lateral)
  w[22] right<-left (lateral)             w[23] right<-right (recurrent)
Inputs: IR readings in [0, 1] (ds0..ds8 order), bias input 1, previous
outputs = previous sigmoid values (0.5 at the start of an evaluation).
Wheel speed = max_speed * (2 s - 1) in m/s.
"""
import math

import numpy as np

_expit = None           # scipy.special.expit, imported on first batched use (it costs a robot
SMALL_BATCH = 8         # process 0.3 s of start-up); up to this many robots: libm, bit-identical


def _logistic(v):
    """1 / (1 + exp(-v)) with libm's exp: the same bits as scipy.special.expit (checked on 6
    million values across [-800, 800], the infinities and NaN)."""
    try:
        return 1.0 / (1.0 + math.exp(-v))
    except OverflowError:           # exp(-v) beyond the largest double: expit gives 0.0
        return 0.0

from dpso_common.khepera import MAX_WHEEL_SPEED

NUM_WEIGHTS = 24
INITIAL_OUTPUT = 0.5

_L_IR = slice(0, 9)
_R_IR = slice(10, 19)


def ann_step(weights, ir, prev, out=None):
    """One batched network update.

    weights (n, 24), ir (n, 9), prev (n, 2) previous sigmoid outputs.
    Returns the new sigmoid outputs (n, 2); written into `out` if given
    (out may be `prev` itself: prev is fully read before out is written).
    """
    n = weights.shape[0]
    act = np.empty((n, 2)) if out is None else out
    pl = prev[:, 0]
    pr = prev[:, 1]
    left = np.einsum('ij,ij->i', weights[:, _L_IR], ir)
    left += weights[:, 9]
    left += weights[:, 20] * pl
    left += weights[:, 21] * pr
    right = np.einsum('ij,ij->i', weights[:, _R_IR], ir)
    right += weights[:, 19]
    right += weights[:, 22] * pl
    right += weights[:, 23] * pr
    act[:, 0] = left
    act[:, 1] = right
    if n <= SMALL_BATCH:                    # a robot node: no numpy ufunc overhead, no scipy
        flat = act.reshape(-1)
        for i, v in enumerate(flat.tolist()):
            flat[i] = _logistic(v)
        return act
    global _expit
    if _expit is None:
        from scipy.special import expit as _expit
    return _expit(act, out=act)  # overflow-safe logistic


def wheel_speeds(outputs, max_speed=MAX_WHEEL_SPEED):
    """Sigmoid outputs (n, 2) -> wheel speeds (n, 2) [m/s] in [-max, max]."""
    v = outputs * (2.0 * max_speed)
    v -= max_speed
    return v


class ControllerBank:
    """Controllers of n robots updated together (one ann_step per call).

    One robot (a robot node, n = 1) steps in plain floats around one einsum for both neurons'
    sums (step_one): the same operations in the same order as ann_step, so the same bits
    (tests/test_core_controller.py), with one numpy call a step instead of some twenty."""

    def __init__(self, weights, max_speed=MAX_WHEEL_SPEED):
        w = np.array(weights, dtype=float, ndmin=2)
        if w.ndim != 2 or w.shape[1] != NUM_WEIGHTS:
            raise ValueError(f'weights must be (n, {NUM_WEIGHTS}), got {w.shape}')
        self.weights = w
        self.max_speed = float(max_speed)
        self.prev = np.full((w.shape[0], 2), INITIAL_OUTPUT)
        if w.shape[0] == 1:
            self._cache_one()

    def _cache_one(self):
        """n = 1: both neurons' IR weights as one (2, 9) array, the other weights as floats."""
        w = self.weights[0]
        self._w_ir = np.ascontiguousarray(np.stack([w[_L_IR], w[_R_IR]]))
        self._w_rest = w.tolist()

    @property
    def n(self):
        return self.weights.shape[0]

    def set_weights(self, i, w):
        """Load new weights for robot i (does not reset its state)."""
        w = np.asarray(w, dtype=float)
        if w.shape != (NUM_WEIGHTS,):
            raise ValueError(f'weights must have shape ({NUM_WEIGHTS},)')
        self.weights[i] = w
        if self.n == 1:
            self._cache_one()

    def reset(self, i=None):
        """Previous outputs back to 0.5 (all robots, or robot i)."""
        if i is None:
            self.prev.fill(INITIAL_OUTPUT)
        else:
            self.prev[i] = INITIAL_OUTPUT

    def step(self, ir):
        """ir (n, 9) in [0, 1] -> wheel speeds (n, 2) [m/s], a new array."""
        if self.n == 1:
            return np.array([self.step_one(ir)])
        ann_step(self.weights, np.asarray(ir, dtype=float), self.prev, out=self.prev)
        return wheel_speeds(self.prev, self.max_speed)

    def step_one(self, ir):
        """n = 1: 9 IR readings in [0, 1] -> (left, right) wheel speeds [m/s], as ann_step
        and wheel_speeds compute them."""
        w = self._w_rest
        pl, pr = self.prev[0].tolist()
        left, right = np.einsum('ij,j->i', self._w_ir, np.ravel(ir)).tolist()
        left = _logistic(left + w[9] + w[20] * pl + w[21] * pr)
        right = _logistic(right + w[19] + w[22] * pl + w[23] * pr)
        self.prev[0] = (left, right)
        m = self.max_speed
        return left * (2.0 * m) - m, right * (2.0 * m) - m
