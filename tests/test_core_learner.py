import json

import numpy as np
import pytest

from dpso_robot.learner import BestRecord, RobotLearner, assign_particles, shared_record
from dpso_robot.pso import PsoParams, consider_new, init_particle, move
from dpso_robot.neighborhood import best_of, lbest
from dpso_experiments.protocol import selected
from dpso_robot.agent import selection_means

P = PsoParams()


def score_fn(w):
    return float(np.exp(-np.sum((w - 5.0) ** 2) / 3200.0))


def run_iteration(learners, rng, ranges=None):
    records = []
    for L in learners:
        for e in L.plan():
            L.record(e, score_fn(e.weights) + 0.01 * rng.standard_normal())
        records += L.finish_evaluations()
    for L in learners:
        for r in records:
            L.receive(r)
    return [L.move(ranges) for L in learners]


def test_assign_particles():
    assert assign_particles(1) == [list(range(10))]
    assert assign_particles(2) == [[0, 1, 2, 3, 4], [5, 6, 7, 8, 9]]
    assert [len(b) for b in assign_particles(5)] == [2] * 5
    assert assign_particles(10)[7] == [7]
    with pytest.raises(ValueError):
        assign_particles(3)


def test_model_needs_one_particle_per_robot():
    with pytest.raises(ValueError):
        RobotLearner(0, [0, 1], P, 'model_a', 1.0, np.random.default_rng(0))
    with pytest.raises(ValueError):
        RobotLearner(0, [0], P, 'ring', 1.0, np.random.default_rng(0))


def test_two_robot_cycle_with_exchange():
    rng = np.random.default_rng(1)
    blocks = assign_particles(2)
    Ls = [RobotLearner(r, b, P, 'lbest', 0.0, np.random.default_rng(10 + r)) for r, b in enumerate(blocks)]
    assert [(e.particle_id, e.kind) for e in Ls[0].plan()] == [(i, 'new') for i in range(5)]
    with pytest.raises(RuntimeError):
        Ls[0].finish_evaluations()                    # nothing recorded yet
    used = run_iteration(Ls, rng)
    # particle 4 (robot 0) has 3 (own) and 5 (robot 1) as neighbours; 0 wraps to 9
    assert used[0][4] == [3, 4, 5] and used[0][0] == [0, 1, 9]
    assert used[1][9] == [0, 8, 9]
    assert all(len(L.known_bests) == 10 for L in Ls)
    assert Ls[0].iteration == 1
    plan = Ls[1].plan()
    assert [(e.particle_id, e.kind) for e in plan[:4]] == [(5, 'new'), (5, 'best'), (6, 'new'), (6, 'best')]
    assert np.array_equal(plan[1].weights, Ls[1].particles[5].best_position)
    # record one evaluation short -> finish refuses
    for e in plan[:-1]:
        Ls[1].record(e, 0.5)
    with pytest.raises(RuntimeError):
        Ls[1].finish_evaluations()
    Ls[1].record(plan[-1], 0.5)
    recs = Ls[1].finish_evaluations()
    assert [r.particle_id for r in recs] == [5, 6, 7, 8, 9] and recs[0].iteration == 1
    for e in Ls[0].plan():
        Ls[0].record(e, 0.5)
    recs += Ls[0].finish_evaluations()
    for L in Ls:
        stored = [L.receive(r) for r in recs]
        assert sum(stored) == 5                       # only the other robot's records
        L.move()
    for _ in range(3):
        run_iteration(Ls, rng)
    assert Ls[0].iteration == Ls[1].iteration == 5
    # both robots know every particle's best: the same swarm best
    assert all(sorted(L.known_bests) == list(range(10)) for L in Ls)
    assert max(r.performance for r in Ls[0].known_bests.values()) == \
        max(r.performance for r in Ls[1].known_bests.values())
    assert Ls[0].best_record().particle_id in range(5)


def test_finish_applies_fold_then_compare():
    L = RobotLearner(0, [0], P, 'lbest', 0.0, np.random.default_rng(2))
    e, = L.plan()
    L.record(e, 0.6)
    rec, = L.finish_evaluations()
    assert (rec.performance, rec.count, rec.iteration) == (0.6, 1, 0)
    L.move()
    new, best = L.plan()
    L.record(new, 0.45)
    L.record(best, 0.2)          # best avg -> 0.4, so 0.45 replaces it
    rec, = L.finish_evaluations()
    assert rec.count == 1 and rec.performance == 0.45
    assert np.array_equal(rec.position, new.weights)


def test_receive_ignores_older_and_own():
    L = RobotLearner(0, [0], P, 'model_b', 1.0, np.random.default_rng(3))
    r5 = BestRecord(5, 5, 3, np.ones(24), 0.7, 2)
    assert L.receive(r5)
    assert not L.receive(BestRecord(5, 5, 2, np.zeros(24), 0.9, 1))
    assert L.known_bests[5].performance == 0.7
    assert L.receive(BestRecord(5, 5, 3, np.zeros(24), 0.6, 3))   # same iteration: newer info
    assert not L.receive(BestRecord(0, 0, 9, np.zeros(24), 1.0, 1))


