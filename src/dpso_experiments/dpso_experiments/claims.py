"""The paper's claims, each asked the same way: our effect beside the paper's, the two-sided
Mann-Whitney U p-value, the power of that test at our run counts to detect the paper's effect,
and a verdict with its reason (rules in stats.verdict; method text in METHOD)."""
import numpy as np
from dpso_common.seeds import power_rng

from .campaign import PAPER_TABLE2, RANGES
from .figures import _fmt, finals, mwu
from .stats import (ALPHA, MIN_POWER, POWER_REPEATS, mwu_power, p_to_superiority, pooled_sd,
                    superiority, superiority_to_sd, verdict)

PAPER_RUNS = 100      # the paper's runs per simulated condition
# A claim stated by direction only (the paper gives no bar heights) is tested at the smallest
# effect that the paper's 100 + 100 runs show at p = 0.05: P(a > b) = 0.58, about 0.29 SD.
DIRECTION_SUPERIORITY = p_to_superiority(ALPHA, PAPER_RUNS, PAPER_RUNS)


def _sd(p):
    return superiority_to_sd(p_to_superiority(p, PAPER_RUNS, PAPER_RUNS))


METHOD = [
    '### How the claims are tested', '',
    '- Each claim reads "a above b" for two sets of per-run values; **ours** is mean(a) - '
    'mean(b); **U p** the two-sided Mann-Whitney U test (scipy, tie-corrected).',
    "- **Power** is that test's power at alpha = 0.05 and our run counts to detect the paper's "
    'effect, by Monte Carlo: both groups are centred on their own means (our effect removed), '
    "a is shifted by the paper's effect, both are resampled with replacement at their own run "
    f'counts, {POWER_REPEATS} times (numpy Generator, seeded per claim), and the power is the '
    'fraction of U tests with p < 0.05. (Fig. 4\'s single- and ten-robot tests come from the '
    'same runs; they are compared unpaired like every other claim.)',
    "- **The paper's effect**: Fig. 4's drop is 5 % of team 1's mean. Fig. 5's is the "
    'probability of superiority P(a > b) that its p-value implies at 100 + 100 runs (normal '
    'approximation of U): 0.522 for p = 0.583, 0.565 for p = 0.110. Every other claim is '
    'stated by direction only (the paper prints no bar heights or curve values); it is tested '
    f'at P(a > b) = {DIRECTION_SUPERIORITY:.2f}, the smallest effect that 100 + 100 runs show '
    'at p = 0.05 (the paper reads its error bars as ruling out noise; at 100 + 100 runs of '
    'normal data the power for it is about 0.5, so such a claim not detected tends to stay '
    'inconclusive). A superiority P is imposed as a shift of sqrt(2) Phi^-1(P) pooled standard '
    f'deviations of our two groups (the normal location model): {_sd(0.583):.2f} SD for p = 0.583, {_sd(0.110):.2f} SD for '
    f'p = 0.110, {superiority_to_sd(DIRECTION_SUPERIORITY):.2f} SD for direction-only claims. '
    '**ours** also gives our P(a > b).',
    f'- **Verdict**, "a above b": *reproduced* when ours has the paper\'s sign and p < 0.05; '
    '*not reproduced* when ours has the opposite sign with p < 0.05, or when nothing is '
    f'detected although the power is >= {MIN_POWER:g}; otherwise *inconclusive* (not detected, '
    f'power < {MIN_POWER:g}). For the paper\'s "no significant difference" claims (Fig. 5: at or '
    'above lbest; Fig. 7: 3.3 m not below 1.2 m; Fig. 8: 1.2 m levels off): *reproduced* '
    'unless a is significantly below b. Table 2 is a computation: *reproduced* when our grid '
    "value rounds to the paper's one decimal.", '']


def _finals(runs, c, key='team_mean'):
    return np.asarray(finals(runs.get(c, []), key), dtype=float)


def _hist(runs, c, key):
    """(runs, iterations + 1) array, (0, 1) without runs."""
    rs = runs.get(c, [])
    if not rs:
        return np.zeros((0, 1))
    return np.array([[h[key] for h in r['history']] for r in rs], dtype=float)


def _diversity(runs, r):
    """Diversity per run and iteration, normalised by the across-run mean at the start."""
    a = _hist(runs, f'sim_model_b_r{r}', 'diversity')
    return a / a[:, 0].mean() if a.size else a


def _col(a, k):
    return a[:, k] if a.shape[0] else np.zeros(0)


