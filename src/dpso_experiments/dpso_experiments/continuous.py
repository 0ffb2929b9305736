"""Never-ending learning in a changing arena (paper Sec. 7; Pugh & Martinoli 2008): the
schedule of the arena's changes and the step they land at, one implementation for the
headless engine (engine.py) and scripts/run --continuous (swarm_run.py, through the
simulator's set_obstacles service). No ROS.

The schedule: `obstacles` posts of `obstacle_radius` appear at iteration `obstacles_at` and
all move to new places at `obstacles_move_at` (both layouts drawn at the start from
seeds.obstacle_rng(seed), at least GAP_ROBOTS robot diameters from the walls and from each
other). A change "at iteration j" lands where iteration j - 1's exchange window opens
(landing_steps), so the evaluations of iteration j and later all see it. Robots a new post
lands on are moved out (seeds.displace_rng(seed)).

A controller kept fixed through the same change (the engine's `fixed_through`) is evaluated
as often as a learning run evaluates each particle, each evaluation followed by the same
shuffle, so its evaluations line up with the learning run's in simulated time: a robot's
evaluation e (0-based) belongs to iteration-equivalent `iteration_of(e)`, and the changes land
at the same steps.
"""
import numpy as np

from arena_sim import obstacles as obst
from arena_sim.world import WorldConfig
from dpso_common import seeds
from dpso_common.config import ConfigError
from dpso_robot.agent import segment_steps

GAP_ROBOTS = 2          # free space between posts and walls, in robot (bumper) diameters


def schedule(seed, obstacles_at, obstacles_move_at, obstacles, obstacle_radius,
             bumper_radius, arena_size=WorldConfig.arena_size):
    """{iteration: (m, 3) layout}: the posts' appearance and their move (module doc)."""
    return obst.schedule(seeds.obstacle_rng(seed), obstacles_at, obstacles_move_at, obstacles,
                         obstacle_radius, arena_size, GAP_ROBOTS * 2.0 * bumper_radius)


def check(o, span):
    """The continuous keys of o (a mapping) against a run of `span` iterations: ConfigError,
    one line, when a change would not land inside the run or the posts do not fit."""
    at, move = o['obstacles_at'], o['obstacles_move_at']
    if not 1 <= at < move <= span:
        raise ConfigError(f'continuous: need 1 <= obstacles_at ({at}) < obstacles_move_at '
                          f'({move}) <= iterations ({span})')
    try:
        schedule(o['seed'], at, move, o['obstacles'], o['obstacle_radius'], o['bumper_radius'])
    except obst.ObstacleError as e:
        raise ConfigError(f'continuous: {e}') from None


def iteration_of(evaluation, per_robot=1):
    """Iteration (-equivalent) of a robot's evaluation number e (0-based) when it carries
    per_robot particles: each evaluated once in iteration 0, twice in every later one
    (protocol.evaluations_per_particle)."""
    e, p = int(evaluation), int(per_robot)
    return 0 if e < p else (e - p) // (2 * p) + 1


def change_row(iteration, sim_seconds, layout, displaced):
    """One landed change, as summary.json and the run files keep it."""
    return {'iteration': int(iteration), 'sim_seconds': float(sim_seconds),
            'obstacles': np.asarray(layout, dtype=float).round(6).tolist(),
            'displaced': [int(i) for i in displaced]}


def landing_steps(plan, per_robot, eval_seconds, shuffle_seconds, dt, start_steps=(0,)):
    """{iteration j: control step k} of each change of plan: the step whose readings end the
    last evaluation of iteration j - 1 for the last robot to get there (the robots' first
    readings start_steps; each robot carries per_robot particles). The change lands once
    those readings are scored and before the world steps on (the engine's order and the
    simulator's), so every evaluation of iteration j sees it."""
    ev, sh = segment_steps(eval_seconds, dt), segment_steps(shuffle_seconds, dt)
    out = {}
    for j in plan:
        e = int(per_robot) * (1 + 2 * (int(j) - 1))       # evaluations before the window
        out[int(j)] = max(start_steps) + e * ev + (e - 1) * sh
    return out


class ArenaChanges:
    """Lands one run's schedule in arena `a` of an Arenas (the engine's side): tick() once per
    control step, after the step's readings are scored (engine._simulate's on_step)."""

    def __init__(self, world, a, plan, seed, steps):
        self.world, self.a, self.plan, self.steps = world, a, dict(plan), dict(steps)
        self.at = {k: j for j, k in self.steps.items()}
        self.rng = seeds.displace_rng(seed)
        self.rows = []

    def tick(self):
        j = self.at.get(self.world.step_count)
        if j is not None:
            layout = self.plan[j]
            moved = self.world.set_obstacles(self.a, layout, self.rng)
            self.rows.append(change_row(j, self.world.time, layout, moved))


def fixed_iteration_means(scores, per_robot=1):
    """[{'iteration', 'mean'}] of a fixed controller's scores (repeats x robots): the mean over
    robots of each iteration-equivalent's evaluations (iteration_of)."""
    by = {}
    for e, row in enumerate(np.asarray(scores, dtype=float)):
        by.setdefault(iteration_of(e, per_robot), []).extend(row.tolist())
    return [{'iteration': k, 'mean': float(np.mean(v))} for k, v in sorted(by.items())]
