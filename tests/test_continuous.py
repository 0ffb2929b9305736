"""Never-ending learning in a changing arena (dpso_experiments.continuous): the engine's
continuous and fixed-through runs, `scripts/experiment continuous` at a tiny size, and
`scripts/run --continuous` end to end on the ROS path."""
import collections
import csv
import json
import subprocess
import sys

import numpy as np
import pytest

from dpso_common.config import ConfigError
from dpso_common.khepera import CONTROL_DT
from dpso_robot.agent import segment_steps
from dpso_experiments import campaign, continuous, experiment as ex, protocol, run
from dpso_experiments.engine import RunConfig, run_batch

TINY = dict(iterations=4, eval_seconds=2.0, shuffle_seconds=0.5, final_select_repeats=1,
            final_test_repeats=1, obstacles_at=2, obstacles_move_at=3)


def test_iterations_of_a_robots_evaluations():
    # one particle per robot: 1 evaluation in iteration 0, then 2 per iteration
    assert [continuous.iteration_of(e) for e in range(7)] == [0, 1, 1, 2, 2, 3, 3]
    # two particles per robot: 2, then 4 per iteration
    assert [continuous.iteration_of(e, 2) for e in range(7)] == [0, 0, 1, 1, 1, 1, 2]


def test_learning_and_fixed_runs_see_the_same_changes_at_the_same_times():
    learn = run_batch([RunConfig(continuous=True, seed=3, **TINY)])[0]
    fixed, plain = run_batch([RunConfig(seed=3, fixed_through=4, **dict(TINY, iterations=2)),
                              RunConfig(seed=3, **dict(TINY, iterations=2))])
    assert 'final' not in learn                       # no end protocol
    assert {e['kind'] for e in learn['evaluations']} == {'new', 'best'}
    lc, fc = learn['continuous']['changes'], fixed['fixed_through']['changes']
    assert [c['iteration'] for c in lc] == [c['iteration'] for c in fc] == [2, 3]
    assert [c['sim_seconds'] for c in lc] == [c['sim_seconds'] for c in fc]
    assert [c['obstacles'] for c in lc] == [c['obstacles'] for c in fc]
    plan = RunConfig(continuous=True, seed=3, **TINY).arena_schedule()
    assert lc[0]['obstacles'] == plan[2].round(6).tolist()
    # a change at j lands where iteration j - 1's exchange window opens: after its evaluations
    ev, sh = segment_steps(2.0, CONTROL_DT), segment_steps(0.5, CONTROL_DT)
    assert lc[0]['sim_seconds'] == pytest.approx((3 * ev + 2 * sh) * CONTROL_DT)
    for c in lc:       # the step at which every robot has finished iteration j - 1
        assert c['sim_seconds'] == learn['history'][c['iteration'] - 1]['sim_seconds']
    # per iteration: the mean of its evaluations; history's mean is the personal bests'
    means = learn['continuous']['iteration_means']
    assert [m['iteration'] for m in means] == list(range(5))
    for m in means:
        got = [e['performance'] for e in learn['evaluations'] if e['iteration'] == m['iteration']]
        assert m['mean'] == pytest.approx(np.mean(got)) and m['count'] == len(got)
    # the fixed controller is the finished run's (its numbers untouched by the comparison)
    def sim(hist):
        return [{k: v for k, v in h.items() if k != 'wall_seconds'} for h in hist]
    assert fixed['final'] == plain['final'] and sim(fixed['history']) == sim(plain['history'])
    assert [m['iteration'] for m in fixed['fixed_through']['iteration_means']] == list(range(5))


def test_bad_continuous_configs_are_refused():
    with pytest.raises(ConfigError, match='obstacles_move_at'):
        RunConfig(continuous=True, **dict(TINY, obstacles_move_at=9))
    with pytest.raises(ConfigError, match='do not fit'):
        RunConfig(continuous=True, **dict(TINY, obstacles=60, obstacle_radius=0.5))
    with pytest.raises(ValueError, match='exclude'):
        RunConfig(continuous=True, fixed_through=4, **TINY)


def test_the_schedule_scales_with_the_campaign_iterations():
    assert campaign.continuous_schedule(50) == (100, 40, 70)
    assert campaign.continuous_schedule(2) == (4, 2, 3)
    assert campaign.continuous_schedule(1) == (2, 1, 2)
    opts = dict(ex.DEFAULTS, real_runs=1)
    learn = campaign.run_config('sim_continuous_learning', 0, opts)
    fixed = campaign.run_config('sim_continuous_fixed', 0, opts)
    assert (learn.iterations, learn.continuous, learn.final) == (100, True, False)
    assert (fixed.iterations, fixed.fixed_through, fixed.final) == (50, 100, True)
    # the fixed condition's learning is the ten-robot lbest run of Fig. 4, the same seed
    base = campaign.run_config('sim_team10_lbest', 0, opts)
    assert campaign._same({'config': {k: v for k, v in vars(fixed).items()
                                      if k != 'fixed_through'}}, base)


