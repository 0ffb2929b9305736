"""The pymunk arena that stands in for the Khepera III hardware (paper, Section 3.1).

Plain Python/numpy/pymunk, no rclpy.  Units SI; angles CCW positive, 0 = robot forward.

Model
-----
* Square arena ``[0, arena_size]^2`` bounded by 4 static thick segments whose inner faces lie exactly
  on x, y in {0, size}.  Robots are pymunk dynamic circles (radius ``body_radius``, mass ``mass``),
  elasticity 0 (bumps do not bounce), friction ``friction`` (default 0: a contact force on a circle
  then passes through its centre, so bumps push but never spin a robot, whose heading stays under
  wheel control; robots meeting a wall or each other at an angle slide along).
* Differential drive, velocity-driven: each control step the commands are clipped to
  +-``max_wheel_speed`` and slipped, ``actual = cmd * (1 + U(-slip, slip))`` per wheel per step; then
  ``v = (vl + vr) / 2``, ``omega = (vr - vl) / axle_length``.  The body's velocity is set ONCE per
  control step to the exact chord of the unicycle arc (direction ``theta + omega dt / 2``, speed
  ``v sinc(omega dt / 2)``) and its angular velocity to ``omega``; the space then advances
  ``control_dt`` in ``substeps`` equal substeps.  Without contacts a control step therefore lands exactly
  on the analytic arc; with contacts the pymunk solver removes the approaching velocity component, so
  a robot pushing a wall or another robot stops (or slides) and never passes through.  Velocities
  are re-imposed at the next control step, so the drive behaves like a stiff speed controller.
* ``wheel_speeds()`` reports the slipped wheel speeds of the last step, as encoders would (a wheel
  spinning against a wall still reports its speed).
* IR sensing: see ``sensors.py`` (analytic, vectorised; readings rounded through float32 so a
  float32 ROS field carries them bit-identically).
* Inactive robots are removed from the space, do not move, are invisible to the others' sensors,
  and read all-zero IR and zero wheel speeds.
* Determinism: all randomness comes from the passed ``numpy.random.Generator``; pymunk is
  deterministic for an identical sequence of operations, so one seed and one command sequence give
  bitwise-identical poses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np
import pymunk
import pymunk.batch as batch

from .sensors import IrModel

_EPS = np.finfo(np.float64).eps

DS_HEADINGS_DEG = (129.2, 76.8, 42.9, 13.3, -13.3, -42.9, -76.8, -129.2, 180.0)


@dataclass
class WorldConfig:
    arena_size: float = 3.0          # m, square; walls at x, y in {0, size}
    n_robots: int = 10
    body_radius: float = 0.06        # m (12 cm body, paper)
    axle_length: float = 0.09        # m, wheel separation
    wheel_radius: float = 0.021      # m (informational: speeds here are linear, m/s)
    max_wheel_speed: float = 0.25    # m/s cap (paper)
    slip_noise: float = 0.10         # relative, uniform per wheel per control step (paper: 10 %)
    ir_range: float = 0.10           # m (paper)
    ir_noise: float = 0.05           # uniform +-0.05 at max range -> 0 at 0 cm (paper)
    ir_headings_deg: tuple = DS_HEADINGS_DEG
    control_dt: float = 0.064        # s (paper)
    substeps: int = 8                # physics substeps per control step (see bench / tests)
    mass: float = 0.69               # kg
    friction: float = 0.0            # contact friction; 0: bumper contacts exert no torque (see doc)
    collision_slop: float = 2e-4     # m, overlap pymunk leaves uncorrected
    collision_bias: float = 1e-12    # fraction of an overlap left after 1 s (pymunk; ~20 %/substep fix)
    placement_margin: float = 0.01   # m, clearance used by place_randomly / teleport_random


def wrap_angle(a):
    """Wrap to (-pi, pi]."""
    return math.pi - np.mod(math.pi - np.asarray(a, dtype=np.float64), 2.0 * math.pi)


class World:
    def __init__(self, config: WorldConfig, rng: np.random.Generator,
                 poses: Optional[np.ndarray] = None) -> None:
        self.cfg = c = config
        self.rng = rng
        self.n = n = int(c.n_robots)
        self._h = c.control_dt / c.substeps
        self._active = np.ones(n, dtype=bool)
        self._pose = np.zeros((n, 3))            # x, y, raw (unwrapped) body angle
        self._wheels = np.zeros((n, 2))
        self.step_count = 0
        self.ir = IrModel(n, c.body_radius, c.arena_size, c.ir_range, c.ir_noise,
                          c.ir_headings_deg)

        self.space = s = pymunk.Space()
        s.gravity = (0.0, 0.0)
        s.damping = 1.0
        s.collision_slop = c.collision_slop
        s.collision_bias = c.collision_bias
        S, w = c.arena_size, 0.5                 # walls: segments of radius w, inner face on the edge
        for a, b in (((-w, -w), (S + w, -w)), ((S + w, -w), (S + w, S + w)),
                     ((S + w, S + w), (-w, S + w)), ((-w, S + w), (-w, -w))):
            seg = pymunk.Segment(s.static_body, a, b, w)
            seg.elasticity = 0.0
            seg.friction = c.friction
            s.add(seg)
        moment = pymunk.moment_for_circle(c.mass, 0.0, c.body_radius)
        self.bodies, self.shapes = [], []
        for _ in range(n):
            body = pymunk.Body(c.mass, moment)
            shape = pymunk.Circle(body, c.body_radius)
            shape.elasticity = 0.0
            shape.friction = c.friction
            s.add(body, shape)
            self.bodies.append(body)
            self.shapes.append(shape)
        self._active_idx = list(range(n))
        self._batch = batch.Buffer()         # reads (the buffer grows as it is filled)
        self._refresh_order()
        if poses is None:
            self.place_randomly()
        else:
            poses = np.asarray(poses, dtype=np.float64)
            if poses.shape != (n, 3):
                raise ValueError(f'poses must be ({n}, 3), got {poses.shape}')
            for i in range(n):
                self.set_pose(i, *poses[i])

    # ------------------------------------------------------------------ state
    @property
    def active(self) -> np.ndarray:
        return self._active.copy()

    @property
    def time(self) -> float:
        return self.step_count * self.cfg.control_dt

    def poses(self) -> np.ndarray:
        p = self._pose.copy()
        p[:, 2] = wrap_angle(p[:, 2])
        return p

    def wheel_speeds(self) -> np.ndarray:
        return self._wheels.copy()

    def ir_readings(self) -> np.ndarray:
        r = self.ir.readings(self._pose, self._active, self.rng)
        r[~self._active] = 0.0
        return r

    # ------------------------------------------------------------------ control
    def step(self, wheel_cmd) -> None:
        c = self.cfg
        cmd = np.asarray(wheel_cmd, dtype=np.float64)
        if cmd.shape != (self.n, 2):
            raise ValueError(f'wheel_cmd must be ({self.n}, 2), got {cmd.shape}')
        if not np.all(np.isfinite(cmd)):
            raise ValueError('wheel_cmd must be finite')
        slip = self.rng.uniform(-c.slip_noise, c.slip_noise, size=(self.n, 2))
        m = c.max_wheel_speed     # np.minimum/np.maximum: np.clip's value, less overhead
        wheels = np.minimum(np.maximum(cmd, -m), m) * (1.0 + slip)
        wheels[~self._active] = 0.0
        self._wheels = wheels
        v = 0.5 * (wheels[:, 0] + wheels[:, 1])
        om = (wheels[:, 1] - wheels[:, 0]) / c.axle_length
        half = 0.5 * c.control_dt * om
        x = math.pi * (half / math.pi)      # sinc(half / pi) as np.sinc computes it
        x = np.where(x, x, _EPS)
        speed = v * (np.sin(x) / x)               # chord speed of the arc
        head = self._pose[:, 2] + half
        # velocities of all bodies in the space's order (the static body's stay 0), set and
        # read back in one call each (pymunk.batch), not body by body
        vel = np.zeros((self._order.size, 3))
        r = self._order[self._robots_in_order]
        vel[self._robots_in_order, 0] = speed[r] * np.cos(head[r])
        vel[self._robots_in_order, 1] = speed[r] * np.sin(head[r])
        vel[self._robots_in_order, 2] = om[r]
        out = batch.Buffer()                # writes: a fresh buffer around our bytes
        out.set_float_buf(vel.tobytes())
        batch.set_space_bodies(self.space, self._SET, out)
        space, h = self.space, self._h
        for _ in range(c.substeps):
            space.step(h)
        buf = self._batch
        buf.clear()
        batch.get_space_bodies(self.space, self._GET, buf)
        got = np.frombuffer(buf.float_buf(), dtype=np.float64).reshape(-1, 3)
        self._pose[r] = got[self._robots_in_order][:, (1, 2, 0)]   # packed as angle, x, y
        self.step_count += 1

    # ------------------------------------------------------------------ placement
    def set_pose(self, i: int, x: float, y: float, theta: float) -> None:
        b = self.bodies[i]
        b.position = (float(x), float(y))
        b.angle = float(theta)
        b.velocity = (0.0, 0.0)
        b.angular_velocity = 0.0
        self._pose[i] = (b.position.x, b.position.y, b.angle)
        if self._active[i]:
            self.space.reindex_shapes_for_body(b)

    def set_active(self, i: int, active: bool) -> None:
        """Add/remove robot i to/from the space.  Reactivation does not check for overlap."""
        active = bool(active)
        if active == self._active[i]:
            return
        b = self.bodies[i]
        if active:
            b.velocity = (0.0, 0.0)
            b.angular_velocity = 0.0
            self.space.add(b, self.shapes[i])
        else:
            self.space.remove(b, self.shapes[i])
            self._wheels[i] = 0.0
        self._active[i] = active
        self._active_idx = [int(j) for j in np.flatnonzero(self._active)]
        self._refresh_order()

    _SET = batch.BodyFields.VELOCITY | batch.BodyFields.ANGULAR_VELOCITY
    _GET = batch.BodyFields.POSITION | batch.BodyFields.ANGLE

    def _refresh_order(self) -> None:
        # pymunk.batch reads and writes every body of the space (the static one too) in the
        # space's own order, which changes as robots leave and come back: map it to robot ids.
        ids = {b.id: i for i, b in enumerate(self.bodies)}
        buf = self._batch
        buf.clear()
        batch.get_space_bodies(self.space, batch.BodyFields.BODY_ID, buf)
        order = [ids.get(int(k), -1) for k in np.frombuffer(buf.int_buf(), dtype=np.int64)]
        self._order = np.array(order, dtype=np.intp)
        self._robots_in_order = self._order >= 0

    def _free_pose(self, others: np.ndarray, max_tries: int = 10000, rng=None):
        rng = self.rng if rng is None else rng
        c = self.cfg
        lo = c.body_radius + c.placement_margin
        hi = c.arena_size - lo
        dmin2 = (2.0 * c.body_radius + c.placement_margin) ** 2
        for _ in range(max_tries):
            x, y = rng.uniform(lo, hi, size=2)
            if others.size == 0 or np.min((others[:, 0] - x) ** 2 + (others[:, 1] - y) ** 2) >= dmin2:
                theta = float(wrap_angle(rng.uniform(-math.pi, math.pi)))
                return float(x), float(y), theta
        raise RuntimeError('no free pose found; arena too crowded')

    def place_randomly(self) -> None:
        """Place all active robots at random non-overlapping poses (clearance placement_margin)."""
        placed = []
        for i in self._active_idx:
            x, y, th = self._free_pose(np.asarray(placed).reshape(-1, 2))
            self.set_pose(i, x, y, th)
            placed.append((x, y))

    def teleport_random(self, i: int, rng=None) -> None:
        """Move robot i to a random pose free of walls and the other active robots.

        rng: the generator to draw from (default: the world's). A per-robot stream makes the
        result independent of the order in which several robots ask."""
        others = [j for j in self._active_idx if j != i]
        self.set_pose(i, *self._free_pose(self._pose[others, :2], rng=rng))
