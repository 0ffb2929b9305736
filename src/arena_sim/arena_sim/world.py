"""The pymunk arena that stands in for the Khepera III hardware (paper, Section 3.1).

Plain Python/numpy/pymunk, no rclpy.  Units SI; angles CCW positive, 0 = robot forward.

Model
-----
* Square arena ``[0, arena_size]^2`` bounded by 4 static thick segments whose inner faces lie exactly
  on x, y in {0, size}.  Robots are pymunk dynamic discs (mass ``mass``, radius ``body_radius``)
  whose contact circle has radius ``bumper_radius`` (the foam ring of Sec. 6; = body_radius in the
  paper's simulation).  Contacts are inelastic with Coulomb friction ``contact_friction`` between
  any two bodies (robot-robot and robot-wall), so a robot pushing a wall at a steep angle stalls
  instead of gliding along it and two robots meeting at an angle can lock together.
* Drive with finite traction (pymunk's top-down friction pattern): each robot is joined to a
  kinematic control body by a pivot joint (force <= ``drive_force``) and a gear joint (torque <=
  ``drive_torque``), both without position correction.  Each control step the commands are
  clipped to +-``max_wheel_speed`` and slipped, ``target = cmd * (1 + U(-slip, slip))`` per wheel
  per step (the floor slip of Sec. 3.1); the control body is given the unicycle velocity of those
  wheel speeds (direction ``theta + omega dt / 2``, speed ``v sinc(omega dt / 2)``: the chord of the
  arc) and the joints pull the robot towards it with bounded force, so it accelerates at most at
  ``drive_force / mass`` and stalls against what resists more.  The forces come from the motors
  of Webots' Khepera III model (maxTorque 0.057 N m per wheel, wheel radius 0.0212 m): 2 x 2.69 N
  along the heading and 2 x 2.69 N x (axle / 2) about the vertical axis.
* ``wheel_speeds()`` is what the encoders count: the clipped command while the robot moves as driven,
  less what it fails to follow (``cmd + (actual - target)``, with ``actual`` the rim speeds of
  the body's motion): a robot stalled against a wall reads about 0.  Floor slip does not show.
  The robot scores the speeds it commands, not these (docs/DRIVER.md).
* IR sensing: see ``sensors.py``; the noise streams are separate from slip and placement and
  drawn in blocks, so a run's numbers do not depend on how the caller batches arenas.
* ``Arenas`` holds A independent arenas stepped together (one pymunk Space each, so an arena's
  numbers never depend on the others): the headless engine runs many learning runs at once with
  it, vectorising everything but the physics.  ``World`` is the single arena (A = 1) with the
  per-arena API the simulator node uses.
* Obstacles (``set_obstacles``, the changing arena of never-ending learning): static circular
  posts (``obstacles.py``) with the walls' contact properties, seen by the IR rays like the walls;
  a robot a new post lands on is moved to a random free pose, and random placement and
  repositioning keep clear of them.  No post: the numbers are those of the plain arena.
* Inactive robots are removed from the space, do not move, are invisible to the others' sensors,
  and read all-zero IR and zero wheel speeds.
* Determinism: all randomness comes from the passed ``numpy.random.Generator`` (one per arena:
  placement, and two streams spawned from it for IR noise and slip); pymunk is deterministic for
  an identical sequence of operations, so one seed and one command sequence give bitwise-identical
  poses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np
import pymunk
import pymunk.batch as batch
from pymunk._chipmunk import lib as _cp

from dpso_common.angles import wrap_angle
from dpso_common.config import ROBOTS
from dpso_common.khepera import (AXLE_LENGTH, BODY_RADIUS, CONTROL_DT, DS_HEADINGS_DEG, MASS,
                                 MAX_WHEEL_SPEED, WHEEL_RADIUS)

from . import obstacles as obst
from .sensors import IR_MODELS, IrModel

_EPS = np.finfo(np.float64).eps
# Webots' Khepera III: RotationalMotor maxTorque 0.057 N m, wheel radius 0.0212 m
WHEEL_FORCE = 0.057 / 0.0212           # [N] per wheel
DRAW_BLOCK = 64                        # noise draws per refill (any value gives the same numbers)


@dataclass
class WorldConfig:
    arena_size: float = 3.0          # m, square; walls at x, y in {0, size}
    n_robots: int = ROBOTS.default
    body_radius: float = BODY_RADIUS  # m (12 cm body, paper); the IR sensors sit on this circle
    bumper_radius: float = 0.06      # m, contact circle (foam bumper ring, Sec. 6: a little larger)
    axle_length: float = AXLE_LENGTH          # m, wheel separation
    wheel_radius: float = WHEEL_RADIUS        # m (encoders report rad/s through it)
    max_wheel_speed: float = MAX_WHEEL_SPEED  # m/s cap (paper)
    slip_noise: float = 0.10         # relative, uniform per wheel per control step (paper: 10 %)
    ir_range: float = 0.10           # m (paper, linear model)
    ir_noise: float = 0.05           # uniform +-0.05 at max range -> 0 at 0 cm (paper)
    ir_model: str = 'linear'         # 'linear' (paper's simulation) | 'khepera3' (calibrated table)
    ir_headings_deg: tuple = DS_HEADINGS_DEG
    control_dt: float = CONTROL_DT   # s (paper)
    substeps: int = 4                # physics substeps per control step (see tests)
    mass: float = MASS               # kg (Khepera III)
    drive_force: float = 2 * WHEEL_FORCE            # N, traction of both wheels together
    drive_torque: float = 2 * WHEEL_FORCE * 0.045   # N m about the vertical axis
    contact_friction: float = 0.6    # Coulomb coefficient of every contact (robot-robot, -wall)
    collision_slop: float = 2e-4     # m, overlap pymunk leaves uncorrected
    collision_bias: float = 1e-12    # fraction of an overlap left after 1 s (pymunk)
    placement_margin: float = 0.01   # m, clearance used by place_randomly / teleport_random

    def __post_init__(self):
        if self.ir_model not in IR_MODELS:
            raise ValueError(f'ir_model must be one of {IR_MODELS}, not {self.ir_model!r}')
        if self.bumper_radius < self.body_radius:
            raise ValueError('bumper_radius must be >= body_radius')
        if self.n_robots < 1 or self.substeps < 1 or self.control_dt <= 0:
            raise ValueError('n_robots >= 1, substeps >= 1 and control_dt > 0 are required')


# pymunk.batch layouts (checked at import): GET rows are angle, x, y, vx, vy, omega; SET rows
# vx, vy, omega.  The C iterators are called directly with preallocated descriptors (the
# batch module's wrappers allocate them each call; pymunk is pinned).
_SET = batch.BodyFields.VELOCITY | batch.BodyFields.ANGULAR_VELOCITY
_GET = (batch.BodyFields.POSITION | batch.BodyFields.ANGLE | batch.BodyFields.VELOCITY
        | batch.BodyFields.ANGULAR_VELOCITY)
_lay = batch.get_body_layout(_GET)
assert (_lay[batch.BodyFields.ANGLE][0], _lay[batch.BodyFields.POSITION][0],
        _lay[batch.BodyFields.VELOCITY][0], _lay[batch.BodyFields.ANGULAR_VELOCITY][0],
        _lay.float_stride) == (0, 1, 3, 5, 6), 'pymunk.batch layout changed'
_lay = batch.get_body_layout(_SET)
assert (_lay[batch.BodyFields.VELOCITY][0], _lay[batch.BodyFields.ANGULAR_VELOCITY][0],
        _lay.float_stride) == (0, 2, 3), 'pymunk.batch layout changed'
_ffi = batch.ffi
_SET_FN = _ffi.addressof(_cp, 'pmSpaceBodySetIteratorFuncBatched')
_GET_FN = _ffi.addressof(_cp, 'pmSpaceBodyGetIteratorFuncBatched')
_each, _step = _cp.cpSpaceEachBody, _cp.cpSpaceStep


def _descriptor(fields, buf):
    d = _ffi.new('pmBatchedData *')
    d.fields = fields.value
    d.floatArray = buf._float_arr
    d.intArray = buf._int_arr
    return d


class _Arena:
    """One pymunk Space: walls, robots, their control bodies and drive joints."""

    def __init__(self, c: WorldConfig):
        self.space = s = pymunk.Space()
        s.gravity = (0.0, 0.0)
        s.damping = 1.0
        s.collision_slop = c.collision_slop
        s.collision_bias = c.collision_bias
        self.mu = mu = math.sqrt(c.contact_friction)   # pymunk multiplies the two coefficients
        self.posts = []                        # static circles of the obstacles in force
        S, w = c.arena_size, 0.5               # walls: segments of radius w, inner face on the edge
        for a, b in (((-w, -w), (S + w, -w)), ((S + w, -w), (S + w, S + w)),
                     ((S + w, S + w), (-w, S + w)), ((-w, S + w), (-w, -w))):
            seg = pymunk.Segment(s.static_body, a, b, w)
            seg.elasticity = 0.0
            seg.friction = mu
            s.add(seg)
        moment = pymunk.moment_for_circle(c.mass, 0.0, c.body_radius)
        self.parts = []                        # per robot: body, shape, control, pivot, gear
        for _ in range(c.n_robots):
            body = pymunk.Body(c.mass, moment)
            shape = pymunk.Circle(body, c.bumper_radius)
            shape.elasticity = 0.0
            shape.friction = mu
            ctl = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            pivot = pymunk.PivotJoint(ctl, body, (0.0, 0.0), (0.0, 0.0))
            pivot.max_bias = 0.0
            pivot.max_force = c.drive_force
            gear = pymunk.GearJoint(ctl, body, 0.0, 1.0)
            gear.max_bias = 0.0
            gear.max_force = c.drive_torque
            parts = (body, shape, ctl, pivot, gear)
            s.add(*parts)
            self.parts.append(parts)
        self.ptr = s._space
        self.get_buf = batch.Buffer()
        self.set_buf = batch.Buffer()
        self.refresh_order()

    def refresh_order(self):
        """Rows of the robots and control bodies in the space's body order (which pymunk.batch
        reads and writes; it changes as robots leave and come back)."""
        ids = {}
        for i, (body, _, ctl, _, _) in enumerate(self.parts):
            ids[body.id] = (0, i)
            ids[ctl.id] = (1, i)
        buf = self.get_buf
        buf.clear()
        batch.get_space_bodies(self.space, batch.BodyFields.BODY_ID, buf)
        order = [ids.get(int(k), (-1, -1))        # (-1, -1): the static body
                 for k in np.frombuffer(buf.int_buf(), dtype=np.uint64)]
        rob = sorted((i, row) for row, (kind, i) in enumerate(order) if kind == 0)
        ctl = sorted((i, row) for row, (kind, i) in enumerate(order) if kind == 1)
        self.ids = np.array([i for i, _ in rob], dtype=np.intp)     # active robots, by id
        self.rob_rows = np.array([r for _, r in rob], dtype=np.intp)
        self.ctl_rows = np.array([r for _, r in ctl], dtype=np.intp)
        self.rob_row_of = {i: r for i, r in rob}
        self.all_active = len(rob) == len(self.parts)
        m = 2 * len(rob)
        if self.all_active and np.array_equal(self.rob_rows, np.arange(0, m, 2)) and \
                np.array_equal(self.ctl_rows, np.arange(1, m, 2)):
            self.rob_sel, self.ctl_sel = slice(0, m, 2), slice(1, m, 2)   # views
            self.uniform = len(order) == m + 1          # robots, controls, the static body
        else:
            self.uniform = False
            self.rob_sel, self.ctl_sel = self.rob_rows, self.ctl_rows
        # velocities written each step: robots keep theirs (read back after the previous step)
        self.set_arr = np.zeros((len(order), 3))
        for i, r in self.rob_row_of.items():
            body = self.parts[i][0]
            self.set_arr[r] = (*body.velocity, body.angular_velocity)
        self._got_flat = np.zeros(len(order) * 6 + 8)
        self.bind(self.set_arr, self._got_flat)

    def bind(self, set_arr, got_flat):
        """Make set_arr (rows, 3) and got_flat (rows * 6 + 8,) the arrays pymunk.batch writes
        and reads (Arenas binds views of one array per batch); set_arr takes the current
        velocities. The reads get room to spare so that pymunk's push never grows
        (reallocates) them: it does so when fewer than 3 free slots are left."""
        set_arr[:] = self.set_arr
        self.set_arr = set_arr
        self.set_buf.set_float_buf(set_arr)
        self._set = _descriptor(_SET, self.set_buf)
        self._set_fa = self.set_buf._float_arr
        self._got_flat = got_flat
        rows = len(set_arr)
        self.got = got_flat[:rows * 6].reshape(-1, 6)
        self.get_buf.set_float_buf(got_flat)
        self._get = _descriptor(_GET, self.get_buf)
        self._get_fa = self.get_buf._float_arr
        self.got_rob = self.got[self.rob_sel]

    def drive(self, ctl_vel, substeps, h, state):
        """Control bodies at ctl_vel (n, 3: vx, vy, omega), advance substeps x h, then write
        the active robots' (angle, x, y, vx, vy, omega) into state (n, 6)."""
        a = self.set_arr
        if self.all_active:
            a[self.ctl_sel] = ctl_vel
        else:
            a[self.ctl_sel] = ctl_vel[self.ids]
        self.advance(substeps, h)
        if self.all_active:
            g = self.got_rob
            state[:] = g
        else:
            g = self.got[self.rob_sel]
            state[self.ids] = g
        a[self.rob_sel] = g[:, 3:6]            # robots' velocities go back unchanged next step

    def advance(self, substeps, h):
        """Write set_arr's velocities into the space, step it substeps x h, read the bodies
        back into got."""
        ptr = self.ptr
        self._set_fa.num = 0                   # the setter reads the records from the start
        _each(ptr, _SET_FN, self._set)
        for _ in range(substeps):
            _step(ptr, h)
        self._get_fa.num = 0
        _each(ptr, _GET_FN, self._get)

    def set_pose(self, i, x, y, theta):
        body = self.parts[i][0]
        body.position = (float(x), float(y))
        body.angle = float(theta)
        body.velocity = (0.0, 0.0)
        body.angular_velocity = 0.0
        if body.space is not None:
            self.space.reindex_shapes_for_body(body)
            self.set_arr[self.rob_row_of[i]] = 0.0
        return body.angle, body.position.x, body.position.y

    def set_posts(self, layout):
        """Replace the obstacles' static circles by those of layout (m, 3)."""
        if self.posts:
            self.space.remove(*self.posts)
        self.posts = []
        for x, y, r in layout:
            post = pymunk.Circle(self.space.static_body, float(r), (float(x), float(y)))
            post.elasticity = 0.0
            post.friction = self.mu
            self.posts.append(post)
        if self.posts:
            self.space.add(*self.posts)

    def set_active(self, i, active):
        body, shape, ctl, pivot, gear = self.parts[i]
        if active:
            body.velocity = (0.0, 0.0)
            body.angular_velocity = 0.0
            self.space.add(body, shape, ctl, pivot, gear)
        else:
            self.space.remove(body, shape, ctl, pivot, gear)
        self.refresh_order()