def test_scripts_experiment_continuous_end_to_end(tmp_path):
    out = tmp_path / 'continuous'
    ex.main(['continuous', '--out', str(out), '--runs', '1', '--iterations', '2',
             '--eval-seconds', '1', '--shuffle-seconds', '0.5', '--select-repeats', '1',
             '--final-test-repeats', '2', '--jobs', '1'])
    for f in ('continuous.csv', 'continuous_runs.csv', 'fig_continuous.png', 'report.md'):
        assert (out / f).stat().st_size > 0, f
    rows = list(csv.DictReader(open(out / 'continuous.csv')))
    assert [int(r['iteration']) for r in rows] == list(range(5))     # 2 x 2 iterations
    learn = json.load(open(out / 'runs' / 'sim_continuous_learning' / '0.json'))
    assert [c['iteration'] for c in learn['continuous']['changes']] == [2, 3]
    got = [float(r['learning swarm (evaluations) mean']) for r in rows]
    assert got == pytest.approx([m['mean'] for m in learn['continuous']['iteration_means']],
                                rel=1e-5)
    per_run = list(csv.DictReader(open(out / 'continuous_runs.csv')))
    assert collections.Counter((r['condition'], r['change']) for r in per_run) == {
        ('sim_continuous_learning', '2'): 1, ('sim_continuous_learning', '3'): 1,
        ('sim_continuous_fixed', '2'): 1, ('sim_continuous_fixed', '3'): 1}
    rep = (out / 'report.md').read_text()
    assert 'never-ending learning in a changing arena' in rep and 'drop (before' in rep
    # resumable: the same command runs nothing again
    before = (out / 'runs' / 'sim_continuous_learning' / '0.json').stat().st_mtime_ns
    ex.main(['continuous', '--out', str(out), '--runs', '1', '--iterations', '2',
             '--eval-seconds', '1', '--shuffle-seconds', '0.5', '--select-repeats', '1',
             '--final-test-repeats', '2', '--jobs', '1'])
    assert (out / 'runs' / 'sim_continuous_learning' / '0.json').stat().st_mtime_ns == before


@pytest.mark.parametrize('argv, says', [
    (['--continuous'], 'obstacles_move_at (70) <= iterations (10)'),
    (['--continuous', '--iterations', '20', '--obstacles-at', '10', '--obstacles-move-at', '10'],
     'obstacles_at (10) < obstacles_move_at (10)'),
    (['--continuous', '--iterations', '100', '--obstacles', '60', '--obstacle-radius', '0.5'],
     'do not fit'),
    (['--obstacle-radius', '0'], '--obstacle-radius: 0.0 is out of range'),
    (['--obstacles', '0'], '--obstacles: 0 is out of range'),
])
def test_bad_continuous_flags_are_one_line_and_exit_2(capsys, argv, says):
    with pytest.raises(SystemExit) as e:
        run.parse_args(argv)
    lines = capsys.readouterr().err.strip().splitlines()
    assert e.value.code == 2 and len(lines) == 1 and says in lines[0], lines


