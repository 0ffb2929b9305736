"""Noise-resistant PSO particle (Pugh, Zhang & Martinoli 2005; paper Section 2, Table 1).

Per iteration, for each particle: the new position is evaluated once and the
personal best is re-evaluated once. The re-evaluation is folded into the
best's running average FIRST (fold_reevaluation), THEN the new score is
compared against that updated average (consider_new); a strictly higher new
score replaces the personal best with a count of 1.
"""
from dataclasses import dataclass
from typing import Optional

import numpy as np


@dataclass
class PsoParams:
    particles: int = 10
    pw: float = 2.0       # attraction to the personal best
    nw: float = 2.0       # attraction to the neighbourhood best
    w: float = 0.8        # inertia
    v_max: float = 20.0   # velocity clamp, each dimension in [-v_max, v_max]
    init_range: float = 20.0  # positions and velocities start in U[-r, r]
    dim: int = 24


@dataclass
class Particle:
    id: int
    position: np.ndarray
    velocity: np.ndarray
    best_position: Optional[np.ndarray] = None  # None until first evaluated
    best_performance: float = 0.0               # running average of the best's scores
    best_count: int = 0                         # evaluations in that average


def init_particle(pid, params, rng):
    """Random position and velocity, each U[-init_range, init_range] per dimension."""
    r = params.init_range
    pos = rng.uniform(-r, r, params.dim)
    vel = rng.uniform(-r, r, params.dim)
    return Particle(int(pid), pos, vel)


def move(particle, neighborhood_best_position, params, rng):
    """v = w v + pw U (x* - x) + nw U (x*_n - x), clamp v, x += v (in place).

    Two independent U[0, 1) draws per dimension: all pw draws, then all nw draws.
    Positions are unbounded.
    """
    if particle.best_position is None:
        raise ValueError(f'particle {particle.id} has no personal best yet')
    x = particle.position
    r1 = rng.random(params.dim)
    r2 = rng.random(params.dim)
    nbest = np.asarray(neighborhood_best_position, dtype=float)
    v = (params.w * particle.velocity
         + params.pw * r1 * (particle.best_position - x)
         + params.nw * r2 * (nbest - x))
    np.clip(v, -params.v_max, params.v_max, out=v)
    particle.velocity = v
    particle.position = x + v
    return particle


def fold_reevaluation(particle, score):
    """Fold one re-evaluation of the personal best into its running average."""
    if particle.best_position is None:
        raise ValueError(f'particle {particle.id} has no personal best to re-evaluate')
    c = particle.best_count
    particle.best_performance = (particle.best_performance * c + float(score)) / (c + 1)
    particle.best_count = c + 1


def consider_new(particle, score):
    """Replace the personal best by the current position if none yet or score is
    strictly higher than the (already re-evaluated) average. Returns True if replaced."""
    score = float(score)
    if particle.best_position is None or score > particle.best_performance:
        particle.best_position = particle.position.copy()
        particle.best_performance = score
        particle.best_count = 1
        return True
    return False


def _floats(a):
    return None if a is None else [float(x) for x in a]


def particle_to_dict(p):
    """JSON-able dict; Python floats round-trip exactly through json."""
    return {
        'id': int(p.id),
        'position': _floats(p.position),
        'velocity': _floats(p.velocity),
        'best_position': _floats(p.best_position),
        'best_performance': float(p.best_performance),
        'best_count': int(p.best_count),
    }


def particle_from_dict(d):
    bp = d['best_position']
    return Particle(
        id=int(d['id']),
        position=np.array(d['position'], dtype=float),
        velocity=np.array(d['velocity'], dtype=float),
        best_position=None if bp is None else np.array(bp, dtype=float),
        best_performance=float(d['best_performance']),
        best_count=int(d['best_count']),
    )