def test_a_received_best_is_never_the_senders_array():
    """The learner keeps a copy of what it hears (a message's buffer, the sender's array), or
    a shared record, which is read-only: no receiver can change what another one holds."""
    L = RobotLearner(0, [0], P, 'lbest', 1.0, np.random.default_rng(3))
    pos = np.ones(24)
    L.receive(BestRecord(5, 5, 3, pos, np.float64(0.7), 2))
    pos[:] = 0.0
    kept = L.known_bests[5]
    assert np.all(kept.position == 1.0) and type(kept.performance) is float
    shared = shared_record(BestRecord(6, 6, 3, pos, 0.5, 1))
    L.receive(shared)
    assert L.known_bests[6] is shared                    # one copy for every receiver
    with pytest.raises(ValueError):
        shared.position[0] = 1.0


def test_model_b_neighborhood_uses_ranges_and_known_only():
    L = RobotLearner(0, [0], P, 'model_b', 1.0, np.random.default_rng(4))
    e, = L.plan()
    L.record(e, 0.5)
    L.finish_evaluations()
    L.receive(BestRecord(3, 3, 0, np.ones(24), 0.9, 1))
    used = L.move({3: 0.8, 4: 0.9, 6: 2.0})           # 4 in range but unknown -> skipped
    assert used == {0: [0, 3]}
    L.record(L.plan()[0], 0.1)
    L.record(L.plan()[1], 0.1)
    L.finish_evaluations()
    assert L.move({6: 2.0}) == {0: [0]}               # nobody in range -> own particle


def test_round_trip_gives_identical_future():
    rng = np.random.default_rng(5)
    Ls = [RobotLearner(r, b, P, 'lbest', 0.0, np.random.default_rng(20 + r))
          for r, b in enumerate(assign_particles(2))]
    run_iteration(Ls, rng)
    L = Ls[0]
    for e in L.plan()[:3]:
        L.record(e, 0.3)                              # mid-iteration save
    d = json.loads(json.dumps(L.to_dict()))
    L2 = RobotLearner.from_dict(d, np.random.default_rng(999))
    assert [e.kind for e in L2.plan()] == [e.kind for e in L.plan()]
    for A in (L, L2):
        for e in A.plan():
            if (e.particle_id, e.kind) in A.pending():
                A.record(e, score_fn(e.weights))
        A.finish_evaluations()
        A.move()
    for a, b in zip(L.plan(), L2.plan()):
        assert a.particle_id == b.particle_id and np.array_equal(a.weights, b.weights)
    assert L.to_dict() == L2.to_dict()


# --- noise resistance pays -------------------------------------------------
# Smooth 24-D bump in [0, 1] plus heavy-tailed additive noise (Student t, 2 dof,
# scale 0.05): robot evaluations have such outliers (a lucky start pose). With
# thin Gaussian noise the advantage is small and sign-unstable (see the summary).
C = np.full(24, 5.0)
ITER, RUNS = 30, 40


def true_f(x):
    return float(np.exp(-np.sum((x - C) ** 2) / 3200.0))


def noisy(x, rng):
    return true_f(x) + 0.05 * rng.standard_t(2)


def final_selection(cands, evaluate, repeats, rng):
    """The paper's final selection as the agents run it: each candidate `repeats` times, in id
    order; the highest mean wins (protocol.selected)."""
    scores = {p: [evaluate(cands[p], rng) for _ in range(repeats)] for p in sorted(cands)}
    return selected(selection_means(scores))


def noise_resistant(seed):
    rng = np.random.default_rng(seed)
    L = RobotLearner(0, list(range(10)), P, 'lbest', 0.0, rng)
    for it in range(ITER + 1):
        for e in L.plan():
            L.record(e, noisy(e.weights, rng))
        L.finish_evaluations()
        if it < ITER:
            L.move()
    cands = {p: q.best_position for p, q in L.particles.items()}
    picked = final_selection(cands, noisy, 5, rng)
    return true_f(L.best_record().position), true_f(cands[picked])   # it owns every particle


def standard(seed):
    rng = np.random.default_rng(seed)
    parts = [init_particle(i, P, rng) for i in range(10)]
    for it in range(ITER + 1):
        for p in parts:                               # single score vs stored single score
            consider_new(p, noisy(p.position, rng))
        if it == ITER:
            break
        for p in parts:
            cand = {j: (parts[j].best_position, parts[j].best_performance) for j in lbest(p.id, 10) + [p.id]}
            move(p, parts[best_of(cand)].best_position, P, rng)
    own = min(parts, key=lambda p: (-p.best_performance, p.id))
    picked = final_selection({p.id: p.best_position for p in parts}, noisy, 5, rng)
    return true_f(own.best_position), true_f(parts[picked].best_position)


def test_noise_resistance_pays():
    nr = np.array([noise_resistant(s) for s in range(RUNS)])
    st = np.array([standard(s) for s in range(RUNS)])
    # the algorithm's own best: observed margin ~0.2 (SE ~0.02); require 0.1
    assert nr[:, 0].mean() - st[:, 0].mean() > 0.1
    # after the paper's 5-repeat final selection: observed ~+0.05; require > 0
    assert nr[:, 1].mean() > st[:, 1].mean()
