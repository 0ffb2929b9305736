"""Headless engine (dpso_experiments.engine): determinism, seeding, learning, final protocol."""
import json

import numpy as np
import pytest

from arena_sim.world import World, WorldConfig
from dpso_common import seeds
from dpso_experiments import protocol
from dpso_experiments.engine import (RELPOS_HZ, RunConfig, _RelPos, evaluate_fixed, make_agents,
                                     run_learning)
from relpos_emulator.model import RelPosConfig, measure

TINY = dict(iterations=2, eval_seconds=2.0, shuffle_seconds=0.5, final_select_repeats=1,
            final_test_repeats=2)


def _strip(r):
    r = json.loads(json.dumps(r))
    for h in r['history']:
        h.pop('wall_seconds')
    for k in ('wall_seconds', 'total_wall_seconds'):
        r.pop(k)
    return r


@pytest.fixture(scope='module')
def tiny_b():
    return run_learning(RunConfig(neighborhood='model_b', radius=1.2, seed=5, **TINY))


def test_same_seed_identical_result(tiny_b):
    again = run_learning(RunConfig(neighborhood='model_b', radius=1.2, seed=5, **TINY))
    assert _strip(again) == _strip(tiny_b)


def test_different_seeds_differ(tiny_b):
    other = run_learning(RunConfig(neighborhood='model_b', radius=1.2, seed=6, **TINY))
    assert other['final']['best_weights'] != tiny_b['final']['best_weights']
    assert [e['performance'] for e in other['evaluations']] != \
        [e['performance'] for e in tiny_b['evaluations']]


def test_result_structure(tiny_b):
    h = tiny_b['history']
    assert [x['iteration'] for x in h] == [0, 1, 2]
    for x in h:
        assert 0.0 <= x['mean'] <= x['best'] <= 1.0
        assert x['diversity'] > 0.0
        assert 0.0 <= x['neighbours_measured'] <= 9 and 0.0 <= x['neighbours_true'] <= 9
        # every robot is within 5 m of every other in a 3 m x 3 m arena (diagonal 4.24 m)
        assert x['neighbours_true_by_radius']['5.0'] == 9.0
        assert x['relpos_age'] < 1.0 / RELPOS_HZ
    assert np.all(np.diff([x['sim_seconds'] for x in h]) > 0)
    # evaluations: iteration 0 one per particle, then new + best per particle, then selection
    kinds = [e['kind'] for e in tiny_b['evaluations']]
    assert kinds.count('new') == 10 * 3 and kinds.count('best') == 10 * 2
    assert kinds.count('select') == 10
    plan = protocol.evaluation_plan(10, 10, TINY['iterations'], TINY['final_select_repeats'])
    assert [sum(e['robot'] == r for e in tiny_b['evaluations']) for r in range(10)] == plan
    f = tiny_b['final']
    assert len(f['best_weights']) == 24
    means = {int(k): v for k, v in f['selection_means'].items()}
    assert f['selected_particle'] == max(means, key=lambda p: (means[p], -p))
    assert len(f['alone_runs']) == 2 and len(f['team_runs']) == 2
    assert 0.0 <= f['alone_mean'] <= 1.0 and 0.0 <= f['team_mean'] <= 1.0


def test_selected_weights_are_that_particles_best():
    cfg = RunConfig(robots=2, seed=1, **TINY)
    r = run_learning(cfg)
    pid = r['final']['selected_particle']
    # the selection evaluations of the selected particle are the ones its mean came from
    sel = [e['performance'] for e in r['evaluations']
           if e['kind'] == 'select' and e['particle'] == pid]
    assert np.isclose(np.mean(sel), r['final']['selection_means'][str(pid)])
    assert r['history'][0]['neighbours_true_by_radius']['5.0'] == 1.0  # two robots: one other


def test_learning_improves_over_random_controllers():
    cfg = dict(iterations=4, eval_seconds=6.0, shuffle_seconds=0.5, final_select_repeats=1,
               final_test_repeats=3)
    learned, rising = [], []
    for s in (0, 1):
        r = run_learning(RunConfig(seed=s, **cfg))
        learned.append(r['final']['team_mean'])
        rising.append(r['history'][-1]['mean'] - r['history'][0]['mean'])
    rnd = [evaluate_fixed(np.random.default_rng([7, k]).uniform(-20, 20, 24), (7, k), 10, 1,
                          eval_seconds=6.0, shuffle_seconds=0.5)['mean'] for k in range(4)]
    assert min(rising) > 0.1            # the swarm's personal bests get better
    assert np.mean(learned) > np.mean(rnd) + 0.05


def test_evaluate_fixed_deterministic_and_uses_start_poses():
    w = np.random.default_rng(3).uniform(-20, 20, 24)
    poses = np.array([[0.5, 0.5, 0.0], [2.5, 2.5, np.pi]])
    a = evaluate_fixed(w, 11, 2, 2, start_poses=poses, eval_seconds=1.0, shuffle_seconds=0.5)
    b = evaluate_fixed(w, 11, 2, 2, start_poses=poses, eval_seconds=1.0, shuffle_seconds=0.5)
    c = evaluate_fixed(w, 11, 2, 2, start_poses=poses[::-1] + [[0.3, 0, 0], [0, 0.2, 1.0]],
                       eval_seconds=1.0, shuffle_seconds=0.5)
    assert a == b
    assert np.array(a['scores']).shape == (2, 2)
    assert a['scores'][0] != c['scores'][0]
    assert np.isclose(a['mean'], np.mean(a['scores']))


