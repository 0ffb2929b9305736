"""Conversions between a standard driver's messages and the robot node's (docs/DRIVER.md). No ROS.

Each check returns a rejection reason ('' = good); the node counts it (RejectionLog) and drops the
message.
"""
import math

WHEEL_JOINTS = ('left_wheel_joint', 'right_wheel_joint')   # the project's joint_states names


def range_to_proximity(distance, min_range, max_range):
    """(proximity, reason): a sensor_msgs/Range reading [m] as a normalised IR proximity, as
    IrProximity defines it: 1 - distance / max_range (0 = nothing within max_range, 1 = touching,
    linear). REP-117: +inf = nothing detected (0.0), -inf = too close to measure (1.0), NaN =
    invalid; a finite value outside [min_range, max_range] is to be discarded (Range.msg)."""
    d, lo, hi = float(distance), float(min_range), float(max_range)
    if not (math.isfinite(hi) and hi > 0.0 and math.isfinite(lo) and 0.0 <= lo <= hi):
        return None, 'range_bad_limits'
    if math.isnan(d):
        return None, 'range_nan'
    if d == math.inf:
        return 0.0, ''
    if d == -math.inf:
        return 1.0, ''
    if d < lo or d > hi:
        return None, 'range_out_of_limits'
    return min(1.0, max(0.0, 1.0 - d / hi)), ''


def check_twist(linear, angular):
    """A command's six components must be finite."""
    return '' if all(math.isfinite(float(v)) for v in (*linear, *angular)) else 'cmd_non_finite'


def pick_wheels(names, position, velocity, effort, left, right):
    """(arrays, reason): the driver's JointState (joints in any order, with any names) reduced to
    its two wheels `left`, `right`, in WHEEL_JOINTS order. arrays: (position, velocity, effort),
    each [left, right] or [] where the driver sent none (JointState: empty = not reported)."""
    names = list(names)
    arrays = [list(a) for a in (position, velocity, effort)]
    if any(len(a) not in (0, len(names)) for a in arrays):
        return None, 'joint_state_lengths'
    if len(set(names)) != len(names):
        return None, 'joint_state_duplicate_names'
    if left not in names or right not in names:
        return None, 'wheel_joint_missing'
    i, j = names.index(left), names.index(right)
    out = tuple([float(a[i]), float(a[j])] if a else [] for a in arrays)
    if not all(math.isfinite(v) for a in out for v in a):
        return None, 'joint_state_non_finite'
    return out, ''
