"""One robot's learning timeline: evaluations, shuffles, exchange windows, final selection.

Pure logic shared by the ROS robot node and the headless runner. The caller runs each
`Segment` for its duration (controller and performance are per-step work it does itself) and
calls `finish()` at its end; the agent answers with the next segment and the events the
caller must act on (broadcast bests, save a checkpoint, log an evaluation, ...).

Per iteration (paper Fig. 1 and Sec. 6.1), for each planned evaluation: evaluate for
eval_seconds, then shuffle for shuffle_seconds (random wheel speeds, or a random
reposition asked of the simulator). The shuffle after the iteration's last evaluation is the
exchange window: own bests are broadcast at its start and the particles move at its end, with
the neighbourhood measured at the end of the last evaluation.
"""
from dataclasses import dataclass, field

import numpy as np

from dpso_common.khepera import MAX_WHEEL_SPEED

from .realign import SwarmProgress

SHUFFLES = ('random_walk', 'reposition', 'none')


@dataclass
class AgentConfig:
    iterations: int = 50          # PSO iterations after the initial evaluation
    eval_seconds: float = 30.0    # [s]
    shuffle_seconds: float = 3.0  # [s]
    shuffle: str = 'reposition'   # 'random_walk' (real robots), 'reposition' (simulation) or
                                  # 'none' (stand still: the next evaluation starts where this ended)
    final_select_repeats: int = 5        # final selection: evaluations of each candidate (0 = skip)
    max_speed: float = MAX_WHEEL_SPEED   # [m/s]
    realign_iterations: int = 1   # realign when the swarm is this many iterations ahead (0: never)

    def __post_init__(self):
        if self.shuffle not in SHUFFLES:
            raise ValueError(f'shuffle must be one of {SHUFFLES}, not {self.shuffle!r}')
        if self.iterations < 0 or self.eval_seconds <= 0 or self.shuffle_seconds < 0 or \
                self.realign_iterations < 0:
            raise ValueError('iterations >= 0, eval_seconds > 0, shuffle_seconds >= 0, '
                             'realign_iterations >= 0')


@dataclass
class Segment:
    kind: str                           # 'evaluate' | 'shuffle' | 'done'
    duration: float = 0.0               # [s]
    weights: np.ndarray = None          # evaluate: the controller's 24 weights
    particle_id: int = -1               # evaluate: whose candidate
    eval_kind: str = ''                 # evaluate: 'new' | 'best' | 'select' | 'fixed'
    wheel_speeds: tuple = (0.0, 0.0)    # shuffle: constant wheel speeds [m/s]
    reposition: bool = False            # shuffle: ask the simulator for a random pose
    exchange: bool = False              # shuffle: the iteration's exchange window
    iteration: int = 0


@dataclass
class Event:
    kind: str      # 'evaluated' | 'broadcast' | 'moved' | 'checkpoint' | 'selected' | 'realigned'
    data: dict = field(default_factory=dict)


