"""A run's results across the processes of its phases (the launch path hands each phase's
findings to the next through OUT/state/results.json), the end protocol computed from the
records, the progress lines of a run whose output is not a terminal, and the results node's
refusal of a directory the launch file did not prepare."""
import io
import subprocess
import sys
import time
from types import SimpleNamespace

import pytest

from dpso_experiments import phases, run_nodes
from dpso_experiments.results import RunResults
from dpso_experiments.spec import SPEC


def _rec(phase, robot, particle, kind, perf, it=0):
    return dict(phase=phase, robot=robot, particle=particle, iteration=it, kind=kind,
                performance=perf, sim_time=1.0, weights=[float(particle)] * 24)


def _monitor(evaluations, history=(), best=None, phase_sim=None, rejected=None):
    return SimpleNamespace(evaluations=list(evaluations), history=lambda: list(history),
                           final_best=lambda: best, phase_sim=phase_sim or {},
                           rejected=rejected or {})


def _opts(**kw):
    return dict(SPEC.defaults(), robots=2, particles=2, final_test_repeats=2, **kw)


def test_what_one_phase_found_is_the_next_phases_start(tmp_path):
    o = _opts()
    (tmp_path / 'state').mkdir()
    learn = RunResults(str(tmp_path), o)
    learn.save()                                  # the launch file: nothing yet, the start
    wall0 = learn.wall0
    learned = [_rec('learn', 0, 0, 'select', 0.5), _rec('learn', 1, 1, 'select', 0.7)]
    hist = [dict(iteration=0, best=0.7, mean=0.6, diversity=None)]
    first = RunResults(str(tmp_path), o)
    first.load()
    first.monitor = _monitor(learned, hist, (0.7, 1, [1.0] * 24), {'learn': 50.0},
                             {'bad_signature': 2})
    first.save(done='learn')
    second = RunResults(str(tmp_path), o)
    second.load()
    assert abs(second.wall0 - wall0) < 0.05      # the run's start, not this process's
    tests = [_rec('alone', 0, -1, 'fixed', 0.4)]
    second.monitor = _monitor(tests, (), None, {'alone': 8.0}, {'bad_signature': 1})
    assert second.evaluations() == learned + tests
    assert second.history() == hist and second.best() == [0.7, 1, [1.0] * 24]
    assert second.phase_sim() == {'learn': 50.0, 'alone': 8.0}
    assert second.monitor_rejected() == {'bad_signature': 3}
    assert second.done_phases() == ['learn']
    assert second.selection()[0] == 1            # the highest selection mean


def test_the_end_protocol_from_the_records(tmp_path):
    r = RunResults(str(tmp_path), _opts())
    evals = [_rec('learn', 0, 0, 'select', 0.6), _rec('learn', 1, 1, 'select', 0.6),
             _rec('learn', 0, 0, 'select', 0.6), _rec('learn', 1, 1, 'select', 0.6)]
    # repeats x robots: run j is the mean over the robots of their j-th evaluation
    evals += [_rec('alone', 0, -1, 'fixed', x) for x in (0.2, 0.4, 0.9)]   # a third: ignored
    evals += [_rec('team', rb, -1, 'fixed', x) for rb, x in ((0, 0.1), (1, 0.3), (0, 0.5),
                                                              (1, 0.7))]
    r.monitor = _monitor(evals)
    best, means, weights = r.selection()
    assert best == 0 and means == {0: 0.6, 1: 0.6} and weights == [0.0] * 24  # tie: lowest
    final = r.final()
    assert final['alone_runs'] == pytest.approx([0.2, 0.4])
    assert final['team_runs'] == pytest.approx([0.2, 0.6])
    assert final['team_mean'] == pytest.approx(0.4) and final['selected_particle'] == 0
    with pytest.raises(RuntimeError, match='no final selection'):
        RunResults(str(tmp_path), _opts()).selection()


