"""The continuous experiment's analysis (never-ending learning in a changing arena,
continuous.py): the learning swarm's curves and the fixed controller's, fig_continuous.png,
continuous.csv, continuous_runs.csv, the drop and recovery at each change with U tests, and
the report section."""
import os

import numpy as np

from .figures import _fmt, _write_csv, curve_figure, mean_sem, mwu

CONTINUOUS_LABELS = ('learning swarm (evaluations)', 'learning swarm (personal bests)',
                     'fixed controller (evaluations)')


def _means_curve(rows):
    return [x['mean'] for x in rows]


def _continuous_curves(runs):
    """{label: (runs, iterations) array} of the three curves, and the changes' iterations."""
    learn, fixed = runs.get('sim_continuous_learning', []), runs.get('sim_continuous_fixed', [])
    cl = [r for r in learn if 'continuous' in r]
    cf = [r for r in fixed if 'fixed_through' in r]

    def arr(rows):
        if not rows:
            return np.full((1, 2), np.nan)
        n = min(len(x) for x in rows)
        return np.array([x[:n] for x in rows], dtype=float)
    curves = dict(zip(CONTINUOUS_LABELS, (
        arr([_means_curve(r['continuous']['iteration_means']) for r in cl]),
        arr([[h['mean'] for h in r['history']] for r in cl]),
        arr([_means_curve(r['fixed_through']['iteration_means']) for r in cf]))))
    n = max(a.shape[1] for a in curves.values())        # all alike, nan where a curve is short
    curves = {k: np.pad(a, ((0, 0), (0, n - a.shape[1])), constant_values=np.nan)
              for k, a in curves.items()}
    src = cl or cf
    changes = ([c['iteration'] for c in (src[0]['continuous'] if cl else
                                         src[0]['fixed_through'])['changes']] if src else [])
    return curves, changes


