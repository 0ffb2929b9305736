"""PSO neighbourhoods: index ring (lbest) and the paper's communication models.

The functions return the OTHER members of a particle's neighbourhood. As in
standard lbest, the caller takes the neighbourhood best over these neighbours
AND the particle itself (so an empty list means: use the own personal best,
the paper's Model B rule when nobody is in range).

Model A / B take measured ranges {robot id: range [m]} from the relative
positioning system, never true poses. Inputs are assumed already validated
(finite, non-negative; see validation.py); no checks are made here.
"""


def lbest(particle_id, particles):
    """Ring with one neighbour each side modulo swarm size: [left, right].

    Deduplicated for small swarms (swarm of 2 -> [other]; swarm of 1 -> [])."""
    left = (particle_id - 1) % particles
    right = (particle_id + 1) % particles
    out = []
    for j in (left, right):
        if j != particle_id and j not in out:
            out.append(j)
    return out


def model_a(ranges, k=2):
    """Model A: the k robots measured closest (ties -> lower robot id)."""
    order = sorted(ranges.items(), key=lambda kv: (kv[1], kv[0]))
    return [rid for rid, _ in order[:k]]


def model_b(ranges, radius):
    """Model B: every robot with measured range <= radius [m], by id; may be empty."""
    return sorted(rid for rid, r in ranges.items() if r <= radius)


def best_of(candidates):
    """Id with the highest performance in {id: (position, performance)}; ties -> lowest id."""
    if not candidates:
        raise ValueError('best_of needs at least one candidate')
    return min(candidates, key=lambda pid: (-candidates[pid][1], pid))
