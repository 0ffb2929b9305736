"""Experiment campaigns of the paper (Figs. 4-8, 10, 11, Table 2) on the headless engine.

    scripts/experiment NAME [--runs N] [--real-runs M] [--out DIR] [--jobs J] [--iterations K]
                            [--cluster ADDRESS] [--report-only]

NAME: team-size | neighborhoods | comm-range | swarm-mean | diversity | neighbours | real-robot |
shuffle | swarm-size | all.
Each learning run is one task (ProcessPoolExecutor over --jobs processes) whose result goes to its
own file OUT/runs/<condition>/<seed>.json, written atomically; a run whose file exists with the
same configuration is not redone, so an interrupted campaign resumes where it stopped, and
experiments sharing a condition (comm-range / swarm-mean / diversity / neighbours all use the
Model B runs; team-size's 10-robot case is neighborhoods' lbest) share its files. Run seeds are
0..N-1 in every condition (common random numbers across conditions); the real-robot-style
conditions (real_*) have --real-runs runs (default: --runs). --cluster ADDRESS runs the same
tasks on the workers of an existing Dask scheduler instead (cluster.py); they write the run files,
so OUT must be on a filesystem every worker sees.

Outputs in OUT: <experiment>.csv data (per run) and summaries, fig*.png drawn like the paper's
(bars of means with standard-error bars across runs; curves over iterations), report.md with our
numbers beside the paper's claims (U-test p-value, power, verdict per claim: claims.py), and what
the report is made from in committable form: archive/<condition>.jsonl.gz and manifest.json
(archive.py). --report-only runs nothing, takes the options of manifest.json unless given, and
reads archive/ when runs/ is absent: the same report, byte for byte.
It also draws behaviour_<condition>.png: the paths of each condition's median learned
controller (behaviour.py).

"Final best performance" of a run (Figs. 5, 6, 10, 11) is the paper's end protocol: the selected
best controller's mean over 40 x 30 s tests with ten robots all running it (the alone test, one
robot, is also recorded and is what Fig. 4 shows beside it).
"""
import argparse
import os
import shlex
import sys
import time

from .analyses import ANALYSES, headline
from .archive import code_version, load_manifest, save_manifest, write_archive, FORMAT, ARCHIVE
from .behaviour import report_section as behaviour_section
from .campaign import EXPERIMENTS, ORDER, ensure_runs, is_real, n_runs  # noqa: F401
from .claims import METHOD, claims_table, evaluate_claims

DEFAULTS = {'runs': 10, 'real_runs': None, 'iterations': 50, 'eval_seconds': 30.0,
            'shuffle_seconds': 3.0, 'select_repeats': 5, 'final_test_repeats': 40}
# options that make runs different: another value starts another campaign (and manifest)
RUN_OPTIONS = ('iterations', 'eval_seconds', 'shuffle_seconds', 'select_repeats',
               'final_test_repeats')


def _utc(t):
    return time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime(t))


def _count(ns):
    lo, hi = min(ns, default=0), max(ns, default=0)
    return f'{hi}' if lo == hi else f'{lo} to {hi}'


def campaign_line(manifest, name):
    inv = (manifest or {}).get('invocations', [])
    if not inv:
        return ('Campaign: not recorded (manifest.json lists no invocation that ran these '
                'runs); wall time unknown.')
    last = inv[-1]
    code = (last['code_commit'] or 'unknown')[:12] + (' with uncommitted changes'
                                                      if last.get('code_dirty') else '')
    wall = sum(i['wall_seconds'] for i in inv)
    resumed = (f'{len(inv)} invocations: the campaign was resumed; each command is in '
               'manifest.json' if len(inv) > 1 else 'one invocation')
    return (f'Campaign: `{last["command"]}` at code {code}, finished {last["finished_utc"]}; '
            f'**{wall:.0f} s wall** in all ({resumed}). `scripts/experiment {name} --report-only '
            '--out <this directory>` rewrites the report from archive/ and manifest.json.')


