"""Throughput of the headless runner (engine.run_learning), on one core.

Prints result lines; the LAST line is exactly ``engine_realtime_factor: <value> x``: simulated
seconds per wall second of one 10-robot learning run (default: 50 iterations, 30 s evaluations,
the paper's setup, learning only). Also reported: a 1-robot run managing all 10 particles, and
the bare world's steps/s measured in the same process (the floor the engine cannot beat), so a
figure taken on a loaded machine can be read relative to it.
"""
import argparse
import time

import numpy as np

from .engine import RunConfig, run_learning


def world_rate(seconds=2.0, n=10):
    from arena_sim.world import World, WorldConfig
    cfg = WorldConfig(n_robots=n)
    w = World(cfg, np.random.default_rng(0))
    cmds = np.random.default_rng(1).uniform(-0.25, 0.25, size=(500, n, 2))
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for k in range(500):
            w.step(cmds[k])
            w.ir_readings()
            w.wheel_speeds()
        steps += 500
    return steps / (time.perf_counter() - t0)


def timed(cfg):
    t0, c0 = time.perf_counter(), time.process_time()
    r = run_learning(cfg)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return r['sim_seconds'], wall, cpu


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--iterations', type=int, default=50, help='10-robot run')
    ap.add_argument('--iterations-single', type=int, default=10, help='1-robot run (0: skip)')
    ap.add_argument('--eval-seconds', type=float, default=30.0)
    ap.add_argument('--seed', type=int, default=0)
    a = ap.parse_args(argv)
    dt = 0.064
    c0 = time.process_time()
    t0 = time.perf_counter()
    wr = world_rate()
    share = (time.process_time() - c0) / (time.perf_counter() - t0)
    print(f'cpu_share_during_world_bench: {share:.2f} (1.00 = an idle core)')
    print(f'world_only_steps_per_second: {wr:.0f} steps/s (10 robots, same process)')
    print(f'world_only_realtime_factor: {wr * dt:.0f} x')
    if a.iterations_single > 0:
        cfg1 = RunConfig(robots=1, iterations=a.iterations_single, eval_seconds=a.eval_seconds,
                         final=False, seed=a.seed)
        sim1, wall1, cpu1 = timed(cfg1)
        print(f'single_robot_run: 1 robot, 10 particles, {cfg1.iterations} iterations, '
              f'{cfg1.eval_seconds:g} s evaluations: sim {sim1:.0f} s, wall {wall1:.2f} s, '
              f'cpu {cpu1:.2f} s')
        print(f'single_robot_realtime_factor_cpu_time: {sim1 / cpu1:.0f} x')
        print(f'single_robot_realtime_factor: {sim1 / wall1:.0f} x')
    cfg = RunConfig(robots=10, iterations=a.iterations, eval_seconds=a.eval_seconds,
                    final=False, seed=a.seed)
    sim, wall, cpu = timed(cfg)
    print(f'team_run: 10 robots, {cfg.iterations} iterations, {cfg.eval_seconds:g} s evaluations, '
          f'learning only: sim {sim:.0f} s, wall {wall:.2f} s, cpu {cpu:.2f} s, '
          f'{sim / dt / wall:.0f} steps/s')
    print(f'engine_realtime_factor_cpu_time: {sim / cpu:.1f} x (what an idle core would give)')
    print(f'engine_vs_world_only: {sim / dt / wall / wr:.2f}')
    print(f'engine_realtime_factor: {sim / wall:.1f} x')


if __name__ == '__main__':
    main()
