"""Obstacles of a changing arena (never-ending learning, paper Sec. 7): circular posts that
appear in the arena and later move.  Pure numpy, no rclpy, no pymunk (world.py puts them in
the physics, sensors.py casts the IR rays at them).

An obstacle layout is an (m, 3) float array of rows (x [m], y [m], radius [m]) in the arena
frame (walls at x, y in {0, arena_size}); m = 0 is the empty arena.  A schedule is
{iteration: layout}: the layout in force from that iteration's first evaluation on.
"""
from __future__ import annotations

import numpy as np

MAX_OBSTACLES = 64
MIN_RADIUS = 0.01      # [m]
MAX_RADIUS = 1.0       # [m]


class ObstacleError(ValueError):
    """A layout that cannot be used; str() is one line."""


def check(layout, arena_size: float) -> np.ndarray:
    """The layout as an (m, 3) float array, or ObstacleError: every value finite, radius in
    [MIN_RADIUS, MAX_RADIUS], each post wholly inside the arena, at most MAX_OBSTACLES."""
    a = np.asarray(layout, dtype=np.float64)
    if a.size == 0:
        return np.zeros((0, 3))
    if a.ndim != 2 or a.shape[1] != 3:
        raise ObstacleError(f'obstacles must be rows of (x, y, radius), got shape {a.shape}')
    if len(a) > MAX_OBSTACLES:
        raise ObstacleError(f'at most {MAX_OBSTACLES} obstacles, got {len(a)}')
    if not np.all(np.isfinite(a)):
        raise ObstacleError('obstacle values must be finite')
    x, y, r = a.T
    if np.any(r < MIN_RADIUS) or np.any(r > MAX_RADIUS):
        raise ObstacleError(f'obstacle radius must be in [{MIN_RADIUS:g}, {MAX_RADIUS:g}] m')
    S = float(arena_size)
    if np.any(x - r < 0) or np.any(y - r < 0) or np.any(x + r > S) or np.any(y + r > S):
        raise ObstacleError(f'every obstacle must lie wholly inside the {S:g} m arena')
    return a.copy()


def random_layout(rng: np.random.Generator, count: int, radius: float, arena_size: float,
                  gap: float, max_tries: int = 10000) -> np.ndarray:
    """count posts of the given radius [m] at uniform random places, at least `gap` [m] from
    each wall and from each other (a robot of diameter < gap passes between any two).
    ObstacleError when they do not fit in max_tries draws."""
    lo, hi = radius + gap, arena_size - radius - gap
    if hi < lo:
        raise ObstacleError(f'an obstacle of radius {radius:g} m with a {gap:g} m gap does not '
                            f'fit in the {arena_size:g} m arena')
    out = []
    for _ in range(max_tries):
        if len(out) == count:
            break
        x, y = rng.uniform(lo, hi, size=2)
        if all((x - a) ** 2 + (y - b) ** 2 >= (2 * radius + gap) ** 2 for a, b, _ in out):
            out.append((float(x), float(y), float(radius)))
    if len(out) < count:
        raise ObstacleError(f'{count} obstacles of radius {radius:g} m do not fit in the '
                            f'{arena_size:g} m arena with {gap:g} m between them')
    return np.array(out).reshape(-1, 3)


def schedule(rng: np.random.Generator, appear_at: int, move_at: int, count: int,
             radius: float, arena_size: float, gap: float) -> dict:
    """{appear_at: layout, move_at: another layout}: the posts appear, then all move to new
    random places (both drawn now from rng, so the schedule does not depend on the run)."""
    first = random_layout(rng, count, radius, arena_size, gap)
    return {int(appear_at): first,
            int(move_at): random_layout(rng, count, radius, arena_size, gap)}


def overlapping(layout: np.ndarray, xy: np.ndarray, clearance: float) -> np.ndarray:
    """(n,) bool: which points xy (n, 2) [m] are closer than radius + clearance to a post."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    if len(layout) == 0 or len(xy) == 0:
        return np.zeros(len(xy), dtype=bool)
    d2 = (xy[:, None, 0] - layout[None, :, 0]) ** 2 + (xy[:, None, 1] - layout[None, :, 1]) ** 2
    return np.any(d2 < (layout[None, :, 2] + clearance) ** 2, axis=1)


def ray_distances(ox, oy, ux, uy, posts, valid) -> np.ndarray:
    """Distance [m] along each ray to the first post it hits, inf if none; 0 for an origin
    inside a post (as sensors.py does for robots).  Rays of A arenas: origins ox, oy and unit
    directions ux, uy (A, n, k); posts (A, M, 3) rows of layouts padded to M, valid (A, M)
    which rows are posts.  Returns (A, n, k)."""
    px = posts[:, None, None, :, 0]                     # (A, 1, 1, M)
    py = posts[:, None, None, :, 1]
    r = posts[:, None, None, :, 2]
    wx, wy = px - ox[..., None], py - oy[..., None]     # (A, n, k, M)
    b = wx * ux[..., None] + wy * uy[..., None]
    q = wx * wx + wy * wy - r * r
    disc = b * b - q
    hit = (disc >= 0.0) & ((b > 0.0) | (q < 0.0)) & valid[:, None, None, :]
    t = np.where(q < 0.0, 0.0, b - np.sqrt(np.maximum(disc, 0.0)))
    return np.where(hit, t, np.inf).min(axis=-1)


def padded(layouts) -> tuple:
    """(posts (A, M, 3), valid (A, M)) of one layout per arena, M the largest post count."""
    m = max(len(x) for x in layouts)
    posts = np.zeros((len(layouts), m, 3))
    valid = np.zeros((len(layouts), m), dtype=bool)
    for a, x in enumerate(layouts):
        posts[a, :len(x)] = x
        valid[a, :len(x)] = True
    return posts, valid
