"""One analysis per result of the paper: CSV data, a figure and a report section each."""
import os
import numpy as np

from dpso_common.khepera import BODY_RADIUS

from .campaign import CONDITIONS, CURVE_RANGES, EXPERIMENTS, PAPER_TABLE2, RANGES, REAL_RANGES
from .claims import METHOD, claims_table, verdict_counts
from .figures import (_argmax, _fmt, _write_csv, bar_figure, curve, curve_figure, finals,
                      mean_sem, mwu)


def _per_run_rows(runs_by_cond, conditions, extra=lambda c: []):
    rows = []
    for c in conditions:
        for r in runs_by_cond[c]:
            f = r['final']
            rows.append([c] + extra(c) + [r['config']['seed'], f['alone_mean'], f['team_mean'],
                                          r['history'][-1]['best'], r['history'][-1]['mean']])
    return rows


def analyse_team_size(runs, out):
    conds = EXPERIMENTS['team-size']
    teams = [CONDITIONS[c]['robots'] for c in conds]
    _write_csv(os.path.join(out, 'team_size.csv'),
               ['condition', 'team_size', 'seed', 'alone', 'ten_robots', 'final_iter_best',
                'final_iter_mean'],
               _per_run_rows(runs, conds, lambda c: [CONDITIONS[c]['robots']]))
    alone = [mean_sem(finals(runs[c], 'alone_mean')) for c in conds]
    team = [mean_sem(finals(runs[c], 'team_mean')) for c in conds]
    _write_csv(os.path.join(out, 'team_size_summary.csv'),
               ['team_size', 'alone_mean', 'alone_sem', 'ten_mean', 'ten_sem', 'runs'],
               [[t, a[0], a[1], b[0], b[1], len(runs[c])] for t, a, b, c in
                zip(teams, alone, team, conds)])
    bar_figure(os.path.join(out, 'fig4_team_size.png'), [str(t) for t in teams], None, None,
               'Number of robots in learning group',
               'Fig. 4: final best performance vs team size',
               groups={'Single robot evaluation': ([a[0] for a in alone], [a[1] for a in alone]),
                       'Ten robot evaluation': ([b[0] for b in team], [b[1] for b in team])})
    drop_t = 100 * (team[0][0] - team[-1][0]) / team[0][0]
    drop_a = 100 * (alone[0][0] - alone[-1][0]) / alone[0][0]
    lines = ['## Team size (paper Fig. 4, Section 3)', '',
             '![Fig. 4](fig4_team_size.png)', '',
             '| team size | single-robot evaluation | ten-robot evaluation | runs |',
             '|---|---|---|---|']
    for t, a, b, c in zip(teams, alone, team, conds):
        lines.append(f'| {t} | {_fmt(a[0])} ± {_fmt(a[1])} | {_fmt(b[0])} ± {_fmt(b[1])} | '
                     f'{len(runs[c])} |')
    all_alone_higher = all(a[0] > b[0] for a, b in zip(alone, team))
    lines += ['', '- Paper: about a 5 % decrease going from one to ten robots; single-robot '
              'evaluation above ten-robot evaluation for all team sizes.',
              f'- Ours: {_fmt(drop_t, 1)} % decrease (ten-robot evaluation) and '
              f'{_fmt(drop_a, 1)} % (single-robot evaluation) from team 1 to team 10. '
              f'Single-robot evaluation higher for every team size: '
              f'{"yes" if all_alone_higher else "no"}.', '']
    return lines


def _bars_section(runs, out, conds, labels, fname, title, xlabel, csvname):
    ms = [mean_sem(finals(runs[c])) for c in conds]
    ma = [mean_sem(finals(runs[c], 'alone_mean')) for c in conds]
    _write_csv(os.path.join(out, csvname),
               ['condition', 'seed', 'alone', 'ten_robots', 'final_iter_best', 'final_iter_mean'],
               _per_run_rows(runs, conds))
    base = os.path.splitext(csvname)[0]
    _write_csv(os.path.join(out, base + '_summary.csv'),
               ['condition', 'label', 'ten_mean', 'ten_sem', 'alone_mean', 'alone_sem', 'runs'],
               [[c, l, m[0], m[1], a[0], a[1], len(runs[c])]
                for c, l, m, a in zip(conds, labels, ms, ma)])
    bar_figure(os.path.join(out, fname), labels, [m[0] for m in ms], [m[1] for m in ms],
               xlabel, title)
    rows = ['| condition | final best (ten robots) | single robot | runs |', '|---|---|---|---|']
    for c, l, m, a in zip(conds, labels, ms, ma):
        rows.append(f'| {l} | {_fmt(m[0])} ± {_fmt(m[1])} | {_fmt(a[0])} ± {_fmt(a[1])} | '
                    f'{len(runs[c])} |')
    return ms, rows


