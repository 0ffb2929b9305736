"""One analysis per result of the paper: CSV data, a figure and a report section each."""
import os
import numpy as np

from dpso_common.khepera import BODY_RADIUS

from .campaign import CONDITIONS, CURVE_RANGES, EXPERIMENTS, PAPER_TABLE2, RANGES, REAL_RANGES
from .claims import METHOD, claims_table, verdict_counts
from .continuous_report import analyse_continuous
from .figures import (_argmax, _fmt, _write_csv, bar_figure, curve, curve_figure, finals,
                      mean_sem, mwu)
from .swarm_size import analyse_swarm_size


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


ANALYSES = {'team-size': analyse_team_size, 'neighborhoods': analyse_neighborhoods,
            'comm-range': analyse_comm_range, 'swarm-mean': analyse_swarm_mean,
            'diversity': analyse_diversity, 'neighbours': analyse_neighbours,
            'real-robot': analyse_real, 'shuffle': analyse_shuffle,
            'swarm-size': analyse_swarm_size,
            'continuous': analyse_continuous}


def headline(results):
    """The paper's claims beside ours, one table row each (for the 'all' report)."""
    return (['## At a glance: the paper\'s claims', '',
             f'Verdicts: {verdict_counts(results)} (method below the table).', '']
            + claims_table(results) + METHOD)
