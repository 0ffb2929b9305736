"""Experiment campaigns (dpso_experiments.experiment) at a tiny size: outputs, resume, sharing,
the archive a report is regenerated from, and the claims' statistics (power, verdicts)."""
import csv
import gzip
import json
import os
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

from dpso_experiments import experiment as ex
from dpso_experiments import stats
from dpso_experiments.archive import archived

TINY = ['--runs', '2', '--iterations', '1', '--eval-seconds', '1', '--shuffle-seconds', '0.5',
        '--select-repeats', '1', '--final-test-repeats', '2', '--jobs', '1']
SHARED = TINY + ['--real-runs', '1']      # the real-robot-style conditions get one run each
N_SHARED = 2 * 24 + 1 * 5                # 24 simulated conditions, 5 real-robot-style ones

OUTPUTS = {
    'team-size': ['team_size.csv', 'team_size_summary.csv', 'fig4_team_size.png'],
    'neighborhoods': ['neighborhoods.csv', 'neighborhoods_summary.csv', 'fig5_neighborhoods.png'],
    'comm-range': ['comm_range.csv', 'comm_range_summary.csv', 'fig6_comm_range.png'],
    'swarm-mean': ['swarm_mean.csv', 'fig7_swarm_mean.png'],
    'diversity': ['diversity.csv', 'fig8_diversity.png'],
    'neighbours': ['table2_neighbours.csv'],
    'real-robot': ['real_neighborhoods.csv', 'real_comm_range.csv',
                   'fig10_real_neighborhoods.png', 'fig11_real_comm_range.png'],
    'shuffle': ['shuffle.csv', 'shuffle_summary.csv', 'fig_shuffle.png'],
    'swarm-size': ['swarm_size.csv', 'swarm_size_summary.csv', 'fig_swarm_size.png',
                   'fig_swarm_size_curves.png'],
    'continuous': ['continuous.csv', 'continuous_runs.csv', 'fig_continuous.png'],
}


@pytest.fixture(scope='module')
def shared_runs(tmp_path_factory):
    """One tiny campaign of every condition; each experiment's test copies its runs."""
    out = tmp_path_factory.mktemp('all')
    ex.main(['all', '--out', str(out)] + SHARED)
    return out


def test_all_writes_every_output(shared_runs):
    for name, files in OUTPUTS.items():
        for f in files:
            p = shared_runs / f
            assert p.exists() and p.stat().st_size > 0, (name, f)
    rep = (shared_runs / 'report.md').read_text()
    for title in ('Fig. 4', 'Fig. 5', 'Fig. 6', 'Fig. 7', 'Fig. 8', 'Table 2', 'Fig. 10',
                  'Fig. 11', 'Beyond the paper: what the shuffle is for',
                  'Beyond the paper: larger swarms',
                  'Beyond the paper: never-ending learning in a changing arena'):
        assert title in rep
    assert ('2 runs per simulated condition, 1 per real-robot-style condition' in rep
            and '1 PSO iterations' in rep)
    n = sum(len(fs) for _, _, fs in os.walk(shared_runs / 'runs'))
    assert n == N_SHARED and len(ex.EXPERIMENTS['all']) == 29
    # the counts line states what is on disk, condition by condition
    line = next(x for x in rep.splitlines() if x.startswith('Runs per condition: '))
    stated = dict(kv.split(': ') for kv in line[len('Runs per condition: '):].split(', '))
    on_disk = {c: str(len(os.listdir(shared_runs / 'runs' / c))) for c in ex.EXPERIMENTS['all']}
    assert stated == on_disk
    assert {v for c, v in stated.items() if c.startswith('real_')} == {'1'}
    assert {v for c, v in stated.items() if c.startswith('sim_')} == {'2'}


CLAIM_ROW = re.compile(r'^\| (.+?) \| .+ \| '
                       r'\*\*(reproduced|not reproduced|inconclusive)\*\*: .+ \|$')


def test_claims_table_one_row_per_claim(shared_runs):
    rep = (shared_runs / 'report.md').read_text()
    glance = rep.split('## At a glance')[1].split('### How the claims are tested')[0]
    rows = [CLAIM_ROW.match(x) for x in glance.splitlines() if x.startswith('| ') and
            not x.startswith('| claim')]
    assert rows and all(rows)
    claims = [m.group(1) for m in rows]
    for fig in ('Fig. 4', 'Fig. 5', 'Fig. 6', 'Fig. 7', 'Fig. 8', 'Table 2', 'Fig. 10', 'Fig. 11'):
        assert any(fig + ')' in c or fig + ';' in c for c in claims), fig
    # each claim also appears once in its own section
    rest = rep.split('### How the claims are tested')[1]
    for c in claims:
        assert sum(1 for x in rest.splitlines() if x.startswith(f'| {c} |')) == 1, c
    # Table 2 is a computation: reproduced exactly where our grid rounds to the paper's value
    for r in csv.DictReader(open(shared_runs / 'table2_neighbours.csv')):
        same = round(float(r['grid_point']), 1) == float(r['paper'])
        row = next(x for x in rep.splitlines()
                   if x.startswith(f'| expected neighbours at r = {float(r["radius"])} m'))
        assert ('**reproduced**' in row) == same and ('**not reproduced**' in row) != same


