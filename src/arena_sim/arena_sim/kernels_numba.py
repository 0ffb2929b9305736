"""The compiled kernels themselves (numba, imported only by kernels.load; see kernels.py).

Module-level functions, so that numba's cache finds them again in every process: as closures
(inside a function), ray_cast's cache entry was keyed on the dispatchers it calls (fmin, fmax),
which differ from process to process, so each process compiled it anew (about 1 s of CPU) and
added one more entry to the cache."""
import math

import numba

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


KERNELS = {'ray_cast': ray_cast, 'linear_readings': linear_readings,
           'wheel_targets': wheel_targets, 'control_velocities': control_velocities,
           'encoders': encoders}
