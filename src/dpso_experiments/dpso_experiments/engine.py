"""Headless runner: one distributed-PSO learning run on the simulated arena (paper Sections 3-6).

Builds on the pure models only (dpso_robot.agent/stepper/learner, arena_sim.world,
relpos_emulator.model); the ROS nodes run the same Agent/SwarmStepper per robot, with the random
streams of `seeds.py`, so both paths give the same numbers.

Per control step (64 ms): IR + wheel readings -> SwarmStepper.on_readings -> events handled
(broadcast records reach every other robot: wireless, no range limit) -> random repositions
(per-robot teleport streams) -> World.step(commands).

Relative positioning (paper Sec. 6.1): a round of `relpos_emulator.measure` is due at the first
control step whose sim time reaches each multiple of 1/15 s, on the poses of that step (before
the robots' readings of that step are processed). Every agent is given its ranges
{robot id: measured range} whenever some segment ends at this step, from the latest round; the
agent keeps the ones in force at the end of its iteration's last evaluation (Model A/B).
Rounds nobody reads are not computed: their noise draws are skipped on the relpos stream
(measure draws a fixed 2 n^2 normals per round), so the numbers are those of measuring every
round. Occlusion is off for the paper's simulation (Sec. 6.1 says so), on for real-robot runs.

History, one entry per iteration k = 0..iterations, taken when every robot has finished the
iteration's evaluations (before the particles move): best = max over particles of the
personal-best average, mean = mean of those averages (the paper's "average swarm
performance"), diversity of the particle positions just evaluated (swarm_metrics.diversity),
neighbour counts at the end of the iteration's last evaluation.

Never-ending learning (continuous.py): a `continuous` run learns with no end protocol while
the arena's posts appear and move at the steps continuous.landing_steps names (out
'continuous': the changes and the per-iteration evaluation means); `fixed_through` > 0 runs
the end protocol's controller fixed on the team through the same changes (out
'fixed_through').

History rows, the selection rule, the final tests' seeds and the result schema are those of
protocol.py (shared with the ROS orchestrator). The selection means are the agents' own; the
winner is tested final_test_repeats x eval_seconds on one robot alone and on `final_team_robots`
(10) robots all running it (evaluate_fixed).
"""
import math
import time
from dataclasses import asdict, dataclass

import numpy as np

from arena_sim import kernels, spec as sim_spec
from arena_sim.world import Arenas, WorldConfig
from dpso_common import seeds
from dpso_common.angles import wrap_angle
from dpso_common.config import OCCLUSION, RELPOS_RATE, ROBOTS, SEED
from dpso_common.diff_drive import command_round_trip
from dpso_common.khepera import CONTROL_DT, MAX_WHEEL_SPEED
from dpso_robot.agent import Agent, AgentConfig, FixedSchedule
from dpso_robot.learner import RobotLearner, assign_particles, shared_record
from dpso_robot import spec as robot_spec
from dpso_robot.pso import PsoParams
from dpso_robot.spec import check_team
from dpso_robot.stepper import SwarmStepper
from relpos_emulator import spec as relpos_spec
from relpos_emulator.model import RelPosConfig, exact, measure

from dpso_robot import relpos_rounds as rounds

from . import continuous, protocol
from .spec import (CONTINUOUS, FIXED_THROUGH, OBSTACLE_RADIUS, OBSTACLES, OBSTACLES_AT,
                   OBSTACLES_MOVE_AT, SYNC_SPREAD, TEST_SHUFFLE)

RELPOS_HZ = RELPOS_RATE.default
NEIGHBOUR_RADII = (0.3, 0.8, 1.0, 1.2, 3.3, 5.0)   # Table 2: true counts recorded for each
DT_NS = round(CONTROL_DT * 1e9)                     # control step [ns] (paper: 64 ms)