@pytest.mark.parametrize('name', sorted(OUTPUTS))
def test_each_experiment_end_to_end(name, shared_runs, tmp_path, capsys):
    # reuse the shared run files (also checks that a NAME finds and reuses them)
    os.symlink(shared_runs / 'runs', tmp_path / 'runs')
    ex.main([name, '--out', str(tmp_path)] + SHARED)
    err = capsys.readouterr().err
    k = sum(1 if c.startswith('real_') else 2 for c in ex.EXPERIMENTS[name])
    assert f'{k} of {k} runs already done; running 0' in err
    for f in OUTPUTS[name] + ['report.md']:
        assert (tmp_path / f).stat().st_size > 0
    rep = (tmp_path / 'report.md').read_text()
    assert rep.startswith(f'# DPSO reproduction: {name}')


def test_table2_values(shared_runs):
    rows = list(csv.DictReader(open(shared_runs / 'table2_neighbours.csv')))
    assert [float(r['radius']) for r in rows] == [0.3, 0.8, 1.0, 1.2, 3.3, 5.0]
    for r in rows:
        assert abs(float(r['grid_point']) - float(r['paper'])) < 0.25
    assert float(rows[-1]['true_mean']) == 9.0


def test_resume_skips_finished_runs(tmp_path, capsys):
    args = ['neighbours', '--out', str(tmp_path)] + TINY[:-2] + ['--jobs', '1']
    ex.main(args)
    files = sorted((tmp_path / 'runs').rglob('*.json'))
    assert len(files) == 2 * 6
    mtimes = {p: p.stat().st_mtime_ns for p in files}
    victim = files[3]
    kept = json.loads(victim.read_text())
    victim.unlink()
    capsys.readouterr()
    ex.main(args)       # restored from the archive the first invocation wrote
    assert '12 of 12 runs already done; running 0' in capsys.readouterr().err
    assert json.loads(victim.read_text()) == archived(kept) and 'evaluations' in kept
    victim.unlink()
    shutil.rmtree(tmp_path / 'archive')     # as after an interrupted first invocation
    ex.main(args)
    err = capsys.readouterr().err
    assert '11 of 12 runs already done; running 1' in err
    for p in files:
        if p != victim:
            assert p.stat().st_mtime_ns == mtimes[p]
    assert victim.exists()
    # a truncated file (interrupted write from another tool) is redone too
    victim.write_text('{"config": ')
    shutil.rmtree(tmp_path / 'archive')
    ex.main(args)
    assert '11 of 12 runs already done; running 1' in capsys.readouterr().err
    # other settings -> other runs
    ex.main(['neighbours', '--out', str(tmp_path), '--runs', '1', '--iterations', '2']
            + TINY[4:])
    assert '0 of 6 runs already done; running 6' in capsys.readouterr().err


def test_process_pool_path(tmp_path):
    env = dict(os.environ)
    r = subprocess.run([sys.executable, '-m', 'dpso_experiments.experiment', 'swarm-mean',
                        '--out', str(tmp_path)] + TINY[:-2] + ['--jobs', '2', '--runs', '1'],
                       env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / 'fig7_swarm_mean.png').exists()
    assert len(list((tmp_path / 'runs').rglob('*.json'))) == 3
    assert not list((tmp_path / 'runs').rglob('.tmp-*'))
    for p in (tmp_path / 'runs').rglob('*.json'):
        assert p.stat().st_mode & 0o777 == 0o644