def test_progress_lines_at_each_iteration_and_at_the_end(monkeypatch):
    clock = [100.0]
    monkeypatch.setattr(time, 'monotonic', lambda: clock[0])
    out = io.StringIO()
    bar = phases.LineBar(40, 'learning', file=out)
    bar.update(0)                                          # the first line
    bar.set_postfix_str('iteration 1/2 best 0.5 mean 0.4')
    clock[0] += 1.0
    bar.update(16)                                         # a new iteration: a line
    bar.set_postfix_str('iteration 1/2 best 0.6 mean 0.5')
    clock[0] += 1.0
    bar.update(4)                                          # same iteration, 1 s later: none
    clock[0] += phases.LINE_EVERY
    bar.update(4)                                          # LINE_EVERY later: a line
    bar.update(4)                                          # just after it: none
    bar.close()                                            # the last state, not yet shown
    bar.close()                                            # nothing new: no line
    lines = out.getvalue().splitlines()
    assert lines[0] == 'learning: 0/40 evaluations (0 %)'
    assert lines[1].startswith('learning: 16/40 evaluations (40 %), ~') and \
        lines[1].endswith('iteration 1/2 best 0.5 mean 0.4')
    assert lines[2].startswith('learning: 24/40 evaluations (60 %)')
    assert lines[3].startswith('learning: 28/40 evaluations (70 %)')
    assert len(lines) == 4, lines


def test_the_results_node_refuses_an_unprepared_directory(processes, tmp_path):
    p = processes.start([sys.executable, '-m', 'dpso_experiments.results_node', '--ros-args',
                         '-p', f'out:={tmp_path}'], stdout=subprocess.PIPE,
                        stderr=subprocess.STDOUT, text=True)
    out, _ = p.communicate(timeout=60)
    assert p.returncode == 2, out
    assert 'bad options: out: no run options in' in out and 'Traceback' not in out, out
    assert run_nodes.options_path(str(tmp_path)) in out


def test_the_lockstep_holds_until_a_node_counts_a_break(tmp_path):
    """summary.json 'lockstep': the breaks the simulator and the robots counted
    (rejections.LockstepLog files), held only where there are none; None in realtime."""
    from dpso_common.rejections import LockstepLog
    o = _opts()
    state = tmp_path / 'state'
    state.mkdir()
    r = RunResults(str(tmp_path), o)
    clean = {'held': True, 'silenced': 0, 'started_without': 0, 'started_without_obstacles': 0,
             'started_without_relpos': 0, 'wait_timed_out': 0}
    assert r.lockstep() == clean and r.lockstep_warning() is None     # no files yet
    for name in ('arena_sim', 'robot_0', 'robot_1'):
        LockstepLog(run_nodes.lockstep_path(str(tmp_path), name)).write(force=True)
    assert r.lockstep() == clean                                       # files, no counts
    sim = LockstepLog(run_nodes.lockstep_path(str(tmp_path), 'arena_sim'))
    sim.count('silenced', 2)
    sim.write()
    robot = LockstepLog(run_nodes.lockstep_path(str(tmp_path), 'robot_1'))
    robot.count('wait_timed_out')
    robot.write()
    (state / 'lockstep_robot_0.json').write_text('{"lockstep": ')    # cut short: skipped
    assert r.lockstep() == dict(clean, held=False, silenced=2, wait_timed_out=1)
    assert 'silenced 2, wait_timed_out 1' in r.lockstep_warning()
    assert LockstepLog(run_nodes.lockstep_path(str(tmp_path), 'arena_sim')).counts == \
        {'silenced': 2}                                                # a restart goes on
    assert RunResults(str(tmp_path), _opts(mode='realtime')).lockstep() is None


def test_a_phase_that_hears_nothing_from_the_swarm_ends_instead_of_waiting(monkeypatch):
    """phases.watch: SILENCE s without a message ends the phase (Silent, a TimeoutError:
    exit code 4) rather than leaving the run to its timeout; messages keep it going."""
    monkeypatch.setattr(phases, 'SILENCE', 0.3)
    monkeypatch.setattr(phases, 'CHECK_PERIOD', 0.01)

    class Phase:
        checks = 0

        def done(self):
            return self.checks >= 60

        def progress(self):
            pass

        def close(self):
            pass

    def run(talking):
        mon, ph = SimpleNamespace(callbacks=0), Phase()

        def spin_once(timeout_sec):
            if talking and timeout_sec:     # one message per wait, none while draining
                mon.callbacks += 1
            time.sleep(min(timeout_sec, 0.01))

        def check():
            ph.checks += 1
        t0 = time.monotonic()
        phases.watch(SimpleNamespace(spin_once=spin_once), mon, ph, check)
        return time.monotonic() - t0

    assert run(True) > 0.3                  # 60 checks, longer than SILENCE: never silent
    with pytest.raises(phases.Silent, match='heard nothing from the robots for 0.3 s'):
        run(False)
    assert issubclass(phases.Silent, TimeoutError)


