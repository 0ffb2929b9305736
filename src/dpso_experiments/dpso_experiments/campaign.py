"""Conditions of the paper's experiments and the campaign runner: one learning run per task
over all cores, each stored atomically as OUT/runs/<condition>/<seed>.json so an interrupted
campaign resumes without redoing finished runs (runs found only in OUT/archive/ are restored
from it, and a report with no OUT/runs/ reads the archive)."""
import json
import os
import signal
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict
from dpso_common.config import ROBOTS
from dpso_common.files import write_json_atomic

from .archive import load_manifest, read_archive
from .engine import RunConfig, run_batch


RANGES = (0.3, 0.8, 1.0, 1.2, 3.3, 5.0)
CURVE_RANGES = (0.3, 1.2, 3.3)
REAL_RANGES = (0.3, 1.0, 3.3)
SWARM_SIZES = (10, 20, 50, 100)
SWARM_NEIGHBORHOODS = {'lbest': 'lbest', 'model_a': 'model_a', 'model_b': 'model_b_r1.2'}
PAPER_TABLE2 = {0.3: 0.3, 0.8: 1.8, 1.0: 2.3, 1.2: 3.1, 3.3: 8.9, 5.0: 9.0}


def _conditions():
    c = {}
    for t in (1, 2, 5, 10):
        c[f'sim_team{t}_lbest'] = dict(robots=t, neighborhood='lbest')
    c['sim_model_a'] = dict(neighborhood='model_a')
    for r in RANGES:
        c[f'sim_model_b_r{r}'] = dict(neighborhood='model_b', radius=r)
    # the real-robot stand-in (Sec. 6): 3 s random wheel speeds instead of repositioning, the
    # board's 10 % range noise and occlusion, the calibrated Khepera III IR response, a 5 mm
    # foam bumper ring, robots started within 2 s of each other
    real = dict(shuffle='random_walk', occlusion=True, relpos_range_noise=0.1,
                relpos_bearing_noise_deg=3.0, ir_model='khepera3', bumper_radius=0.065,
                sync_spread=2.0)
    # beyond the paper (Sec. 7): what the shuffle between evaluations is for. The same simulated
    # world and noise as sim_team10_lbest (random repositioning), learning with 3 s of random
    # wheel speeds, or with no shuffle at all (the robots stand still for the window); the
    # final tests of all three reposition between evaluations, so they measure alike
    c['sim_shuffle_random_walk'] = dict(shuffle='random_walk', test_shuffle='reposition')
    c['sim_shuffle_none'] = dict(shuffle='none', test_shuffle='reposition')
    # beyond the paper (Sec. 7): larger swarms, one particle per robot, all in the one arena;
    # the 10-particle case is the runs above (sim_team10_lbest, sim_model_a, sim_model_b_r1.2)
    for n in SWARM_SIZES[1:]:
        for nb, name in SWARM_NEIGHBORHOODS.items():
            c[f'sim_swarm{n}_{name}'] = dict(robots=n, particles=n, neighborhood=nb,
                                              **({'radius': 1.2} if nb == 'model_b' else {}))
    c.update(_continuous_conditions())
    c['real_lbest'] = dict(neighborhood='lbest', **real)
    c['real_model_a'] = dict(neighborhood='model_a', **real)
    for r in REAL_RANGES:
        c[f'real_model_b_r{r}'] = dict(neighborhood='model_b', radius=r, **real)
    return c


# ----------------------------------------------------------------------------- continuous
# beyond the paper (Sec. 7): never-ending learning in a changing arena (continuous.py). The
# learning swarm runs twice the campaign's iterations with no end protocol; the comparison is
# sim_team10_lbest's run (the same seed, identical numbers) whose selected controller then runs
# fixed through the same changes. The schedule scales with --iterations K: obstacles appear at
# 0.8 K and move at 1.4 K (K = 50: 100 iterations, 40 and 70).
CONTINUOUS = ('sim_continuous_learning', 'sim_continuous_fixed')
SPAN, APPEAR, MOVE = 2.0, 0.8, 1.4


def _continuous_conditions():
    return {'sim_continuous_learning': dict(continuous=True),
            'sim_continuous_fixed': dict()}


def continuous_schedule(iterations):
    """(span, obstacles_at, obstacles_move_at) of the continuous conditions at K iterations."""
    k = int(iterations)
    span = max(2, round(SPAN * k))
    at = min(max(1, round(APPEAR * k)), span - 1)
    return span, at, min(max(at + 1, round(MOVE * k)), span)


def _continuous_config(condition, kw, opts):
    span, at, move = continuous_schedule(opts['iterations'])
    kw.update(obstacles_at=at, obstacles_move_at=move)
    if condition == 'sim_continuous_learning':
        kw['iterations'] = span
    else:
        kw['fixed_through'] = span
    return kw