def analyse_neighborhoods(runs, out):
    conds = EXPERIMENTS['neighborhoods']
    ms, rows = _bars_section(runs, out, conds, ['lbest', 'Model A', 'Model B'],
                             'fig5_neighborhoods.png',
                             'Fig. 5: neighbourhood models (Model B r = 1.2 m)',
                             'Neighborhood type', 'neighborhoods.csv')
    return ['## Communication-based neighbourhoods (paper Fig. 5, Section 4)', '',
            '![Fig. 5](fig5_neighborhoods.png)', ''] + rows + [
        '', '- Paper: Model A and Model B at or above lbest, not significantly '
            '(U-test A vs lbest p = 0.583, B vs lbest p = 0.110).',
        f'- Ours: A - lbest = {_fmt(ms[1][0] - ms[0][0])}, B - lbest = '
        f'{_fmt(ms[2][0] - ms[0][0])}.', '']


def analyse_comm_range(runs, out):
    conds = EXPERIMENTS['comm-range']
    labels = [f'{r}' for r in RANGES]
    ms, rows = _bars_section(runs, out, conds, labels, 'fig6_comm_range.png',
                             'Fig. 6: Model B communication range', 'Communication range (m)',
                             'comm_range.csv')
    means = [m[0] for m in ms]
    return ['## Communication range (paper Fig. 6, Section 5)', '',
            '![Fig. 6](fig6_comm_range.png)', ''] + rows + [
        '', '- Paper: best results for intermediate ranges (0.8-1.2 m; 1.2 m "ultimately '
            'achieving the best performance", Sec. 5.2); a dip at 1.0 m; 5.0 m below 3.3 m.',
        f'- Ours: highest mean at {_argmax(means, RANGES)} m.', '']


def analyse_swarm_mean(runs, out):
    conds = EXPERIMENTS['swarm-mean']
    curves = {f'{r} m': curve(runs[c], 'mean') for r, c in zip(CURVE_RANGES, conds)}
    _curve_csv(os.path.join(out, 'swarm_mean.csv'), curves)
    curve_figure(os.path.join(out, 'fig7_swarm_mean.png'), curves, 'Average swarm performance',
                 'Fig. 7: mean of the personal-best averages (Model B)')
    end = {k: mean_sem(a[:, -1]) for k, a in curves.items()}
    return ['## Average swarm performance over the iterations (paper Fig. 7)', '',
            '![Fig. 7](fig7_swarm_mean.png)', '',
            '| range | swarm mean at the last iteration | runs |', '|---|---|---|'] + [
        f'| {k} | {_fmt(v[0])} ± {_fmt(v[1])} | {curves[k].shape[0]} |' for k, v in end.items()] + [
        '', '- Paper: 0.3 m performs poorly; 1.2 m and 3.3 m both perform well.', '']


def _curve_csv(path, curves):
    ks = list(curves)
    n = max(a.shape[1] for a in curves.values())
    header = ['iteration']
    for k in ks:
        header += [f'{k} mean', f'{k} sem']
    rows = []
    for i in range(n):
        row = [i]
        for k in ks:
            a = curves[k][:, i]
            m, s = mean_sem(a)
            row += [m, s]
        rows.append(row)
    _write_csv(path, header, rows)


