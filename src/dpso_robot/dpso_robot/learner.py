"""One robot's share of the distributed noise-resistant PSO (paper Sections 3-5).

A pure state machine, shared by the ROS robot node and the headless runner;
it knows nothing of time, ROS or the simulator. Cycle per iteration:
  plan() -> evaluate each Evaluation -> record() each -> finish_evaluations()
  -> broadcast the returned BestRecords, receive() the others' -> move(ranges).
Iteration 0 evaluates the initial positions only; iterations 1..N evaluate the
new position and re-evaluate the personal best of every own particle.
"""
from dataclasses import asdict, dataclass

import numpy as np

from . import neighborhood as nb
from . import pso

NEIGHBORHOODS = ('lbest', 'model_a', 'model_b')
_RENAMED = {'swarm_size': 'particles'}    # checkpoints written before the rename
MODEL_A_K = 2  # paper: the two closest robots


@dataclass
class BestRecord:
    particle_id: int
    robot_id: int
    iteration: int
    position: np.ndarray
    performance: float
    count: int


class SharedRecord(BestRecord):
    """A BestRecord that every receiver may keep as it is: made by shared_record only."""


def shared_record(r):
    """A copy of record r with exact types and a read-only position, which every receiver
    keeps as it is (the engine hands one to all the robots that hear a broadcast)."""
    pos = np.array(r.position, dtype=float)
    pos.flags.writeable = False
    return SharedRecord(int(r.particle_id), int(r.robot_id), int(r.iteration), pos,
                        float(r.performance), int(r.count))


def record_to_dict(r):
    return {'particle_id': int(r.particle_id), 'robot_id': int(r.robot_id),
            'iteration': int(r.iteration), 'position': [float(x) for x in r.position],
            'performance': float(r.performance), 'count': int(r.count)}


def record_from_dict(d):
    return BestRecord(int(d['particle_id']), int(d['robot_id']), int(d['iteration']),
                      np.array(d['position'], dtype=float), float(d['performance']),
                      int(d['count']))


@dataclass
class Evaluation:
    particle_id: int
    kind: str           # 'new' (current position) or 'best' (personal-best re-evaluation)
    weights: np.ndarray


def assign_particles(robots, particles=10):
    """Contiguous blocks: robot r manages particles [r k, (r+1) k), k = particles / robots."""
    if robots < 1 or particles % robots != 0:
        raise ValueError(f'{particles} particles not divisible by {robots} robots')
    k = particles // robots
    return [list(range(r * k, (r + 1) * k)) for r in range(robots)]