def _specs(runs):
    """(section, id, claim, paper, a, b, kind, paper effect) for every claim of the paper."""
    P = 'p'
    D = ('direction',)
    t = {k: f'sim_team{k}_lbest' for k in (1, 2, 5, 10)}
    s = [('team-size', 'fig4_drop', 'ten-robot test: team 1 above team 10 (Fig. 4)', '~5 % drop',
          _finals(runs, t[1]), _finals(runs, t[10]), 'above', ('relative', 0.05)),
         ('team-size', 'fig4_alone_drop', 'single-robot test: team 1 above team 10 (Fig. 4)',
          'team 1 higher', _finals(runs, t[1], 'alone_mean'), _finals(runs, t[10], 'alone_mean'),
          'above', D)]
    for k in (1, 2, 5, 10):
        s.append(('team-size', f'fig4_alone_above_{k}',
                  f'team {k}: single-robot test above ten-robot test (Fig. 4)', 'higher',
                  _finals(runs, t[k], 'alone_mean'), _finals(runs, t[k]), 'above', D))
    for name, c, p in (('Model A', 'sim_model_a', 0.583), ('Model B (1.2 m)', 'sim_model_b_r1.2',
                                                          0.110)):
        s.append(('neighborhoods', f'fig5_{c}', f'{name} at or above lbest (Fig. 5)',
                  f'above, n.s., p = {p:.3f}', _finals(runs, c), _finals(runs, t[10]),
                  'not_below', (P, p)))
    b = {r: _finals(runs, f'sim_model_b_r{r}') for r in RANGES}
    for r in (0.3, 3.3, 5.0):
        s.append(('comm-range', f'fig6_best_vs_{r}', f'1.2 m above {r} m (Fig. 6: intermediate '
                  'best)', '1.2 m higher', b[1.2], b[r], 'above', D))
    for r in (0.8, 1.2):
        s.append(('comm-range', f'fig6_dip_{r}', f'dip at 1.0 m: {r} m above 1.0 m (Fig. 6)',
                  f'{r} m higher', b[r], b[1.0], 'above', D))
    s.append(('comm-range', 'fig6_5.0', '5.0 m below 3.3 m (Fig. 6)', '3.3 m higher', b[3.3],
              b[5.0], 'above', D))
    m = {r: _col(_hist(runs, f'sim_model_b_r{r}', 'mean'), -1) for r in (0.3, 1.2, 3.3)}
    for r in (1.2, 3.3):
        s.append(('swarm-mean', f'fig7_{r}_vs_0.3', f'swarm mean at the end: {r} m above 0.3 m '
                  '(Fig. 7)', f'{r} m higher', m[r], m[0.3], 'above', D))
    s.append(('swarm-mean', 'fig7_3.3_vs_1.2', 'swarm mean at the end: 3.3 m not below 1.2 m, '
              'both high (Fig. 7)', 'both high', m[3.3], m[1.2], 'not_below', D))
    d = {r: _diversity(runs, r) for r in (0.3, 1.2, 3.3)}
    n_it = max(a.shape[1] for a in d.values()) - 1
    s.append(('diversity', 'fig8_0.3', 'diversity 0.3 m: end above 2 x start (Fig. 8)',
              '> 2 x start', _col(d[0.3], -1), 2 * _col(d[0.3], 0), 'above', D))
    a33 = d[3.3]
    worst = 1 + int(np.argmax(a33[:, 1:].mean(axis=0))) if a33.shape[0] and n_it else 0
    s.append(('diversity', 'fig8_3.3', f'diversity 3.3 m: below start throughout (start above '
              f'its highest mean after it, iteration {worst}; Fig. 8)', '< start throughout',
              _col(a33, 0), _col(a33, worst), 'above', D))
    early, mid = max(1, round(n_it / 5)), max(1, n_it // 2)
    s.append(('diversity', 'fig8_1.2_rise', f'diversity 1.2 m rises early: iteration {early} '
              'above start (Fig. 8)', 'rises early', _col(d[1.2], early), _col(d[1.2], 0),
              'above', D))
    s.append(('diversity', 'fig8_1.2_level', f'diversity 1.2 m levels off: no significant rise '
              f'from iteration {mid} to the end (Fig. 8)', 'levels off', _col(d[1.2], mid),
              _col(d[1.2], -1), 'not_below', D))
    rl = _finals(runs, 'real_lbest')
    rb = {r: _finals(runs, f'real_model_b_r{r}') for r in (0.3, 1.0, 3.3)}
    s.append(('real-robot', 'fig10_b', 'real-robot setting: Model B (1.0 m) above lbest '
              '(Fig. 10)', 'B higher, n.s. (5 runs)', rb[1.0], rl, 'above', D))
    s.append(('real-robot', 'fig10_a', 'real-robot setting: lbest above Model A (Fig. 10)',
              'A lower, n.s. (5 runs)', rl, _finals(runs, 'real_model_a'), 'above', D))
    for r in (0.3, 3.3):
        s.append(('real-robot', f'fig11_vs_{r}', f'real-robot setting: 1.0 m above {r} m '
                  '(Fig. 11)', '1.0 m higher, n.s. (5 runs)', rb[1.0], rb[r], 'above', D))
    return s


def _test(spec):
    section, cid, text, paper, a, b, kind, eff = spec
    ma = float(a.mean()) if a.size else float('nan')
    diff = ma - float(b.mean()) if a.size and b.size else float('nan')
    p = mwu(a, b)
    if eff[0] == 'relative':
        shift, target = eff[1] * abs(ma), None
        size = f'{100 * eff[1]:g} %: shift {_fmt(shift)}'
    else:
        target = (p_to_superiority(eff[1], PAPER_RUNS, PAPER_RUNS) if eff[0] == 'p'
                  else DIRECTION_SUPERIORITY)
        d = superiority_to_sd(target)
        shift = d * pooled_sd(a, b)
        size = f'P(a>b) {target:.3f}, {d:.2f} SD: shift {_fmt(shift)}'
    power = mwu_power(a, b, shift, power_rng(cid))
    v, why = verdict(kind, diff, p, power)
    ours = f'{diff:+.3f}' if np.isfinite(diff) else 'nan'
    if eff[0] == 'relative' and np.isfinite(diff) and ma:
        ours += f' ({100 * diff / ma:+.1f} %)'
    if a.size and b.size:
        ours += f', P(a>b) {superiority(a, b):.2f}'
    return dict(section=section, id=cid, claim=text, paper=paper, ours=ours, effect=diff,
                p=p, power=power, shift=shift, superiority=target, size=size, runs=(a.size, b.size),
                verdict=v, reason=why)


def _table2():
    from dpso_robot.swarm_metrics import expected_neighbours
    out = []
    for r in RANGES:
        g = expected_neighbours(r, resolution=300)
        ok = round(g, 1) == PAPER_TABLE2[r]
        out.append(dict(section='neighbours', id=f'table2_{r}',
                        claim=f'expected neighbours at r = {r} m, grid (Table 2)',
                        paper=f'{PAPER_TABLE2[r]}', ours=f'{g:.2f}', effect=g, p=None, power=None,
                        shift=None, superiority=None, size='', runs=None,
                        verdict='reproduced' if ok else 'not reproduced',
                        reason=("rounds to the paper's value" if ok else
                                f"rounds to {round(g, 1)}, not the paper's {PAPER_TABLE2[r]}")))
    return out


def evaluate_claims(runs, sections=None):
    """The result dict of every claim (of the given report sections), in the report's order."""
    res = [_test(s) for s in _specs(runs) if sections is None or s[0] in sections]
    t2 = _table2() if sections is None or 'neighbours' in sections else []
    k = next((i for i, c in enumerate(res) if c['section'] == 'real-robot'), len(res))
    return res[:k] + t2 + res[k:]


def claims_table(results, section=None):
    """Markdown rows (all claims, or one section's)."""
    rows = ['| claim | paper | ours: a - b | U p | power (runs a + b; paper\'s effect as a '
            'shift) | verdict |', '|---|---|---|---|---|---|']
    for c in results:
        if section is not None and c['section'] != section:
            continue
        if c['p'] is None:
            pw, p = 'computation', '-'
        else:
            pw = (f'{_fmt(c["power"], 2)} ({c["runs"][0]} + {c["runs"][1]}; {c["size"]})')
            p = _fmt(c['p'])
        rows.append(f'| {c["claim"]} | {c["paper"]} | {c["ours"]} | {p} | {pw} | '
                    f'**{c["verdict"]}**: {c["reason"]} |')
    return rows + ['']


def verdict_counts(results):
    n = {}
    for c in results:
        n[c['verdict']] = n.get(c['verdict'], 0) + 1
    return ', '.join(f'{n.get(k, 0)} {k}' for k in ('reproduced', 'not reproduced',
                                                     'inconclusive'))
