"""A robot that fell behind realigns to the swarm's iteration (dpso_robot.realign, Agent.realign,
RobotLearner.skip_to), without ROS: three robots, each with its own stepper as each robot node
has, hearing each other's broadcasts; one stops taking readings for a while (a cut link)."""
import numpy as np
import pytest

from dpso_common import seeds
from dpso_robot.agent import Agent, AgentConfig
from dpso_robot.learner import RobotLearner, assign_particles
from dpso_robot.pso import PsoParams
from dpso_robot.realign import SwarmProgress
from dpso_robot.stamps import StampGuard
from dpso_robot.stepper import SwarmStepper

DT = 0.064
DT_NS = 64_000_000
# 10-step evaluations, 3-step shuffles: iteration 0 lasts 13 steps, every later one 26
CFG = dict(iterations=6, eval_seconds=0.64, shuffle_seconds=0.192, shuffle='none',
           final_select_repeats=0)


class Robot:
    """What robot_node.py does with a reading, less ROS: stamps, stepper, realignment."""

    def __init__(self, agent, max_gap=0.0):
        self.agent, self.log = agent, []
        self.st = SwarmStepper([agent], DT, 0.25)
        self.guard = StampGuard(DT, max_gap=max_gap)

    def reading(self, k, team):
        v = self.guard.check(k * DT_NS)
        if v.restart:
            self.st.restart_segment(0)
        elif v.bridged:
            self.st.skip_readings(0, v.bridged)
        _, events, _ = self.st.on_readings(np.zeros((1, 9)))
        events = [e for _, e in events]
        if self.agent.realign_due():
            seg, more = self.agent.realign(k * DT_NS)
            self.st.replace_segment(0, seg)
            events += more
        for e in events:
            self.log.append((k, e))
            if e.kind == 'broadcast':
                for other in team:
                    if other is not self:
                        for rec in e.data['records']:
                            other.agent.hear(rec, k * DT_NS)

    def steps_of(self, kind):
        return [(k, e.data) for k, e in self.log if e.kind == kind]


def team_of(n=3, realign_iterations=1, seed=0, **kw):
    cfg = AgentConfig(realign_iterations=realign_iterations, **CFG)
    return [Robot(Agent(RobotLearner(r, pids, PsoParams(particles=n), 'lbest', 1.2,
                                     seeds.learner_rng(seed, r)), cfg,
                        seeds.shuffle_rng(seed, r)), **kw)
            for r, pids in enumerate(assign_particles(n, n))]


def run(team, paused=range(0), who=2, steps=400):
    for k in range(steps):
        for i, r in enumerate(team):
            if not (i == who and k in paused) and not r.st.done():
                r.reading(k, team)
    return team


@pytest.mark.parametrize('who, at', [(2, 62), (0, 63)], ids=['hears-first', 'hears-late'])
def test_a_robot_cut_off_for_two_iterations_realigns_into_the_swarms_window(who, at):
    # cut at step 20 (iteration 1), back at 55: the others broadcast iteration 1 at step 36
    # and iteration 2 at step 62, while it is still evaluating its iteration 1 again. Robot 2
    # hears them before its reading 62; robot 0 takes its reading 62 first and realigns at 63,
    # 64 ms into the swarm's window, which it then shortens by as much
    team = run(team_of(), paused=range(20, 55), who=who)
    late, others = team[who], [r for i, r in enumerate(team) if i != who]
    [(k, d)] = late.steps_of('realigned')
    # it was in iteration 1 (never finished) when the swarm broadcast iteration 2
    assert (d['from'], d['to'], d['skipped'], d['not_evaluated']) == (1, 2, [1], [1, 2])
    assert d['elapsed'] == pytest.approx((at - 62) * DT)
    # it broadcast its bests again, as of iteration 2, at once
    assert k == at and [[r.iteration for r in d['records']]
                        for j, d in late.steps_of('broadcast') if j == k] == [[2]]
    # from then on it moves at the same steps as the others, and ends learning with them
    moves = [[(k, d['iteration']) for k, d in r.steps_of('moved')] for r in [late] + others]
    after = [m for m in moves[0] if m[0] > k]
    assert after[0] == (65, 3) and all(m in moves[1] and m in moves[2] for m in after)
    assert [r.agent.learner.iteration for r in team] == [6, 6, 6]
    assert [r.agent.stage for r in team] == ['done'] * 3


def test_without_realigning_the_robot_stays_behind_by_the_cut():
    team = run(team_of(realign_iterations=0), paused=range(20, 55))
    assert team[2].steps_of('realigned') == []
    end = [r.steps_of('moved')[-1][0] for r in team]
    assert end[0] == end[1] and end[2] - end[0] >= 35      # behind by the whole cut, for good


def test_a_robot_less_than_an_iteration_behind_does_not_realign():
    # 10 readings lost and the 7 of the evaluation they cut: 16 steps behind, of 26
    team = run(team_of(), paused=range(20, 30))
    assert [r.steps_of('realigned') for r in team] == [[], [], []]
    assert [r.agent.learner.iteration for r in team] == [6, 6, 6]


