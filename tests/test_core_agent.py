"""The robot's timeline (agent) and per-step work (stepper), without ROS or a simulator."""
import numpy as np
import pytest

from dpso_common import seeds
from dpso_robot.agent import Agent, AgentConfig, FixedSchedule, segment_steps
from dpso_robot.learner import RobotLearner, assign_particles
from dpso_robot.pso import PsoParams
from dpso_robot.stepper import SwarmStepper

DT = 0.064


def make_agents(team, cfg, seed=0, neighborhood='lbest'):
    return [Agent(RobotLearner(r, pids, PsoParams(), neighborhood, 1.2,
                               seeds.learner_rng(seed, r)), cfg, seeds.shuffle_rng(seed, r))
            for r, pids in enumerate(assign_particles(team))]


def drive(stepper, agents, readings_fn, max_steps=200000):
    """Feed readings until every robot is done; deliver broadcasts to everyone."""
    log = []
    for k in range(max_steps):
        cmd, events, rep = stepper.on_readings(readings_fn(k))
        for i, e in events:
            log.append((k, i, e))
            if e.kind == 'broadcast':
                for j, a in enumerate(agents):
                    if j != i:
                        for rec in e.data['records']:
                            a.learner.receive(rec)
        if stepper.done():
            return log, k
    raise AssertionError('never finished')


def test_segment_steps_counts_30_s_at_64_ms():
    assert segment_steps(30.0, DT) == 469      # 469 x 64 ms = 30.016 s, the first >= 30 - dt/2
    assert segment_steps(3.0, DT) == 47
    assert segment_steps(0.064, DT) == 1


@pytest.mark.parametrize('team', [1, 2, 5, 10])
def test_every_robot_runs_the_papers_evaluation_count(team):
    cfg = AgentConfig(iterations=3, eval_seconds=0.64, shuffle_seconds=0.128, final_select_repeats=2)
    agents = make_agents(team, cfg)
    st = SwarmStepper(agents, DT, 0.25)
    zero = np.zeros((team, 9))
    log, steps = drive(st, agents, lambda k: zero)
    k = 10 // team
    for r in range(team):
        ev = [e for _, i, e in log if i == r and e.kind == 'evaluated']
        assert sum(e.data['kind'] == 'new' for e in ev) == k * (1 + 3)
        assert sum(e.data['kind'] == 'best' for e in ev) == k * 3
        assert sum(e.data['kind'] == 'select' for e in ev) == k * 2
        assert agents[r].learner.iteration == 3
    # per robot: (k (1 + 2*3) + 2k) evaluations of 10 steps, each followed by a 2-step shuffle
    per_robot = (k * 7 + 2 * k) * (10 + 2)
    assert steps == per_robot


def test_straight_full_speed_scores_like_the_formula():
    """A controller driving both wheels at full speed with nothing near scores ~1."""
    w = np.zeros(24)
    w[9] = w[19] = 50.0                       # huge biases: both wheels saturate forward
    cfg = AgentConfig(eval_seconds=1.0, shuffle_seconds=0.128)
    sched = FixedSchedule(w, 2, cfg, np.random.default_rng(0))
    st = SwarmStepper([sched], DT, 0.25)
    cmds = []
    for k in range(100):
        cmd, events, _ = st.on_readings(np.zeros((1, 9)))
        cmds.append(cmd[0].copy())
        if st.done():
            break
    assert sched.scores == pytest.approx([1.0, 1.0])
    assert np.allclose(cmds[0], 0.25)


def test_score_uses_commanded_speeds_so_slip_cannot_turn_a_straight_run():
    """Equal commanded wheel speeds give dv = 0 whatever the slip (paper Sec. 6: a robot scores
    the wheel speeds it drives): in the simulated world with 10 % slip, which really turns the
    body, a straight-driving controller scores exactly V (1 - sqrt(0)) (1 - i)."""
    from arena_sim.world import World, WorldConfig
    w = np.zeros(24)
    w[9] = w[19] = 1.0                        # both wheels at 0.25 (2 s(1) - 1) m/s
    cfg = AgentConfig(eval_seconds=1.28, shuffle_seconds=0.128)
    sched = FixedSchedule(w, 1, cfg, np.random.default_rng(0))
    st = SwarmStepper([sched], DT, 0.25)
    world = World(WorldConfig(n_robots=1, slip_noise=0.1), np.random.default_rng(1),
                  poses=[(0.5, 1.5, 0.0)])
    irs = []
    while not st.done():
        ir = world.ir_readings()
        if st.segments[0] is not None and st.segments[0].kind == 'evaluate':
            irs.append(ir[0])                 # a reading scored by the evaluation in progress
        cmd, _, _ = st.on_readings(ir)
        world.step(cmd)
    v = 0.25 * (2.0 / (1.0 + np.exp(-1.0)) - 1.0)
    i_term = np.mean(irs, axis=0).max()
    assert len(irs) == segment_steps(1.28, DT)
    assert sched.scores[0] == pytest.approx(v / 0.25 * (1.0 - i_term), rel=1e-12)
    assert abs(world.poses()[0, 2]) > 1e-3      # the slip did turn the body


