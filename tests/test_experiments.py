"""Experiment campaigns (dpso_experiments.experiment) at a tiny size: outputs, resume, sharing."""
import csv
import os
import subprocess
import sys

import pytest

from dpso_experiments import experiment as ex

TINY = ['--runs', '2', '--iterations', '1', '--eval-seconds', '1', '--shuffle-seconds', '0.5',
        '--select-repeats', '1', '--final-test-repeats', '2', '--jobs', '1']

OUTPUTS = {
    'team-size': ['team_size.csv', 'team_size_summary.csv', 'fig4_team_size.png'],
    'neighborhoods': ['neighborhoods.csv', 'neighborhoods_summary.csv', 'fig5_neighborhoods.png'],
    'comm-range': ['comm_range.csv', 'comm_range_summary.csv', 'fig6_comm_range.png'],
    'swarm-mean': ['swarm_mean.csv', 'fig7_swarm_mean.png'],
    'diversity': ['diversity.csv', 'fig8_diversity.png'],
    'neighbours': ['table2_neighbours.csv'],
    'real-robot': ['real_neighborhoods.csv', 'real_comm_range.csv',
                   'fig10_real_neighborhoods.png', 'fig11_real_comm_range.png'],
}


@pytest.fixture(scope='module')
def shared_runs(tmp_path_factory):
    """One tiny campaign of every condition; each experiment's test copies its runs."""
    out = tmp_path_factory.mktemp('all')
    ex.main(['all', '--out', str(out)] + TINY)
    return out


def test_all_writes_every_output(shared_runs):
    for name, files in OUTPUTS.items():
        for f in files:
            p = shared_runs / f
            assert p.exists() and p.stat().st_size > 0, (name, f)
    rep = (shared_runs / 'report.md').read_text()
    for title in ('Fig. 4', 'Fig. 5', 'Fig. 6', 'Fig. 7', 'Fig. 8', 'Table 2', 'Fig. 10',
                  'Fig. 11'):
        assert title in rep
    assert '2 runs per condition' in rep and '1 PSO iterations' in rep
    assert 'p = ' in rep
    n = sum(len(fs) for _, _, fs in os.walk(shared_runs / 'runs'))
    assert n == 2 * len(ex.EXPERIMENTS['all']) == 2 * 16


@pytest.mark.parametrize('name', sorted(OUTPUTS))
def test_each_experiment_end_to_end(name, shared_runs, tmp_path, capsys):
    # reuse the shared run files (also checks that a NAME finds and reuses them)
    os.symlink(shared_runs / 'runs', tmp_path / 'runs')
    ex.main([name, '--out', str(tmp_path)] + TINY)
    err = capsys.readouterr().err
    k = 2 * len(ex.EXPERIMENTS[name])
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
    victim.unlink()
    capsys.readouterr()
    ex.main(args)
    err = capsys.readouterr().err
    assert '11 of 12 runs already done; running 1' in err
    for p in files:
        if p != victim:
            assert p.stat().st_mtime_ns == mtimes[p]
    assert victim.exists()
    # a truncated file (interrupted write from another tool) is redone too
    victim.write_text('{"config": ')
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
