"""Checks on everything a robot node (or the monitor) reads. Each returns None when the input is acceptable,
else a short reason (the key it is counted under). Pure functions, no ROS.

The rule that bounds what a lying robot can do: a robot may only speak for the particles it
manages (the particle-to-robot assignment is fixed at start, Sec. 3.1), with a finite position
of the right length, a performance in [0, 1], an evaluation count that its iteration allows, and
an iteration within a window of the receiver's own. So a liar can at worst replace its own
particles' bests with a claimed performance <= 1; it cannot speak for other robots' particles,
and honest robots still re-evaluate and average their own personal bests every iteration.
"""
import math

import numpy as np

NUM_WEIGHTS = 24
NUM_SENSORS = 9
ITERATION_WINDOW = 5   # a best more than this many iterations away from ours is rejected


def check_particle_best(robot_id, particle_id, iteration, position, performance, evaluations,
                        owner_of, my_iteration, particles, robots=None):
    """owner_of: {particle id: robot id that manages it}; robots: team size (None: not checked,
    an out-of-team sender is then 'not_owner')."""
    if robots is not None and not 0 <= robot_id < robots:
        return 'unknown_robot'
    if not 0 <= particle_id < particles:
        return 'unknown_particle'
    if owner_of.get(particle_id) != robot_id:
        return 'not_owner'
    if len(position) != NUM_WEIGHTS:
        return 'bad_length'
    if not np.all(np.isfinite(np.asarray(position, dtype=float))):
        return 'non_finite_position'
    if not math.isfinite(performance):
        return 'non_finite_performance'
    if not 0.0 <= performance <= 1.0:
        return 'performance_out_of_range'
    # a best formed at iteration k averages at most k + 1 evaluations (one per iteration)
    if evaluations < 1 or evaluations > iteration + 1:
        return 'bad_evaluation_count'
    if abs(int(iteration) - int(my_iteration)) > ITERATION_WINDOW:
        return 'iteration_out_of_window'
    return None


def check_ir(proximity):
    if len(proximity) != NUM_SENSORS:
        return 'ir_bad_length'
    if all(0.0 <= x <= 1.0 for x in proximity):     # the every-step case, without numpy
        return None
    a = np.asarray(proximity, dtype=float)
    if not np.all(np.isfinite(a)):
        return 'ir_non_finite'
    if np.any(a < 0.0) or np.any(a > 1.0):
        return 'ir_out_of_range'
    return None


def check_relative_positions(ids, ranges, bearings, robots):
    if not (len(ids) == len(ranges) == len(bearings)):
        return 'relpos_length_mismatch'
    for i, r, b in zip(ids, ranges, bearings):
        if not 0 <= i < robots:
            return 'relpos_unknown_robot'
        if not (math.isfinite(r) and math.isfinite(b)):
            return 'relpos_non_finite'
        if r < 0.0:
            return 'relpos_negative_range'
    return None


NO_PARTICLE = 65535    # EvaluationRecord / LearningStatus particle_id of a fixed controller
KINDS = (0, 1, 2, 3)   # EvaluationRecord.kind: new, best, fixed, select
FIXED = 2              # EvaluationRecord.KIND_FIXED: the only kind outside learning
PHASES = range(7)      # LearningStatus.phase


def check_evaluation_record(robot_id, particle_id, iteration, kind, performance, weights,
                            owner_of, robots, learning=True, iterations=None):
    """learning: records of the learning phase, where a robot only evaluates particles it
    manages (new positions, bests, final selection); else a fixed controller (test phases)."""
    if not 0 <= robot_id < robots:
        return 'unknown_robot'
    if kind not in KINDS:
        return 'unknown_kind'
    if learning:
        if kind == FIXED:
            return 'fixed_while_learning'
        if particle_id not in owner_of:
            return 'unknown_particle'
        if owner_of[particle_id] != robot_id:
            return 'not_owner'
        if iterations is not None and iteration > iterations:
            return 'iteration_out_of_window'
    elif particle_id != NO_PARTICLE or kind != FIXED:
        return 'not_fixed'
    if not np.all(np.isfinite(np.asarray(weights, dtype=float))):
        return 'non_finite_position'
    if not math.isfinite(performance):
        return 'non_finite_performance'
    if not 0.0 <= performance <= 1.0:
        return 'performance_out_of_range'
    return None


def check_status(robot_id, phase, neighbours, values, robots, particles):
    """values: the status's float fields (elapsed, performances)."""
    if not 0 <= robot_id < robots:
        return 'unknown_robot'
    if len(neighbours) > particles:
        return 'oversized'
    if phase not in PHASES:
        return 'unknown_phase'
    if not all(math.isfinite(v) for v in values):
        return 'non_finite_status'
    return None
