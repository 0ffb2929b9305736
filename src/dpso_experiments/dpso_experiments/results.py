"""A distributed run's results, across its phases: summary.json, evaluations.csv, history.csv,
the plots and the pictures in OUT. scripts/run (swarm_run.py) keeps one monitor for the whole
run; the launch path (results_node.py) has one process per phase, each handing what it found on
to the next through OUT/state/results.json (save / load). Either way the same files come out.
The end protocol's selection and tests are computed from the evaluation records here."""
import csv
import json
import os
import time

from dpso_common.rejections import LockstepLog
from dpso_robot.agent import selection_means

from . import pose_log, protocol, run_nodes, trajectories

STATE = 'results.json'      # in OUT/state: what the phases so far found (the launch path)


class RunResults:
    def __init__(self, out, opts, wall0=None):
        self.out, self.o = out, opts
        self.wall0 = time.monotonic() if wall0 is None else wall0   # the run's start
        self.poses = pose_log.PoseLog(os.path.join(out, 'poses'))
        self.monitor = None          # the current phase's SwarmMonitor
        self.prior = dict(evaluations=[], history=[], best=None, phase_sim={}, rejected={},
                          done=[])
        self.restarts = {}           # child name -> times restarted
        self.rejoin_retries = {}     # child name -> of those, restarts for not rejoining
        self.changes = []            # --continuous: the arena changes that landed

    # --- across processes (the launch path) ----------------------------------------------
    def state_path(self):
        return os.path.join(run_nodes.state_dir(self.out), STATE)

    def save(self, done=None):
        """What every phase so far found, for the next phase's process (done: the phase
        just completed)."""
        state = dict(evaluations=self.evaluations(), history=self.history(), best=self.best(),
                     phase_sim=self.phase_sim(), rejected=self.monitor_rejected(),
                     done=self.prior['done'] + ([done] if done else []),
                     wall0_epoch=time.time() - (time.monotonic() - self.wall0))
        tmp = self.state_path() + '.tmp'
        with open(tmp, 'w') as f:
            json.dump(state, f)
        os.replace(tmp, self.state_path())

    def load(self):
        """The state an earlier phase saved (its wall clock start carried over)."""
        with open(self.state_path()) as f:
            state = json.load(f)
        self.wall0 = time.monotonic() - (time.time() - state.pop('wall0_epoch'))
        self.prior = state

    def done_phases(self):
        """The phases completed, from the saved state ([] without one)."""
        try:
            with open(self.state_path()) as f:
                return json.load(f).get('done', [])
        except (OSError, ValueError):
            return []

    # --- what is known -------------------------------------------------------------------
    def evaluations(self):
        return self.prior['evaluations'] + (self.monitor.evaluations if self.monitor else [])

    def history(self):
        return (self.monitor.history() if self.monitor else None) or self.prior['history']

    def best(self):
        """[performance, particle, position] of the last iteration's best personal best."""
        fb = self.monitor.final_best() if self.monitor else None
        if fb is None:
            return self.prior['best']
        return [float(fb[0]), int(fb[1]), [float(x) for x in fb[2]]]

    def phase_sim(self):
        out = dict(self.prior['phase_sim'])
        for k, v in (self.monitor.phase_sim.items() if self.monitor else ()):
            out[k] = max(out.get(k, 0.0), v)
        return out

    def monitor_rejected(self):
        out = dict(self.prior['rejected'])
        for k, v in (self.monitor.rejected.items() if self.monitor else ()):
            out[k] = out.get(k, 0) + v
        return dict(sorted(out.items()))

    # --- the end protocol ----------------------------------------------------------------
    def selection(self):
        """(selected particle, selection means, its weights) from the 'select' records."""
        scores, weights = {}, {}
        for e in self.evaluations():
            if e['kind'] == 'select':
                scores.setdefault(e['particle'], []).append(e['performance'])
                weights[e['particle']] = e['weights']
        if not scores:
            raise RuntimeError('no final selection was recorded')
        means = selection_means(scores)
        best = protocol.selected(means)
        return best, means, weights[best]

    def test_result(self, label):
        """protocol.final_test_result of the test 'alone' or 'team' (repeats x robots)."""
        per_robot = {}
        for e in self.evaluations():
            if e['phase'] == label:
                per_robot.setdefault(e['robot'], []).append(e['performance'])
        n = self.o['final_test_repeats']
        return protocol.final_test_result(
            [list(x) for x in zip(*(per_robot[r][:n] for r in sorted(per_robot)))])

    def final(self):
        """`final` of summary.json (protocol.final_result) once both tests are recorded."""
        best, means, w = self.selection()
        return protocol.final_result(w, best, means, self.test_result('alone'),
                                     self.test_result('team'))

    # --- outputs -------------------------------------------------------------------------
    def _rejections(self):
        """Rejected input per receiver and reason: the nodes' state/rejections_<name>.json
        and the monitor's own count of messages it did not record."""
        out = {}
        names = [f'robot_{r}' for r in range(self.o['robots'])] + ['arena_sim',
                                                                    'relpos_emulator']
        for name in names:
            path = os.path.join(run_nodes.state_dir(self.out), f'rejections_{name}.json')
            try:
                with open(path) as f:
                    out[name] = json.load(f)['rejected']
            except (OSError, ValueError, KeyError):
                pass
        out['monitor'] = self.monitor_rejected()
        return out

    def lockstep(self):
        """Lockstep runs: the breaks counted in OUT/state/lockstep_<name>.json (robots the
        simulator stopped waiting for, robots, obstacles or the emulator it started without,
        segment ends that went on without what they wait for) and `held`: none, so the run is
        its seed's, the one the engine gives. None in realtime mode."""
        if self.o.get('mode') != 'lockstep':
            return None
        out = dict.fromkeys(LockstepLog.REASONS, 0)
        for name in ['arena_sim'] + [f'robot_{r}' for r in range(self.o['robots'])]:
            # no file or a broken one: nothing counted (a node writes it once it counts)
            for k, v in LockstepLog(run_nodes.lockstep_path(self.out, name)).counts.items():
                out[k] = out.get(k, 0) + v
        return dict(held=not any(out.values()), **out)

    def lockstep_warning(self):
        """A line for the end of a lockstep run that broke (None where it held)."""
        ls = self.lockstep()
        if ls is None or ls['held']:
            return None
        what = ', '.join(f'{k} {v}' for k, v in ls.items() if k != 'held' and v)
        return (f"lockstep broken ({what}): this run is not seed {self.o['seed']}'s repeatable "
                "run (summary.json 'lockstep'; the nodes' logs say when)")

    def _timing(self):
        """startup_seconds: wall s from the run's start to the first simulated step;
        learning_realtime_factor: sim s per wall s of the learning phase from that step on."""
        t = self.poses.timing('learn')
        if t is None:
            return dict(startup_seconds=None, learning_realtime_factor=None)
        first, sim, wall = t
        return dict(startup_seconds=first - self.wall0,
                    learning_realtime_factor=sim / wall if wall > 0 else None)

    def write(self, status, final=None):
        """summary.json, evaluations.csv, history.csv and the plots."""
        o, hist, fb, evals = self.o, self.history(), self.best(), self.evaluations()
        summary = dict(
            status=status, config=dict(o),
            iterations_completed=max((h['iteration'] for h in hist), default=-1),
            best_performance=None if fb is None else float(fb[0]),
            best_particle=None if fb is None else int(fb[1]),
            best_weights=None if fb is None else [float(x) for x in fb[2]],
            sim_seconds=float(sum(self.phase_sim().values())),
            wall_seconds=time.monotonic() - self.wall0,
            history=hist, final=final, evaluations=len(evals),
            restarts=dict(sorted(self.restarts.items())),
            rejoin_retries=dict(sorted(self.rejoin_retries.items())),
            rejected=self._rejections(),
            lockstep=self.lockstep())
        summary.update(self._timing())
        if final is not None:
            summary['best_weights'] = final['best_weights']
        if o.get('continuous'):
            summary['continuous'] = self.write_continuous(hist, evals)
        with open(os.path.join(self.out, 'summary.json'), 'w') as f:
            json.dump(summary, f, indent=1)
        with open(os.path.join(self.out, 'evaluations.csv'), 'w', newline='') as f:
            w = csv.writer(f)
            w.writerow(['phase', 'robot', 'particle', 'iteration', 'kind', 'performance',
                        'sim_time'])
            for e in evals:
                w.writerow([e['phase'], e['robot'], e['particle'], e['iteration'], e['kind'],
                            repr(e['performance']), f"{e['sim_time']:.3f}"])
        if hist:
            from .plots import plot_history     # matplotlib: 0.3 s, off the start-up path
            plot_history(hist, self.out, title=f"{o['robots']} robots, {o['neighborhood']}")

    def write_continuous(self, hist, evals):
        """--continuous: per iteration the mean of its evaluations and of the particles'
        personal bests, and how many arena changes it saw (summary.json "continuous",
        continuous.csv)."""
        means = protocol.evaluation_means([e for e in evals if e['phase'] == 'learn'])
        bests = {h['iteration']: h['mean'] for h in hist}
        landed = sorted(self.changes, key=lambda c: c['iteration'])
        with open(os.path.join(self.out, 'continuous.csv'), 'w', newline='') as f:
            w = csv.writer(f)
            w.writerow(['iteration', 'evaluations_mean', 'evaluations', 'bests_mean',
                        'changes_landed'])
            for row in means:
                k = row['iteration']
                w.writerow([k, repr(row['mean']), row['count'],
                            repr(bests[k]) if k in bests else '',
                            sum(1 for c in landed if c['iteration'] <= k)])
        return {'changes': landed, 'iteration_means': means}

    def write_pictures(self, final, log=print):
        """trajectories.png, arena.gif (trajectories.py) from the true poses of the run."""
        try:
            phases = ('alone', 'team') if final is not None else ('learn',)
            panels = trajectories.run_panels(self.poses.track(phases), self.evaluations(),
                                             self.o['eval_seconds'], final is not None)
            if self.changes and final is None:      # the posts of the last evaluation
                last = max(self.changes, key=lambda c: c['iteration'])['obstacles']
                for p in panels:
                    p['posts'] = last
            trajectories.write_run_pictures(self.out, panels, f"{self.o['robots']} robots, "
                                            f"{self.o['neighborhood']}, seed {self.o['seed']}")
        except Exception as e:  # noqa: BLE001 - pictures must not cost the run its results
            log(f'trajectories not drawn: {e!r}')
