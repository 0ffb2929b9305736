"""Swarm diversity and the expected number of neighbours (paper Section 5.1, Table 2)."""
import numpy as np


def diversity(positions):
    """D = 1/(n(n-1)) sum_i sum_{k != i} ||x_i - x_k|| (mean pairwise distance); 0 for n < 2."""
    x = np.asarray(positions, dtype=float)
    if x.ndim != 2 or x.shape[0] < 2:
        return 0.0
    from scipy.spatial.distance import pdist    # 0.3 s of imports: only where it is used
    return float(pdist(x).mean())


def expected_neighbours(radius, arena_size=3.0, team_size=10, resolution=600, body_radius=0.0):
    """Expected number of other robots within `radius` [m], robots uniform in the arena.

    The paper's grid method: robot centres on the cell centres of a
    resolution x resolution grid over [body_radius, arena_size - body_radius]^2;
    P = fraction of (A, B) grid-position pairs with |A - B| <= radius (all pairs,
    A = B included), scaled by team_size - 1. The pair-distance distribution
    depends only on the cell offset (dx, dy), which occurs (m-|dx|)(m-|dy|)
    times, so the sum is O(m^2).
    """
    m = int(resolution)
    side = arena_size - 2.0 * body_radius
    if m < 1 or side <= 0:
        raise ValueError('need resolution >= 1 and arena_size > 2 body_radius')
    h = side / m
    d = np.arange(-(m - 1), m)
    weight = (m - np.abs(d)).astype(float)            # pairs per 1-D offset
    d2 = (d * h) ** 2
    inside = (d2[:, None] + d2[None, :]) <= radius * radius * (1 + 1e-12)
    pairs = weight @ inside @ weight
    return float(pairs / float(m) ** 4 * (team_size - 1))