def analyse_diversity(runs, out):
    conds = EXPERIMENTS['diversity']
    raw = {f'{r} m': curve(runs[c], 'diversity') for r, c in zip(CURVE_RANGES, conds)}
    # normalised to a starting value of 1: the across-run mean divided by its iteration-0 value
    # (per run alike, so the band is the scaled standard error)
    norm = {k: a / a[:, :1].mean() for k, a in raw.items()}
    _curve_csv(os.path.join(out, 'diversity.csv'), norm)
    curve_figure(os.path.join(out, 'fig8_diversity.png'), norm, 'Diversity (normalised)',
                 'Fig. 8: particle diversity, normalised to its start (Model B)', hline=1.0)
    lines = ['## Swarm diversity (paper Fig. 8)', '', '![Fig. 8](fig8_diversity.png)', '',
             '| range | end / start | max / start | min / start (after start) | '
             'iterations below start |', '|---|---|---|---|---|']
    for k, a in norm.items():
        m = a.mean(axis=0)
        lines.append(f'| {k} | {_fmt(m[-1], 2)} | {_fmt(m.max(), 2)} | '
                     f'{_fmt(m[1:].min() if m.size > 1 else m[0], 2)} | '
                     f'{int((m[1:] < 1).sum())} of {m.size - 1} |')
    lines += ['', '- Paper: 0.3 m rises to more than twice its start by the end; 3.3 m drops at '
                  'once and stays below its start; 1.2 m rises early then levels off.', '']
    return lines


def analyse_neighbours(runs, out):
    from dpso_robot.swarm_metrics import expected_neighbours
    rows, lines = [], ['## Expected number of neighbours (paper Table 2)', '',
                       '| r (m) | paper | grid (ours, point robots) | grid (centres >= 6 cm from '
                       'walls) | measured, relpos during learning | true positions during '
                       'learning | runs |', '|---|---|---|---|---|---|---|']
    all_sim_b = [r for c in EXPERIMENTS['comm-range'] if c in runs for r in runs[c]]
    for rr, c in zip(RANGES, EXPERIMENTS['neighbours']):
        g0 = expected_neighbours(rr, resolution=300)
        g1 = expected_neighbours(rr, resolution=300, body_radius=BODY_RADIUS)
        meas = [np.mean([h['neighbours_measured'] for h in r['history']]) for r in runs[c]]
        true = [np.mean([h['neighbours_true_by_radius'][str(rr)] for h in r['history']])
                for r in all_sim_b]
        m, s = mean_sem(meas)
        t, ts = mean_sem(true)
        rows.append([rr, PAPER_TABLE2[rr], g0, g1, m, s, t, ts, len(runs[c])])
        lines.append(f'| {rr} | {PAPER_TABLE2[rr]} | {_fmt(g0, 2)} | {_fmt(g1, 2)} | '
                     f'{_fmt(m, 2)} ± {_fmt(s, 2)} | {_fmt(t, 2)} ± {_fmt(ts, 2)} | {len(runs[c])} |')
    _write_csv(os.path.join(out, 'table2_neighbours.csv'),
               ['radius', 'paper', 'grid_point', 'grid_body', 'measured_mean', 'measured_sem',
                'true_mean', 'true_sem', 'runs'], rows)
    lines += ['', '- Measured: mean over iterations of the per-robot count of robots whose '
                  'relative-positioning range (exact, as in the paper\'s simulation: no noise, no '
                  'occlusion) is within r, at the end '
                  "of each iteration's last evaluation, in the Model B runs at that r. True: the "
                  'same from true positions, pooled over all simulated Model B runs.', '']
    return lines


def analyse_real(runs, out):
    c10 = ['real_lbest', 'real_model_a', 'real_model_b_r1.0']
    ms, rows = _bars_section(runs, out, c10, ['lbest', 'Model A', 'Model B'],
                             'fig10_real_neighborhoods.png',
                             'Fig. 10: neighbourhoods, real-robot setting (r = 1.0 m)',
                             'Neighborhood type', 'real_neighborhoods.csv')
    c11 = [f'real_model_b_r{r}' for r in REAL_RANGES]
    ms11, rows11 = _bars_section(runs, out, c11, [str(r) for r in REAL_RANGES],
                                 'fig11_real_comm_range.png',
                                 'Fig. 11: Model B range, real-robot setting',
                                 'Communication range (m)', 'real_comm_range.csv')
    return ['## Real-robot setting (paper Figs. 10 and 11, Section 6)', '',
            'Simulated stand-in for the real robots (Sec. 6): 3 s random wheel speeds instead of '
            'random repositioning; the relative-positioning board\'s 10 % range noise and '
            'occlusion; the calibrated Khepera III IR response (Webots\' table) instead of the '
            'linear 10 cm model; a 5 mm foam bumper ring; robots started within 2 s of each '
            'other.', '',
            '![Fig. 10](fig10_real_neighborhoods.png)', ''] + rows + [
        '', '- Paper (5 runs): Model B above lbest, Model A below; no significant differences.',
        f'- Ours: A - lbest = {_fmt(ms[1][0] - ms[0][0])}, B - lbest = '
        f'{_fmt(ms[2][0] - ms[0][0])}.', '',
        '![Fig. 11](fig11_real_comm_range.png)', ''] + rows11 + [
        '', '- Paper (5 runs): intermediate range (1.0 m) highest, no significant differences.',
        f'- Ours: highest mean at {_argmax([m[0] for m in ms11], REAL_RANGES)} m.', '']


