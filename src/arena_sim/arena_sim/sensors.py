"""Vectorised IR proximity model of the Khepera III (paper, Section 3.1).

Each robot carries 9 IR sensors on its body edge, in ds0..ds8 order (headings +129.2, +76.8, +42.9,
+13.3, -13.3, -42.9, -76.8, -129.2, 180 degrees; 0 = forward, CCW positive).  A sensor casts a ray from
its mounting point on the body edge, outward along its heading, up to ``ir_range``.  With ``d`` the
distance from the sensor to the nearest obstacle (arena wall or another active robot body) along the
ray, the noise-free reading is linear: ``r = 1 - d / ir_range`` (1.0 at 0 cm, 0.0 at and beyond the
10 cm range).  The paper's noise is uniform, +-0.05 at maximum range shrinking linearly to +-0 at 0 cm:
``a = ir_noise * (1 - r)`` and ``r + U[-a, a]``, clipped to [0, 1] (so with nothing in range the
reading is ``max(0, U[-0.05, 0.05])``).

Everything is computed analytically with numpy (ray/circle against all robots, ray/line against the
4 axis-aligned walls); no physics-engine queries.  No rclpy.
"""

from __future__ import annotations

import numpy as np


def round_float32(a: np.ndarray) -> np.ndarray:
    """Round float64 values through float32, so a float32 ROS field carries them bit-identically."""
    return a.astype(np.float32).astype(np.float64)


class IrModel:
    """Analytic IR ray caster for ``n`` equal circular robots in a square arena ``[0, size]^2``."""

    def __init__(self, n: int, body_radius: float, arena_size: float, ir_range: float,
                 ir_noise: float, headings_deg) -> None:
        self.n = int(n)
        self.radius = float(body_radius)
        self.size = float(arena_size)
        self.range = float(ir_range)
        self.noise = float(ir_noise)
        self.headings = np.deg2rad(np.asarray(headings_deg, dtype=np.float64))  # (k,)
        self.k = self.headings.size
        # Self-exclusion mask (i, 1, j): a ray never sees its own body.
        self._self = np.eye(self.n, dtype=bool)[:, None, :]

    def distances(self, poses: np.ndarray, target_mask: np.ndarray) -> np.ndarray:
        """Distance (m) from each sensor to the first obstacle along its ray, ``inf`` if none.

        poses: (n, 3) x, y, theta.  target_mask: (n,) bool, robots that can be seen (active ones).
        Returns (n, k), clipped below at 0 (a sensor already inside an obstacle reads d = 0).
        """
        R = self.radius
        ang = poses[:, 2:3] + self.headings[None, :]          # (n, k)
        ux = np.cos(ang)
        uy = np.sin(ang)
        ox = poses[:, 0:1] + R * ux                            # sensor origins on the body edge
        oy = poses[:, 1:2] + R * uy

        # Walls x = 0, x = S, y = 0, y = S.  For each axis the positive one of the two ray
        # parameters is the exit wall; fmax handles u = +-0 (-> inf) without branches.
        with np.errstate(divide='ignore', invalid='ignore'):
            ix = 1.0 / ux
            iy = 1.0 / uy
            tx = np.fmax((self.size - ox) * ix, -ox * ix)
            ty = np.fmax((self.size - oy) * iy, -oy * iy)
        d = np.fmin(tx, ty)

        # Other robots: ray o + t u against circle (c, R).  w = c - o, b = w.u, q = |w|^2 - R^2,
        # first hit at t = b - sqrt(b^2 - q) when b^2 >= q and b > 0; q < 0 means the sensor is
        # inside that body (overlap) -> t = 0.  Only robots whose centres are within 2R + range
        # of each other can be seen within range: the others are culled first (readings are
        # the same; distances beyond the range to such robots are not reported).
        px, py = poses[:, 0], poses[:, 1]
        cx = px[None, :] - px[:, None]
        cy = py[None, :] - py[:, None]
        reach = 2.0 * R + self.range
        near = (cx * cx + cy * cy <= reach * reach) & target_mask[None, :] & ~self._self[:, 0, :]
        rows = np.flatnonzero(near.any(axis=1))
        if rows.size:
            oxr, oyr, uxr, uyr = ox[rows], oy[rows], ux[rows], uy[rows]
            wx = px[None, None, :] - oxr[:, :, None]          # (m, k, n)
            wy = py[None, None, :] - oyr[:, :, None]
            b = wx * uxr[:, :, None] + wy * uyr[:, :, None]
            q = wx * wx + wy * wy - R * R
            disc = b * b - q
            hit = (disc >= 0.0) & ((b > 0.0) | (q < 0.0)) & near[rows][:, None, :]
            if hit.any():
                t = b - np.sqrt(np.maximum(disc, 0.0))
                t = np.where(q < 0.0, 0.0, t)
                t = np.where(hit, t, np.inf).min(axis=2)
                d[rows] = np.fmin(d[rows], t)
        return np.maximum(d, 0.0)

    def readings(self, poses: np.ndarray, target_mask: np.ndarray,
                 rng: np.random.Generator) -> np.ndarray:
        """Noisy normalised readings (n, k) in [0, 1], rounded through float32 (see module doc).

        Draws exactly n*k uniforms from ``rng`` per call.
        """
        d = self.distances(poses, target_mask)
        r = np.maximum(1.0 - d / self.range, 0.0)             # d = inf -> 0
        u = rng.uniform(-1.0, 1.0, size=r.shape)
        r += self.noise * (1.0 - r) * u
        np.minimum(np.maximum(r, 0.0, out=r), 1.0, out=r)    # = np.clip, less overhead
        return round_float32(r)
