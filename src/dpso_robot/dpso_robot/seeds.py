"""The one place where random streams are derived from a run's seed.

The ROS nodes and the headless runner both use these, so that one seed gives the same run
on either path. Each stream is an independent numpy Generator (SeedSequence entropy lists).
"""
import numpy as np


def learner_rng(seed, robot_id):
    return np.random.default_rng([int(seed), int(robot_id), 0])


def shuffle_rng(seed, robot_id):
    return np.random.default_rng([int(seed), int(robot_id), 1])


def world_rng(seed):
    return np.random.default_rng([int(seed), 99])


def relpos_rng(seed):
    return np.random.default_rng([int(seed), 98])


def teleport_rng(seed, robot_id):
    return np.random.default_rng([int(seed), 100 + int(robot_id)])