def continuous_windows(curve, changes, end):
    """Per run (rows of curve), for each change j (the next one or `end` after it): the mean
    over the w iterations before j ('before'), the value at j, the first iteration that sees
    the change ('at'), and the mean over the last w iterations before the next change ('late');
    w = a third of the shortest stretch between changes, at most 10."""
    bounds = list(changes) + [end]
    w = max(1, min(10, min(b - a for a, b in zip([0] + bounds[:-1], bounds)) // 3))
    out = []
    for j, nxt in zip(changes, bounds[1:]):
        out.append({'change': j, 'window': w,
                    'before': np.nanmean(curve[:, max(0, j - w):j], axis=1),
                    'at': curve[:, j],
                    'late': np.nanmean(curve[:, max(j, nxt - w):nxt], axis=1)})
    return out


def analyse_continuous(runs, out):
    """Beyond the paper (Sec. 7; Pugh & Martinoli 2008): never-ending learning while the arena
    changes, against the end protocol's controller of a finished run kept fixed through the
    same changes (continuous.py)."""
    from .analyses import _curve_csv
    curves, changes = _continuous_curves(runs)
    learn, best, fixed = (curves[k] for k in CONTINUOUS_LABELS)
    n = max(a.shape[1] for a in curves.values())
    _curve_csv(os.path.join(out, 'continuous.csv'), curves)
    names = ['appear', 'move']
    curve_figure(os.path.join(out, 'fig_continuous.png'), curves, 'Performance',
                 'Never-ending learning in a changing arena (lbest, 10 robots)',
                 marks=[(j, f'obstacles {names[i] if i < 2 else i}') for i, j in
                        enumerate(changes)])
    end = n
    wl = continuous_windows(learn, changes, end) if changes else []
    wf = continuous_windows(fixed, changes, end) if changes else []
    rows = []
    for cond, win in (('sim_continuous_learning', wl), ('sim_continuous_fixed', wf)):
        for c in win:
            seeds_ = [r['config']['seed'] for r in runs.get(cond, [])]
            for s, b, a, l in zip(seeds_, c['before'], c['at'], c['late']):
                rows.append([cond, s, c['change'], c['window'], float(b), float(a), float(l)])
    _write_csv(os.path.join(out, 'continuous_runs.csv'),
               ['condition', 'seed', 'change', 'window', 'before', 'at', 'late'], rows)
    k = len(runs.get('sim_continuous_learning', [])), len(runs.get('sim_continuous_fixed', []))
    lines = ['## Beyond the paper: never-ending learning in a changing arena (Sec. 7)', '',
             'The paper ends each run with a final selection; its Sec. 7 (and Pugh & Martinoli '
             '2008) asks how the swarm copes when it never stops learning and the world '
             'changes. Here ten robots (lbest, random repositioning) learn for twice the '
             'campaign\'s iterations with no final selection; at the marked iterations '
             'circular posts appear in the arena, then all move to new places (seeded random '
             'layouts, the same for both curves of a seed; robots a post lands on are moved '
             'out). The comparison is the same seed\'s finished ten-robot lbest run of Fig. 4 '
             '(the same numbers), whose selected controller is then kept fixed on the ten '
             'robots through the same changes, evaluated as often and at the same simulated '
             'times as the learning swarm evaluates. Curves: mean over runs with standard-error '
             'bands; "evaluations" is the mean of an iteration\'s evaluations (the learning '
             'swarm\'s include its exploratory new positions), "personal bests" the mean of the '
             'particles\' personal-best averages after it (Fig. 7\'s measure).', '',
             '![continuous](fig_continuous.png)', '',
             f'Runs: {k[0]} learning, {k[1]} fixed.', '',
             '| change | curve | before | first iteration after | last iterations before the '
             'next change (or the end) |', '|---|---|---|---|---|']
    for c in range(len(changes)):
        for label, win in (('learning swarm', wl), ('fixed controller', wf)):
            x = win[c]
            lines.append(f'| obstacles {names[c]} at {x["change"]} | {label} | '
                         + ' | '.join(f'{_fmt(m)} ± {_fmt(e)}' for m, e in
                                      (mean_sem(x[key]) for key in ('before', 'at', 'late')))
                         + ' |')
    lines += ['', '| change | test | learning | fixed | U p |', '|---|---|---|---|---|']
    for c in range(len(changes)):
        dl = wl[c]['before'] - wl[c]['at']
        df = wf[c]['before'] - wf[c]['at']
        w = wl[c]['window']
        for what, a, b in (('drop (before - first after)', dl, df),
                           (f'level over the last {w} iterations before the next change',
                            wl[c]['late'], wf[c]['late']),
                           ('recovery (last iterations - first after)',
                            wl[c]['late'] - wl[c]['at'], wf[c]['late'] - wf[c]['at'])):
            lines.append(f'| obstacles {names[c]} at {changes[c]} | {what} | '
                         f'{_fmt(mean_sem(a)[0])} | {_fmt(mean_sem(b)[0])} | {_fmt(mwu(a, b))} |')
    lines.append('')
    for c in range(len(changes)):
        back_l = wl[c]['late'] - wl[c]['before']
        back_f = wf[c]['late'] - wf[c]['before']
        lines.append(
            f'- Obstacles {names[c]} at {changes[c]}: the learning swarm\'s evaluations change '
            f'by {_fmt(-mean_sem(wl[c]["before"] - wl[c]["at"])[0])} at once and end '
            f'{_fmt(mean_sem(back_l)[0])} from their level before (fixed controller: '
            f'{_fmt(-mean_sem(wf[c]["before"] - wf[c]["at"])[0])} and '
            f'{_fmt(mean_sem(back_f)[0])}; U p of the two = {_fmt(mwu(back_l, back_f))}).')
    lines += [f'- Windows: "before" is the mean over the {wl[0]["window"] if wl else 0} '
              'iterations before a change, "first after" the iteration that first sees it, '
              '"last iterations" the mean over as many iterations before the next change (or '
              'the end). U tests compare the learning swarm\'s evaluations with the fixed '
              'controller\'s, run by run.' if changes else '- No run finished.', '']
    return lines