def test_the_progress_line_computes_no_diversity_while_the_swarm_learns(monkeypatch):
    """The learning phase's progress line (every SHOW_EVERY s) shows the last iteration's best
    and mean only: it computes no swarm diversity, whose first use imports scipy (0.7 s of CPU
    taken from the lockstep); the run's history still has it."""
    from dpso_experiments import protocol
    from dpso_experiments.monitor import SwarmMonitor
    m = SwarmMonitor.__new__(SwarmMonitor)      # its bookkeeping only, no ROS
    m.particles = 2
    m.bests = {0: {0: (0.2, 1, None), 1: (0.4, 1, None)}}
    m.positions = {0: {0: [0.0, 0.0], 1: [3.0, 4.0]}}
    m.evaluations, m.sim_time = [], SimpleNamespace(by_phase=lambda: {'learn': 12.0})
    assert m.history()[0]['diversity'] == 5.0
    ph = phases.Phase.__new__(phases.Phase)
    ph.m, ph.o, ph.phase = m, {'iterations': 5}, 'learn'
    ph.bar = phases.LineBar(total=10, desc='learning', file=io.StringIO())

    def no_diversity(positions):
        raise AssertionError('diversity computed for the progress line')
    monkeypatch.setattr(protocol, 'diversity', no_diversity)
    ph.progress()
    assert ph.bar.postfix == 'iteration 0/5 best 0.400 mean 0.300 sim 12s'


def test_an_earlier_run_in_out_is_moved_aside_whole_and_other_files_are_left(tmp_path):
    out = tmp_path / 'run'
    assert run_nodes.set_aside_earlier_run(out) is None            # no OUT yet
    out.mkdir()
    (out / 'notes.txt').write_text('mine')
    assert run_nodes.set_aside_earlier_run(out) is None            # not a run's: written into
    assert (out / 'notes.txt').read_text() == 'mine'
    for n, mark in enumerate(('state', 'summary.json'), 1):
        (out / mark).mkdir() if mark == 'state' else (out / mark).write_text('{}')
        assert run_nodes.set_aside_earlier_run(out) == f'{out}.{n}'
        assert not out.exists() and (tmp_path / f'run.{n}' / mark).exists()
        assert (tmp_path / f'run.{n}' / 'notes.txt').read_text() == 'mine'
        out.mkdir()
        (out / 'notes.txt').write_text('mine')


def test_the_monitor_counts_sim_time_from_the_simulators_clock():
    """A simulator killed between two of the robots' statuses (every 256 readings in lockstep)
    still has its whole time counted: the monitor also hears /clock; a late /clock of the dead
    simulator adds nothing to the new one's; /clock is not a message from the swarm."""
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock
    from dpso_experiments.monitor import SwarmMonitor
    from dpso_experiments.sim_time import SimTime
    m = SwarmMonitor.__new__(SwarmMonitor)      # its bookkeeping only, no ROS
    m.phase, m.sim_time, m.callbacks = 'learn', SimTime(), 0
    m.on_clock(Clock(clock=Time(sec=40, nanosec=960_000_000)))
    assert m.sim_seconds == pytest.approx(40.96)
    m.simulator_restarted()
    m.on_clock(Clock(clock=Time(sec=41, nanosec=0)))        # the dead one's, late
    m.on_clock(Clock(clock=Time(sec=1, nanosec=24_000_000)))
    assert m.sim_seconds == pytest.approx(40.96 + 1.024)
    assert m.callbacks == 0
