"""A distributed run on separate hosts (network namespaces, multihost.py) over a clean network
and over a lossy one, back to back, with the same configuration: the figures of
tests/test_multihost.py at a size of one's choosing. Prints the link rates set, per link the
bytes and packets sent and dropped (tc -s qdisc), the cut (when, how long), the iterations
completed and the learned performance beside the clean run's; last, the faulty run's best
performance minus the clean run's as `multihost_best_delta: <value>`.

    python -m dpso_experiments.bench_multihost [--robots 4] [--iterations 10]
        [--eval-seconds 30] [--robot-rate 256000] [--congested-rate 112000]
        [--cut-seconds 8] [--mode realtime|lockstep] [--out DIR]

Needs root (network namespaces); takes about (2 x iterations + 1) x (eval + 3 s) twice.
"""
import argparse
import json
import os
import random
import sys
import tempfile

from . import multihost, netns


def _scenarios(a):
    clean = multihost.Scenario(
        robots=a.robots, iterations=a.iterations, eval_seconds=a.eval_seconds,
        neighborhood=a.neighborhood, seed=a.seed, mode=a.mode,
        timeout=60 + 4 * (2 * a.iterations + 1) * (a.eval_seconds + 3.0))
    return clean, multihost.lossy(clean, a.robot_rate, a.congested_rate,
                                  cut_seconds=a.cut_seconds)


def _print_links(r):
    scn = r['scenario']
    print(f"{'link':16} {'rate [kbit/s]':>14} {'learning':>9} {'dir':>4} {'sent [B]':>10} "
          f"{'packets':>8} {'dropped':>8} {'overlimits':>10}")
    for host, st in r['links'].items():
        for d in ('up', 'down'):
            q = st[d]
            rate = scn['rates'].get(host)
            lr = scn['learning_rates'].get(host)
            print(f"{host:16} {rate / 1000 if rate else '-':>14} {lr / 1000 if lr else '-':>9} "
                  f"{d:>4} {q['link_bytes']:>10} {q['link_packets']:>8} {q['drops']:>8} "
                  f"{q['overlimits']:>10}")


def _line(label, r):
    s = r['summary'] or {}
    h = (s.get('history') or [{}])[-1]
    print(f"{label}: status {s.get('status')}, iterations {s.get('iterations_completed')}, "
          f"evaluations {s.get('evaluations')}, best {h.get('best', float('nan')):.3f}, "
          f"mean {h.get('mean', float('nan')):.3f}, sim {s.get('sim_seconds', 0):.1f} s in "
          f"{r['wall_seconds']:.1f} s wall, evaluations restarted for missing readings "
          f"{sum(r['gap_restarts'].values())} {r['gap_restarts']}")
    return h.get('best', float('nan'))


def main(argv=None):
    ap = argparse.ArgumentParser(prog='scripts/bench multihost', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--robots', type=int, default=4)
    ap.add_argument('--iterations', type=int, default=10)
    ap.add_argument('--eval-seconds', type=float, default=30.0)
    ap.add_argument('--neighborhood', default='model_a',
                    choices=('lbest', 'model_a', 'model_b'))
    ap.add_argument('--seed', type=int, default=5)
    ap.add_argument('--robot-rate', type=int, default=256_000,
                    help='a robot link [bit/s] (the others scaled from it)')
    ap.add_argument('--congested-rate', type=int, default=112_000,
                    help='a robot link [bit/s] from the first evaluation on')
    ap.add_argument('--cut-seconds', type=float, default=8.0)
    ap.add_argument('--mode', default='realtime', choices=('realtime', 'lockstep'))
    ap.add_argument('--out', default=None, help='keep the runs here (default: a temp dir)')
    a = ap.parse_args(argv)
    why = netns.unavailable()
    if why:
        print(f'scripts/bench multihost: network namespaces cannot be made: {why}',
              file=sys.stderr)
        return 2
    netns.remove_stale()
    out = a.out or tempfile.mkdtemp(prefix='bench_multihost_')
    env = dict(os.environ, ROS_DOMAIN_ID=str(random.SystemRandom().randint(1, 100)))
    results = {}
    for label, scn in zip(('clean', 'faulty'), _scenarios(a)):
        results[label] = multihost.run(scn, os.path.join(out, label), env,
                                       f'{os.getpid()}{label[0]}')
    with open(os.path.join(out, 'multihost.json'), 'w') as f:
        json.dump(results, f, indent=1)
    f = results['faulty']
    print(f'runs in {out}; {a.mode}, {a.robots} robots, {a.iterations} iterations, '
          f'{a.eval_seconds:g} s evaluations, {a.neighborhood}')
    _print_links(f)
    if f['congestion']:
        print(f"congestion (learning rates) from {f['congestion']['at']:.1f} s")
    c = f['cut']
    if c:
        print(f"cut: robot_{f['scenario']['cut_robot']}'s link down from {c['start']:.1f} s to "
              f"{c['end']:.1f} s ({c['end'] - c['start']:.1f} s), in its evaluation "
              f"{c['evaluations_done'] + 1}")
    clean_best = _line('clean', results['clean'])
    faulty_best = _line('faulty', f)
    print(f'multihost_best_delta: {faulty_best - clean_best:+.3f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