# Each field's Param (dpso_common.config): its name, default, type and range are the nodes'
# and scripts/run's.
_P = dict(robots=ROBOTS, particles=robot_spec.PARTICLES, iterations=robot_spec.ITERATIONS,
          eval_seconds=robot_spec.EVAL_SECONDS, shuffle_seconds=robot_spec.SHUFFLE_SECONDS,
          shuffle=robot_spec.SHUFFLE, test_shuffle=TEST_SHUFFLE,
          neighborhood=robot_spec.NEIGHBORHOOD,
          radius=robot_spec.RADIUS, occlusion=OCCLUSION,
          relpos_range_noise=relpos_spec.RELPOS_RANGE_NOISE,
          relpos_bearing_noise_deg=relpos_spec.RELPOS_BEARING_NOISE_DEG,
          ir_model=sim_spec.IR_MODEL, bumper_radius=sim_spec.BUMPER_RADIUS,
          sync_spread=SYNC_SPREAD, final_select_repeats=robot_spec.FINAL_SELECT_REPEATS,
          final_test_repeats=robot_spec.FINAL_TEST_REPEATS, final_team_robots=ROBOTS, seed=SEED,
          continuous=CONTINUOUS, obstacles_at=OBSTACLES_AT, obstacles_move_at=OBSTACLES_MOVE_AT,
          obstacles=OBSTACLES, obstacle_radius=OBSTACLE_RADIUS, fixed_through=FIXED_THROUGH)


@dataclass
class RunConfig:
    robots: int = _P['robots'].default
    particles: int = _P['particles'].default
    iterations: int = _P['iterations'].default
    eval_seconds: float = _P['eval_seconds'].default
    shuffle_seconds: float = _P['shuffle_seconds'].default
    shuffle: str = _P['shuffle'].default
    test_shuffle: str = _P['test_shuffle'].default
    neighborhood: str = _P['neighborhood'].default
    radius: float = _P['radius'].default
    occlusion: bool = _P['occlusion'].default
    relpos_range_noise: float = _P['relpos_range_noise'].default
    relpos_bearing_noise_deg: float = _P['relpos_bearing_noise_deg'].default
    ir_model: str = _P['ir_model'].default
    bumper_radius: float = _P['bumper_radius'].default
    sync_spread: float = _P['sync_spread'].default
    final: bool = True
    final_select_repeats: int = _P['final_select_repeats'].default
    final_test_repeats: int = _P['final_test_repeats'].default
    final_team_robots: int = _P['final_team_robots'].default
    seed: int = _P['seed'].default
    record_positions: bool = False      # robot poses once per simulated second
    # never-ending learning in a changing arena (continuous.py): continuous runs learn through
    # the changes with no end protocol (final is False); fixed_through > 0 runs the end
    # protocol's controller fixed through them. Neither: the arena never changes.
    continuous: bool = _P['continuous'].default
    obstacles_at: int = _P['obstacles_at'].default
    obstacles_move_at: int = _P['obstacles_move_at'].default
    obstacles: int = _P['obstacles'].default
    obstacle_radius: float = _P['obstacle_radius'].default
    fixed_through: int = _P['fixed_through'].default

    def __post_init__(self):
        """Every field checked against its Param (ConfigError, a ValueError)."""
        for name, p in _P.items():
            setattr(self, name, p.coerce(getattr(self, name)))
        check_team(self.robots, self.particles, self.neighborhood)
        if self.continuous and self.fixed_through:
            raise ValueError('continuous and fixed_through exclude each other')
        if self.continuous:
            self.final = False
        if self.continuous or self.fixed_through:
            continuous.check(asdict(self), self.iterations if self.continuous else
                             self.fixed_through)

    def arena_schedule(self):
        """{iteration: obstacle layout} of a continuous or fixed_through run, else {}."""
        if not (self.continuous or self.fixed_through):
            return {}
        return continuous.schedule(self.seed, self.obstacles_at, self.obstacles_move_at,
                                   self.obstacles, self.obstacle_radius, self.bumper_radius)

    def world_config(self, robots=None):
        return WorldConfig(n_robots=self.robots if robots is None else robots,
                           ir_model=self.ir_model, bumper_radius=self.bumper_radius)

    def relpos_config(self):
        return RelPosConfig(range_noise=self.relpos_range_noise,
                            bearing_noise=math.radians(self.relpos_bearing_noise_deg),
                            occlusion=self.occlusion, body_radius=self.bumper_radius)


