"""Throughput of the headless engine on one core (scripts/bench engine).

The campaign runs many learning runs of one condition together (engine.run_batch: one pymunk
space per run, everything else vectorised across runs), so the figure is the per-core throughput
of that: simulated seconds of 10-robot, 50-iteration learning runs (the paper's setup, learning
only) per wall second, with --batch runs at once. Also printed, measured in the same process:
the bare world (Arenas, same batch) before and after the batch, and one run alone. The LAST
line is exactly ``engine_realtime_factor: <value> x``.
"""
import argparse
import time

import numpy as np

from dpso_common.config import ROBOTS
from .engine import RunConfig, run_batch


def world_rate(arenas=32, n=10, seconds=3.0):
    """Control steps per second of one arena (world step + IR), `arenas` stepped together."""
    from arena_sim.world import Arenas, WorldConfig
    w = Arenas(WorldConfig(n_robots=n), [np.random.default_rng(i) for i in range(arenas)],
               compiled=True)
    cmds = np.random.default_rng(1).uniform(-0.25, 0.25, size=(64, arenas, n, 2)) + 0.1
    w.step(cmds[0])                 # warm: the kernels load on the first reading
    w.ir_readings()
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for k in range(64):
            w.step(cmds[k])
            w.ir_readings()
        steps += 64
    return steps * arenas / (time.perf_counter() - t0)


def timed(cfgs):
    t0, c0 = time.perf_counter(), time.process_time()
    rs = run_batch(cfgs)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return sum(r['sim_seconds'] for r in rs), wall, cpu


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--iterations', type=int, default=50)
    ap.add_argument('--eval-seconds', type=float, default=30.0)
    ap.add_argument('--batch', type=int, default=32, help='runs simulated together')
    ap.add_argument('--seed', type=int, default=0)
    a = ap.parse_args(argv)
    dt = 0.064
    wr = world_rate(a.batch)
    print(f'world_only_steps_per_second: {wr:.0f} arena-steps/s (10 robots, {a.batch} arenas '
          'together, same process)')
    print(f'world_only_realtime_factor: {wr * dt:.0f} x')
    cfg = dict(robots=ROBOTS.default, iterations=a.iterations, eval_seconds=a.eval_seconds, final=False)
    sim1, wall1, _ = timed([RunConfig(seed=a.seed, **cfg)])
    print(f'single_run_realtime_factor: {sim1 / wall1:.0f} x (one run alone)')
    sim, wall, cpu = timed([RunConfig(seed=a.seed + s, **cfg) for s in range(a.batch)])
    print(f'batch: {a.batch} runs x 10 robots, {a.iterations} iterations, '
          f'{a.eval_seconds:g} s evaluations, learning only: sim {sim:.0f} s, wall {wall:.1f} s, '
          f'cpu {cpu:.1f} s')
    print(f'engine_realtime_factor_cpu_time: {sim / cpu:.0f} x')
    # the machine's speed drifts over the minute the batch takes: the bare world again, and
    # the ratio to the mean of the two
    wr2 = world_rate(a.batch)
    print(f'world_only_realtime_factor_after: {wr2 * dt:.0f} x (the bare world after the batch)')
    print(f'engine_vs_world_only: {sim / wall / (0.5 * (wr + wr2) * dt):.2f}')
    print(f'engine_realtime_factor: {sim / wall:.0f} x')


if __name__ == '__main__':
    main()
