"""Beyond the paper (Sec. 7): how a larger swarm learns. 10, 20, 50 and 100 particles on as many
robots in the one arena (3 m square), with lbest, Model A and Model B (r = 1.2 m): final performance (the
selected controller on ten robots, as in Fig. 5), learning curves over iterations and over
simulated time, and how many iterations the swarm takes to get most of the way."""
import os

import numpy as np
from arena_sim.world import WorldConfig

from .campaign import SWARM_NEIGHBORHOODS, SWARM_SIZES, swarm_condition
from .figures import _fmt, _plt, _write_csv, bar_figure, finals, mean_sem, mwu
from .protocol import standard_error

LABELS = {'lbest': 'lbest', 'model_a': 'Model A', 'model_b': 'Model B (1.2 m)'}
RISE = 0.9          # learning speed: iterations until the swarm mean has made 90 % of its rise


def iterations_to_rise(history, key='mean', share=RISE):
    """First iteration at which history[key] has risen `share` of the way from its first to
    its last value (0 when it never rose)."""
    v = np.array([h[key] for h in history], dtype=float)
    if v.size < 2 or not v[-1] > v[0]:
        return 0
    return int(np.argmax(v >= v[0] + share * (v[-1] - v[0])))


def _curves(runs, key='mean'):
    """(runs, iterations + 1) values and the mean simulated time [s] of each iteration."""
    if not runs:
        return np.full((1, 2), np.nan), np.array([0.0, 1.0])
    k = min(len(r['history']) for r in runs)
    v = np.array([[h[key] for h in r['history'][:k]] for r in runs], dtype=float)
    t = np.array([[h['sim_seconds'] for h in r['history'][:k]] for r in runs]).mean(axis=0)
    return v, t