def test_a_short_gap_is_bridged_and_keeps_the_robot_on_the_swarms_time():
    # readings 3..7 lost (0.32 s) inside the first evaluation (readings 1..10), with
    # max_reading_gap 1 s: bridged, the evaluation ends at reading 10 like the others'
    bridged = run(team_of(max_gap=1.0), paused=range(3, 8))
    restarted = run(team_of(max_gap=0.0), paused=range(3, 8))
    end = [r.steps_of('evaluated')[0][0] for r in bridged]
    assert end == [10, 10, 10] and bridged[2].steps_of('evaluated')[0][1]['particle_id'] == 2
    # what each evaluation scored (EvaluationRecord.steps): all 10 readings, or the 5 received
    assert [r.steps_of('evaluated')[0][1]['steps'] for r in bridged] == [10, 10, 5]
    # not bridged, it starts again at the reading after the gap and ends 7 readings later
    assert [r.steps_of('evaluated')[0][0] for r in restarted] == [10, 10, 17]
    # a gap over an evaluation's end ends it at the next reading
    assert [r.steps_of('evaluated')[0][0] for r in run(team_of(max_gap=1.0),
                                                        paused=range(3, 12))] == [10, 10, 12]


def test_one_robot_alone_cannot_move_the_swarms_iteration():
    p = SwarmProgress(robot_id=0, robots=5)
    p.hear(3, 40, 9)                       # one robot (a liar, or lost in the future)
    assert p.current() is None
    p.hear(1, 4, 7)
    assert p.current() == (4, 7)           # the second highest: what two robots have reached
    p.hear(2, 5, 11)
    p.hear(4, 5, 12)
    assert p.current() == (5, 12)
    p.hear(0, 99, 1)                       # its own broadcasts do not count
    assert p.current() == (5, 12)
    p.new_time_base()                      # the clock restarted: no stamp means anything
    assert p.current() == (5, None)
    p.hear(2, 5, 3)                        # the same broadcast again, on the new clock
    assert p.current() == (5, 3)
    two = SwarmProgress(robot_id=1, robots=2)
    two.hear(0, 3, 5)
    assert two.current() == (3, 5)         # a team of two: the other robot is the swarm
    assert SwarmProgress(robot_id=0, robots=1).current() is None


def learner(iteration_done=True):
    lr = RobotLearner(0, [0, 1], PsoParams(particles=4), 'lbest', 1.2, np.random.default_rng(1))
    if iteration_done:
        for ev in lr.plan():
            lr.record(ev, 0.5)
        lr.finish_evaluations()
        lr.move()
    return lr


def test_skip_to_keeps_positions_and_bests_and_stands_in_the_exchange():
    lr = learner()
    lr.record(lr.plan()[0], 0.9)           # an evaluation of iteration 1: dropped
    pos = {p: q.position.copy() for p, q in lr.particles.items()}
    best = {p: (q.best_position.copy(), q.best_performance, q.best_count)
            for p, q in lr.particles.items()}
    records = lr.skip_to(4)
    assert (lr.iteration, lr.phase) == (4, 'move')
    assert [(r.particle_id, r.iteration, r.count) for r in records] == [(0, 4, 1), (1, 4, 1)]
    for pid, q in lr.particles.items():
        assert np.array_equal(q.position, pos[pid])
        assert np.array_equal(q.best_position, best[pid][0])
        assert (q.best_performance, q.best_count) == best[pid][1:]
    lr.move()
    assert lr.iteration == 5 and len(lr.pending()) == 4    # the dropped score is gone
    with pytest.raises(ValueError):
        lr.skip_to(4)                      # behind where it is
    with pytest.raises(RuntimeError):
        learner(iteration_done=False).skip_to(3)     # no personal best yet: it cannot move


def test_the_engine_realigns_robots_that_start_iterations_late():
    """The headless engine calls the same code: robots started up to 6 s apart in a run whose
    iterations last 1.3 s; the late ones realign and every iteration still gets its history."""
    from dpso_experiments.engine import RunConfig, run_learning
    cfg = RunConfig(robots=4, particles=4, iterations=8, eval_seconds=0.512,
                    shuffle_seconds=0.128, sync_spread=6.0, final=False, seed=2)
    starts = seeds.start_offsets(cfg.seed, 4, cfg.sync_spread)
    r = run_learning(cfg)
    assert [h['iteration'] for h in r['history']] == list(range(9))
    new = [sum(e['robot'] == i and e['kind'] == 'new' for e in r['evaluations'])
           for i in range(4)]
    first = min(range(4), key=starts.__getitem__)
    assert new[first] == 9                     # the first robot evaluated every iteration
    assert min(new) < 9                        # the late ones skipped some
    assert max(starts) - min(starts) > 2 * 1.28


def test_the_orchestrators_history_keeps_a_skipped_iterations_best():
    """scripts/run's history has a row per iteration although a robot that realigned never
    broadcast the iterations it skipped: its particle's best through them is the one it kept."""
    from dpso_experiments.monitor import SwarmMonitor
    m = SwarmMonitor.__new__(SwarmMonitor)      # its bookkeeping only, no ROS
    m.particles, m.positions = 2, {}
    m.bests = {0: {0: (0.2, 1, None), 1: (0.3, 1, None)}, 1: {0: (0.4, 2, None)},
               2: {0: (0.5, 3, None)}, 3: {0: (0.5, 4, None), 1: (0.3, 1, None)},
               4: {0: (0.6, 5, None)}}
    rows = m.history()
    # particle 1 skipped iterations 1 and 2 (its best 0.3 went on), and 4 is not over yet
    assert [(h['iteration'], h['mean']) for h in rows] == \
        [(0, 0.25), (1, 0.35), (2, 0.4), (3, 0.4)]