# ----------------------------------------------------------------------------- archive, manifest
def test_archive_round_trip(shared_runs, tmp_path, capsys):
    out = tmp_path / 'report'
    shutil.copytree(shared_runs, out)
    m = json.loads((out / 'manifest.json').read_text())
    # every run is archived once, with the sha256 of its line, and equals its run file
    listed = m['archive']['conditions']
    assert sum(len(v) for v in listed.values()) == N_SHARED
    run = json.loads((out / 'runs' / 'sim_model_a' / '1.json').read_text())
    with gzip.open(out / 'archive' / 'sim_model_a.jsonl.gz') as f:
        lines = f.read().splitlines()
    assert [json.loads(x)['config']['seed'] for x in lines] == [0, 1]
    assert json.loads(lines[1]) == archived(run) != run       # less the evaluations
    shutil.rmtree(out / 'runs')
    capsys.readouterr()
    ex.main(['all', '--report-only', '--out', str(out)])       # options from manifest.json
    assert 'no runs/ directory: reading the archive' in capsys.readouterr().err
    assert (out / 'report.md').read_bytes() == (shared_runs / 'report.md').read_bytes()
    for f in ('team_size.csv', 'comm_range_summary.csv', 'diversity.csv', 'manifest.json'):
        assert (out / f).read_bytes() == (shared_runs / f).read_bytes(), f
    # the same campaign command restores its runs from the archive instead of redoing them
    ex.main(['all', '--out', str(out)] + SHARED)
    assert f'{N_SHARED} of {N_SHARED} runs already done; running 0' in capsys.readouterr().err
    assert json.loads((out / 'runs' / 'sim_model_a' / '1.json').read_text()) == archived(run)
    # an archived run that differs from the manifest is refused with a clear error
    shutil.rmtree(out / 'runs')
    bad = json.loads(lines[1])
    bad['final']['team_mean'] += 0.1
    with gzip.open(out / 'archive' / 'sim_model_a.jsonl.gz', 'wb') as f:
        f.write(lines[0] + b'\n' + json.dumps(bad).encode() + b'\n')
    with pytest.raises(ValueError, match='sim_model_a.jsonl.gz line 2 .*sha256'):
        ex.main(['all', '--report-only', '--out', str(out)])


def test_manifest_sums_wall_time_over_resumed_invocations(tmp_path):
    args = ['swarm-mean', '--out', str(tmp_path)] + TINY
    ex.main(args)
    ex.main(args)                 # nothing left to run: not an invocation of the campaign
    ex.main(['swarm-mean', '--out', str(tmp_path), '--runs', '3'] + TINY[2:])
    m = json.loads((tmp_path / 'manifest.json').read_text())
    inv = m['invocations']
    assert [i['runs_done'] for i in inv] == [6, 3]
    assert m['options']['runs'] == 3
    assert m['wall_seconds'] == pytest.approx(sum(i['wall_seconds'] for i in inv), abs=0.11)
    rep = (tmp_path / 'report.md').read_text()
    assert f'**{m["wall_seconds"]:.0f} s wall** in all (2 invocations' in rep
    assert inv[-1]['command'] in rep
    assert inv[-1]['command'].startswith('scripts/experiment swarm-mean --out ')
    head = subprocess.run(['git', 'rev-parse', 'HEAD'], capture_output=True, text=True,
                          cwd=os.path.dirname(ex.__file__))
    if head.returncode == 0:                  # the code commit the campaign ran
        assert inv[-1]['code_commit'] == head.stdout.strip()
        assert inv[-1]['code_commit'][:12] in rep
    # a report of another configuration leaves the campaign's record alone
    before = (tmp_path / 'manifest.json').read_bytes()
    ex.main(['swarm-mean', '--report-only', '--out', str(tmp_path), '--iterations', '2'])
    assert (tmp_path / 'manifest.json').read_bytes() == before
    assert 'Campaign: not recorded' in (tmp_path / 'report.md').read_text()
    # another run configuration is another campaign
    ex.main(['swarm-mean', '--out', str(tmp_path), '--runs', '1', '--iterations', '2']
            + TINY[4:])
    inv = json.loads((tmp_path / 'manifest.json').read_text())['invocations']
    assert len(inv) == 1 and inv[0]['runs_done'] == 3


# ----------------------------------------------------------------------------- power, verdicts
def test_power_against_known_answers():
    rng = np.random.default_rng(7)
    x, y = rng.normal(size=64), rng.normal(size=64)
    sd = np.sqrt((x.var(ddof=1) + y.var(ddof=1)) / 2)
    # a shift of 3 SD is detected every time; none, at about alpha (two-sided)
    assert stats.mwu_power(x, y, 3 * sd, np.random.default_rng(1)) > 0.999
    assert abs(stats.mwu_power(x, y, 0.0, np.random.default_rng(2)) - 0.05) < 0.02
    # normal shift of 0.5 SD at 64 + 64: t-test power 0.80, U test about 0.78 (ARE 3 / pi)
    assert 0.70 < stats.mwu_power(x, y, 0.5 * sd, np.random.default_rng(3)) < 0.87
    # power grows with the run count
    x2, y2 = rng.normal(size=16), rng.normal(size=16)
    assert stats.mwu_power(x2, y2, 0.5, np.random.default_rng(4)) < 0.5
    # the direction-only effect is the one 100 + 100 runs detect half the time (normal data)
    from dpso_experiments.claims import DIRECTION_SUPERIORITY
    from scipy.stats import norm
    q = norm.ppf((np.arange(100) + 0.5) / 100)
    d = stats.superiority_to_sd(DIRECTION_SUPERIORITY) * stats.pooled_sd(q, q)
    assert 0.42 < stats.mwu_power(q, q, d, np.random.default_rng(6)) < 0.58
    # too few runs: unknown
    assert np.isnan(stats.mwu_power([1.0], [1.0, 2.0], 1.0, np.random.default_rng(5)))


