"""One analysis per result of the paper: CSV data, a figure and a report section each."""
import os
import numpy as np

from .campaign import CONDITIONS, CURVE_RANGES, EXPERIMENTS, PAPER_TABLE2, RANGES, REAL_RANGES
from .figures import _argmax, _fmt, _write_csv, bar_figure, curve, curve_figure, finals, mean_sem, mwu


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
    p_t = mwu(finals(runs[conds[0]]), finals(runs[conds[-1]]))
    p_a = mwu(finals(runs[conds[0]], 'alone_mean'), finals(runs[conds[-1]], 'alone_mean'))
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
              f'{_fmt(drop_a, 1)} % (single-robot evaluation) from team 1 to team 10; '
              f'U-test team 1 vs team 10: p = {_fmt(p_t)} (ten-robot), p = {_fmt(p_a)} (single). '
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
    pa = mwu(finals(runs[conds[1]]), finals(runs[conds[0]]))
    pb = mwu(finals(runs[conds[2]]), finals(runs[conds[0]]))
    return ['## Communication-based neighbourhoods (paper Fig. 5, Section 4)', '',
            '![Fig. 5](fig5_neighborhoods.png)', ''] + rows + [
        '', '- Paper: Model A and Model B at or above lbest, not significantly '
            '(U-test A vs lbest p = 0.583, B vs lbest p = 0.110).',
        f'- Ours: A - lbest = {_fmt(ms[1][0] - ms[0][0])}, B - lbest = '
        f'{_fmt(ms[2][0] - ms[0][0])}; U-test A vs lbest p = {_fmt(pa)}, '
        f'B vs lbest p = {_fmt(pb)}.', '']


def analyse_comm_range(runs, out):
    conds = EXPERIMENTS['comm-range']
    labels = [f'{r}' for r in RANGES]
    ms, rows = _bars_section(runs, out, conds, labels, 'fig6_comm_range.png',
                             'Fig. 6: Model B communication range', 'Communication range (m)',
                             'comm_range.csv')
    means = [m[0] for m in ms]
    inter = [1, 2, 3]    # 0.8, 1.0, 1.2
    bi = _argmax([means[i] for i in inter], inter)
    bi = 3 if bi == 'nan' else bi
    p_lo = mwu(finals(runs[conds[bi]]), finals(runs[conds[0]]))
    p_hi = mwu(finals(runs[conds[bi]]), finals(runs[conds[-1]]))
    p_33 = mwu(finals(runs[conds[bi]]), finals(runs[conds[4]]))
    return ['## Communication range (paper Fig. 6, Section 5)', '',
            '![Fig. 6](fig6_comm_range.png)', ''] + rows + [
        '', '- Paper: best results for intermediate ranges (0.8-1.2 m); a dip at 1.0 m; '
            '5.0 m below 3.3 m.',
        f'- Ours: highest mean at {_argmax(means, RANGES)} m; best intermediate range {RANGES[bi]} m: '
        f'U-test vs 0.3 m p = {_fmt(p_lo)}, vs 3.3 m p = {_fmt(p_33)}, vs 5.0 m p = {_fmt(p_hi)}.',
        '']


def analyse_swarm_mean(runs, out):
    conds = EXPERIMENTS['swarm-mean']
    curves = {f'{r} m': curve(runs[c], 'mean') for r, c in zip(CURVE_RANGES, conds)}
    _curve_csv(os.path.join(out, 'swarm_mean.csv'), curves)
    curve_figure(os.path.join(out, 'fig7_swarm_mean.png'), curves, 'Average swarm performance',
                 'Fig. 7: mean of the personal-best averages (Model B)')
    end = {k: mean_sem(a[:, -1]) for k, a in curves.items()}
    ks = list(curves)
    p1 = mwu(curves[ks[0]][:, -1], curves[ks[1]][:, -1])
    p2 = mwu(curves[ks[1]][:, -1], curves[ks[2]][:, -1])
    return ['## Average swarm performance over the iterations (paper Fig. 7)', '',
            '![Fig. 7](fig7_swarm_mean.png)', '',
            '| range | swarm mean at the last iteration | runs |', '|---|---|---|'] + [
        f'| {k} | {_fmt(v[0])} ± {_fmt(v[1])} | {curves[k].shape[0]} |' for k, v in end.items()] + [
        '', '- Paper: 0.3 m performs poorly; 1.2 m and 3.3 m both perform well.',
        f'- Ours: U-test at the last iteration, 0.3 vs 1.2 m p = {_fmt(p1)}, '
        f'1.2 vs 3.3 m p = {_fmt(p2)}.', '']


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
    ks = list(norm)
    p = mwu(norm[ks[0]][:, -1], norm[ks[2]][:, -1])
    lines += ['', '- Paper: 0.3 m rises to more than twice its start by the end; 3.3 m drops at '
                  'once and stays below its start; 1.2 m rises early then levels off.',
              f'- Ours: U-test of the end values, 0.3 vs 3.3 m: p = {_fmt(p)}.', '']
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
        g1 = expected_neighbours(rr, resolution=300, body_radius=0.06)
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
                  'relative-positioning range (10 % noise, no occlusion) is within r, at the end '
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
    pa = mwu(finals(runs[c10[1]]), finals(runs[c10[0]]))
    pb = mwu(finals(runs[c10[2]]), finals(runs[c10[0]]))
    p1 = mwu(finals(runs[c11[1]]), finals(runs[c11[0]]))
    p3 = mwu(finals(runs[c11[1]]), finals(runs[c11[2]]))
    return ['## Real-robot setting (paper Figs. 10 and 11, Section 6)', '',
            'Simulated stand-in for the real robots: 3 s random wheel speeds instead of random '
            'repositioning, occlusion of the relative positioning on (10 % range noise).', '',
            '![Fig. 10](fig10_real_neighborhoods.png)', ''] + rows + [
        '', '- Paper (5 runs): Model B above lbest, Model A below; no significant differences.',
        f'- Ours: A - lbest = {_fmt(ms[1][0] - ms[0][0])} (U p = {_fmt(pa)}), B - lbest = '
        f'{_fmt(ms[2][0] - ms[0][0])} (U p = {_fmt(pb)}).', '',
        '![Fig. 11](fig11_real_comm_range.png)', ''] + rows11 + [
        '', '- Paper (5 runs): intermediate range (1.0 m) highest, no significant differences.',
        f'- Ours: 1.0 vs 0.3 m U p = {_fmt(p1)}, 1.0 vs 3.3 m U p = {_fmt(p3)}; highest mean at '
        f'{_argmax([m[0] for m in ms11], REAL_RANGES)} m.', '']