class RobotLearner:
    def __init__(self, robot_id, particle_ids, params, neighborhood, radius, rng, _init=True):
        if neighborhood not in NEIGHBORHOODS:
            raise ValueError(f'unknown neighborhood {neighborhood!r}')
        ids = sorted(int(p) for p in particle_ids)
        if not ids or len(set(ids)) != len(ids):
            raise ValueError('particle_ids must be non-empty and unique')
        if any(p < 0 or p >= params.particles for p in ids):
            raise ValueError('particle ids must lie in [0, particles)')
        if neighborhood != 'lbest' and ids != [int(robot_id)]:
            raise ValueError(f'{neighborhood} needs exactly one particle per robot, '
                             'with particle id == robot id')
        self.robot_id = int(robot_id)
        self.params = params
        self.neighborhood = neighborhood
        self.radius = float(radius)
        self.rng = rng
        self.iteration = 0
        self.phase = 'evaluate'   # 'evaluate' until finish_evaluations, then 'move'
        self._scores = {}         # (particle_id, kind) -> score
        self.known_bests = {}
        self.particles = {p: pso.init_particle(p, params, rng) for p in ids} if _init else {}

    # --- evaluation phase -------------------------------------------------
    def plan(self):
        """Evaluations for the current iteration (fresh weight copies)."""
        out = []
        for pid in sorted(self.particles):
            p = self.particles[pid]
            out.append(Evaluation(pid, 'new', p.position.copy()))
            if self.iteration > 0:
                out.append(Evaluation(pid, 'best', p.best_position.copy()))
        return out

    def _planned_keys(self):
        kinds = ('new',) if self.iteration == 0 else ('new', 'best')
        return [(pid, k) for pid in sorted(self.particles) for k in kinds]

    def record(self, evaluation, score):
        """Store the score of one planned evaluation (a repeat overwrites)."""
        if self.phase != 'evaluate':
            raise RuntimeError('record() after finish_evaluations(); call move() first')
        key = (int(evaluation.particle_id), evaluation.kind)
        if key not in self._planned_keys():
            raise ValueError(f'{key} is not a planned evaluation of iteration {self.iteration}')
        self._scores[key] = float(score)

    def pending(self):
        """Planned (particle_id, kind) pairs still without a score."""
        return [k for k in self._planned_keys() if k not in self._scores]

    def finish_evaluations(self):
        """Apply the scores: fold the best's re-evaluation, then consider the new one.

        Returns the own particles' BestRecords (to broadcast); also stored."""
        if self.phase != 'evaluate':
            raise RuntimeError('finish_evaluations() called twice without move()')
        missing = self.pending()
        if missing:
            raise RuntimeError(f'evaluations missing: {missing}')
        records = []
        for pid in sorted(self.particles):
            p = self.particles[pid]
            if self.iteration > 0:
                pso.fold_reevaluation(p, self._scores[(pid, 'best')])
            pso.consider_new(p, self._scores[(pid, 'new')])
            rec = BestRecord(pid, self.robot_id, self.iteration, p.best_position.copy(),
                             p.best_performance, p.best_count)
            self.known_bests[pid] = rec
            records.append(rec)
        self._scores = {}
        self.phase = 'move'
        return records

    def can_skip(self):
        """Every own particle has a personal best (it was evaluated once): it can move."""
        return all(p.best_position is not None for p in self.particles.values())

    def skip_to(self, iteration):
        """The robot fell behind: drop the iteration in progress (its scores so far) and stand
        where the swarm stands, at the end of `iteration`'s evaluations (phase 'move'). The
        particles keep their positions and personal bests (the skipped iterations evaluate
        nothing) and move with the others at the end of the window. Returns the own
        BestRecords, of `iteration`, to broadcast (also stored)."""
        iteration = int(iteration)
        if iteration < self.iteration or (iteration == self.iteration and self.phase == 'move'):
            raise ValueError(f'skip_to({iteration}) from iteration {self.iteration} '
                             f'({self.phase}): not ahead')
        if not self.can_skip():
            raise RuntimeError('skip_to() before every own particle has a personal best')
        self._scores = {}
        self.iteration, self.phase = iteration, 'move'
        records = []
        for pid in sorted(self.particles):
            p = self.particles[pid]
            rec = BestRecord(pid, self.robot_id, iteration, p.best_position.copy(),
                             p.best_performance, p.best_count)
            self.known_bests[pid] = rec
            records.append(rec)
        return records

    # --- communication and movement --------------------------------------
    def receive(self, record):
        """Store another particle's best if not own and at least as new as the known one: a
        copy, or the record itself where it is a shared one (shared_record)."""
        pid = int(record.particle_id)
        if pid in self.particles:
            return False
        known = self.known_bests.get(pid)
        if known is not None and record.iteration < known.iteration:
            return False
        self.known_bests[pid] = record if type(record) is SharedRecord else shared_record(record)
        return True

    def neighborhood_of(self, particle_id, ranges=None):
        """Neighbour particle ids (the particle itself excluded).

        ranges: {robot id: measured range [m]}; for Model A/B robot id == particle id."""
        if self.neighborhood == 'lbest':
            return nb.lbest(particle_id, self.params.particles)
        r = {k: v for k, v in (ranges or {}).items() if k != self.robot_id}
        if self.neighborhood == 'model_a':
            return nb.model_a(r, MODEL_A_K)
        return nb.model_b(r, self.radius)

    def move(self, ranges=None):
        """PSO move of every own particle; iteration += 1.

        Neighbourhood best over the known neighbours (unknown ones skipped) and
        the particle itself. Returns {particle id: sorted candidate ids used}."""
        if self.phase != 'move':
            raise RuntimeError('move() before finish_evaluations()')
        used = {}
        for pid in sorted(self.particles):
            p = self.particles[pid]
            cand = {pid: (p.best_position, p.best_performance)}
            for n in self.neighborhood_of(pid, ranges):
                if n in self.particles:
                    q = self.particles[n]
                    cand[n] = (q.best_position, q.best_performance)
                elif n in self.known_bests:
                    kb = self.known_bests[n]
                    cand[n] = (kb.position, kb.performance)
            best = nb.best_of(cand)
            pso.move(p, cand[best][0], self.params, self.rng)
            used[pid] = sorted(cand)
        self.iteration += 1
        self.phase = 'evaluate'
        return used

    # --- queries -----------------------------------------------------------
    @staticmethod
    def _best(records):
        if not records:
            return None
        return min(records, key=lambda r: (-r.performance, r.particle_id))

    def best_record(self):
        """Best known record among own particles (None before the first finish)."""
        return self._best([self.known_bests[p] for p in self.particles if p in self.known_bests])

    # --- persistence -------------------------------------------------------
    def to_dict(self):
        return {
            'robot_id': self.robot_id,
            'params': asdict(self.params),
            'neighborhood': self.neighborhood,
            'radius': self.radius,
            'iteration': self.iteration,
            'phase': self.phase,
            'scores': [[pid, kind, s] for (pid, kind), s in sorted(self._scores.items())],
            'particles': [pso.particle_to_dict(self.particles[p]) for p in sorted(self.particles)],
            'known_bests': [record_to_dict(self.known_bests[p]) for p in sorted(self.known_bests)],
            'rng': self.rng.bit_generator.state,
        }

    @classmethod
    def from_dict(cls, d, rng):
        """Rebuild a learner; rng (same bit generator type) is set to the saved state."""
        params = pso.PsoParams(**{_RENAMED.get(k, k): v for k, v in d['params'].items()})
        parts = [pso.particle_from_dict(p) for p in d['particles']]
        neighborhood = d['neighborhood'] if 'neighborhood' in d else d['neighbourhood']
        self = cls(d['robot_id'], [p.id for p in parts], params, neighborhood,
                   d['radius'], rng, _init=False)
        self.particles = {p.id: p for p in parts}
        self.iteration = int(d['iteration'])
        self.phase = d['phase']
        self._scores = {(int(pid), kind): float(s) for pid, kind, s in d['scores']}
        self.known_bests = {int(r['particle_id']): record_from_dict(r) for r in d['known_bests']}
        if rng.bit_generator.state['bit_generator'] != d['rng']['bit_generator']:
            raise ValueError('rng bit generator type differs from the saved one')
        rng.bit_generator.state = d['rng']
        return self
