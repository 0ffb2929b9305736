"""Vectorised IR proximity model of the Khepera III (paper, Section 3.1).

Each robot carries 9 IR sensors on its body edge, in ds0..ds8 order (headings +129.2, +76.8, +42.9,
+13.3, -13.3, -42.9, -76.8, -129.2, 180 degrees; 0 = forward, CCW positive).  A sensor casts a ray from
its mounting point on the body edge, outward along its heading.  With ``d`` the distance from the
sensor to the nearest obstacle along the ray (an arena wall, a post of obstacles.py, or another
active robot's contact circle, the foam bumper ring where one is fitted), the reading is one of two response curves:

* ``linear`` (the paper's simulation, Sec. 3.1): ``r = 1 - d / ir_range`` (1.0 at 0 cm, 0.0 at and
  beyond the 10 cm range), plus uniform noise +-``ir_noise`` at maximum range shrinking linearly to
  0 at 0 cm: ``a = ir_noise * (1 - r)``, ``r + U[-a, a]``.
* ``khepera3`` (the real-robot stand-in): the response calibrated on a real Khepera III (Vishay
  TCRT5000, white obstacle, 0 to 44.55 cm) in Webots' ``Khepera3_DistanceSensor.proto``, as a
  lookup table of raw values with a relative Gaussian noise; the reading is the raw value
  interpolated linearly (as Webots does) and divided by its value at 0 cm (3983), with noise
  ``N(0, (noise(d) * r)^2)``.  Beyond 44.55 cm it stays at the table's last value (7 / 3983).

Readings are clipped to [0, 1] and rounded through float32 (a float32 ROS field carries them
bit-identically).  Everything is computed analytically with numpy (ray/circle against the robots of
the same arena, ray/line against its 4 axis-aligned walls) for a batch of arenas at once: poses
``(A, n, 3)``, readings ``(A, n, k)``; row results do not depend on the other rows.  No rclpy.
"""

from __future__ import annotations

import numpy as np

from .obstacles import ray_distances

IR_MODELS = ('linear', 'khepera3')

# Webots Khepera3_DistanceSensor lookupTable: distance [m], raw value, relative noise (std dev).
KHEPERA3_TABLE = np.array([
    (0.0, 3983, 0.0015), (0.0045, 3967, 0.0010), (0.0090, 3947, 0.0024), (0.0135, 3561, 0.0955),
    (0.0180, 2645, 0.1913), (0.0225, 1945, 0.2228), (0.0270, 1426, 0.2336),
    (0.0315, 1093, 0.2315), (0.0360, 841, 0.2403), (0.0405, 653, 0.2669), (0.0495, 420, 0.2315),
    (0.0585, 284, 0.2059), (0.0675, 193, 0.1462), (0.0765, 138, 0.1477), (0.0855, 101, 0.1195),
    (0.0945, 78, 0.1478), (0.1035, 60, 0.2162), (0.1530, 23, 0.5235), (0.2520, 11, 0.8371),
    (0.3510, 10, 0.9243), (0.4455, 7, 1.0)])
KHEPERA3_RANGE = float(KHEPERA3_TABLE[-1, 0])   # [m] the table's last point
_TRUE = np.ones(1, dtype=bool)


def round_float32(a: np.ndarray) -> np.ndarray:
    """Round float64 values through float32, so a float32 ROS field carries them bit-identically."""
    return a.astype(np.float32).astype(np.float64)