CONDITIONS = _conditions()


def swarm_condition(size, neighborhood):
    """The condition of the swarm-size experiment with `size` particles on as many robots."""
    if size == 10:
        return {'lbest': 'sim_team10_lbest', 'model_a': 'sim_model_a',
                'model_b': 'sim_model_b_r1.2'}[neighborhood]
    return f'sim_swarm{size}_{SWARM_NEIGHBORHOODS[neighborhood]}'


EXPERIMENTS = {
    'team-size': [f'sim_team{t}_lbest' for t in (1, 2, 5, 10)],
    'neighborhoods': ['sim_team10_lbest', 'sim_model_a', 'sim_model_b_r1.2'],
    'comm-range': [f'sim_model_b_r{r}' for r in RANGES],
    'swarm-mean': [f'sim_model_b_r{r}' for r in CURVE_RANGES],
    'diversity': [f'sim_model_b_r{r}' for r in CURVE_RANGES],
    'neighbours': [f'sim_model_b_r{r}' for r in RANGES],
    'real-robot': ['real_lbest', 'real_model_a'] + [f'real_model_b_r{r}' for r in REAL_RANGES],
    'shuffle': ['sim_team10_lbest', 'sim_shuffle_random_walk', 'sim_shuffle_none'],
    'swarm-size': [swarm_condition(n, nb) for nb in SWARM_NEIGHBORHOODS for n in SWARM_SIZES],
    'continuous': list(CONTINUOUS),
}
ORDER = ['team-size', 'neighborhoods', 'comm-range', 'swarm-mean', 'diversity', 'neighbours',
         'real-robot', 'shuffle', 'swarm-size',
         'continuous']
BEYOND_PAPER = ('shuffle', 'swarm-size', 'continuous')     # Sec. 7's questions, not its figures
EXPERIMENTS['all'] = sorted({c for k in ORDER for c in EXPERIMENTS[k]})

def is_real(condition):
    """Real-robot-style conditions (Figs. 10, 11): --real-runs runs each."""
    return condition.startswith('real_')


def n_runs(condition, opts):
    return opts['real_runs'] if is_real(condition) else opts['runs']


# ----------------------------------------------------------------------------- running
def run_config(condition, seed, opts):
    kw = dict(CONDITIONS[condition])
    kw.update(seed=int(seed), iterations=opts['iterations'], eval_seconds=opts['eval_seconds'],
              shuffle_seconds=opts['shuffle_seconds'],
              final_select_repeats=opts['select_repeats'],
              final_test_repeats=opts['final_test_repeats'])
    if condition in CONTINUOUS:
        kw = _continuous_config(condition, kw, opts)
    return RunConfig(**kw)


def run_path(out, condition, seed):
    return os.path.join(out, 'runs', condition, f'{seed}.json')


def _write_atomic(path, obj):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    write_json_atomic(path, obj, indent=None, allow_nan=True)


def load_run(path, cfg=None):
    """The stored run, or None when missing, unreadable or of another configuration."""
    try:
        with open(path) as f:
            r = json.load(f)
    except (OSError, ValueError):
        return None
    return r if cfg is None or _same(r, cfg) else None


def _compact(result):
    """Evaluations as columns (a run has ~1000 of them)."""
    ev = result.pop('evaluations')
    cols = ('robot', 'particle', 'iteration', 'kind', 'performance')
    result['evaluations'] = {k: [e[k] for e in ev] for k in cols}
    return result


ROBOTS_PER_TASK = 200    # a task runs this many robots' worth of runs at once (engine batch)