class Arenas:
    """A independent arenas of n robots, stepped together (see module doc).

    rngs: one numpy Generator per arena (placement; IR noise and slip streams are spawned from
    it). poses: (A, n, 3) initial poses, or None for random placement. compiled: sense with
    the compiled kernels where numba is present (kernels.py: the same numbers, faster; they
    cost about a second to load, so the simulator node's one arena goes without)."""

    def __init__(self, config: WorldConfig, rngs: Sequence[np.random.Generator],
                 poses: Optional[np.ndarray] = None, compiled: bool = False) -> None:
        self.cfg = c = config
        self.rngs = list(rngs)
        self.A = A = len(self.rngs)
        self.n = n = int(c.n_robots)
        self._h = c.control_dt / c.substeps
        self._active = np.ones((A, n), dtype=bool)
        self._state = np.zeros((A, n, 6))           # angle (raw), x, y, vx, vy, omega
        self._pose = np.zeros((A, n, 3))            # x, y, raw (unwrapped) body angle
        self._wheels = np.zeros((A, n, 2))
        self.step_count = 0
        self.ir = IrModel(n, c.body_radius, c.arena_size, c.ir_range, c.ir_noise,
                          c.ir_headings_deg, c.ir_model, c.bumper_radius)
        self._kernels = self.ir.kernels if self.ir.use_kernels(compiled) else None
        An = (A, n)
        self._buf = (np.zeros(An + (2,)), np.zeros(An + (2,)), np.zeros(An), np.zeros(An),
                     np.zeros(An), np.zeros(An), np.zeros(An + (3,)))   # _targets_compiled's
        streams = [r.spawn(2) for r in self.rngs]
        self._ir_rngs = [s[0] for s in streams]
        self._slip_rngs = [s[1] for s in streams]
        self._ir_draws = np.zeros((A, DRAW_BLOCK, n, self.ir.k))
        self._slip_draws = np.zeros((A, DRAW_BLOCK, n, 2))
        self._ir_calls = 0
        self.arenas = [_Arena(c) for _ in range(A)]
        self._bind()
        self._obstacles = [np.zeros((0, 3)) for _ in range(A)]   # (m, 3) posts per arena
        self._padded = None                    # obstacles.padded of them; None: no post
        if poses is None:
            for a in range(A):
                self._place(a)
        else:
            poses = np.asarray(poses, dtype=np.float64)
            if poses.shape != (A, n, 3):
                raise ValueError(f'poses must be ({A}, {n}, 3), got {poses.shape}')
            for a in range(A):
                for i in range(n):
                    self._set_pose(a, i, *poses[a, i])

    def use_kernels(self) -> bool:
        """From the next step on, sense and step with the compiled kernels (the same numbers)
        where numba is present; returns whether."""
        if self.ir.use_kernels(True):
            self._kernels = self.ir.kernels
        return self._kernels is not None

    # ------------------------------------------------------------------ state
    @property
    def time(self) -> float:
        return self.step_count * self.cfg.control_dt

    def poses(self) -> np.ndarray:
        p = self._pose.copy()
        p[..., 2] = wrap_angle(p[..., 2])
        return p

    def raw_poses(self) -> np.ndarray:
        """(A, n, 3) poses with unwrapped angles (a view: do not modify)."""
        return self._pose

    def wheel_speeds(self) -> np.ndarray:
        return self._wheels.copy()

    def ir_readings(self) -> np.ndarray:
        """(A, n, 9) readings; each call draws the next noise (the stream advances per call)."""
        j = self._ir_calls % DRAW_BLOCK
        if j == 0:
            shape = (DRAW_BLOCK, self.n, self.ir.k)
            for a, g in enumerate(self._ir_rngs):
                self._ir_draws[a] = (g.uniform(-1.0, 1.0, size=shape) if self.cfg.ir_model ==
                                     'linear' else g.standard_normal(size=shape))
        self._ir_calls += 1
        r = self.ir.readings(self._pose, self._active, self._ir_draws[:, j], self._padded)
        r[~self._active] = 0.0
        return r

    # ------------------------------------------------------------------ control
    def step(self, wheel_cmd) -> None:
        """wheel_cmd (A, n, 2) [m/s] left, right: one control step of every arena."""
        c = self.cfg
        cmd = np.asarray(wheel_cmd, dtype=np.float64)
        if cmd.shape != (self.A, self.n, 2):
            raise ValueError(f'wheel_cmd must be ({self.A}, {self.n}, 2), got {cmd.shape}')
        if not np.all(np.isfinite(cmd)):
            raise ValueError('wheel_cmd must be finite')
        j = self.step_count % DRAW_BLOCK
        if j == 0:
            s = c.slip_noise
            for a, g in enumerate(self._slip_rngs):
                self._slip_draws[a] = g.uniform(-s, s, size=(DRAW_BLOCK, self.n, 2))
        slip = self._slip_draws[:, j]
        if self._kernels is not None:
            clipped, target, ctl = self._targets_compiled(cmd, slip)
        else:
            m = c.max_wheel_speed     # np.minimum/np.maximum: np.clip's value, less overhead
            clipped = np.minimum(np.maximum(cmd, -m), m)
            clipped[~self._active] = 0.0
            target = clipped * (1.0 + slip)
            v = 0.5 * (target[..., 0] + target[..., 1])
            om = (target[..., 1] - target[..., 0]) / c.axle_length
            half = 0.5 * c.control_dt * om
            x = math.pi * (half / math.pi)      # sinc(half / pi) as np.sinc computes it
            x = np.where(x, x, _EPS)
            speed = v * (np.sin(x) / x)               # chord speed of the arc
            head = self._pose[..., 2] + half
            ctl = np.empty((self.A, self.n, 3))
            np.multiply(speed, np.cos(head), out=ctl[..., 0])
            np.multiply(speed, np.sin(head), out=ctl[..., 1])
            ctl[..., 2] = om
        st, sub, h = self._state, c.substeps, self._h
        if self._shared is not None:           # one numpy pass for all arenas, then pymunk
            S, G = self._shared
            S[:, 1::2] = ctl
            for arena in self.arenas:
                arena.advance(sub, h)
            st[:] = G
            S[:, 0:-1:2] = G[..., 3:6]
        else:
            for a, arena in enumerate(self.arenas):
                arena.drive(ctl[a], sub, h, st[a])
        if self._kernels is not None:
            th = st[..., 0]
            wheels = np.empty((self.A, self.n, 2))
            self._kernels['encoders'](st, np.cos(th), np.sin(th), clipped, target, self._active,
                                      0.5 * c.axle_length, self._pose, wheels)
        else:
            self._pose[..., 0] = st[..., 1]
            self._pose[..., 1] = st[..., 2]
            self._pose[..., 2] = th = st[..., 0]
            fwd = st[..., 3] * np.cos(th) + st[..., 4] * np.sin(th)
            turn = (0.5 * c.axle_length) * st[..., 5]
            wheels = clipped - target
            wheels[..., 0] += fwd - turn
            wheels[..., 1] += fwd + turn
            wheels[~self._active] = 0.0
        self._wheels = wheels
        self.step_count += 1

    def _targets_compiled(self, cmd, slip):
        """The numpy branch of step before the physics, by the kernels (the same numbers)."""
        c, k, (clipped, target, v, om, half, x, ctl) = self.cfg, self._kernels, self._buf
        k['wheel_targets'](cmd, slip, self._active, c.max_wheel_speed, c.axle_length,
                           0.5 * c.control_dt, _EPS, clipped, target, v, om, half, x)
        head = self._pose[..., 2] + half
        k['control_velocities'](v, np.sin(x), x, np.cos(head), np.sin(head), om, ctl)
        return clipped, target, ctl

    def _bind(self):
        """Where every arena has all its robots in the space in the same body order, bind
        their pymunk.batch arrays to views of two shared ones (step then copies for all arenas
        at once); else each arena steps through its own (_Arena.drive)."""
        ar = self.arenas
        self._shared = None
        if not all(x.uniform for x in ar):
            return
        rows = len(ar[0].set_arr)
        S = np.zeros((self.A, rows, 3))
        flat = np.zeros((self.A, rows * 6 + 8))
        for a, x in enumerate(ar):
            x.bind(S[a], flat[a])
        G = flat[:, :rows * 6].reshape(self.A, rows, 6)[:, 0:-1:2]    # robots (A, n, 6)
        self._shared = (S, G)

    # ------------------------------------------------------------------ placement
    def set_pose(self, a: int, i: int, x: float, y: float, theta: float) -> None:
        self._set_pose(a, i, x, y, theta)

    def _set_pose(self, a, i, x, y, theta):
        th, px, py = self.arenas[a].set_pose(i, x, y, theta)
        self._state[a, i] = (th, px, py, 0.0, 0.0, 0.0)
        self._pose[a, i] = (px, py, th)

    def set_active(self, a: int, i: int, active: bool) -> None:
        """Add/remove robot i of arena a to/from its space.  Reactivation does not check for
        overlap."""
        active = bool(active)
        if active == self._active[a, i]:
            return
        self.arenas[a].set_active(i, active)
        self._bind()
        if not active:
            self._wheels[a, i] = 0.0
        self._state[a, i, 3:] = 0.0
        self._active[a, i] = active

    def _free_pose(self, others: np.ndarray, rng, max_tries: int = 10000, posts=None):
        c = self.cfg
        lo = c.bumper_radius + c.placement_margin
        hi = c.arena_size - lo
        dmin2 = (2.0 * c.bumper_radius + c.placement_margin) ** 2
        for _ in range(max_tries):
            x, y = rng.uniform(lo, hi, size=2)
            if (others.size == 0 or np.min((others[:, 0] - x) ** 2 + (others[:, 1] - y) ** 2)
                    >= dmin2) and (posts is None or not obst.overlapping(posts, [(x, y)], lo)[0]):
                theta = float(wrap_angle(rng.uniform(-math.pi, math.pi)))
                return float(x), float(y), theta
        raise RuntimeError('no free pose found; arena too crowded')

    def place_randomly(self, a: int = 0) -> None:
        """Place all active robots of arena a at random non-overlapping poses."""
        self._place(a)

    def _place(self, a):
        placed = []
        for i in np.flatnonzero(self._active[a]):
            x, y, th = self._free_pose(np.asarray(placed).reshape(-1, 2), self.rngs[a],
                                       posts=self._posts(a))
            self._set_pose(a, int(i), x, y, th)
            placed.append((x, y))

    def teleport_random(self, a: int, i: int, rng=None) -> None:
        """Move robot i of arena a to a random pose free of walls and the other active robots.

        rng: the generator to draw from (default: the arena's). A per-robot stream makes the
        result independent of the order in which several robots ask."""
        self._teleport(a, i, rng)

    def _teleport(self, a, i, rng=None):
        others = [j for j in np.flatnonzero(self._active[a]) if j != i]
        rng = self.rngs[a] if rng is None else rng
        self._set_pose(a, i, *self._free_pose(self._pose[a, others, :2], rng,
                                              posts=self._posts(a)))

    # ------------------------------------------------------------------ obstacles
    def _posts(self, a):
        return self._obstacles[a] if len(self._obstacles[a]) else None

    def obstacles(self, a: int = 0) -> np.ndarray:
        """(m, 3) posts of arena a: x [m], y [m], radius [m] (a copy)."""
        return self._obstacles[a].copy()

    def set_obstacles(self, a: int, layout, rng: np.random.Generator) -> list:
        """Replace arena a's obstacles by layout (obstacles.check: ObstacleError, nothing
        changed, if it does not fit).  Active robots the new posts overlap are moved, in id
        order, to random free poses drawn from rng; returns their ids.  ObstacleError, nothing
        changed, when no free pose is left for one of them."""
        layout = obst.check(layout, self.cfg.arena_size)
        before, poses = self._obstacles[a], self._pose[a].copy()
        self._put_posts(a, layout)
        ids = np.flatnonzero(self._active[a])
        hit = obst.overlapping(layout, self._pose[a, ids, :2], self.cfg.bumper_radius)
        moved = [int(i) for i in ids[hit]]
        try:
            for i in moved:
                self._teleport(a, i, rng)
        except RuntimeError:                   # no free place left: undo, change nothing
            self._put_posts(a, before)
            for i in moved:
                self._set_pose(a, i, *poses[i])
            raise obst.ObstacleError('no free place left for the robots the posts land on') \
                from None
        return moved

    def _put_posts(self, a, layout):
        self.arenas[a].set_posts(layout)
        self._obstacles[a] = layout
        any_post = any(len(x) for x in self._obstacles)
        self._padded = obst.padded(self._obstacles) if any_post else None