def _curve_figure(path, runs):
    """One column per neighbourhood: the swarm mean (mean of the personal bests) over
    iterations (top) and over simulated time (bottom), one line per swarm size."""
    plt = _plt()
    fig, axes = plt.subplots(2, len(SWARM_NEIGHBORHOODS), figsize=(10.5, 5.6), sharey=True)
    styles = ['-', '--', '-.', ':']
    for j, nb in enumerate(SWARM_NEIGHBORHOODS):
        for i, n in enumerate(SWARM_SIZES):
            v, t = _curves(runs[swarm_condition(n, nb)])
            m, s = v.mean(axis=0), standard_error(v, axis=0)
            for ax, x in ((axes[0, j], np.arange(v.shape[1])), (axes[1, j], t / 3600.0)):
                ax.plot(x, m, styles[i], color='black', label=f'{n}', linewidth=1.1)
                ax.fill_between(x, m - s, m + s, color='0.8', alpha=0.6, linewidth=0)
        axes[0, j].set_title(LABELS[nb], fontsize=9)
        axes[0, j].set_xlabel('Iteration')
        axes[1, j].set_xlabel('Simulated time (h)')
    for r in (0, 1):
        axes[r, 0].set_ylabel('Mean of personal bests')
    axes[0, 0].legend(title='particles', frameon=False, fontsize=8, title_fontsize=8)
    fig.suptitle('Beyond the paper: learning curves by swarm size (one particle per robot)',
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def analyse_swarm_size(runs, out):
    nbs = list(SWARM_NEIGHBORHOODS)
    cond = {(n, nb): swarm_condition(n, nb) for n in SWARM_SIZES for nb in nbs}
    rows, summary = [], []
    for (n, nb), c in cond.items():
        for r in runs[c]:
            f = r['final']
            rows.append([c, n, nb, r['config']['seed'], f['team_mean'], f['alone_mean'],
                         r['history'][-1]['best'], r['history'][-1]['mean'],
                         iterations_to_rise(r['history'])])
    _write_csv(os.path.join(out, 'swarm_size.csv'),
               ['condition', 'particles', 'neighborhood', 'seed', 'ten_robots', 'alone',
                'final_iter_best', 'final_iter_mean', 'iterations_to_90pct'], rows)
    team = {k: mean_sem(finals(runs[c])) for k, c in cond.items()}
    rise = {k: [iterations_to_rise(r['history']) for r in runs[c]] for k, c in cond.items()}
    for (n, nb), c in cond.items():
        a = mean_sem(finals(runs[c], 'alone_mean'))
        summary.append([c, n, nb, *team[n, nb], *a,
                        float(np.median(rise[n, nb])) if rise[n, nb] else float('nan'),
                        len(runs[c])])
    _write_csv(os.path.join(out, 'swarm_size_summary.csv'),
               ['condition', 'particles', 'neighborhood', 'ten_mean', 'ten_sem', 'alone_mean',
                'alone_sem', 'median_iterations_to_90pct', 'runs'], summary)
    bar_figure(os.path.join(out, 'fig_swarm_size.png'), [str(n) for n in SWARM_SIZES], None,
               None, 'Particles (= robots) in the learning swarm',
               'Beyond the paper: final best performance (ten-robot test) vs swarm size',
               groups={LABELS[nb]: ([team[n, nb][0] for n in SWARM_SIZES],
                                    [team[n, nb][1] for n in SWARM_SIZES]) for nb in nbs})
    _curve_figure(os.path.join(out, 'fig_swarm_size_curves.png'), runs)
    table = ['| particles | ' + ' | '.join(LABELS[nb] for nb in nbs) + ' | runs |',
             '|---|' + '---|' * len(nbs) + '---|']
    for n in SWARM_SIZES:
        cells = [f'{_fmt(team[n, nb][0])} ± {_fmt(team[n, nb][1])} '
                 f'({np.median(rise[n, nb]) if rise[n, nb] else float("nan"):.0f} it.)'
                 for nb in nbs]
        counts = sorted({len(runs[cond[n, nb]]) for nb in nbs})
        table.append(f'| {n} | ' + ' | '.join(cells) + f' | {"/".join(map(str, counts))} |')
    tests = ['', '| comparison | a - b (ten robots) | U p | runs |', '|---|---|---|---|']
    for nb in nbs:                                     # each size against the paper's ten
        for n in SWARM_SIZES[1:]:
            a, b = finals(runs[cond[n, nb]]), finals(runs[cond[10, nb]])
            tests.append(f'| {LABELS[nb]}: {n} - 10 particles | {_diff(a, b)} | '
                         f'{_fmt(mwu(a, b))} | {len(a)} + {len(b)} |')
    for n in SWARM_SIZES:                              # the neighbourhoods at each size
        for nb in nbs[1:]:
            a, b = finals(runs[cond[n, nb]]), finals(runs[cond[n, 'lbest']])
            tests.append(f'| {n} particles: {LABELS[nb]} - lbest | {_diff(a, b)} | '
                         f'{_fmt(mwu(a, b))} | {len(a)} + {len(b)} |')
    side = WorldConfig().arena_size
    best = {n: max(nbs, key=lambda nb: team[n, nb][0] if np.isfinite(team[n, nb][0])
                   else -np.inf) for n in SWARM_SIZES}
    return ['## Beyond the paper: larger swarms (Sec. 7)', '',
            'The paper learns with ten particles and asks (Sec. 7) how a larger swarm changes '
            'the learning rate and which neighbourhood suits it. Here 10, 20, 50 and 100 '
            f'particles, one per robot, all in the same {side:g} m x {side:g} m arena (so a larger '
            'swarm is also a denser one: more robots in each other\'s way and, for Model B, more robots '
            'within 1.2 m), everything else as in Fig. 5. The final test is the same for every '
            'size (the selected controller on ten robots), so the bars compare what was '
            'learned. Every iteration takes the same simulated time at every size (all robots '
            'evaluate at once), so a larger swarm gathers proportionally more robot-time of '
            'experience per iteration; the curves show whether that buys faster learning. '
            'The curves are the swarm\'s own scores in its own arena, so a more crowded arena '
            'lowers them: compare their shapes (how fast each rises) across sizes, and what '
            'was learned by the bars.', '',
            '![swarm size](fig_swarm_size.png)', '',
            '![learning curves](fig_swarm_size_curves.png)', '',
            'Final best performance (ten-robot test, mean ± standard error across runs) and, in '
            'brackets, the median number of iterations the mean of the personal bests takes to '
            f'make {RISE:.0%} of its rise over the run:', ''] + table + tests + [
        '', '- Best neighbourhood at each size: ' +
        ', '.join(f'{n}: {LABELS[best[n]]}' for n in SWARM_SIZES) + '.', '']


def _diff(a, b):
    return f'{np.mean(a) - np.mean(b):+.3f}' if len(a) and len(b) else 'nan'
