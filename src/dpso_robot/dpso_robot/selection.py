"""Final selection (paper Section 3.1): every candidate is evaluated `repeats`
times and the highest mean wins (ties -> lowest id)."""
import numpy as np


def select_best(candidates, evaluate, repeats=5, *, rng):
    """candidates {id: weights}; evaluate(weights, rng) -> score.

    Candidates are evaluated in id order, all repeats of one before the next.
    Returns (best_id, {id: mean score})."""
    if not candidates:
        raise ValueError('no candidates')
    if repeats < 1:
        raise ValueError('repeats must be >= 1')
    means = {}
    for cid in sorted(candidates):
        w = np.asarray(candidates[cid], dtype=float)
        means[cid] = float(np.mean([evaluate(w, rng) for _ in range(repeats)]))
    best = min(means, key=lambda c: (-means[c], c))
    return best, means
