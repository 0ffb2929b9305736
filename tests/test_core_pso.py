import json

import numpy as np

from dpso_robot.pso import (Particle, PsoParams, consider_new, fold_reevaluation, init_particle,
                            move, particle_from_dict, particle_to_dict)


class StubRng:
    """Returns the given U[0,1) vectors in order."""

    def __init__(self, *draws):
        self.draws = [np.asarray(d, dtype=float) for d in draws]

    def random(self, n):
        d = self.draws.pop(0)
        assert d.shape == (n,)
        return d


def test_move_reproduces_equations_with_clamp():
    P = PsoParams(dim=3)
    p = Particle(0, np.array([1.0, 19.0, -5.0]), np.array([2.0, 10.0, -20.0]),
                 best_position=np.array([3.0, 19.0, 30.0]), best_performance=0.5, best_count=1)
    nbest = np.array([0.0, 29.0, -5.0])
    move(p, nbest, P, StubRng([0.5, 0.1, 0.9], [0.25, 0.5, 0.2]))
    # dim0: 0.8*2 + 2*0.5*(3-1) + 2*0.25*(0-1) = 1.6 + 2 - 0.5 = 3.1
    # dim1: 0.8*10 + 0 + 2*0.5*(29-19) = 8 + 10 = 18 -> x = 37 (leaves [-20,20])
    # dim2: -16 + 2*0.9*35 + 0 = 47 -> clamped to 20
    assert np.allclose(p.velocity, [3.1, 18.0, 20.0])
    assert np.allclose(p.position, [4.1, 37.0, 15.0])
    # next move: dim1 stays outside [-20, 20] (positions are unbounded)
    move(p, nbest, P, StubRng([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]))
    assert np.allclose(p.velocity, [0.8 * 3.1, 14.4, 16.0])
    assert np.allclose(p.position, [4.1 + 2.48, 51.4, 31.0])
    # strongly negative velocity is clamped at -20
    move(p, np.full(3, -1000.0), P, StubRng([0.0] * 3, [1.0] * 3))
    assert np.allclose(p.velocity, -20.0)


def test_move_with_seeded_rng_draw_order():
    P = PsoParams()
    rng = np.random.default_rng(5)
    p = init_particle(0, P, rng)
    p.best_position = p.position + 1.0
    nb = p.position - 2.0
    draws = np.random.default_rng(5)
    draws.uniform(-20, 20, 24), draws.uniform(-20, 20, 24)
    r1, r2 = draws.random(24), draws.random(24)
    v0 = p.velocity.copy()
    x0 = p.position.copy()
    move(p, nb, P, rng)
    v = np.clip(0.8 * v0 + 2 * r1 * 1.0 + 2 * r2 * (-2.0), -20, 20)
    assert np.allclose(p.velocity, v) and np.allclose(p.position, x0 + v)


def test_init_ranges():
    rng = np.random.default_rng(0)
    ps = [init_particle(i, PsoParams(), rng) for i in range(50)]
    allx = np.concatenate([p.position for p in ps] + [p.velocity for p in ps])
    assert allx.min() >= -20 and allx.max() <= 20 and allx.min() < -19 and allx.max() > 19
    assert ps[0].best_position is None and ps[0].best_count == 0


def test_reevaluation_average_and_replacement_sequence():
    p = Particle(0, np.array([1.0]), np.zeros(1))
    assert consider_new(p, 0.3)                        # first evaluation always becomes best
    assert (p.best_performance, p.best_count) == (0.3, 1)
    p.position = np.array([2.0])
    fold_reevaluation(p, 0.5)                         # best avg (0.3+0.5)/2 = 0.4
    assert np.isclose(p.best_performance, 0.4) and p.best_count == 2
    assert not consider_new(p, 0.4)                   # equal is not better
    p.position = np.array([3.0])
    fold_reevaluation(p, 0.1)                         # (0.4*2+0.1)/3 = 0.3
    assert np.isclose(p.best_performance, 0.3) and p.best_count == 3
    assert consider_new(p, 0.35)                      # beats the folded average
    assert p.best_position.tolist() == [3.0] and p.best_count == 1
    p.position[0] = 9.0
    assert p.best_position.tolist() == [3.0]          # best is a copy
    fold_reevaluation(p, 0.45)
    assert np.isclose(p.best_performance, 0.4) and p.best_count == 2


def test_dict_round_trip_exact():
    rng = np.random.default_rng(7)
    p = init_particle(3, PsoParams(), rng)
    q = particle_from_dict(json.loads(json.dumps(particle_to_dict(p))))
    assert q.best_position is None
    consider_new(p, 1 / 3)
    fold_reevaluation(p, 0.1234567890123)
    q = particle_from_dict(json.loads(json.dumps(particle_to_dict(p))))
    for a in ('position', 'velocity', 'best_position'):
        assert np.array_equal(getattr(p, a), getattr(q, a))
    assert q.best_performance == p.best_performance and q.best_count == 2 and q.id == 3