class World(Arenas):
    """The single arena of the simulator node: the same model with per-arena shapes."""

    def __init__(self, config: WorldConfig, rng: np.random.Generator,
                 poses: Optional[np.ndarray] = None) -> None:
        if poses is not None:
            poses = np.asarray(poses, dtype=np.float64)
            if poses.shape != (config.n_robots, 3):
                raise ValueError(f'poses must be ({config.n_robots}, 3), got {poses.shape}')
            poses = poses[None]
        super().__init__(config, [rng], poses)
        self.rng = rng

    @property
    def active(self) -> np.ndarray:
        return self._active[0].copy()

    def poses(self) -> np.ndarray:
        return super().poses()[0]

    def raw_poses(self) -> np.ndarray:
        return self._pose[0]

    def wheel_speeds(self) -> np.ndarray:
        return self._wheels[0].copy()

    def ir_readings(self) -> np.ndarray:
        return super().ir_readings()[0]

    def step(self, wheel_cmd) -> None:
        cmd = np.asarray(wheel_cmd, dtype=np.float64)
        if cmd.shape != (self.n, 2):
            raise ValueError(f'wheel_cmd must be ({self.n}, 2), got {cmd.shape}')
        super().step(cmd[None])

    def set_pose(self, i: int, x: float, y: float, theta: float) -> None:
        self._set_pose(0, i, x, y, theta)

    def set_active(self, i: int, active: bool) -> None:
        super().set_active(0, i, active)

    def place_randomly(self) -> None:
        self._place(0)

    def teleport_random(self, i: int, rng=None) -> None:
        self._teleport(0, i, rng)

    def obstacles(self) -> np.ndarray:
        return super().obstacles(0)

    def set_obstacles(self, layout, rng: np.random.Generator) -> list:
        return super().set_obstacles(0, layout, rng)