class IrModel:
    """Analytic IR ray caster for arenas of ``n`` equal circular robots in ``[0, size]^2``.

    body_radius: where the sensors sit (the body edge); contact_radius: the circle other robots'
    rays hit (the bumper ring, >= body_radius)."""

    def __init__(self, n: int, body_radius: float, arena_size: float, ir_range: float,
                 ir_noise: float, headings_deg, model: str = 'linear',
                 contact_radius: float = None) -> None:
        if model not in IR_MODELS:
            raise ValueError(f'ir_model must be one of {IR_MODELS}, not {model!r}')
        self.n = int(n)
        self.radius = float(body_radius)
        self.contact = float(body_radius if contact_radius is None else contact_radius)
        self.size = float(arena_size)
        self.range = float(ir_range)
        self.noise = float(ir_noise)
        self.model = model
        # how far a sensor can see anything that changes its reading [m]
        self.reach = self.range if model == 'linear' else KHEPERA3_RANGE
        self.headings = np.deg2rad(np.asarray(headings_deg, dtype=np.float64))  # (k,)
        self.k = self.headings.size
        self._not_self = ~np.eye(self.n, dtype=bool)
        self.kernels = None     # kernels.load(): compiled twins of distances and readings

    def use_kernels(self, on: bool = True) -> bool:
        """Run the compiled kernels (same numbers) where numba is present; returns whether."""
        from . import kernels
        self.kernels = kernels.load() if on else None
        return self.kernels is not None

    def distances(self, poses: np.ndarray, target_mask: np.ndarray,
                  obstacles=None) -> np.ndarray:
        """Distance (m) from each sensor to the first obstacle along its ray, ``inf`` if none
        within reach.  poses (A, n, 3) x, y, theta; target_mask (A, n) robots that can be seen;
        obstacles: None or (posts (A, M, 3), valid (A, M)) of obstacles.padded.
        Returns (A, n, k), clipped below at 0 (a sensor inside an obstacle reads d = 0)."""
        R, C = self.radius, self.contact
        ang = poses[..., 2:3] + self.headings                  # (A, n, k)
        ux = np.cos(ang)
        uy = np.sin(ang)
        if self.kernels is not None:
            if obstacles is None:
                d = np.full(ux.shape, np.inf)
            else:
                d = ray_distances(poses[..., 0:1] + R * ux, poses[..., 1:2] + R * uy, ux, uy,
                                  *obstacles)
            self.kernels['ray_cast'](poses[..., 0], poses[..., 1], ux, uy, R, C, self.size,
                                     R + C + self.reach, target_mask, d)
            return d
        ox = poses[..., 0:1] + R * ux                          # sensor origins on the body edge
        oy = poses[..., 1:2] + R * uy
        # Walls x = 0, x = S, y = 0, y = S: for each axis the positive one of the two ray
        # parameters is the exit wall; fmax handles u = +-0 (-> inf) without branches.
        with np.errstate(divide='ignore', invalid='ignore'):
            ix = 1.0 / ux
            iy = 1.0 / uy
            tx = np.fmax((self.size - ox) * ix, -ox * ix)
            ty = np.fmax((self.size - oy) * iy, -oy * iy)
        d = np.fmin(tx, ty)
        if obstacles is not None:             # posts: the same ray casting as robots' circles
            d = np.fmin(d, ray_distances(ox, oy, ux, uy, *obstacles))
        # Other robots of the same arena: ray o + t u against circle (c, C).  w = c - o,
        # b = w.u, q = |w|^2 - C^2; first hit at t = b - sqrt(b^2 - q) when b^2 >= q and b > 0;
        # q < 0: the sensor is inside that circle -> t = 0.  Only pairs whose centres are within
        # R + C + reach can be seen: the others are culled first (readings are the same).
        n, k = self.n, self.k
        px, py = poses[..., 0], poses[..., 1]                  # (A, n)
        cx = px[:, None, :] - px[:, :, None]                   # (A, i, j) = j - i
        cy = py[:, None, :] - py[:, :, None]
        cx *= cx                                               # in place: cx^2 + cy^2
        cy *= cy
        cx += cy
        reach = R + C + self.reach
        near = cx <= reach * reach
        near &= target_mask[:, None, :]
        near &= self._not_self
        obs, pj = np.divmod(np.flatnonzero(near), n)           # pairs, sorted by (arena, i)
        if obs.size:                                           # obs = a n + i, tgt = a n + j
            tgt = obs - obs % n + pj
            ox, oy, ux, uy = (v.reshape(-1, k) for v in (ox, oy, ux, uy))
            wx = px.reshape(-1)[tgt][:, None] - ox[obs]        # (P, k)
            wy = py.reshape(-1)[tgt][:, None] - oy[obs]
            b = wx * ux[obs] + wy * uy[obs]
            q = wx * wx + wy * wy - C * C
            disc = b * b - q
            hit = (disc >= 0.0) & ((b > 0.0) | (q < 0.0))
            t = b - np.sqrt(np.maximum(disc, 0.0))
            t = np.where(q < 0.0, 0.0, t)
            t = np.where(hit, t, np.inf)
            # nearest hit per observer (a, i): minimum over its pairs
            first = np.flatnonzero(np.concatenate((_TRUE, obs[1:] != obs[:-1])))
            tmin = np.minimum.reduceat(t, first, axis=0)
            o = obs[first]
            df = d.reshape(-1, k)                              # a view: d is updated
            df[o] = np.fmin(df[o], tmin)
        return np.maximum(d, 0.0)

    def readings(self, poses: np.ndarray, target_mask: np.ndarray, u: np.ndarray,
                 obstacles=None) -> np.ndarray:
        """Noisy normalised readings (A, n, k) in [0, 1], rounded through float32.

        u (A, n, k): the noise draws, U[-1, 1] for ``linear``, N(0, 1) for ``khepera3``;
        obstacles: as distances()."""
        d = self.distances(poses, target_mask, obstacles)
        if self.kernels is not None and self.model == 'linear':
            r = np.empty_like(d)
            self.kernels['linear_readings'](d, u, self.range, self.noise, r)
            return r
        if self.model == 'linear':
            r = np.maximum(1.0 - d / self.range, 0.0)          # d = inf -> 0
            r += self.noise * (1.0 - r) * u
        else:
            t = KHEPERA3_TABLE
            dd = np.minimum(d, KHEPERA3_RANGE)                 # inf -> the last point
            r = np.interp(dd, t[:, 0], t[:, 1]) / t[0, 1]
            r += np.interp(dd, t[:, 0], t[:, 2]) * r * u
        np.minimum(np.maximum(r, 0.0, out=r), 1.0, out=r)    # = np.clip, less overhead
        return round_float32(r)