SHUFFLE_LABELS = {'sim_team10_lbest': 'random reposition (paper)',
                  'sim_shuffle_random_walk': '3 s random wheel speeds',
                  'sim_shuffle_none': 'no shuffle'}


def analyse_shuffle(runs, out):
    """Beyond the paper (Sec. 7): does the shuffle between evaluations matter? Learned with
    random repositioning (the paper's simulation), 3 s of random wheel speeds (its real robots)
    or none; tested alike (repositioning between tests), compared as in Fig. 4."""
    conds = EXPERIMENTS['shuffle']
    labels = [SHUFFLE_LABELS[c] for c in conds]
    ms, rows = _bars_section(runs, out, conds, labels, 'fig_shuffle.png',
                             'Beyond the paper: the shuffle between evaluations (lbest, 10 robots)',
                             'Shuffle during learning', 'shuffle.csv')
    ref = conds[0]
    tests = ['', '| comparison | test | a - b | U p | runs |', '|---|---|---|---|---|']
    for c in conds[1:]:
        for key, what in (('team_mean', 'ten robots'), ('alone_mean', 'single robot')):
            a, b = finals(runs[ref], key), finals(runs[c], key)
            d = float(np.mean(a) - np.mean(b)) if len(a) and len(b) else float('nan')
            tests.append(f'| {SHUFFLE_LABELS[ref]} - {SHUFFLE_LABELS[c]} | {what} | {d:+.3f} | '
                         f'{_fmt(mwu(a, b))} | {len(a)} + {len(b)} |')
    return ['## Beyond the paper: what the shuffle is for (Sec. 7)', '',
            'The paper repositions robots at random between evaluations in simulation and drives '
            'them 3 s at random wheel speeds on the real robots, and asks (Sec. 7) how much '
            'either matters. Here the same simulated world and noise as the ten-robot lbest runs '
            'of Fig. 4, learning with each shuffle or none (the robots stand still for the 3 s '
            'window, which still carries the exchange of bests, so the next evaluation starts '
            'where the last one ended); the final tests of all three reposition between '
            'evaluations, so they measure the learned controllers alike.', '',
            '![shuffle](fig_shuffle.png)', ''] + rows + tests + ['']


# ----------------------------------------------------------------------------- continuous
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
    lines += ['', f'- Windows: "before" is the mean over the {wl[0]["window"] if wl else 0} '
              'iterations before a change, "first after" the iteration that first sees it, '
              '"last iterations" the mean over as many iterations before the next change (or '
              'the end). U tests compare the learning swarm\'s evaluations with the fixed '
              'controller\'s, run by run.' if changes else '- No run finished.', '']
    return lines


ANALYSES = {'team-size': analyse_team_size, 'neighborhoods': analyse_neighborhoods,
            'comm-range': analyse_comm_range, 'swarm-mean': analyse_swarm_mean,
            'diversity': analyse_diversity, 'neighbours': analyse_neighbours,
            'real-robot': analyse_real, 'shuffle': analyse_shuffle,
            'continuous': analyse_continuous}


def headline(results):
    """The paper's claims beside ours, one table row each (for the 'all' report)."""
    return (['## At a glance: the paper\'s claims', '',
             f'Verdicts: {verdict_counts(results)} (method below the table).', '']
            + claims_table(results) + METHOD)