def test_paper_effect_from_its_p_value_and_as_a_shift():
    from scipy.stats import mannwhitneyu, norm
    # the p-value a superiority gives at 100 + 100 runs inverts p_to_superiority
    for p in (0.05, 0.110, 0.583):
        ps = stats.p_to_superiority(p, 100, 100)
        u = ps * 100 * 100
        z = (u - 5000) / np.sqrt(100 * 100 * 201 / 12)
        assert 2 * norm.sf(z) == pytest.approx(p, rel=1e-9)
    assert stats.p_to_superiority(0.05, 100, 100) == pytest.approx(0.580, abs=5e-4)
    # the shift imposed for P(a > b) = q gives that superiority between normal samples
    rng = np.random.default_rng(8)
    x, y = rng.normal(0, 2, size=3000), rng.normal(0, 2, size=3000)
    s = stats.superiority_to_sd(0.58) * stats.pooled_sd(x, y)
    assert stats.pooled_sd(x, y) == pytest.approx(2.0, rel=0.03)
    assert stats.superiority(x - x.mean() + s, y - y.mean()) == pytest.approx(0.58, abs=0.01)
    # and at 100 + 100 runs the U test's p-value of that superiority is the one it came from
    q = stats.p_to_superiority(0.110, 100, 100)
    xs = norm.ppf((np.arange(100) + 0.5) / 100)          # evenly spread normal quantiles
    ys = xs[::-1] - stats.superiority_to_sd(q)
    assert mannwhitneyu(xs, ys).pvalue == pytest.approx(0.110, abs=0.01)


@pytest.mark.parametrize('kind, effect, p, power, want', [
    ('above', +0.03, 0.01, 0.9, 'reproduced'),          # paper's sign, significant
    ('above', -0.03, 0.01, 0.9, 'not reproduced'),      # opposite sign, significant
    ('above', +0.01, 0.30, 0.85, 'not reproduced'),     # well powered, not detected
    ('above', +0.01, 0.30, 0.40, 'inconclusive'),       # under-powered, not detected
    ('above', -0.01, 0.30, float('nan'), 'inconclusive'),
    ('above', +0.03, float('nan'), 0.9, 'inconclusive'),  # no test possible
    ('not_below', -0.02, 0.30, 0.1, 'reproduced'),      # no significant difference
    ('not_below', +0.05, 0.001, 0.1, 'reproduced'),     # significantly above: at or above
    ('not_below', -0.05, 0.001, 0.1, 'not reproduced'),  # significantly below
])
def test_verdict_rules(kind, effect, p, power, want):
    v, why = stats.verdict(kind, effect, p, power)
    assert v == want and why


def test_verdict_boundaries():
    assert stats.verdict('above', 0.01, 0.05, 0.5)[0] == 'inconclusive'      # p < alpha strictly
    assert stats.verdict('above', 0.01, 0.2, 0.8)[0] == 'not reproduced'     # power >= 0.8
    with pytest.raises(ValueError):
        stats.verdict('below', 0.0, 0.5, 0.5)


def test_interrupted_campaign_counts_both_invocations(tmp_path, monkeypatch):
    from dpso_experiments import campaign
    real_task, calls = campaign._task, []

    def task(t):        # Ctrl-C arrives during the third batch (a batch: one condition's 2 seeds)
        calls.append(t)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real_task(t)

    monkeypatch.setattr(campaign, '_task', task)
    args = ['swarm-mean', '--out', str(tmp_path)] + TINY
    with pytest.raises(SystemExit) as e:
        ex.main(args)
    assert e.value.code == 130
    inv = json.loads((tmp_path / 'manifest.json').read_text())['invocations']
    assert [(i['runs_done'], i['interrupted']) for i in inv] == [(4, True)]
    ex.main(args)
    m = json.loads((tmp_path / 'manifest.json').read_text())
    assert [(i['runs_done'], i['interrupted']) for i in m['invocations']] == [(4, True),
                                                                              (2, False)]
    rep = (tmp_path / 'report.md').read_text()
    assert f'**{m["wall_seconds"]:.0f} s wall** in all (2 invocations: the campaign was resumed' \
        in rep
    assert ('Runs per condition: sim_model_b_r0.3: 2, sim_model_b_r1.2: 2, '
            'sim_model_b_r3.3: 2') in rep