def start_readings(offsets, dt_ns=DT_NS):
    """First reading (0-based) of each robot: the first k with k dt >= its start offset [s], the
    comparison the robot node makes on its readings' stamps (parameter start_time)."""
    out = []
    for t in offsets:
        k = max(0, int(math.ceil(float(t) * 1e9 / dt_ns)) - 1)
        while k * dt_ns < float(t) * 1e9:
            k += 1
        out.append(k)
    return out


class _RelPosClock:
    """The 15 Hz round schedule of relative positioning, shared by every arena of a batch: a
    round is due at the first control step whose sim time reaches each multiple of 1/15 s, on
    the poses of that step (snapshotted for all arenas at once)."""

    def __init__(self, world, dt):
        self.world, self.dt = world, dt
        self.round = -1
        self._next = 0              # first control step of the next round
        self.snap = None            # raw poses (A, n, 3) of the latest round
        self.snap_time = 0.0

    def tick(self):
        """Call once per control step before the readings are processed."""
        k = self.world.step_count
        if k < self._next:
            return
        r = rounds.round_at_step(k, self.dt, RELPOS_HZ)
        if r > self.round:
            self.round = r
            self._next = rounds.next_round_step(k, self.dt, RELPOS_HZ)
            self.snap = self.world._pose.copy()
            self.snap_time = k * self.dt


class _RelPos:
    """Lazy relative-positioning rounds of arena `arena` (see module doc): a round is measured
    only when read; the draws of the rounds nobody read are skipped on the stream (measure draws
    a fixed 2 n^2 normals per round), so the numbers are those of measuring every round."""

    def __init__(self, world, config, rng, dt, arena=0, clock=None):
        self.world, self.cfg, self.rng, self.a = world, config, rng, arena
        self.n = world.n
        self.own_clock = clock is None
        self.clock = _RelPosClock(world, dt) if clock is None else clock
        self._consumed = -1         # last round whose draws were taken from the stream
        self.result = None          # (ranges dicts, true distances) of round self._consumed

    def tick(self):
        if self.own_clock:
            self.clock.tick()

    @property
    def snap_time(self):
        return self.clock.snap_time

    def latest(self):
        """(list of {robot id: range} per robot, (n, n) true distances) of the latest round."""
        r = self.clock.round
        if self._consumed != r:
            skipped = r - 1 - self._consumed
            if skipped > 0 and not exact(self.cfg):
                self.rng.standard_normal(2 * self.n * self.n * skipped)
            self._consumed = r
            p = self.clock.snap[self.a].copy()
            p[:, 2] = wrap_angle(p[:, 2])
            meas = measure(p, self.cfg, self.rng, self.world._active[self.a])
            # ranges travel as float32 on the ROS path (RelativePositions): the same here
            ranges = [dict(zip(m.ids.tolist(), m.ranges.astype(np.float32).tolist()))
                      for m in meas]
            d = np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])
            self.result = (ranges, d)
        return self.result


def make_agents(cfg):
    """The team's agents, seeded as seeds.py says."""
    acfg = AgentConfig(iterations=cfg.iterations, eval_seconds=cfg.eval_seconds,
                       shuffle_seconds=cfg.shuffle_seconds, shuffle=cfg.shuffle,
                       final_select_repeats=cfg.final_select_repeats if cfg.final else 0,
                       max_speed=MAX_WHEEL_SPEED)
    params = PsoParams(particles=cfg.particles)
    agents = []
    for r, pids in enumerate(assign_particles(cfg.robots, cfg.particles)):
        learner = RobotLearner(r, pids, params, cfg.neighborhood, cfg.radius,
                               seeds.learner_rng(cfg.seed, r))
        agents.append(Agent(learner, acfg, seeds.shuffle_rng(cfg.seed, r)))
    return agents