def test_evaluate_fixed_random_walk_shuffle():
    w = np.zeros(24)
    w[9] = w[19] = 20.0          # both wheels full forward
    r = evaluate_fixed(w, 0, 1, 3, shuffle='random_walk', eval_seconds=1.0, shuffle_seconds=0.5)
    assert len(r['run_means']) == 3 and r['sem'] >= 0.0


def test_seed_conventions():
    s = 4
    assert seeds.learner_rng(s, 2).random() == np.random.default_rng([4, 2, 0]).random()
    assert seeds.shuffle_rng(s, 2).random() == np.random.default_rng([4, 2, 1]).random()
    assert seeds.world_rng(s).random() == np.random.default_rng([4, 99]).random()
    assert seeds.relpos_rng(s).random() == np.random.default_rng([4, 98]).random()
    assert seeds.teleport_rng(s, 3).random() == np.random.default_rng([4, 103]).random()
    assert seeds.key(seeds.final_test_seed(4, 'team')) == [4, 2]
    agents = make_agents(RunConfig(seed=s, robots=10))
    first = agents[3].learner.particles[3].position
    ref = np.random.default_rng([4, 3, 0]).uniform(-20, 20, 24)
    assert np.array_equal(first, ref)


def test_lazy_relpos_equals_measuring_every_round():
    n, dt = 6, 0.064
    cfg = RelPosConfig(range_noise=0.1, occlusion=True)
    world_a = World(WorldConfig(n_robots=n), np.random.default_rng(1))
    world_b = World(WorldConfig(n_robots=n), np.random.default_rng(1))
    eager_rng = np.random.default_rng(2)
    lazy = _RelPos(world_b, cfg, np.random.default_rng(2), dt)
    cmd_rng = np.random.default_rng(3)
    last_round, eager = -1, None
    compared = 0
    for k in range(120):
        r = int(np.floor(k * dt * RELPOS_HZ + 1e-9))
        if r > last_round:
            last_round = r
            eager = measure(world_a.poses(), cfg, eager_rng, world_a.active)
        lazy.tick()
        if k % 7 == 3:
            ranges, _ = lazy.latest()
            for m in eager:
                assert ranges[m.observer] == {int(j): float(x) for j, x in
                                              zip(m.ids, m.ranges.astype(np.float32))}
            compared += 1
        cmd = cmd_rng.uniform(-0.25, 0.25, (n, 2))
        world_a.step(cmd)
        world_b.step(cmd)
    assert compared > 10


def test_config_checks():
    with pytest.raises(ValueError):
        RunConfig(robots=5, neighborhood='model_a')
    with pytest.raises(ValueError):
        RunConfig(neighborhood='gbest')


def test_stepper_commands_and_segment_ends():
    """SwarmStepper (with its vectorised command / next-end bookkeeping): controller output while
    evaluating, constant shuffle speeds while shuffling, 0 when done; ends on segment_steps."""
    from dpso_robot.agent import AgentConfig, FixedSchedule, segment_steps
    from dpso_robot.controller import ControllerBank
    from dpso_robot.stepper import SwarmStepper
    dt = 0.064
    acfg = AgentConfig(iterations=0, eval_seconds=0.5, shuffle_seconds=0.3, shuffle='random_walk')
    w = np.random.default_rng(0).uniform(-5, 5, (2, 24))
    sch = [FixedSchedule(w[0], 2, acfg, np.random.default_rng(1)),
           FixedSchedule(w[1], 3, acfg, np.random.default_rng(2))]
    st = SwarmStepper(sch, dt, 0.25)
    ref = ControllerBank(w.copy(), 0.25)
    rng = np.random.default_rng(3)
    ke, ks = segment_steps(0.5, dt), segment_steps(0.3, dt)
    k = 0
    while not st.done():
        ir = rng.uniform(0, 0.3, (2, 9))
        cmd, _, _ = st.on_readings(ir)
        for i in range(2):
            seg = st.segments[i]
            if seg.kind == 'evaluate':
                if st.count[i] == 0:
                    ref.reset(i)
            elif seg.kind == 'shuffle':
                assert tuple(cmd[i]) == seg.wheel_speeds
            else:
                assert tuple(cmd[i]) == (0.0, 0.0)
        v = ref.step(ir)
        for i in range(2):
            if st.segments[i].kind == 'evaluate':
                assert np.array_equal(cmd[i], v[i])
        k += 1
        assert k < 1000
    # robot 1 runs 3 evaluations and 2 shuffles; the stepper's first reading starts them
    assert k == 1 + 3 * ke + 2 * ks
    assert len(sch[0].scores) == 2 and len(sch[1].scores) == 3
