"""Never-ending learning in a changing arena (paper Sec. 7; Pugh & Martinoli 2008): the
schedule of the arena's changes and when they land, one implementation for the headless
engine (engine.py) and scripts/run --continuous (swarm_run.py). No ROS.

The schedule: `obstacles` posts of `obstacle_radius` appear at iteration `obstacles_at` and
all move to new places at `obstacles_move_at` (both layouts drawn at the start from
seeds.obstacle_rng(seed), at least GAP_ROBOTS robot diameters from the walls and from each
other). A change "at iteration j" lands when iteration j - 1 is complete, every particle's
best of it known: the start of its exchange window, so the evaluations of iteration j and
later all see it. Robots a new post lands on are moved out (seeds.displace_rng(seed)).

A controller kept fixed through the same change (the engine's `fixed_through`) is evaluated
as often as a learning run evaluates each particle, each evaluation followed by the same
shuffle, so its evaluations line up with the learning run's in simulated time: a robot's
evaluation e (0-based) belongs to iteration-equivalent `iteration_of(e)`, and the change at j
lands when every robot has finished the last evaluation of iteration-equivalent j - 1, where
the learning run's exchange window of iteration j - 1 opens.
"""
import numpy as np

from arena_sim import obstacles as obst
from arena_sim.world import WorldConfig
from dpso_common import seeds
from dpso_common.config import ConfigError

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


def completes(evaluation, per_robot=1):
    """The iteration a robot's evaluation e is the last one of, or None."""
    n, p = int(evaluation) + 1, int(per_robot)
    if n % p or (n // p - 1) % 2:
        return None
    return (n // p - 1) // 2


def change_row(iteration, sim_seconds, layout, displaced):
    """One landed change, as summary.json and the run files keep it."""
    return {'iteration': int(iteration), 'sim_seconds': float(sim_seconds),
            'obstacles': np.asarray(layout, dtype=float).round(6).tolist(),
            'displaced': [int(i) for i in displaced]}


class ArenaChanges:
    """Lands one run's schedule in arena `a` of an Arenas (the engine's side)."""

    def __init__(self, world, a, plan, seed):
        self.world, self.a, self.plan = world, a, dict(plan)
        self.rng = seeds.displace_rng(seed)
        self.rows = []

    def iteration_complete(self, k):
        """Iteration k is complete: land the change scheduled at k + 1, if any."""
        layout = self.plan.get(k + 1)
        if layout is not None:
            moved = self.world.set_obstacles(self.a, layout, self.rng)
            self.rows.append(change_row(k + 1, self.world.time, layout, moved))


class FixedThrough:
    """Counts a fixed controller's evaluations in arena `a` and lands the schedule where the
    learning run's exchange windows open (module doc); per-iteration means at the end."""

    def __init__(self, changes, robots, per_robot=1):
        self.changes, self.robots, self.per_robot = changes, robots, per_robot
        self.scores = [[] for _ in range(robots)]
        self._done = 0                      # evaluations every robot has finished

    def on_events(self, events):
        for i, e in events:
            if e.kind == 'evaluated':
                self.scores[i].append(float(e.data['score']))
        done = min(len(s) for s in self.scores)
        while self._done < done:
            self._done += 1
            k = completes(self._done - 1, self.per_robot)   # finished by everyone
            if k is not None:
                self.changes.iteration_complete(k)

    def iteration_means(self):
        """[{'iteration', 'mean'}]: the mean over robots of each iteration-equivalent's
        evaluations."""
        by = {}
        for s in self.scores:
            for e, x in enumerate(s):
                by.setdefault(iteration_of(e, self.per_robot), []).append(x)
        return [{'iteration': k, 'mean': float(np.mean(v))} for k, v in sorted(by.items())]