def test_batched_and_single_stepper_give_identical_commands_and_scores():
    """The headless runner steps n robots at once, the robot node steps one: same numbers."""
    rng = np.random.default_rng(3)
    cfg = AgentConfig(iterations=1, eval_seconds=0.64, shuffle_seconds=0.128,
                      shuffle='random_walk', final_select_repeats=0)
    team = 5
    together = SwarmStepper(make_agents(team, cfg, seed=4), DT, 0.25)
    alone_agents = make_agents(team, cfg, seed=4)
    alone = [SwarmStepper([a], DT, 0.25) for a in alone_agents]
    for k in range(60):
        ir = rng.uniform(0, 1, (team, 9)).astype(np.float32).astype(float)
        cmd, ev, _ = together.on_readings(ir)
        for i in range(team):
            c1, ev1, _ = alone[i].on_readings(ir[i:i + 1])
            assert np.array_equal(c1[0], cmd[i])
            s_all = [e.data['score'] for j, e in ev if j == i and e.kind == 'evaluated']
            s_one = [e.data['score'] for _, e in ev1 if e.kind == 'evaluated']
            assert s_all == s_one


def test_resume_from_checkpoint_continues_identically():
    """A robot restarted from its saved state makes the same moves as one that never stopped."""
    cfg = AgentConfig(iterations=2, eval_seconds=0.32, shuffle_seconds=0.064, final_select_repeats=0)
    a = make_agents(1, cfg, seed=7)[0]
    st = SwarmStepper([a], DT, 0.25)
    rng = np.random.default_rng(1)
    readings = [rng.uniform(0, 1, (1, 9)) for _ in range(400)]
    saved = None
    for k in range(400):
        _, events, _ = st.on_readings(readings[k])
        if any(e.kind == 'moved' for _, e in events) and saved is None:
            saved, k_saved = a.to_dict(), k
    assert saved is not None
    b = make_agents(1, cfg, seed=7)[0]
    b.learner = RobotLearner.from_dict(saved['learner'], seeds.learner_rng(7, 0))
    b.restore(saved)
    assert b.learner.iteration == 1
    for pid, p in a.learner.particles.items():
        q = b.learner.particles[pid]
        assert q.best_count >= 1 and np.isfinite(q.position).all()
    # the resumed learner plans exactly what the original planned right after the save,
    # and its next move draws the same random numbers
    assert len(a.learner.plan()) == 2 * 10     # new position + personal best of 10 particles
    c = make_agents(1, cfg, seed=7)[0]
    st3 = SwarmStepper([c], DT, 0.25)
    for k in range(k_saved + 1):
        st3.on_readings(readings[k])
    assert [e.weights.tolist() for e in c.learner.plan()] == \
        [e.weights.tolist() for e in b.learner.plan()]
    assert c.learner.rng.random() == b.learner.rng.random()


def test_no_shuffle_stands_still_for_the_window_and_draws_nothing():
    """shuffle 'none' (beyond the paper, Sec. 7): the window still comes (it carries the
    exchange) but the robot neither moves nor asks to be moved, and no random number is used,
    so the next evaluation starts where the last ended."""
    from dpso_robot.agent import make_shuffle
    cfg = AgentConfig(shuffle='none')
    rng = np.random.default_rng(3)
    state = rng.bit_generator.state
    seg = make_shuffle(cfg, rng, exchange=True, iteration=4)
    assert (seg.kind, seg.duration, seg.wheel_speeds, seg.reposition, seg.exchange) == \
        ('shuffle', 3.0, (0.0, 0.0), False, True)
    assert rng.bit_generator.state == state
    walk = make_shuffle(AgentConfig(shuffle='random_walk'), rng)
    assert walk.wheel_speeds != (0.0, 0.0) and not walk.reposition