def batch_size(condition):
    """Runs of one condition simulated together in one process (engine.run_batch)."""
    robots = CONDITIONS[condition].get('robots', ROBOTS.default)
    return max(1, min(50, ROBOTS_PER_TASK // robots))


def _task(args):
    """One batch: several seeds of one condition, each written to its own file."""
    condition, seeds_, opts, paths = args
    cfgs = [run_config(condition, s, opts) for s in seeds_]
    for s, path, res in zip(seeds_, paths, run_batch(cfgs)):
        res = _compact(res)
        res['condition'] = condition
        _write_atomic(path, res)
    return condition, list(seeds_)


def _cost(condition, opts):
    """Relative cost of one batch (runs of a batch x robots): the dearest go first."""
    robots = CONDITIONS[condition].get('robots', ROBOTS.default)
    return (batch_size(condition) * (1.0 + 0.1 * robots)
            * (2.0 if condition in CONTINUOUS else 1.0))


def _raise_interrupt(*_):
    raise KeyboardInterrupt


# the engine's names for two keys of runs archived before RunConfig took the spec's names
LEGACY_KEYS = {'swarm_size': 'particles', 'neighbourhood': 'neighborhood'}


def _same(run, cfg):
    """run was made with cfg. A field added to RunConfig after the run was made counts as equal
    when cfg has it at its default (the default is what the code did before the field)."""
    if not isinstance(run, dict) or not isinstance(run.get('config'), dict):
        return False
    want = json.loads(json.dumps(asdict(cfg)))
    have = {LEGACY_KEYS.get(k, k): v for k, v in run['config'].items()}
    defaults = json.loads(json.dumps(asdict(type(cfg)())))
    return all(have[k] == v if k in have else v == defaults[k] for k, v in want.items()) and \
        set(have) <= set(want)


def ensure_runs(conditions, opts, out, jobs, log=print, run=True, done=None, cluster=None):
    """Run every (condition, seed) without a valid file; returns {condition: [run dicts]}
    (finished runs only: with run=False nothing is run and the report uses what exists, from
    OUT/runs/ or, when that is absent, from OUT/archive/). done: a list each finished
    (condition, seed) is appended to. cluster: a distributed.Client (cluster.connect) that
    runs the batches instead of local processes.

    Seed-major order (all conditions of seed 0, then of seed 1, ...), so a campaign stopped
    part-way has about as many runs in every condition."""
    seeds = {c: range(n_runs(c, opts)) for c in conditions}
    from_archive = not run and not os.path.isdir(os.path.join(out, 'runs'))
    archived = (read_archive(out, conditions, load_manifest(out)) if run or from_archive
                else {c: {} for c in conditions})
    if from_archive:
        log('no runs/ directory: reading the archive')
        runs = {c: [archived[c][s] for s in seeds[c]
                    if _same(archived[c].get(s), run_config(c, s, opts))] for c in conditions}
        log(f'{sum(map(len, runs.values()))} of {sum(map(len, seeds.values()))} runs archived; '
            'report only')
        return runs
    todo = []
    for c in conditions:
        for s in seeds[c]:
            p = run_path(out, c, s)
            cfg = run_config(c, s, opts)
            if load_run(p, cfg) is None:
                if run and _same(archived[c].get(s), cfg):
                    _write_atomic(p, archived[c][s])       # restored from the archive
                else:
                    todo.append((c, s, opts, p))
    n_all = sum(map(len, seeds.values()))
    n_todo = len(todo)
    # batches of seeds per condition, seed-major: a campaign stopped part-way has about as many
    # runs in every condition
    by_cond = {}
    for c, s, o, p in todo:
        by_cond.setdefault(c, []).append((s, p))
    tasks = []
    for c, items in by_cond.items():
        b = batch_size(c)
        for i in range(0, len(items), b):
            chunk = items[i:i + b]
            tasks.append((c, [x[0] for x in chunk], opts, [x[1] for x in chunk]))
    tasks.sort(key=lambda t: (t[1][0], -_cost(t[0], opts), t[0]))
    todo = tasks
    if not run:
        log(f'{n_all - n_todo} of {n_all} runs done; report only')
        todo = []
    else:
        where = (f'the cluster at {cluster.scheduler.address}' if cluster is not None
                 else f'{jobs} process(es)')
        log(f'{n_all - n_todo} of {n_all} runs already done; running {n_todo} in {len(todo)} '
            f'batch{"" if len(todo) == 1 else "es"} on {where}')
    try:
        from tqdm import tqdm
    except ImportError:           # pragma: no cover
        tqdm = None
    bar = tqdm(total=n_todo if todo else 0, desc='runs', unit='run', file=sys.stderr,
               disable=not todo, smoothing=0.05) if tqdm else None

    def finished(c, ss):
        if done is not None:
            done.extend((c, s) for s in ss)
        bar and bar.update(len(ss))

    workers = None
    if cluster is not None:
        if todo:
            from .cluster import run_tasks
            workers = run_tasks(cluster, todo, finished)
    elif jobs <= 1:
        for t in todo:
            finished(*_task(t))
    elif todo:
        ex = ProcessPoolExecutor(max_workers=jobs)
        old = signal.signal(signal.SIGTERM, _raise_interrupt)
        try:
            futs = [ex.submit(_task, t) for t in todo]
            for f in as_completed(futs):
                finished(*f.result())
        except KeyboardInterrupt:
            # Ctrl-C or SIGTERM: finished runs are on disk; stop the workers, leave no orphan
            for p in list(getattr(ex, '_processes', {}).values()):
                p.kill()
            ex.shutdown(wait=False, cancel_futures=True)
            raise
        finally:
            signal.signal(signal.SIGTERM, old)
        ex.shutdown(wait=True)
    if bar:
        bar.close()
    if workers:
        log(workers)
    runs = {}
    for c in conditions:
        got = [load_run(run_path(out, c, s), run_config(c, s, opts)) for s in seeds[c]]
        runs[c] = [r for r in got if r is not None]
    return runs



