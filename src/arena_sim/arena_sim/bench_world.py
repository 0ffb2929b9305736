"""Headless throughput benchmark of the arena: 10 robots, random wheel commands, IR sensing.

Prints result lines; the LAST line is exactly ``world_steps_per_second: <value> steps/s``, where one
step = ``World.step`` (all substeps) + ``World.ir_readings`` + ``World.wheel_speeds``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from dpso_common.config import ROBOTS

from .world import World, WorldConfig


def run(seconds: float = 5.0, seed: int = 0, n_robots: int = ROBOTS.default) -> dict:
    cfg = WorldConfig(n_robots=n_robots)
    rng = np.random.default_rng(seed)
    world = World(cfg, rng)
    cmd_rng = np.random.default_rng(seed + 1)
    block = 1000
    # Commands are drawn before timing: the figure measures the world, not the command source.
    cmds = cmd_rng.uniform(-cfg.max_wheel_speed, cfg.max_wheel_speed, size=(block, n_robots, 2))
    for k in range(200):                          # warm-up
        world.step(cmds[k])
        world.ir_readings()
    steps = 0
    t0 = time.perf_counter()
    elapsed = 0.0
    while elapsed < seconds:
        for k in range(block):
            world.step(cmds[k])
            world.ir_readings()
            world.wheel_speeds()
        steps += block
        elapsed = time.perf_counter() - t0
    return {'steps': steps, 'wall_s': elapsed, 'sim_s': steps * cfg.control_dt,
            'substeps': cfg.substeps, 'n_robots': n_robots, 'rate': steps / elapsed}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=5.0)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--robots', type=int, default=ROBOTS.default)
    a = ap.parse_args(argv)
    r = run(a.seconds, a.seed, a.robots)
    print(f"robots: {r['n_robots']}")
    print(f"substeps_per_control_step: {r['substeps']}")
    print(f"control_steps: {r['steps']}")
    print(f"wall_time: {r['wall_s']:.3f} s")
    print(f"sim_time: {r['sim_s']:.1f} s")
    print(f"realtime_factor: {r['sim_s'] / r['wall_s']:.1f}")
    print(f"world_steps_per_second: {r['rate']:.0f} steps/s")


if __name__ == '__main__':
    main()
