"""The distributed run's speed: a lockstep learning run through scripts/run's own code path
(`python -m dpso_experiments.run ... --skip-final`), learning phase only, beside the echo bench
(arena_sim.bench_ros: the same simulator answered by trivial robots) measured in the same
invocation, so the ratio to the transport's ceiling shows. Prints the CPU each process spent per
control step in the learning phase (where the time goes), the wall time of its steps (the
simulator's pose file: the median, and what the steps slower than 3 x that hold), the start-up
time, and last
`run_realtime_factor: X x` (summary.json's learning_realtime_factor).

    python -m dpso_experiments.bench_run [--robots 10] [--iterations 10] [--eval-seconds 30]
                                         [--profile DIR] [--no-pin-robots]

The run's length is scripts/run's by default (10 iterations of 30 s evaluations: a learning
phase of about 695 sim s, 10,860 steps, 20 to 30 s of wall time here), so the figure is the
one users' runs get. A shorter run (--iterations 3 --eval-seconds 10: 94 sim s, 1,470 steps,
about 3 s) is quicker but reads lower: its segment ends come 2.5 times as often per step, and
it is too short to pay for the simulator's compiled kernels (kernels.worth), so it senses with
numpy throughout.

--profile DIR runs every node under cProfile (DPSO_PROFILE, dpso_common.spin), prints the top
of the simulator's and robot_0's profiles and leaves all of them in DIR; profiling slows the
run, so its figure is not the run's speed.
"""
import argparse
import json
import os
import pstats
import shutil
import subprocess
import sys
import tempfile
import time

from arena_sim import bench_ros

from .pose_log import PoseLog, stalls
from .spec import SPEC

CONTROL_DT = 0.064


def _sample(pids_path, monitor_pid):
    """{name: {pid: CPU seconds}} of scripts/run ('monitor') and every child in pids.json."""
    try:
        with open(pids_path) as f:
            pids = json.load(f)
    except (OSError, ValueError):
        pids = {}
    pids['monitor'] = monitor_pid
    return {name: {pid: bench_ros.cpu_seconds(pid)} for name, pid in pids.items()}


def learning_run(args, out):
    """(summary.json, {process: CPU s per control step of the learning phase}, the wall s of
    each of its steps or None)."""
    cmd = [sys.executable, '-m', 'dpso_experiments.run', '--robots', str(args.robots),
           '--particles', str(args.robots), '--iterations', str(args.iterations),
           '--eval-seconds', str(args.eval_seconds), '--neighborhood', args.neighborhood,
           '--skip-final', '--seed', str(args.seed), '--out', out]
    if not args.pin_robots:
        cmd.append('--no-pin-robots')
    t0 = time.monotonic()
    samples = []                                # (monotonic s, _sample())
    env = dict(os.environ)
    if args.profile:
        env['DPSO_PROFILE'] = os.path.abspath(args.profile)
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    pids_path = os.path.join(out, 'pids.json')
    while proc.poll() is None:
        samples.append((time.monotonic(), _sample(pids_path, proc.pid)))
        time.sleep(0.1)
    if proc.returncode != 0:
        raise SystemExit(f'scripts/run failed with exit code {proc.returncode}')
    with open(os.path.join(out, 'summary.json')) as f:
        s = json.load(f)
    start = t0 + s['startup_seconds']           # the first simulated step (to ~0.1 s)
    end = start + s['sim_seconds'] / s['learning_realtime_factor']    # the last one
    base, last = {}, {}
    for t, snap in samples:
        if t > end:
            break                               # pictures and files: not the lockstep's
        for name, by_pid in snap.items():
            for pid, c in by_pid.items():
                if c <= 0:
                    continue                    # gone
                if t >= start:
                    base.setdefault((name, pid), c)
                last[(name, pid)] = c
    steps = max(1, round(s['sim_seconds'] / CONTROL_DT))
    cpu = {}
    for key, c in last.items():
        if key in base:
            cpu[key[0]] = cpu.get(key[0], 0.0) + (c - base[key]) / steps
    return s, cpu, PoseLog(os.path.join(out, 'poses')).step_walls('learn')