def write_report(name, runs, opts, out, manifest):
    names = ORDER if name == 'all' else [name]
    n = {c: len(v) for c, v in runs.items()}
    sim = [k for c, k in n.items() if not is_real(c)]
    real = [k for c, k in n.items() if is_real(c)]
    paper_size = opts['iterations'] == 50 and opts['eval_seconds'] == 30.0
    counts = ', '.join(x for x in (sim and f'{_count(sim)} runs per simulated condition',
                                   real and f'{_count(real)} per real-robot-style condition') if x)
    head = [f'# DPSO reproduction: {name}', '', campaign_line(manifest, name), '',
            f'- **{counts}** (paper: 100 in simulation, 5 on real robots), '
            f'**{opts["iterations"]} PSO iterations** (paper: 50), '
            f'{opts["eval_seconds"]:g} s evaluations (paper: 30 s), '
            f'{opts["shuffle_seconds"]:g} s shuffles (paper: 3 s).',
            f'- Final protocol: every personal best {opts["select_repeats"]} x '
            f'{opts["eval_seconds"]:g} s, best mean selected, then {opts["final_test_repeats"]} x '
            f'{opts["eval_seconds"]:g} s alone and with ten robots (paper: 5 and 40).',
            '- Error bars and ± are standard errors across runs; p-values are two-sided '
            'Mann-Whitney U tests across runs (scipy.stats.mannwhitneyu); each claim also has '
            "the test's power for the paper's effect and a verdict.",
            '- "Final best (ten robots)" = the selected controller tested on ten robots all '
            'running it; "single robot" = tested alone.']
    short = {c: n_runs(c, opts) for c in runs if n[c] < n_runs(c, opts)}
    if short:
        head.append(f'- **Campaign still in progress** when this report was written: '
                    f'{len(short)} condition(s) short of their {_count(list(short.values()))} '
                    'runs.')
    if not paper_size:
        head.append('- **Smaller than the paper\'s setup**: numbers are indicative only.')
    if min(n.values(), default=0) < 20:
        head.append(f'- With {_count(list(n.values()))} runs per condition, differences of a few '
                    'percent are within noise: read the power and verdicts before the bar heights.')
    head += ['', 'Runs per condition: ' + ', '.join(f'{c}: {k}' for c, k in sorted(n.items())),
             '']
    results = evaluate_claims(runs, names)
    body = headline(results) if name == 'all' else []
    for k in names:
        body += ANALYSES[k](runs, out)
        if any(c['section'] == k for c in results):     # beyond-the-paper sections have none
            body += ['Claims (tested as in "How the claims are tested"):', '']
            body += claims_table(results, k)
    if name != 'all':
        body += METHOD
    body += behaviour_section(runs, out)      # a picture of each condition's learned controller
    with open(os.path.join(out, 'report.md'), 'w') as f:
        f.write('\n'.join(head + body) + '\n')


def same_campaign(manifest, opts):
    return manifest is not None and all(manifest.get('options', {}).get(k) == opts[k]
                                        for k in RUN_OPTIONS)


def record_campaign(out, name, opts, command, t0, done, runs, code=(None, None),
                    interrupted=False):
    """Update OUT/manifest.json (and, with runs read from runs/, the archive): an invocation
    that ran runs is added to the campaign; changed run options start a new campaign.
    code: (commit, dirty) of the code when the invocation started."""
    m = load_manifest(out)
    if not same_campaign(m, opts):
        m = {'options': dict(opts), 'invocations': [], 'archive': {'conditions': {}}}
    if done:
        commit, dirty = code
        t1 = time.time()
        m['options'] = dict(opts)
        m['invocations'].append({
            'command': command, 'experiment': name, 'code_commit': commit, 'code_dirty': dirty,
            'started_utc': _utc(t0), 'finished_utc': _utc(t1), 'wall_seconds': round(t1 - t0, 1),
            'runs_done': len(done), 'interrupted': interrupted})
    m['wall_seconds'] = round(sum(i['wall_seconds'] for i in m['invocations']), 1)
    if runs is not None:
        listing = dict(m.get('archive', {}).get('conditions', {}))
        listing.update(write_archive(out, runs))
        m['archive'] = {'format': FORMAT, 'dir': ARCHIVE, 'conditions': listing}
    save_manifest(out, m)
    return m


