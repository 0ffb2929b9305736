"""What the paper-sized campaign costs on this machine (scripts/bench campaign).

Times a representative slice over all cores: for every condition of `scripts/experiment all`,
one batch of seeds as the campaign simulates them together (campaign.batch_size, engine.run_batch)
with the full protocol's parts at reduced length: learning with `--iterations` iterations (the
selection's 5 repeats are evaluations like these), and the final tests alone and with ten robots
at `--test-repeats` repeats. Each part's CPU time per run is scaled to the paper's length (cost
grows with the number of evaluations: particles x (1 + 2 x 50 + 5) per robot, and 40 test
repeats), summed over 100 runs per simulated condition and 20 per real-robot-style one, and
divided by the cores. Also printed: what each experiment would take alone, and the experiments of
the paper's own figures together (all but those beyond the paper, campaign.BEYOND_PAPER).
The LAST line is exactly ``paper_campaign_wall_hours: <value> h``.
"""
import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

from arena_sim import kernels
from dpso_common import seeds

from .bench_engine import world_rate
from .campaign import BEYOND_PAPER, EXPERIMENTS, ORDER, batch_size, is_real, run_config
from .engine import evaluate_fixed_batch, run_batch

PAPER = dict(iterations=50, eval_seconds=30.0, shuffle_seconds=3.0, select_repeats=5,
             final_test_repeats=40)


def _slice(args):
    condition, n, iterations, test_repeats = args
    opts = dict(PAPER, iterations=iterations)
    cfgs = [replace(run_config(condition, 1000 + s, opts), final=False) for s in range(n)]
    c0 = time.process_time()
    run_batch(cfgs)             # learning only: its evaluations cost as the selection's do
    learn = (time.process_time() - c0) / n
    # the final tests, alone and with ten robots, of a plausible avoider (forward bias, the
    # front sensors push the wheels apart): a learned controller's cost, not its score
    c = cfgs[0]
    avoider = [0.0] * 24
    avoider[9] = avoider[19] = 2.0
    avoider[2:6], avoider[12:16] = [3.0, 6.0, -6.0, -3.0], [-3.0, -6.0, 6.0, 3.0]
    w = [avoider] * n
    common = dict(shuffle=c.shuffle, eval_seconds=c.eval_seconds,
                  shuffle_seconds=c.shuffle_seconds)
    c0 = time.process_time()
    evaluate_fixed_batch(w, [seeds.final_test_seed(x.seed, 'alone') for x in cfgs], 1, test_repeats,
                         world_config=c.world_config(1), **common)
    evaluate_fixed_batch(w, [seeds.final_test_seed(x.seed, 'team') for x in cfgs], 10, test_repeats,
                         world_config=c.world_config(10), **common)
    final = (time.process_time() - c0) / n
    scale_learn = (1 + 2 * PAPER['iterations'] + 5) / (1 + 2 * iterations)
    return condition, learn * scale_learn + final * PAPER['final_test_repeats'] / test_repeats


def report(cost, n_of, runs, real_runs, jobs, wall):
    """The bench's lines from each condition's CPU seconds per paper-sized run (cost) and the
    batch it was timed in (n_of); the last is paper_campaign_wall_hours."""
    n = {c: real_runs if is_real(c) else runs for c in cost}

    def hours(cs):
        return sum(n[c] * cost[c] for c in cs) / 3600

    lines = [f'{c}: {cost[c]:.2f} cpu s per paper-sized run (batches of {n_of[c]}) x {n[c]} runs'
             for c in EXPERIMENTS['all']]
    lines.append(f'slice: {len(cost)} conditions in {wall:.0f} s wall on {jobs} process(es)')
    for k in ORDER:       # a condition of several experiments counts in each
        lines.append(f'experiment {k}: {hours(EXPERIMENTS[k]) / jobs:.2f} h wall alone '
                     f'({len(EXPERIMENTS[k])} conditions)')
    paper = {c for k in ORDER if k not in BEYOND_PAPER for c in EXPERIMENTS[k]}
    lines.append(f'paper_figures_wall_hours: {hours(paper) / jobs:.2f} h ({len(paper)} conditions:'
                 f' every experiment but {", ".join(BEYOND_PAPER)}, which go beyond the paper)')
    total = hours(EXPERIMENTS['all'])
    lines.append(f'paper_campaign_cpu_hours: {total:.2f} h')
    lines.append(f'paper_campaign_wall_hours: {total / jobs:.2f} h')
    return lines


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--iterations', type=int, default=4, help='learning iterations in the slice')
    ap.add_argument('--test-repeats', type=int, default=4, help='final test repeats in the slice')
    ap.add_argument('--runs', type=int, default=100, help='runs per simulated condition')
    ap.add_argument('--real-runs', type=int, default=20, help='runs per real-robot-style one')
    ap.add_argument('--jobs', type=int, default=os.cpu_count() or 1)
    a = ap.parse_args(argv)
    wr = world_rate(32, seconds=2.0)
    print(f'world_only_realtime_factor: {wr * 0.064:.0f} x per core (10 robots, 32 arenas)')
    conds = EXPERIMENTS['all']
    n_of = {c: min(batch_size(c), a.real_runs if is_real(c) else a.runs) for c in conds}
    tasks = [(c, n_of[c], a.iterations, a.test_repeats) for c in conds]
    tasks.sort(key=lambda t: -t[1] * (10 // run_config(t[0], 0, PAPER).robots))
    t0 = time.perf_counter()
    # the kernels load once per worker (kernels.worth): the slices run as the campaign's
    # batches do, not as short runs that would not pay for loading them
    with ProcessPoolExecutor(max_workers=a.jobs, initializer=kernels.load) as ex:
        cost = dict(ex.map(_slice, tasks))
    wall = time.perf_counter() - t0
    wr2 = world_rate(32, seconds=2.0)
    print(f'world_only_realtime_factor_after: {wr2 * 0.064:.0f} x per core (after the slice: the '
          "machine's speed drifts)")
    for line in report(cost, n_of, a.runs, a.real_runs, a.jobs, wall):
        print(line)


if __name__ == '__main__':
    main()
