"""Floreano & Mondada obstacle-avoidance performance F = V (1 - sqrt(dv)) (1 - i).

Exact definitions (REFERENCE.md, time averages over the T control steps of
one evaluation, m = max wheel speed):
  V  = mean_t clip((|vL| + |vR|) / (2 m), 0, 1)
  dv = mean_t clip(|vL - vR| / (2 m), 0, 1)
  i  = max_k mean_t clip(ir_k, 0, 1)     (k over the 9 sensors)
The clips keep F in [0, 1] even when measured speeds exceed m (slip noise).
F = 0 for an evaluation with no steps.
"""
import numpy as np

from dpso_common.khepera import MAX_WHEEL_SPEED, NUM_SENSORS


class PerformanceAccumulator:
    """Running sums of the three terms for n robots.

    One robot (a robot node) is summed in plain floats: the same IEEE operations on the same
    values as the array path, so the same bits (tests/test_core_performance.py), without the dozen
    numpy calls a step costs, which in a node woken among a dozen processes cost far more than
    the arithmetic (a cold cache at every reading)."""

    def __init__(self, n=1, max_speed=MAX_WHEEL_SPEED):
        self.n = int(n)
        self._scale = 1.0 / (2.0 * float(max_speed))
        self._speed = np.zeros(self.n)
        self._turn = np.zeros(self.n)
        self._ir = np.zeros((self.n, NUM_SENSORS))
        self._steps = np.zeros(self.n, dtype=np.int64)
        # n = 1: the sums as floats (speed, turn, ir0..ir8) and steps; the arrays follow on reading
        self._one = [0.0] * (2 + NUM_SENSORS) if self.n == 1 else None
        self._one_steps = 0

    @property
    def steps(self):
        """Steps added per robot since its reset, (n,) int."""
        self._sync()
        return self._steps

    def _sync(self):
        if self._one is not None:
            self._speed[0], self._turn[0] = self._one[0], self._one[1]
            self._ir[0] = self._one[2:]
            self._steps[0] = self._one_steps

    def reset(self, i=None):
        """Start a new evaluation for all robots, or for robot i only."""
        if self._one is not None:
            self._one[:] = [0.0] * len(self._one)
            self._one_steps = 0
        idx = slice(None) if i is None else i
        self._speed[idx] = 0.0
        self._turn[idx] = 0.0
        self._ir[idx] = 0.0
        self._steps[idx] = 0

    def add(self, v, ir):
        """One control step: wheel speeds v (n, 2) [m/s], IR readings (n, 9)."""
        if self._one is not None:
            return self.add_one(*np.ravel(v).tolist(), np.ravel(ir).tolist())
        v = np.asarray(v, dtype=float).reshape(self.n, 2)
        ir = np.asarray(ir, dtype=float).reshape(self.n, NUM_SENSORS)
        s = self._scale
        # both terms are >= 0 already: only the cap at 1 is needed
        self._speed += np.minimum((np.abs(v[:, 0]) + np.abs(v[:, 1])) * s, 1.0)
        self._turn += np.minimum(np.abs(v[:, 0] - v[:, 1]) * s, 1.0)
        self._ir += np.minimum(np.maximum(ir, 0.0), 1.0)    # = np.clip, less overhead
        self._steps += 1

    def add_one(self, v_left, v_right, ir):
        """add() for one robot in plain floats (n = 1): wheel speeds [m/s], 9 IR readings."""
        s, a = self._scale, self._one
        a[0] += min((abs(v_left) + abs(v_right)) * s, 1.0)
        a[1] += min(abs(v_left - v_right) * s, 1.0)
        a[2:] = [b + min(max(x, 0.0), 1.0) for b, x in zip(a[2:], ir)]
        self._one_steps += 1

    def terms(self):
        """(V, dv, i), each (n,); zeros where no steps were added."""
        t = np.maximum(self.steps, 1)      # (synced)
        return self._speed / t, self._turn / t, (self._ir / t[:, None]).max(axis=1)

    def performance(self):
        """F (n,) in [0, 1]; 0 for robots with no steps."""
        V, dv, i = self.terms()
        f = V * (1.0 - np.sqrt(dv)) * (1.0 - i)
        return np.where(self._steps > 0, np.clip(f, 0.0, 1.0), 0.0)
