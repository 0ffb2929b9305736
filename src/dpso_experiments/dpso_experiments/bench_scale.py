"""Large swarms in one arena (scripts/bench scale): 10, 30 and 100 robots, one particle each,
lbest and Model B (r = 1.2 m), learning only, one core. Prints the cost per control step at each
size so its growth shows; the LAST line is exactly
``scale_100_robots_realtime_factor: <value> x`` (the slower of lbest and Model B).

Each run is repeated (--repeats) and the fastest counts, the median beside it: on a shared
virtual machine the same run's wall time varies by up to 2x from one minute to the next, and
interference only ever adds time.

The runs are short (--iterations) stand-ins for runs of the paper's length, which load the
compiled kernels (arena_sim.kernels.worth): they are loaded first, so the figures are those of
the code such a run steps through (the same numbers either way)."""
import argparse
import statistics
import time

from arena_sim import kernels

from .bench_engine import world_rate
from .engine import RunConfig, run_batch


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--iterations', type=int, default=2)
    ap.add_argument('--eval-seconds', type=float, default=30.0)
    ap.add_argument('--repeats', type=int, default=3, help='runs of each case; the fastest counts')
    a = ap.parse_args(argv)
    dt = 0.064
    worst = None
    print(f"kernels: {'compiled (numba)' if kernels.load() else 'numpy (no numba)'}")
    for n in (10, 30, 100):
        wr = max(world_rate(1, n, seconds=1.0) for _ in range(a.repeats))
        print(f'robots {n}: world only {1e6 / wr:.0f} us/step ({wr * dt:.0f} x)')
        for nb in ('lbest', 'model_b'):
            cfg = RunConfig(robots=n, particles=n, neighborhood=nb, radius=1.2,
                            iterations=a.iterations, eval_seconds=a.eval_seconds, final=False)
            walls = []
            for _ in range(a.repeats):
                t0 = time.perf_counter()
                r = run_batch([cfg])[0]
                walls.append(time.perf_counter() - t0)
            wall = min(walls)
            rtf = r['sim_seconds'] / wall
            steps = r['sim_seconds'] / dt
            print(f'robots {n} {nb}: {1e6 * wall / steps:.0f} us/step, {rtf:.0f} x real time '
                  f'(fastest of {a.repeats}; median {r["sim_seconds"] / statistics.median(walls):.0f} x)')
            if n == 100:
                worst = rtf if worst is None else min(worst, rtf)
    print(f'scale_100_robots_realtime_factor: {worst:.1f} x')


if __name__ == '__main__':
    main()