ANALYSES = {'team-size': analyse_team_size, 'neighborhoods': analyse_neighborhoods,
            'comm-range': analyse_comm_range, 'swarm-mean': analyse_swarm_mean,
            'diversity': analyse_diversity, 'neighbours': analyse_neighbours,
            'real-robot': analyse_real}


def headline(runs):
    """The paper's claims beside ours, one table row each (for the 'all' report)."""
    from dpso_robot.swarm_metrics import expected_neighbours
    f = lambda c, k='team_mean': finals(runs.get(c, []), k)
    m = lambda c, k='team_mean': mean_sem(f(c, k))[0]
    rows = ['## At a glance', '', '| claim (paper) | paper | ours |', '|---|---|---|']
    t1, t10 = m('sim_team1_lbest'), m('sim_team10_lbest')
    rows.append(f'| drop in final performance (ten-robot test), team 1 -> 10 (Fig. 4) | ~5 % | '
                f'{_fmt(100 * (t1 - t10) / t1, 1)} % (U p = '
                f'{_fmt(mwu(f("sim_team1_lbest"), f("sim_team10_lbest")))}) |')
    a1, a10 = m('sim_team1_lbest', 'alone_mean'), m('sim_team10_lbest', 'alone_mean')
    rows.append(f'| same, single-robot test (Fig. 4) | lower for 10 | '
                f'{_fmt(100 * (a1 - a10) / a1, 1)} % |')
    lb = m('sim_team10_lbest')
    rows.append(f'| Model A - lbest (Fig. 5), U-test p | >= 0, p = 0.583 | '
                f'{_fmt(m("sim_model_a") - lb)}, p = '
                f'{_fmt(mwu(f("sim_model_a"), f("sim_team10_lbest")))} |')
    rows.append(f'| Model B (1.2 m) - lbest (Fig. 5), U-test p | >= 0, p = 0.110 | '
                f'{_fmt(m("sim_model_b_r1.2") - lb)}, p = '
                f'{_fmt(mwu(f("sim_model_b_r1.2"), f("sim_team10_lbest")))} |')
    cr = [m(f'sim_model_b_r{r}') for r in RANGES]
    rows.append(f'| best communication range (Fig. 6) | intermediate (0.8-1.2 m) | '
                f'{_argmax(cr, RANGES)} m (' + ', '.join(f'{r}: {_fmt(v)}' for r, v in
                                                         zip(RANGES, cr)) + ') |')
    sm = {r: curve(runs.get(f'sim_model_b_r{r}', []), 'mean')[:, -1] for r in CURVE_RANGES}
    rows.append('| swarm mean at the end, 0.3 / 1.2 / 3.3 m (Fig. 7) | 0.3 low, 1.2 and 3.3 '
                'high | ' + ' / '.join(_fmt(mean_sem(v)[0]) for v in sm.values()) + ' |')
    dv = {}
    for r in CURVE_RANGES:
        a = curve(runs.get(f'sim_model_b_r{r}', []), 'diversity')
        dv[r] = a.mean(axis=0) / a[:, 0].mean()
    rows.append(f'| diversity end/start, 0.3 m (Fig. 8) | > 2 | {_fmt(dv[0.3][-1], 2)} |')
    rows.append(f'| diversity, 3.3 m: max after start / end (Fig. 8) | < 1 throughout | '
                f'{_fmt(dv[3.3][1:].max() if dv[3.3].size > 1 else float("nan"), 2)} / '
                f'{_fmt(dv[3.3][-1], 2)} |')
    rows.append(f'| diversity, 1.2 m: max / end (Fig. 8) | rises early, levels off | '
                f'{_fmt(dv[1.2].max(), 2)} / {_fmt(dv[1.2][-1], 2)} |')
    rows.append('| expected neighbours, grid, r = ' + ', '.join(str(r) for r in RANGES) +
                ' (Table 2) | ' + ', '.join(str(PAPER_TABLE2[r]) for r in RANGES) + ' | ' +
                ', '.join(_fmt(expected_neighbours(r, resolution=300), 1) for r in RANGES) + ' |')
    rl = m('real_lbest')
    rows.append(f'| real-robot setting: A - lbest / B (1.0 m) - lbest (Fig. 10) | < 0 / > 0 | '
                f'{_fmt(m("real_model_a") - rl)} / {_fmt(m("real_model_b_r1.0") - rl)} |')
    rr = [m(f'real_model_b_r{r}') for r in REAL_RANGES]
    rows.append(f'| real-robot setting: best range of 0.3 / 1.0 / 3.3 m (Fig. 11) | 1.0 m | '
                f'{_argmax(rr, REAL_RANGES)} m |')
    return rows + ['']
