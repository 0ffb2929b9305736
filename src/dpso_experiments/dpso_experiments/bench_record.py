"""What recording costs: the same distributed run with and without --record, back to back,
`--pairs` times (plain first in each pair). Per run: the learning phase's real-time factor
(summary.json learning_realtime_factor: sim s per wall s from the first simulated step to the
last), the whole run's (sim s / wall s, start-up and outputs included), CPU time of every
process of the run, the recorder's own CPU time and the bag's size. Prints, last, the median
over pairs of the learning real-time factor lost to recording as `record_rtf_cost: <value> %`
(before it: the CPU added, the bag size per simulated minute).

    python -m dpso_experiments.bench_record [--pairs 3] [--robots 10] [--iterations 3]

On a shared machine the real-time factor moves with the others' load: read the CPU figures too.
"""
import argparse
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile

import numpy as np


def one_run(out, args, record):
    shutil.rmtree(out, ignore_errors=True)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    cmd = [sys.executable, '-m', 'dpso_experiments.run', '--robots', str(args.robots),
           '--particles', str(args.robots), '--iterations', str(args.iterations),
           '--skip-final', '--seed', '1', '--out', out] + (['--record'] if record else [])
    subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    with open(os.path.join(out, 'summary.json')) as f:
        s = json.load(f)
    row = dict(rtf=s['learning_realtime_factor'], whole=s['sim_seconds'] / s['wall_seconds'],
               sim=s['sim_seconds'],
               cpu=after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime,
               load=os.getloadavg()[0])
    if record:
        with open(os.path.join(out, 'logs', 'recorder.log')) as f:
            m = re.search(r'([\d.]+) s of CPU time', f.read())
        row['recorder_cpu'] = float(m.group(1)) if m else float('nan')
        row['bag_mb'] = os.path.getsize(os.path.join(out, 'bag', 'bag_0.mcap')) / 1e6
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--pairs', type=int, default=3)
    ap.add_argument('--robots', type=int, default=10)
    ap.add_argument('--iterations', type=int, default=3)
    a = ap.parse_args(argv)
    tmp = tempfile.mkdtemp(prefix='bench_record_')
    cost, cpu_added, mb_min = [], [], []
    try:
        for i in range(a.pairs):
            plain = one_run(os.path.join(tmp, 'run'), a, False)
            rec = one_run(os.path.join(tmp, 'run'), a, True)
            cost.append(100 * (1 - rec['rtf'] / plain['rtf']))
            cpu_added.append(100 * (rec['cpu'] / plain['cpu'] - 1))
            mb_min.append(rec['bag_mb'] / (rec['sim'] / 60))
            print(f"pair {i}: real-time factor {plain['rtf']:.2f} -> {rec['rtf']:.2f} "
                  f"(cost {cost[-1]:.1f} %; whole run {plain['whole']:.2f} -> "
                  f"{rec['whole']:.2f}), CPU {plain['cpu']:.1f} -> {rec['cpu']:.1f} s "
                  f"(recorder {rec['recorder_cpu']:.1f} s), bag {rec['bag_mb']:.1f} MB, "
                  f"load {plain['load']:.1f} / {rec['load']:.1f}", flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f'record_cpu_added: {np.median(cpu_added):.1f} %')
    print(f'bag_size: {np.median(mb_min):.2f} MB per simulated minute')
    print(f'record_rtf_cost: {np.median(cost):.1f} %')


if __name__ == '__main__':
    main()