def test_scripts_run_continuous_on_the_ros_path(ros_env, tmp_path):
    """scripts/run --continuous: no end protocol, both changes landed by the simulator after
    the evaluations of the iteration before, at the engine's steps (so the run is the
    engine's, score for score), and the per-iteration performance written."""
    out = tmp_path / 'run'
    robots, iters, seed = 2, 3, 5
    cmd = [sys.executable, '-m', 'dpso_experiments.run', '--continuous', '--robots', str(robots),
           '--particles', str(robots), '--iterations', str(iters), '--eval-seconds', '1.0',
           '--shuffle-seconds', '1.0', '--obstacles-at', '1', '--obstacles-move-at', '2',
           '--obstacles', '3', '--seed', str(seed), '--step-timeout', '10', '--out', str(out)]
    p = subprocess.run(cmd, env=ros_env, capture_output=True, text=True, timeout=240,
                       start_new_session=True)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    s = json.load(open(out / 'summary.json'))
    assert s['status'] == 'completed' and s['final'] is None
    with open(out / 'evaluations.csv') as fh:
        evs = list(csv.DictReader(fh))
    assert collections.Counter(r['kind'] for r in evs) == {'new': robots * (1 + iters),
                                                           'best': robots * iters}
    plan = continuous.schedule(seed, 1, 2, 3, 0.1, 0.06)
    ch = s['continuous']['changes']
    assert [c['iteration'] for c in ch] == [1, 2]
    for c in ch:
        assert c['obstacles'] == plan[c['iteration']].round(6).tolist()
        ends = [float(r['sim_time']) for r in evs if int(r['iteration']) == c['iteration'] - 1]
        assert c['sim_seconds'] >= max(ends) - 1e-6
    rows = list(csv.DictReader(open(out / 'continuous.csv')))
    assert [int(r['iteration']) for r in rows] == list(range(iters + 1))
    for r in rows:
        got = [float(e['performance']) for e in evs if e['iteration'] == r['iteration']]
        assert float(r['evaluations_mean']) == pytest.approx(np.mean(got))
    assert [int(r['changes_landed']) for r in rows] == [0, 1, 2, 2]
    # in lockstep the changes land at the engine's steps: the engine's run, score for score
    ref = run_batch([RunConfig(robots=robots, particles=robots, iterations=iters,
                               eval_seconds=1.0, shuffle_seconds=1.0, seed=seed, continuous=True,
                               obstacles_at=1, obstacles_move_at=2, obstacles=3)])[0]
    assert [c['sim_seconds'] for c in ch] == pytest.approx(
        [c['sim_seconds'] for c in ref['continuous']['changes']], abs=1e-9)
    for r in range(robots):
        want = [(e['iteration'], e['kind'], e['performance']) for e in ref['evaluations']
                if e['robot'] == r]
        got = [(int(e['iteration']), e['kind'], float(e['performance'])) for e in evs
               if int(e['robot']) == r]
        assert sorted(got) == sorted(want), r


def test_a_restarted_simulator_gets_the_arena_changes_again(ros_env, processes, tmp_path):
    """--continuous with --on-child-exit restart, the simulator killed after the posts appeared:
    the new one (sim time 0, no post) gets the posts in force at once and the move still to
    come later, so the swarm learns on in the arena it had and sees the move. (In lockstep the
    new simulator also waits for them: without them it would never step.)"""
    import os
    import re
    import signal
    from run_files import read_json, wait_for
    out, cfg = tmp_path / 'run', tmp_path / 'realtime.yaml'
    cfg.write_text('mode: realtime\nrealtime_factor: 2.0\ncmd_timeout: 1.0\n')
    cmd = [sys.executable, '-m', 'dpso_experiments.run', '--config', str(cfg), '--continuous',
           '--robots', '2', '--particles', '2', '--iterations', '5', '--eval-seconds', '2.0',
           '--shuffle-seconds', '1.0', '--obstacles-at', '1', '--obstacles-move-at', '4',
           '--obstacles', '3', '--seed', '7', '--on-child-exit', 'restart', '--out', str(out)]
    run = processes.start(cmd, log_path=str(tmp_path / 'run.log'))
    sim_log = out / 'logs' / 'arena_sim.log'
    landed = re.compile(r'obstacles at sim time ([0-9.]+) s: 3 post')
    try:
        wait_for(lambda: sim_log.exists() and landed.search(sim_log.read_text()), 120,
                 'the posts', run)
        os.killpg(read_json(out / 'pids.json')['arena_sim'], signal.SIGKILL)
        rc = run.wait(timeout=180)
    finally:
        processes.stop_run(run)
    assert rc == 0, (tmp_path / 'run.log').read_text()[-3000:]
    s = json.load(open(out / 'summary.json'))
    assert s['status'] == 'completed' and s['restarts'] == {'arena_sim': 1}
    assert [c['iteration'] for c in s['continuous']['changes']] == [1, 4]
    before, after = sim_log.read_text().split('restarting it with the same arguments')
    assert len(landed.findall(before)) == 1           # the posts appeared; then the kill
    times = [float(t) for t in landed.findall(after)]
    # sim time counts both simulators': together at least every evaluation and shuffle of the
    # plan (the new one alone covers only what was left, from the robots' checkpoints)
    plan = max(protocol.evaluation_plan(2, 2, 5))
    assert s['sim_seconds'] >= plan * (2.0 + 1.0), s['sim_seconds']
    # the new simulator: the posts again as soon as it is up (it runs in real time: when the
    # orchestrator has found its service), then the move, later
    assert len(times) == 2 and times[0] < times[1], after[-2000:]