class Agent:
    """Sequences a RobotLearner's evaluations in time. State that matters survives to_dict."""

    def __init__(self, learner, config, rng):
        self.learner = learner
        self.cfg = config
        self.rng = rng                    # shuffle draws only (the learner has its own)
        self.stage = 'learning'           # 'learning' -> 'selecting' -> 'done'
        self.selection = {}               # particle id -> list of scores
        self.ranges = None                # latest measured {robot id: range [m]}
        self.neighborhoods = {}          # particle id -> particles used at the last move
        self._ranges_at_end = None
        self._current = None
        # the team size: every robot manages as many particles (learner.assign_particles)
        self.progress = SwarmProgress(learner.robot_id,
                                      learner.params.particles // len(learner.particles))

    # --- inputs from the caller ---------------------------------------------
    def set_ranges(self, ranges):
        """Latest relative-positioning measurement {robot id: range [m]}."""
        self.ranges = dict(ranges)

    def hear(self, record, stamp=0):
        """Another robot's BestRecord, broadcast at `stamp` [ns]: to the learner and to the
        swarm's progress. Returns whether the learner kept it."""
        self.note_progress(record.robot_id, record.iteration, stamp)
        return self.learner.receive(record)

    def note_progress(self, robot_id, iteration, stamp=0):
        """Robot `robot_id` broadcast its bests of `iteration` at `stamp` [ns]. An iteration
        past the last one is no honest robot's: it is ignored."""
        if iteration <= self.cfg.iterations:
            self.progress.hear(robot_id, iteration, stamp)

    def new_time_base(self):
        """The readings' clock restarted: the stamps of the bests heard so far mean nothing."""
        self.progress.new_time_base()

    # --- realigning with the swarm -----------------------------------------------
    def realign_due(self):
        """Is the swarm realign_iterations or more iterations ahead of this robot's learning?
        (Only once every own particle has a personal best: before, it cannot move.)"""
        k = self.cfg.realign_iterations
        if k <= 0 or self.stage != 'learning' or \
                self.progress.highest - self.learner.iteration < k:     # the every-time case
            return False
        cur = self.progress.current()
        return cur is not None and min(cur[0], self.cfg.iterations) - self.learner.iteration >= k \
            and self.learner.can_skip()

    def realign(self, now):
        """Join the swarm's exchange window: the iteration in progress is dropped, the learner
        stands at the end of the swarm's iteration (RobotLearner.skip_to), the own bests go out
        again, and the window lasts what is left of the swarm's (it began at the quorum's
        stamp; `now` [ns] is this robot's time). Returns (segment, events) like finish()."""
        target, stamp = self.progress.current()
        target = min(target, self.cfg.iterations)
        lr = self.learner
        first = lr.iteration + (lr.phase == 'move')          # the first not yet evaluated
        # skipped: iterations it never broadcasts; not_evaluated: those it never evaluates
        # (the target's too: it broadcasts the target's bests as they stand)
        info = {'from': lr.iteration, 'to': target, 'skipped': list(range(first, target)),
                'not_evaluated': list(range(first, target + 1))}
        records = lr.skip_to(target)
        elapsed = 0.0 if stamp is None else \
            min(max((now - stamp) * 1e-9, 0.0), self.cfg.shuffle_seconds)
        self._ranges_at_end = self.ranges
        seg = self._shuffle(exchange=True)
        seg.duration = self.cfg.shuffle_seconds - elapsed
        info['elapsed'] = elapsed
        return seg, [Event('realigned', info), Event('broadcast', {'records': records}),
                     Event('checkpoint')]

    # --- the timeline ------------------------------------------------------
    def start(self):
        """First segment (also after a resume from a checkpoint)."""
        if self.stage == 'learning' and self.learner.phase == 'move':
            # Resumed inside an exchange window: broadcast again, then move at its end.
            self._ranges_at_end = self.ranges
            seg = self._shuffle(exchange=True)
            return seg, [Event('broadcast', {'records': self._own_records()})]
        return self._next_evaluation(), []

    def finish(self, score=None):
        """The current segment ended; `score` is its performance when it was an evaluation."""
        seg, events = self._current, []
        if seg is None or seg.kind == 'done':
            return self._set(Segment('done')), events
        if seg.kind == 'evaluate':
            events.append(Event('evaluated', {'particle_id': seg.particle_id, 'kind': seg.eval_kind,
                                              'iteration': seg.iteration, 'score': float(score),
                                              'weights': seg.weights}))
            if self.stage == 'learning':
                ev = next(e for e in self.learner.plan()
                          if (e.particle_id, e.kind) == (seg.particle_id, seg.eval_kind))
                self.learner.record(ev, score)
                if not self.learner.pending():
                    self._ranges_at_end = self.ranges
                    records = self.learner.finish_evaluations()
                    events.append(Event('broadcast', {'records': records}))
                    events.append(Event('checkpoint'))
                    return self._set(self._shuffle(exchange=True)), events
                events.append(Event('checkpoint'))
            else:
                self.selection.setdefault(seg.particle_id, []).append(float(score))
                events.append(Event('checkpoint'))
            return self._set(self._shuffle()), events
        # a shuffle ended
        if seg.exchange:
            if self.learner.iteration >= self.cfg.iterations:
                self.stage = 'selecting' if self.cfg.final_select_repeats > 0 else 'done'
            else:
                used = self.learner.move(self._ranges_at_end)
                self.neighborhoods = used
                events.append(Event('moved', {'neighborhoods': used,
                                              'iteration': self.learner.iteration}))
            events.append(Event('checkpoint'))
        nxt = self._next_evaluation()
        if nxt.kind == 'done' and self.stage == 'selecting':
            self.stage = 'done'
            events.append(Event('selected', {'means': self.selection_means()}))
            events.append(Event('checkpoint'))
        return nxt, events

    def selection_means(self):
        return selection_means(self.selection)

    # --- internals ------------------------------------------------------------
    def _set(self, seg):
        self._current = seg
        return seg

    def _own_records(self):
        return [self.learner.known_bests[p] for p in sorted(self.learner.particles)
                if p in self.learner.known_bests]

    def _next_evaluation(self):
        if self.stage == 'learning':
            done = set(self.learner._scores)
            for ev in self.learner.plan():
                if (ev.particle_id, ev.kind) not in done:
                    return self._set(Segment('evaluate', self.cfg.eval_seconds, ev.weights,
                                             ev.particle_id, ev.kind,
                                             iteration=self.learner.iteration))
            raise RuntimeError('learning stage with nothing left to evaluate')
        if self.stage == 'selecting':
            for pid in sorted(self.learner.particles):
                if len(self.selection.get(pid, [])) < self.cfg.final_select_repeats:
                    p = self.learner.particles[pid]
                    return self._set(Segment('evaluate', self.cfg.eval_seconds,
                                             p.best_position.copy(), pid, 'select',
                                             iteration=self.learner.iteration))
        return self._set(Segment('done'))

    def _shuffle(self, exchange=False):
        return self._set(make_shuffle(self.cfg, self.rng, exchange, self.learner.iteration))

    # --- persistence ------------------------------------------------------------
    def to_dict(self):
        return {'learner': self.learner.to_dict(), 'stage': self.stage,
                'selection': {str(k): v for k, v in self.selection.items()},
                'neighborhoods': {str(k): [int(x) for x in v]
                                   for k, v in self.neighborhoods.items()},
                'shuffle_rng': self.rng.bit_generator.state}

    def restore(self, d):
        """Restore agent-level state saved by to_dict (the learner is rebuilt by the caller)."""
        self.stage = d['stage']
        self.selection = {int(k): [float(x) for x in v] for k, v in d['selection'].items()}
        self.rng.bit_generator.state = d['shuffle_rng']
        used = d.get('neighborhoods', d.get('neighbourhoods', {}))    # (the old spelling)
        self.neighborhoods = {int(k): v for k, v in used.items()}


def selection_means(scores):
    """{particle id: mean of its final-selection scores}, in particle order."""
    return {pid: float(np.mean(s)) for pid, s in sorted(scores.items())}


def make_shuffle(cfg, rng, exchange=False, iteration=0):
    """A shuffle segment: random reposition, one random speed per wheel for its duration, or
    ('none') standing still for it (the window still carries the exchange; no draw)."""
    if cfg.shuffle == 'reposition':
        return Segment('shuffle', cfg.shuffle_seconds, reposition=True, exchange=exchange,
                       iteration=iteration)
    if cfg.shuffle == 'none':
        return Segment('shuffle', cfg.shuffle_seconds, exchange=exchange, iteration=iteration)
    v = rng.uniform(-cfg.max_speed, cfg.max_speed, size=2)
    return Segment('shuffle', cfg.shuffle_seconds, wheel_speeds=(float(v[0]), float(v[1])),
                   exchange=exchange, iteration=iteration)


def segment_steps(duration, dt):
    """Control steps a segment lasts: the first step k with k dt >= duration - dt/2."""
    return max(1, int(np.ceil((duration - 0.5 * dt) / dt - 1e-9)))


class FixedSchedule:
    """Evaluate one fixed controller `repeats` times with shuffles (final protocol)."""

    def __init__(self, weights, repeats, config, rng):
        self.weights = np.asarray(weights, dtype=float)
        self.repeats = int(repeats)
        self.cfg = config
        self.rng = rng
        self.scores = []
        self._in_eval = False

    def start(self):
        return self._evaluate(), []

    def _evaluate(self):
        self._in_eval = True
        return Segment('evaluate', self.cfg.eval_seconds, self.weights, -1, 'fixed')

    def finish(self, score=None):
        if self._in_eval:
            self._in_eval = False
            self.scores.append(float(score))
            ev = [Event('evaluated', {'particle_id': -1, 'kind': 'fixed', 'iteration': 0,
                                      'score': float(score), 'weights': self.weights})]
            if len(self.scores) >= self.repeats:
                return Segment('done'), ev
            return make_shuffle(self.cfg, self.rng), ev
        return self._evaluate(), []