def _simulate(schedules, world, teleports, dt, relpos=None, on_events=None, positions=None,
              start=None, on_step=None):
    """Run the stepper protocol on A arenas of n robots until every schedule is done.

    schedules: A * n (arena-major); teleports: per arena, one stream per robot; relpos: per
    arena, a _RelPos or None; on_events(a, events with robot indices local to arena a)
    returns the robots (local indices) that must realign with the swarm (Agent.realign) or None;
    positions: per arena, a list to append [time, poses] to once per simulated second, or None;
    start: per robot, its first reading; on_step(world), if given, sees every control step's
    poses (those of its readings). Returns the stepper."""
    A, n = world.A, world.n
    st = SwarmStepper(schedules, dt, MAX_WHEEL_SPEED, start)
    agents = [[s for s in schedules[a * n:(a + 1) * n] if isinstance(s, Agent)] for a in range(A)]
    relpos = relpos or [None] * A
    live_relpos = [a for a in range(A) if relpos[a] is not None]
    clocks = list({id(relpos[a].clock): relpos[a].clock for a in live_relpos}.values())
    ir_readings, step, on_readings = world.ir_readings, world.step, st.on_readings
    pos_every = max(1, int(round(1.0 / dt)))
    sent = np.empty((A * n, 2))
    while not st.done():
        for c in clocks:
            c.tick()
        if st.reading > 0 and st.readings_to_next_end <= 1 and live_relpos:
            left = np.where(st.length > 0, st.length - st.count, 1 << 62).reshape(A, n).min(1)
            for a in live_relpos:
                if left[a] <= 1 and agents[a]:
                    ranges, _ = relpos[a].latest()
                    for ag in agents[a]:
                        ag.set_ranges(ranges[ag.learner.robot_id])
        # commands pass through the same unit conversion as on the ROS path (a twist), so
        # both give bit-identical numbers
        cmd, events, rep = on_readings(ir_readings().reshape(A * n, -1))
        if on_step is not None:
            on_step(world)
        if events and on_events is not None:
            by_arena = {}
            for g, e in events:
                by_arena.setdefault(g // n, []).append((g % n, e))
            for a, ev in by_arena.items():
                due = list(on_events(a, ev) or ())
                while due:      # robots that fell behind join the swarm's exchange window
                    j = due.pop(0)
                    g = a * n + j
                    if not schedules[g].realign_due():
                        continue
                    # the broadcast and the realignment are of this same step: 0 s elapsed
                    seg, more = schedules[g].realign(0)
                    cmd[g] = st.replace_segment(g, seg)
                    if seg.reposition:
                        rep.append(g)
                    due += [k for k in on_events(a, [(j, e) for e in more]) or ()
                            if k not in due]
        for g in rep:
            world.teleport_random(g // n, g % n, teleports[g // n][g % n])
        if positions is not None and world.step_count % pos_every == 0:
            p = world.poses()
            for a in range(A):
                if positions[a] is not None:
                    positions[a].append([world.time, p[a, :, :2].round(4).tolist()])
        sent[:, 0], sent[:, 1] = command_round_trip(cmd[:, 0], cmd[:, 1])
        step(sent.reshape(A, n, 2))
    return st


class _Learning:
    """Book-keeping of one learning run inside a batch: history, evaluations, selection."""

    def __init__(self, cfg, agents, relpos, world, a, t0, progress):
        self.cfg, self.agents, self.relpos, self.world, self.a = cfg, agents, relpos, world, a
        self.t0, self.progress = t0, progress
        self.history, self.evaluations, self.selection, self.done_iter = [], [], {}, {}
        self.changes = arena_changes(cfg, world, a) if cfg.continuous else None

    def record_iteration(self, k):
        cfg, n, world = self.cfg, self.cfg.robots, self.world
        parts = [p for a in self.agents for _, p in sorted(a.learner.particles.items())]
        row = protocol.history_row(k, [p.best_performance for p in parts],
                                   [p.position for p in parts])
        ranges, d = self.relpos.latest()
        radius = cfg.radius
        meas = [sum(1 for j, r in ranges[i].items() if j != i and r <= radius) for i in range(n)]
        off = ~np.eye(n, dtype=bool)
        true_by_r = {str(rr): float(((d <= rr) & off).sum(axis=1).mean()) for rr in NEIGHBOUR_RADII}
        self.history.append(dict(row, **{
            'neighbours_measured': float(np.mean(meas)),
            'neighbours_true': float(((d <= radius) & off).sum(axis=1).mean()),
            'neighbours_true_by_radius': true_by_r,
            'relpos_age': float(world.time - self.relpos.snap_time),
            'sim_seconds': float(world.time),
            'wall_seconds': float(time.perf_counter() - self.t0),
        }))
        if self.progress is not None:
            self.progress(k, cfg.iterations)

    def on_events(self, events):
        """Returns the robots that must realign (those that fell behind the swarm)."""
        agents, due = self.agents, []
        for i, e in events:
            if e.kind == 'evaluated':
                d = e.data
                self.evaluations.append({'robot': i, 'particle': int(d['particle_id']),
                                         'iteration': int(d['iteration']), 'kind': d['kind'],
                                         'performance': float(d['score'])})
            elif e.kind == 'broadcast':
                for rec in map(shared_record, e.data['records']):   # one copy for all
                    for j, a in enumerate(agents):
                        if j != i:
                            a.hear(rec)
                self._done(agents[i].learner.iteration)
                due += [j for j, a in enumerate(agents) if j != i and a.realign_due()]
            elif e.kind == 'realigned':
                for k in e.data['skipped']:     # iterations robot i will never broadcast
                    self._done(k)
            elif e.kind == 'selected':
                self.selection.update(e.data['means'])
        return list(dict.fromkeys(due))

    def _done(self, k):
        self.done_iter[k] = self.done_iter.get(k, 0) + 1
        if self.done_iter[k] == self.cfg.robots:
            self.record_iteration(k)


def arena_changes(cfg, world, a, fixed=False):
    """A continuous or fixed_through run's schedule, landed in arena a of world (fixed: for
    the fixed controller, whose robots all start at once)."""
    plan = cfg.arena_schedule()
    starts = [0] if fixed else start_readings(seeds.start_offsets(cfg.seed, cfg.robots,
                                                                   cfg.sync_spread))
    steps = continuous.landing_steps(plan, cfg.particles // cfg.robots, cfg.eval_seconds,
                                     cfg.shuffle_seconds, world.cfg.control_dt, starts)
    return continuous.ArenaChanges(world, a, plan, cfg.seed, steps)


def _ticks(changes):
    """_simulate's on_step for the arena changes of a batch (None when there are none)."""
    live = [c for c in changes if c is not None]
    if not live:
        return None
    return lambda world: [c.tick() for c in live]


def _batch_key(cfg):
    return (cfg.robots, cfg.ir_model, cfg.bumper_radius)


def run_learning(cfg, progress=None):
    """One learning run (and, if cfg.final, the paper's end protocol). Returns a JSON-able dict.

    progress: optional callable(iteration, iterations) called as each iteration completes."""
    return run_batch([cfg], progress)[0]


def run_batch(cfgs, progress=None):
    """Several learning runs at once, in one process (Arenas: one pymunk space per run, all else
    vectorised across runs); each run's numbers are those of run_learning alone. The configs
    must share robots, ir_model and bumper_radius. Returns one result dict per config."""
    cfgs = list(cfgs)
    if len({_batch_key(c) for c in cfgs}) != 1:
        raise ValueError('a batch needs one robots / ir_model / bumper_radius')
    t0 = time.perf_counter()
    c0 = cfgs[0]
    A, n = len(cfgs), c0.robots
    wcfg = c0.world_config()
    dt = wcfg.control_dt
    steps = max(protocol.evaluation_plan(n, c.particles, c.iterations, c.final_select_repeats)[0]
                * (c.eval_seconds + c.shuffle_seconds) for c in cfgs) / dt
    world = Arenas(wcfg, [seeds.world_rng(c.seed) for c in cfgs],
                   compiled=kernels.worth(steps, A * n))
    runs, schedules, start = [], [], []
    clock = _RelPosClock(world, dt)
    for a, cfg in enumerate(cfgs):
        agents = make_agents(cfg)
        relpos = _RelPos(world, cfg.relpos_config(), seeds.relpos_rng(cfg.seed), dt, arena=a,
                         clock=clock)
        runs.append(_Learning(cfg, agents, relpos, world, a, t0, progress if A == 1 else None))
        schedules += agents
        start += start_readings(seeds.start_offsets(cfg.seed, n, cfg.sync_spread))
    teleports = [[seeds.teleport_rng(c.seed, r) for r in range(n)] for c in cfgs]
    positions = [[] if c.record_positions else None for c in cfgs]
    _simulate(schedules, world, teleports, dt, [r.relpos for r in runs],
              lambda a, ev: runs[a].on_events(ev),
              positions if any(p is not None for p in positions) else None, start,
              _ticks([r.changes for r in runs]))
    learn_wall = time.perf_counter() - t0
    outs = []
    for a, (cfg, run) in enumerate(zip(cfgs, runs)):
        out = {'config': asdict(cfg), 'history': run.history, 'evaluations': run.evaluations,
               'sim_seconds': float(world.time), 'wall_seconds': learn_wall / A}
        if positions[a] is not None:
            out['positions'] = positions[a]
        if cfg.continuous:
            out['continuous'] = {'changes': run.changes.rows,
                                 'iteration_means': protocol.evaluation_means(run.evaluations)}
        outs.append(out)
    finals = [c for c in cfgs if c.final]
    if finals:
        weights, best = [], []
        for cfg, run in zip(cfgs, runs):
            if not cfg.final:
                continue
            pid = protocol.selected(run.selection)
            owner = next(g for g in run.agents if pid in g.learner.particles)
            weights.append(owner.learner.particles[pid].best_position.copy())
            best.append(pid)
        common = dict(repeats=c0.final_test_repeats, eval_seconds=c0.eval_seconds,
                      shuffle_seconds=c0.shuffle_seconds, shuffle=c0.test_shuffle or c0.shuffle)
        fc = [c for c in cfgs if c.final]
        alone = evaluate_fixed_batch(weights, [seeds.final_test_seed(c.seed, 'alone') for c in fc], 1,
                                     world_config=c0.world_config(1), **common)
        team = evaluate_fixed_batch(weights, [seeds.final_test_seed(c.seed, 'team') for c in fc],
                                    c0.final_team_robots,
                                    world_config=c0.world_config(c0.final_team_robots), **common)
        j = 0
        for a, cfg in enumerate(cfgs):
            if not cfg.final:
                continue
            outs[a]['final'] = protocol.final_result(weights[j], best[j], runs[a].selection,
                                                     alone[j], team[j])
            j += 1
        for span in sorted({c.fixed_through for c in fc if c.fixed_through}):
            idx = [j for j, c in enumerate(fc) if c.fixed_through == span]
            res = evaluate_fixed_through([weights[j] for j in idx], [fc[j] for j in idx])
            at = [a for a, c in enumerate(cfgs) if c.final]      # fc[j] is cfgs[at[j]]
            for j, r in zip(idx, res):
                outs[at[j]]['fixed_through'] = r
    total = time.perf_counter() - t0
    for out in outs:
        out['total_wall_seconds'] = total / A
    return outs


def evaluate_fixed_through(weights, cfgs):
    """The end protocol's controllers of cfgs (same robots, particles, fixed_through), kept
    fixed on the team through each run's arena changes (continuous.py), with the run's own
    seeds: per robot as many evaluations as a continuous run of fixed_through iterations, so
    the changes land at the same steps. Returns per config {'changes', 'iteration_means'}."""
    c0 = cfgs[0]
    per = c0.particles // c0.robots
    repeats = per * protocol.evaluations_per_particle(c0.fixed_through)
    changes = []

    def hook(world):
        changes.extend(arena_changes(c, world, a, fixed=True) for a, c in enumerate(cfgs))
        return _ticks(changes)
    res = evaluate_fixed_batch(weights, [c.seed for c in cfgs], c0.robots, repeats,
                               shuffle=c0.shuffle, eval_seconds=c0.eval_seconds,
                               shuffle_seconds=c0.shuffle_seconds,
                               world_config=c0.world_config(), arena_hook=hook)
    return [{'changes': ch.rows, 'iteration_means': continuous.fixed_iteration_means(
        r['scores'], per)} for ch, r in zip(changes, res)]


def evaluate_fixed(weights, seed, n_robots, repeats, start_poses=None, shuffle='reposition',
                   eval_seconds=30.0, shuffle_seconds=3.0, world_config=None, record_poses=False):
    """Evaluate one fixed controller on n_robots robots all running it, `repeats` times each.

    Same stepper protocol as learning (evaluate, shuffle, evaluate, ...), FixedSchedule per robot,
    streams from seeds.py (shuffle of robot r, world, teleports); start_poses (n, 3) replaces the
    world's random initial placement. Deterministic in (weights, seed, start_poses).
    Returns {'scores': repeats x n_robots, 'run_means': per repeat, mean over robots,
    'mean', 'sem' (over repeats; 0 for one repeat), 'sim_seconds'}; with record_poses also
    't' (T,) [s] and 'poses' (T, n_robots, 3) [m, m, rad], every control step's poses."""
    return evaluate_fixed_batch([weights], [seed], n_robots, repeats,
                                None if start_poses is None else [start_poses], shuffle,
                                eval_seconds, shuffle_seconds, world_config, record_poses)[0]


def evaluate_fixed_batch(weights, seeds_, n_robots, repeats, start_poses=None,
                         shuffle='reposition', eval_seconds=30.0, shuffle_seconds=3.0,
                         world_config=None, record_poses=False, arena_hook=None):
    """evaluate_fixed for several (weights, seed) pairs at once; each result is the one
    evaluate_fixed gives alone. arena_hook(world), if given, is called with the world before
    the first step and returns a callable(world) called at every step (or None)."""
    acfg = AgentConfig(iterations=0, eval_seconds=eval_seconds, shuffle_seconds=shuffle_seconds,
                       shuffle=shuffle, final_select_repeats=0, max_speed=MAX_WHEEL_SPEED)
    wcfg = world_config or WorldConfig(n_robots=n_robots)
    if wcfg.n_robots != n_robots:
        raise ValueError('world_config.n_robots must be n_robots')
    scheds = []
    for w, s in zip(weights, seeds_):
        w = np.asarray(w, dtype=float)
        scheds += [FixedSchedule(w, repeats, acfg, seeds.shuffle_rng(s, r))
                   for r in range(n_robots)]
    poses = None if start_poses is None else np.asarray(start_poses, dtype=float)
    steps = repeats * (eval_seconds + shuffle_seconds) / wcfg.control_dt
    world = Arenas(wcfg, [seeds.world_rng(s) for s in seeds_], poses=poses,
                   compiled=kernels.worth(steps, len(seeds_) * n_robots))
    teleports = [[seeds.teleport_rng(s, r) for r in range(n_robots)] for s in seeds_]
    track = []
    tick = arena_hook(world) if arena_hook is not None else None
    record = (lambda w: track.append((w.time, w.poses()))) if record_poses else None
    on_step = record if tick is None else tick if record is None else \
        (lambda w: (record(w), tick(w)))
    _simulate(scheds, world, teleports, wcfg.control_dt, on_step=on_step)
    out = []
    for a in range(len(seeds_)):
        sc = np.array([s.scores for s in scheds[a * n_robots:(a + 1) * n_robots]]).T
        out.append(dict(protocol.final_test_result(sc), scores=sc.tolist(),
                        sim_seconds=float(world.time)))
        if record_poses:
            out[-1]['t'] = np.array([t for t, _ in track])
            out[-1]['poses'] = np.array([p[a] for _, p in track])
    return out
