"""Emulated Khepera III relative-positioning board (Pugh & Martinoli, Sec. 6.1).

The real board emits modulated infrared packets (~15 Hz); receivers on other
robots turn the RSSI into a range and bearing of the transmitter, with a range
error of roughly 10 % of the actual range.  Because it is infrared, a robot is
not detected when another robot is in the way.

This module is plain numpy (no rclpy).  It models one "round" of packets: every
active robot observes every other active robot that is within ``max_range`` and
not occluded, with noisy range and bearing.  Packet timing (15 Hz) is left to
the ROS node that calls :func:`measure`.

Noise model (choices made here, not given numerically by the paper beyond
"about 10 % of range"):

* Range: multiplicative Gaussian, ``r_meas = r * |1 + e|`` with
  ``e ~ N(0, range_noise)``, i.e. sigma = ``range_noise * r``.  Non-negativity
  is kept by *reflecting* at zero (absolute value) rather than clipping, so the
  result is never exactly 0 m (a degenerate "coincident robots" value) and the
  distribution stays continuous.  With range_noise = 0.10 a reflection needs
  ``e < -1`` (10 sigma, probability ~8e-24), so it does not bias the moments.
* Bearing: additive Gaussian ``N(0, bearing_noise)`` in rad, then wrapped to
  (-pi, pi].
* Detection is deterministic (no random packet loss): detected iff the true
  centre-to-centre distance is <= ``max_range`` and, with ``occlusion``, the
  straight segment between the two centres is not closer than ``body_radius``
  to the centre of any *third* active robot.  Any active robot occludes,
  whatever its distance from the observer.
* The generator is always advanced by the same amount (two standard-normal
  draws for each of the n*n ordered pairs; none when both noises are 0) whatever the geometry, so the same
  ``rng`` state gives the same output and the stream consumed does not depend on
  which robots happen to be visible.

Conventions: SI units, REP-103 -- bearings are in the observer's frame,
0 = observer's forward (its heading ``theta``), counter-clockwise positive,
wrapped to (-pi, pi].
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np

from dpso_common.angles import wrap_angle
from dpso_common.khepera import BODY_RADIUS

__all__ = [
    "RelPosConfig",
    "Measurement",
    "true_range_bearing",
    "visibility",
    "measure",
]


@dataclass
class RelPosConfig:
    """Parameters of the emulated relative-positioning board.

    max_range: detection limit in m (default 5.0 m covers the 3 m x 3 m arena
        diagonal of 4.24 m, i.e. full visibility apart from occlusion).
    range_noise: std dev of the range error as a fraction of the true range.
    bearing_noise: std dev of the bearing error in rad (default 3 degrees).
    occlusion: whether third robots block the line of sight.
    body_radius: radius (m) of a robot body used for occlusion (Khepera III
        ~0.06 m including the bumper ring).
    """

    max_range: float = 5.0
    range_noise: float = 0.10
    bearing_noise: float = math.radians(3.0)
    occlusion: bool = True
    body_radius: float = BODY_RADIUS

    def __post_init__(self) -> None:
        if not (self.max_range >= 0.0):
            raise ValueError(f"max_range must be >= 0, got {self.max_range}")
        if not (self.range_noise >= 0.0):
            raise ValueError(f"range_noise must be >= 0, got {self.range_noise}")
        if not (self.bearing_noise >= 0.0):
            raise ValueError(f"bearing_noise must be >= 0, got {self.bearing_noise}")
        if not (self.body_radius >= 0.0):
            raise ValueError(f"body_radius must be >= 0, got {self.body_radius}")


@dataclass
class Measurement:
    """What one observer's board reports in one round.

    observer: index of the observing robot.
    ids: indices of the detected robots (ascending), int array.
    ranges: measured ranges in m, same order as ``ids``.
    bearings: measured bearings in rad in the observer's frame (REP-103),
        wrapped to (-pi, pi], same order as ``ids``.
    """

    observer: int
    ids: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    ranges: np.ndarray = field(default_factory=lambda: np.zeros(0))
    bearings: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __len__(self) -> int:
        return int(self.ids.size)


def _check_poses(poses) -> np.ndarray:
    p = np.asarray(poses, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"poses must have shape (n, 3), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("poses must be finite")
    return p


def _check_active(active, n: int) -> np.ndarray:
    if active is None:
        return np.ones(n, dtype=bool)
    a = np.asarray(active, dtype=bool)
    if a.shape != (n,):
        raise ValueError(f"active must have shape ({n},), got {a.shape}")
    return a


def true_range_bearing(poses) -> tuple[np.ndarray, np.ndarray]:
    """Noiseless (n, n) ranges and bearings.

    ``ranges[i, j]`` is the distance between the centres of i and j;
    ``bearings[i, j]`` is the direction of j seen from i in i's frame
    (0 = i's forward, CCW positive, wrapped to (-pi, pi]).  The diagonal is 0.
    """
    p = _check_poses(poses)
    d = p[None, :, :2] - p[:, None, :2]  # d[i, j] = pos_j - pos_i
    ranges = np.hypot(d[..., 0], d[..., 1])
    bearings = wrap_angle(np.arctan2(d[..., 1], d[..., 0]) - p[:, 2][:, None])
    np.fill_diagonal(bearings, 0.0)
    return ranges, bearings


def visibility(poses, config: RelPosConfig, active=None) -> np.ndarray:
    """(n, n) bool matrix: ``vis[i, j]`` is True iff i detects j.

    Requires i != j, both active, true distance <= max_range and, when
    ``config.occlusion``, no third active robot k whose centre is closer than
    ``body_radius`` to the segment between the centres of i and j.
    """
    p = _check_poses(poses)
    n = p.shape[0]
    act = _check_active(active, n)
    ranges, _ = true_range_bearing(p)

    vis = act[:, None] & act[None, :] & (ranges <= config.max_range)
    np.fill_diagonal(vis, False)

    if config.occlusion and n >= 3 and np.any(vis):
        xy = p[:, :2]
        a = xy[:, None, None, :]          # i
        seg = xy[None, :, None, :] - a    # j - i, shape (n, n, 1, 2)
        rel = xy[None, None, :, :] - a    # k - i, shape (n, 1, n, 2)
        seg_len2 = np.sum(seg * seg, axis=-1)  # (n, n, 1)
        dot = np.sum(rel * seg, axis=-1)       # (n, n, n)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(seg_len2 > 0.0, dot / seg_len2, 0.0)
        t = np.clip(t, 0.0, 1.0)
        closest = t[..., None] * seg                        # (n, n, n, 2)
        dist = np.linalg.norm(rel - closest, axis=-1)       # (n, n, n)
        idx = np.arange(n)
        third = (
            act[None, None, :]
            & (idx[None, None, :] != idx[:, None, None])
            & (idx[None, None, :] != idx[None, :, None])
        )
        blocked = np.any(third & (dist < config.body_radius), axis=-1)
        vis &= ~blocked
    return vis


def exact(config: RelPosConfig) -> bool:
    """No range or bearing noise: measure() then draws nothing."""
    return config.range_noise == 0.0 and config.bearing_noise == 0.0


def measure(poses, config: RelPosConfig, rng: np.random.Generator, active=None) -> list[Measurement]:
    """One round of noisy relative-positioning measurements.

    Returns one :class:`Measurement` per robot (index = observer), inactive
    observers getting an empty one.  See the module docstring for the noise
    model.
    """
    p = _check_poses(poses)
    n = p.shape[0]
    act = _check_active(active, n)
    ranges, bearings = true_range_bearing(p)
    vis = visibility(p, config, act)

    # Fixed-size draws: output and rng consumption independent of geometry (none at all for an
    # exact board: the values would be multiplied by 0, so the numbers are the same).
    if exact(config):
        r_meas, b_meas = ranges, wrap_angle(bearings)
    else:
        e_r = rng.standard_normal((n, n))
        e_b = rng.standard_normal((n, n))
        r_meas = ranges * np.abs(1.0 + config.range_noise * e_r)
        b_meas = wrap_angle(bearings + config.bearing_noise * e_b)

    out: list[Measurement] = []
    for i in range(n):
        ids = np.flatnonzero(vis[i])
        out.append(
            Measurement(
                observer=i,
                ids=ids.astype(int),
                ranges=r_meas[i, ids].copy(),
                bearings=b_meas[i, ids].copy(),
            )
        )
    return out