def test_runs_made_before_a_config_field_existed_stay_valid():
    """A field added to RunConfig later (test_shuffle) at its default means what the code did
    before it: the committed 100-run campaign is not redone. At another value it is another run."""
    from dataclasses import asdict
    from dpso_experiments.campaign import _same
    from dpso_experiments.engine import RunConfig
    cfg = RunConfig(seed=4)
    old = {'config': {k: v for k, v in asdict(cfg).items() if k != 'test_shuffle'}}
    assert _same(old, cfg)
    assert not _same(old, RunConfig(seed=4, test_shuffle='reposition'))
    assert not _same(old, RunConfig(seed=5))
    assert not _same({'config': dict(old['config'], unknown=1)}, cfg)


def test_iterations_to_rise():
    from dpso_experiments.swarm_size import iterations_to_rise
    h = [{'mean': v} for v in (0.2, 0.5, 0.65, 0.7, 0.7)]
    assert iterations_to_rise(h) == 2            # 0.2 + 0.9 * 0.5 = 0.65 first reached at 2
    assert iterations_to_rise([{'mean': 0.5}, {'mean': 0.4}]) == 0     # never rose


def test_swarm_size_conditions_are_the_papers_world_scaled():
    from dpso_experiments.campaign import CONDITIONS, swarm_condition
    for n in (20, 50, 100):
        for nb in ('lbest', 'model_a', 'model_b'):
            c = CONDITIONS[swarm_condition(n, nb)]
            assert c['robots'] == c['particles'] == n and c['neighborhood'] == nb
            assert c.get('radius', 1.2) == 1.2
    # ten particles are the Fig. 5 runs themselves (no second copy of the same condition)
    assert [swarm_condition(10, nb) for nb in ('lbest', 'model_a', 'model_b')] == \
        ex.EXPERIMENTS['neighborhoods']


@pytest.mark.parametrize('name', ['shuffle', 'swarm-size'])
def test_beyond_the_paper_at_two_iterations(name, tmp_path):
    """`--runs 1 --iterations 2` of each beyond-the-paper experiment, as a user would run it
    (short evaluations so the suite stays quick)."""
    ex.main([name, '--out', str(tmp_path), '--runs', '1', '--iterations', '2',
             '--eval-seconds', '1', '--shuffle-seconds', '0.5', '--select-repeats', '1',
             '--final-test-repeats', '1', '--jobs', '1'])
    for c in ex.EXPERIMENTS[name]:
        r = json.loads(next((tmp_path / 'runs' / c).glob('*.json')).read_text())
        assert [h['iteration'] for h in r['history']] == [0, 1, 2]
        assert 0.0 < r['final']['team_mean'] <= 1.0
    for f in OUTPUTS[name]:
        assert (tmp_path / f).stat().st_size > 0


@pytest.mark.parametrize('condition, experiment, paper_hours', [
    ('sim_swarm100_lbest', 'swarm-size', 0.0),    # beyond the paper: not in its figures' hours
    ('real_lbest', 'real-robot', 10.0),           # 20 runs of 1 cpu h on 2 cores
])
def test_campaign_bench_hours(condition, experiment, paper_hours):
    """scripts/bench campaign's sums: runs x cost per run over the cores, per experiment, for the
    paper's own figures and for everything; the last line is the issue's figure."""
    from dpso_experiments.bench_campaign import report
    from dpso_experiments.campaign import EXPERIMENTS, is_real
    cost = {c: 3600.0 if c == condition else 0.0 for c in EXPERIMENTS['all']}
    lines = report(cost, {c: 1 for c in cost}, 100, 20, 2, 1.0)
    want = (20 if is_real(condition) else 100) / 2
    value = {ln.split(':')[0]: float(ln.split(':')[1].split()[0]) for ln in lines}
    assert lines[-1] == f'paper_campaign_wall_hours: {want:.2f} h'
    assert value['paper_campaign_cpu_hours'] == 2 * want
    assert value[f'experiment {experiment}'] == want
    assert value['paper_figures_wall_hours'] == paper_hours
    assert value['experiment team-size'] == 0.0
