"""Optional compiled kernels (numba) of the world's hot loops, bit-identical to the numpy code.

``load()`` returns the kernels, or None where numba is missing or ``DPSO_NUMBA=0``; callers
then run the numpy code; ``worth()`` says whether a simulation is long enough to pay for
loading them. Each kernel performs the same IEEE operations in the same order as
its numpy twin (sensors.IrModel.distances / readings), leaves sin and cos to numpy (libm and
numpy's SIMD versions may differ in the last bit) and is compiled without fast-math, so both
give the same numbers (tests/test_kernels.py). Compiled code is cached next to this file.
"""
import math
import os

_loaded = None
# What loading the kernels costs a process (numba and the cached machine code: 0.45 to 0.75 s of
# CPU measured here), against what they save a simulation: about 150 us per control step
# whatever its size (the numpy code's per-call overhead: 175 us for one 10-robot arena) and
# 0.4 us per robot and step stepped together (a batch's arithmetic).
LOAD_SECONDS = 1.0
SAVED_PER_STEP = 150e-6
SAVED_PER_ROBOT_STEP = 0.4e-6


def worth(steps: float, robots: int) -> bool:
    """Whether a simulation of `steps` control steps of `robots` robots stepped together (arenas
    x robots each) should use the kernels: they are loaded already, or it is long enough to pay
    for loading them (one 10-robot run of 7 iterations or more; DPSO_NUMBA=1: always, =0:
    never)."""
    saved = steps * (SAVED_PER_STEP + robots * SAVED_PER_ROBOT_STEP)
    return os.environ.get('DPSO_NUMBA') == '1' or bool(_loaded) or saved >= LOAD_SECONDS


def load():
    """The kernels module namespace (a dict of functions), or None."""
    global _loaded
    if _loaded is None:
        _loaded = _compile() if os.environ.get('DPSO_NUMBA', '1') != '0' else False
    return _loaded or None


class BackgroundLoad:
    """The kernels loaded off the caller's thread for `world` (world.Arenas): a daemon thread
    imports numba and loads every kernel's machine code by stepping a private twin of the world
    (the same call signatures), while the caller goes on with the numpy code; poll() switches
    the world to the kernels once they are ready (same numbers: the switch changes none) and
    returns whether it did. The thread holds the GIL for part of its 0.5 to 0.75 s of CPU."""

    def __init__(self, world):
        import threading
        self.world, self.ok = world, None
        self.thread = threading.Thread(target=self._load, name='kernels', daemon=True)
        self.thread.start()

    def _load(self):
        import numpy as np
        from .world import Arenas
        try:
            if load() is not None:
                twin = Arenas(self.world.cfg, [np.random.default_rng(0)], compiled=True)
                for _ in range(2):
                    twin.step(np.zeros((1, twin.n, 2)))
                    twin.ir_readings()
        except Exception:  # noqa: BLE001 - the numpy code goes on
            self.ok = False

    def poll(self):
        """None while loading; then True (the world steps with them) or False (it does not)."""
        if self.ok is None and not self.thread.is_alive():
            self.ok = self.ok is not False and self.world.use_kernels()
        return self.ok