# ----------------------------------------------------------------------------- CLI
def _options(a, manifest):
    base = manifest.get('options', {}) if (a.report_only and manifest) else {}
    opts = {k: getattr(a, k) if getattr(a, k) is not None else base.get(k, d)
            for k, d in DEFAULTS.items()}
    if opts['real_runs'] is None:
        opts['real_runs'] = opts['runs']
    return opts


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    ap = argparse.ArgumentParser(prog='scripts/experiment', description=__doc__.splitlines()[0])
    ap.add_argument('name', choices=ORDER + ['all'])
    ap.add_argument('--runs', type=int, default=None, help='runs per condition (default 10)')
    ap.add_argument('--real-runs', type=int, default=None,
                    help='runs per real-robot-style condition real_* (default: --runs)')
    ap.add_argument('--out', default=None, help='default results/<NAME>')
    ap.add_argument('--jobs', type=int, default=os.cpu_count() or 1)
    ap.add_argument('--iterations', type=int, default=None, help='PSO iterations (default 50)')
    ap.add_argument('--cluster', metavar='ADDRESS', default=None,
                    help='run on the workers of this Dask scheduler (e.g. tcp://host:8786; '
                         'start them with scripts/dask-worker ADDRESS) instead of --jobs local '
                         'processes; OUT must be on a filesystem every worker sees')
    ap.add_argument('--report-only', action='store_true',
                    help='run nothing: write the report from the finished runs (runs/, or '
                         'archive/ when runs/ is absent), with the options of manifest.json '
                         'unless given')
    # small-size options for tests (hidden)
    ap.add_argument('--eval-seconds', type=float, default=None, help=argparse.SUPPRESS)
    ap.add_argument('--shuffle-seconds', type=float, default=None, help=argparse.SUPPRESS)
    ap.add_argument('--select-repeats', type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument('--final-test-repeats', type=int, default=None, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    for k in ('runs', 'real_runs', 'iterations', 'select_repeats', 'final_test_repeats'):
        if getattr(a, k) is not None and getattr(a, k) < 1:
            ap.error(f'--{k.replace("_", "-")} must be at least 1')
    out = a.out or os.path.join('results', a.name)
    os.makedirs(out, exist_ok=True)
    opts = _options(a, load_manifest(out))
    command = 'scripts/experiment ' + shlex.join(argv)
    from_archive = a.report_only and not os.path.isdir(os.path.join(out, 'runs'))
    t0 = time.time()
    code = code_version() if not a.report_only else (None, None)
    done = []
    client = None
    if a.cluster and not a.report_only:
        from .cluster import ClusterError, connect
        try:
            client = connect(a.cluster, out)
        except ClusterError as e:
            print(f'scripts/experiment: error: {e}', file=sys.stderr)
            sys.exit(2)
    try:
        runs = ensure_runs(EXPERIMENTS[a.name], opts, out, a.jobs,
                           log=lambda s: print(s, file=sys.stderr), run=not a.report_only,
                           done=done, cluster=client)
    except KeyboardInterrupt:
        record_campaign(out, a.name, opts, command, t0, done, None, code, interrupted=True)
        print(f'interrupted: finished runs are kept in {out}/runs; the same command resumes',
              file=sys.stderr)
        sys.exit(130)
    finally:
        if client is not None:
            client.close()
    manifest = load_manifest(out)
    if not a.report_only:
        manifest = record_campaign(out, a.name, opts, command, t0, done, runs, code)
    elif not same_campaign(manifest, opts):
        manifest = None            # a report of other runs than the recorded campaign's
    elif not from_archive:         # keep the archive in step with runs/
        manifest = record_campaign(out, a.name, opts, command, t0, done, runs)
    write_report(a.name, runs, opts, out, manifest)
    print(os.path.join(out, 'report.md'))


if __name__ == '__main__':
    main()
