"""The one place that says which random stream drives what (engine and ROS nodes alike).

A run seed is an int, or a tuple of ints for derived runs (the final protocol's tests use
(seed, 1) alone and (seed, 2) with the team). numpy's SeedSequence takes the list of ints, so
[seed, r, 0] for seed 3 is [3, r, 0] and for (3, 1) it is [3, 1, r, 0].

    learner of robot r      [*seed, r, 0]   PSO initialisation and moves
    shuffle of robot r      [*seed, r, 1]   random-walk wheel speeds (Agent / FixedSchedule)
    world                   [*seed, 99]     initial placement, IR noise, wheel slip
    relative positioning    [*seed, 98]     range/bearing noise (15 Hz rounds)
    teleport of robot r     [*seed, 100 + r] random repositions between evaluations
    start offsets           [*seed, 96]     loosely synchronised starts (no draw when spread is 0)
    obstacle layouts        [*seed, 95]     where the continuous run's obstacles appear and move
    obstacle displacements  [*seed, 94]     robots moved out of an obstacle placed on them
    report: power of claim  [97, crc32(id)] Monte Carlo resamples of the U test's power
The world spawns two child streams of its own for IR noise and slip (arena_sim.world).
"""
import zlib

import numpy as np

WORLD = 99
RELPOS = 98
TELEPORT_BASE = 100
START = 96
POWER = 97
OBSTACLES = 95
DISPLACE = 94


def key(seed):
    """Seed -> list of ints (int or sequence of ints)."""
    if isinstance(seed, (int, np.integer)):
        return [int(seed)]
    return [int(s) for s in seed]


def learner_rng(seed, robot):
    return np.random.default_rng(key(seed) + [int(robot), 0])


def shuffle_rng(seed, robot):
    return np.random.default_rng(key(seed) + [int(robot), 1])


def world_rng(seed):
    return np.random.default_rng(key(seed) + [WORLD])


def relpos_rng(seed):
    return np.random.default_rng(key(seed) + [RELPOS])


def teleport_rng(seed, robot):
    return np.random.default_rng(key(seed) + [TELEPORT_BASE + int(robot)])


def obstacle_rng(seed):
    return np.random.default_rng(key(seed) + [OBSTACLES])


def displace_rng(seed):
    return np.random.default_rng(key(seed) + [DISPLACE])


FINAL_TESTS = {'alone': 1, 'team': 2}


def final_test_seed(seed, test):
    """Seed of a test of the final protocol's selected controller: 'alone' (one robot) or
    'team' (every robot running it); '' is the run seed itself (no test)."""
    if not test:
        return seed
    if test not in FINAL_TESTS:
        raise ValueError(f"final test must be one of {sorted(FINAL_TESTS)} or '', not {test!r}")
    return tuple(key(seed)) + (FINAL_TESTS[test],)


def start_offsets(seed, robots, spread):
    """Start time [s] of each robot in a loosely synchronised run (paper Sec. 6.1: within a second
    or two): U[0, spread) each; all 0 (no draw) when spread is 0."""
    if spread <= 0:
        return [0.0] * int(robots)
    g = np.random.default_rng(key(seed) + [START])
    return [float(x) for x in g.uniform(0.0, float(spread), int(robots))]


def power_rng(claim_id):
    """Resampling stream of the report's power estimate for one claim (not a run seed)."""
    return np.random.default_rng([POWER, zlib.crc32(str(claim_id).encode())])