def _compile():
    try:
        import numba
    except ImportError:
        return False
    jit = numba.njit(cache=True, nogil=True, error_model='numpy')

    @jit
    def fmin(a, b):                 # np.fmin: a NaN operand yields the other
        if a != a:
            return b
        if b != b:
            return a
        return a if a <= b else b

    @jit
    def fmax(a, b):                 # np.fmax
        if a != a:
            return b
        if b != b:
            return a
        return a if a >= b else b

    @jit
    def ray_cast(px, py, ux, uy, radius, contact, size, reach, target, d):
        """sensors.IrModel.distances in place: d (A, n, k) holds inf, or the posts'
        distances, and becomes the distance to the first wall, post or robot, >= 0.
        px, py (A, n) positions; ux, uy (A, n, k) ray directions; target (A, n) visible."""
        A, n, k = ux.shape
        reach2 = reach * reach
        cc = contact * contact
        for a in range(A):
            for i in range(n):
                xi = px[a, i]
                yi = py[a, i]
                for s in range(k):      # walls: the exit wall of each axis
                    vx = ux[a, i, s]
                    vy = uy[a, i, s]
                    ox = xi + radius * vx
                    oy = yi + radius * vy
                    ix = 1.0 / vx
                    iy = 1.0 / vy
                    tx = fmax((size - ox) * ix, -ox * ix)
                    ty = fmax((size - oy) * iy, -oy * iy)
                    d[a, i, s] = fmin(d[a, i, s], fmin(tx, ty))
                for j in range(n):      # other robots within reach
                    if j == i or not target[a, j]:
                        continue
                    cx = px[a, j] - xi
                    cy = py[a, j] - yi
                    if cx * cx + cy * cy > reach2:
                        continue
                    for s in range(k):
                        vx = ux[a, i, s]
                        vy = uy[a, i, s]
                        wx = px[a, j] - (xi + radius * vx)
                        wy = py[a, j] - (yi + radius * vy)
                        b = wx * vx + wy * vy
                        q = wx * wx + wy * wy - cc
                        disc = b * b - q
                        if disc >= 0.0 and (b > 0.0 or q < 0.0):
                            t = 0.0 if q < 0.0 else b - math.sqrt(disc)
                            d[a, i, s] = fmin(d[a, i, s], t)
                for s in range(k):
                    if d[a, i, s] < 0.0:
                        d[a, i, s] = 0.0

    @jit
    def linear_readings(d, u, ir_range, noise, r):
        """sensors.IrModel.readings of the linear model: r = the float32-rounded clip of
        max(1 - d / range, 0) + noise (1 - that) u."""
        A, n, k = d.shape
        for a in range(A):
            for i in range(n):
                for s in range(k):
                    x = 1.0 - d[a, i, s] / ir_range
                    if x < 0.0:
                        x = 0.0
                    x = x + noise * (1.0 - x) * u[a, i, s]
                    if x < 0.0:
                        x = 0.0
                    elif x > 1.0:
                        x = 1.0
                    r[a, i, s] = numba.float64(numba.float32(x))

    @jit
    def wheel_targets(cmd, slip, active, m, axle, hdt, eps, clipped, target, v, om, half, x):
        """world.Arenas.step before the trigonometry: commands clipped to +-m (0 for the
        inactive), slipped; the unicycle (v, om) of the slipped speeds, half the turn of the
        step (hdt = dt / 2) and the sinc argument x (eps where 0)."""
        A, n = active.shape
        for a in range(A):
            for i in range(n):
                for w in range(2):
                    c = cmd[a, i, w]
                    if c < -m:
                        c = -m
                    if c > m:
                        c = m
                    if not active[a, i]:
                        c = 0.0
                    clipped[a, i, w] = c
                    target[a, i, w] = c * (1.0 + slip[a, i, w])
                t0 = target[a, i, 0]
                t1 = target[a, i, 1]
                v[a, i] = 0.5 * (t0 + t1)
                o = (t1 - t0) / axle
                om[a, i] = o
                h = hdt * o
                half[a, i] = h
                y = math.pi * (h / math.pi)
                x[a, i] = y if y != 0.0 else eps

    @jit
    def control_velocities(v, sin_x, x, cos_head, sin_head, om, ctl):
        """The control bodies' (vx, vy, omega): the chord speed v sinc along the mid heading."""
        A, n = v.shape
        for a in range(A):
            for i in range(n):
                speed = v[a, i] * (sin_x[a, i] / x[a, i])
                ctl[a, i, 0] = speed * cos_head[a, i]
                ctl[a, i, 1] = speed * sin_head[a, i]
                ctl[a, i, 2] = om[a, i]

    @jit
    def encoders(st, cos_th, sin_th, clipped, target, active, half_axle, pose, wheels):
        """After the physics: poses from the state (angle, x, y, vx, vy, omega) and what the
        encoders count, cmd + (rim speed - target); 0 for the inactive."""
        A, n = active.shape
        for a in range(A):
            for i in range(n):
                pose[a, i, 0] = st[a, i, 1]
                pose[a, i, 1] = st[a, i, 2]
                pose[a, i, 2] = st[a, i, 0]
                fwd = st[a, i, 3] * cos_th[a, i] + st[a, i, 4] * sin_th[a, i]
                turn = half_axle * st[a, i, 5]
                if active[a, i]:
                    wheels[a, i, 0] = (clipped[a, i, 0] - target[a, i, 0]) + (fwd - turn)
                    wheels[a, i, 1] = (clipped[a, i, 1] - target[a, i, 1]) + (fwd + turn)
                else:
                    wheels[a, i, 0] = 0.0
                    wheels[a, i, 1] = 0.0

    return {'ray_cast': ray_cast, 'linear_readings': linear_readings,
            'wheel_targets': wheel_targets, 'control_velocities': control_velocities,
            'encoders': encoders}
