"""Angles in rad (REP-103: CCW positive). No ROS."""
import math

import numpy as np


def wrap_angle(a):
    """Wrap angle(s) [rad] to (-pi, pi]."""
    return math.pi - np.mod(math.pi - np.asarray(a, dtype=np.float64), 2.0 * math.pi)