def print_top(path, summary, top=12):
    """The functions of one node's profile that take the most own time, per control step."""
    if not os.path.exists(path):
        return print(f'{path}: no profile (the node did not stop cleanly)')
    steps = max(1, round(summary['sim_seconds'] / CONTROL_DT))
    st = pstats.Stats(path)
    rows = sorted(st.stats.items(), key=lambda kv: -kv[1][2])[:top]
    print(f'{os.path.basename(path)}: {st.total_tt / steps * 1e3:.2f} ms of CPU per step in '
          'all (start-up and the final files included); own CPU time per step:')
    for (file, line, func), (_cc, calls, tt, _ct, _callers) in rows:
        where = f'{os.path.basename(file)}:{line}' if line else file
        print(f'  {tt / steps * 1e6:8.1f} us  {calls / steps:6.2f} calls  {func} ({where})')


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--robots', type=int, default=10)
    ap.add_argument('--iterations', type=int, default=SPEC['iterations'].default,
                    help="PSO iterations (default: scripts/run's)")
    ap.add_argument('--eval-seconds', type=float, default=SPEC['eval_seconds'].default,
                    help="length of one evaluation [s] (default: scripts/run's)")
    ap.add_argument('--neighborhood', default='lbest', choices=['lbest', 'model_a', 'model_b'])
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--echo-seconds', type=float, default=10.0,
                    help='wall s of the echo bench run first')
    ap.add_argument('--profile', metavar='DIR',
                    help='profile every node (cProfile) into DIR and print the top of two')
    ap.add_argument('--pin-robots', action=argparse.BooleanOptionalAction, default=True,
                    help="robot r on CPU r mod N, in both runs (scripts/run's pin_robots)")
    a = ap.parse_args(argv)
    echo = bench_ros.run(a.echo_seconds, a.robots, pin_robots=a.pin_robots)
    tmp = tempfile.mkdtemp(prefix='bench_run_')
    try:
        s, cpu, walls = learning_run(a, os.path.join(tmp, 'run'))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    robots = [v for k, v in cpu.items() if k.startswith('robot_')]
    print(f"run: {a.robots} robots, {a.neighborhood}, {a.iterations} iterations of "
          f"{a.eval_seconds:g} s evaluations, {s['sim_seconds']:.0f} sim s in "
          f"{s['wall_seconds']:.1f} wall s (load average {os.getloadavg()[0]:.1f})")
    print('cpu_per_step: ' + ', '.join(
        f'{k} {1e3 * v:.2f} ms' for k, v in sorted(cpu.items()) if not k.startswith('robot_'))
        + (f', each robot {1e3 * sum(robots) / len(robots):.2f} ms' if robots else '')
        + f', total {1e3 * sum(cpu.values()):.2f} ms')
    if walls is not None:
        med, n, share = stalls(walls)
        print(f'steps: median {1e3 * med:.2f} ms of wall time; {n} steps over 3 x that (segment '
              f'ends, statuses): their time beyond the median is {100 * share:.0f} % of the '
              'learning phase')
    print(f"echo: cpu_per_step simulator {1e3 * echo['sim_cpu_per_step']:.2f} ms, each echo "
          f"robot {1e3 * echo['robot_cpu_per_step']:.2f} ms")
    if a.profile:
        for name in ('arena_sim', 'robot_0.dpso_robot'):
            print_top(os.path.join(a.profile, name + '.prof'), s)
        print(f'profiles of every node in {a.profile} (cProfile slows the run: the figures '
              'below are not its speed)')
    print(f"startup_seconds: {s['startup_seconds']:.2f} s")
    print(f"echo_realtime_factor: {echo['rtf']:.1f} x")
    print(f"run_realtime_factor: {s['learning_realtime_factor']:.1f} x")


if __name__ == '__main__':
    main()
