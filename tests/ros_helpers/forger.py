"""A process that is no robot floods a running swarm with forged messages: particle bests,
evaluation records and learning statuses in robot r's name, claiming performance 1.0 for the
weights FORGED (all 7.25) and, for statuses, that r is done. Each forgery is one of

    unsigned       no signature
    bad_signature  random bytes, or r's real key over another run's nonce
    wrong_sender   signed by robot r+1's key (a team member speaking for another)
    replayed       a genuine message of r, captured from the swarm and sent again
    oversized      a header larger than any robot sends

Then it listens to /diagnostics until every node reports the counts expected of it (or a
timeout), and writes {"sent", "expected": {receiver: {reason: count}}, "diagnostics": {name:
{key: value}}} to OUT_JSON. A best reaches every robot but r and the monitor; records and
statuses reach the monitor.

    python forger.py ROBOTS SWARM ROUNDS OUT_JSON KEY_DIR
"""
import json
import sys
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.duration import Duration
from rclpy.qos import QoSProfile

from dpso_interfaces.msg import EvaluationRecord, LearningStatus, ParticleBest
from dpso_common import qos
from dpso_robot import signing
from dpso_robot.learner import assign_particles
from injector import team_signers

FORGED = 7.25
REASONS = ('unsigned', 'bad_signature', 'other_run', 'wrong_sender', 'replayed', 'oversized')
COUNTED_AS = {'other_run': 'bad_signature'}


def deep(profile):
    """The same QoS with a history deep enough that no forgery is overwritten unsent."""
    return QoSProfile(depth=1000, reliability=profile.reliability,
                      durability=profile.durability)


def forged(kind, r, owners, iteration):
    p = owners[r][0]
    w = [FORGED] * 24
    if kind is ParticleBest:
        return ParticleBest(robot_id=r, particle_id=p, iteration=iteration, position=w,
                            performance=1.0, evaluations=1)
    if kind is EvaluationRecord:   # a final-selection candidate
        return EvaluationRecord(robot_id=r, particle_id=p, iteration=iteration,
                                kind=EvaluationRecord.KIND_SELECT,
                                performance=1.0, duration=30.0, steps=469, weights=w)
    return LearningStatus(robot_id=r, iteration=iteration, phase=LearningStatus.PHASE_DONE,
                          best_performance=1.0, best_evaluations=1)


def main(robots, swarm, rounds, out_path, key_dir, timeout=60.0, pause=0.003):
    owners = assign_particles(robots, swarm)
    rng = np.random.default_rng(7)
    rclpy.init()
    node = rclpy.create_node('forger')
    pubs = {ParticleBest: [node.create_publisher(ParticleBest, '/swarm/particle_best',
                                                 deep(qos.SWARM))] * robots,
            EvaluationRecord: [node.create_publisher(EvaluationRecord, '/swarm/evaluations',
                                                     deep(qos.EVALUATIONS))] * robots,
            LearningStatus: [node.create_publisher(LearningStatus, f'/robot_{r}/learning_status',
                                                   deep(qos.STATUS)) for r in range(robots)]}
    genuine = {}          # (type, robot) -> the latest genuine message heard
    node.create_subscription(ParticleBest, '/swarm/particle_best',
                             lambda m: genuine.__setitem__((ParticleBest, m.robot_id), m),
                             qos.SWARM_SUB)
    node.create_subscription(EvaluationRecord, '/swarm/evaluations',
                             lambda m: genuine.__setitem__((EvaluationRecord, m.robot_id), m),
                             qos.EVALUATIONS_SUB)
    for r in range(robots):
        node.create_subscription(LearningStatus, f'/robot_{r}/learning_status',
                                 lambda m: genuine.__setitem__((LearningStatus, m.robot_id), m),
                                 qos.STATUS_SUB)
    diag = {}
    node.create_subscription(DiagnosticArray, '/diagnostics', lambda a: diag.update(
        {s.name: {kv.key: kv.value for kv in s.values} for s in a.status}), 10)
    # receivers matched (our own subscriptions count too), and one genuine message of each
    # type from every robot to replay
    need = [(pubs[ParticleBest][0], robots + 2), (pubs[EvaluationRecord][0], 2)] + \
        [(p, 2) for p in pubs[LearningStatus]]
    end = time.time() + timeout
    while time.time() < end and (any(p.get_subscription_count() < n for p, n in need) or
                                 len(genuine) < 3 * robots):
        rclpy.spin_once(node, timeout_sec=0.05)
    if len(genuine) < 3 * robots:
        print(f'heard only {sorted((t.__name__, r) for t, r in genuine)}', file=sys.stderr)
        sys.exit(1)
    end = time.time() + 1.0       # let the receivers' side match us too
    while time.time() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    captured = dict(genuine)      # replay what was heard before the flood
    signers = team_signers(key_dir, robots)     # sequences from now on
    liars = {r: signing.Signer(s.key, 'ab' * signing.NONCE_BYTES) for r, s in signers.items()}
    expected, sent = {}, 0

    def expect(receiver, reason):
        d = expected.setdefault(receiver, {})
        d[reason] = d.get(reason, 0) + 1

    for _ in range(rounds):
        for kind in (ParticleBest, EvaluationRecord, LearningStatus):
            for r in range(robots):
                it = int(captured[(kind, r)].iteration)
                for how in REASONS:
                    if how == 'replayed':
                        m = captured[(kind, r)]
                    else:
                        m = forged(kind, r, owners, it)
                        if how == 'bad_signature':
                            m.sequence = 1 << 62
                            m.signature = rng.integers(0, 256, 64, dtype=np.uint8)
                        elif how == 'other_run':
                            liars[r].sign(m)
                        elif how == 'wrong_sender':
                            signers[(r + 1) % robots].sign(m)
                        elif how == 'oversized':
                            m.header.frame_id = 'x' * 4096
                            signers[r].sign(m)
                    pubs[kind][r].publish(m)
                    sent += 1
                    reason = COUNTED_AS.get(how, how)
                    expect('monitor', reason)
                    if kind is ParticleBest:
                        for j in range(robots):
                            if j != r:
                                expect(f'robot_{j}', reason)
                    time.sleep(pause * (robots if kind is ParticleBest else 1))
                    rclpy.spin_once(node, timeout_sec=0.0)
    for ps in pubs.values():
        for p in set(ps):
            p.wait_for_all_acked(Duration(seconds=5.0))

    def reported(name, receiver):
        got = diag.get(name, {})
        return all(got.get(f'rejected.{k}') == str(v) for k, v in expected[receiver].items())
    names = {f'dpso_robot: robot_{r}': f'robot_{r}' for r in range(robots)}
    names['dpso_monitor'] = 'monitor'
    end = time.time() + 15.0
    while time.time() < end and not all(reported(n, rcv) for n, rcv in names.items()):
        rclpy.spin_once(node, timeout_sec=0.1)
    with open(out_path, 'w') as f:
        json.dump({'sent': sent, 'expected': expected, 'diagnostics': diag}, f, indent=1)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main(int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], sys.argv[5])
