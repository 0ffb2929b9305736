"""Publishes malformed messages on every topic the nodes of a run read, paced so that no
receiver's queue overflows, then writes what each receiver must have rejected, per reason, to a
JSON file and exits (its transient-local particle bests die with it, so robots started later
never hear them).

    python injector.py ROBOTS SWARM ROUNDS OUT_JSON KEY_DIR

The bad particle bests are those of a broken or lying team member: each is signed with the key of
robot r it names (KEY_DIR holds the run's keys) and counted under its content's reason. Since the types carry fixed-size arrays (24 weights, 9 readings),
wrong lengths no longer reach any receiver (tests/test_core_signing.py shows the wire format
keeps exactly 24 and 9); the best that is too big is one with an oversized header instead.

Expected counts: {receiver: {reason: count}}, receivers robot_<i>, monitor, arena_sim,
relpos_emulator (the run must use Model A or B, so that robots read relative positions and
the emulator runs). A robot ignores bests that claim to come from itself (its own broadcasts come
back to it), so a best claiming robot r is counted by every robot but r."""
import json
import sys
import time

import rclpy
from geometry_msgs.msg import TwistStamped
from rclpy.qos import QoSProfile, QoSReliabilityPolicy, qos_profile_sensor_data

from dpso_interfaces.msg import IrProximity, ParticleBest, RelativePositions, TruePoses
from dpso_common import qos
from dpso_robot import signing
from dpso_robot.learner import assign_particles

NAN, INF = float('nan'), float('inf')
RELIABLE_10 = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE)


def bad_bests(r, robots, swarm):
    """(fields, reason) of malformed particle bests claiming robot r (which owns particle r k)."""
    owners = assign_particles(robots, swarm)
    p = owners[r][0]
    other = owners[(r + 1) % robots][0]
    ok = dict(robot_id=r, particle_id=p, iteration=1, position=[0.1] * 24, performance=0.5,
              evaluations=1)
    return [
        (dict(ok, frame_id='x' * 4096), 'oversized'),
        (dict(ok, position=[0.1] * 23 + [NAN]), 'non_finite_position'),
        (dict(ok, position=[INF] + [0.1] * 23), 'non_finite_position'),
        (dict(ok, performance=NAN), 'non_finite_performance'),
        (dict(ok, performance=INF), 'non_finite_performance'),
        (dict(ok, performance=1.5), 'performance_out_of_range'),
        (dict(ok, performance=-0.25), 'performance_out_of_range'),
        (dict(ok, robot_id=robots + 50), 'unknown_robot'),
        (dict(ok, particle_id=other) if other != p else None, 'not_owner'),
        (dict(ok, particle_id=swarm + 7), 'unknown_particle'),
        (dict(ok, evaluations=0), 'bad_evaluation_count'),
        (dict(ok, evaluations=9), 'bad_evaluation_count'),
        (dict(ok, iteration=100000, evaluations=1), 'iteration_out_of_window'),
    ]


BAD_IR = [([0.5] * 8 + [NAN], 'ir_non_finite'), ([1.5] + [0.5] * 8, 'ir_out_of_range'),
          ([0.5] * 8 + [-0.5], 'ir_out_of_range')]


def bad_relpos(robots):
    return [(([0, 1], [0.5], [0.1]), 'relpos_length_mismatch'),
            (([robots + 3], [0.5], [0.1]), 'relpos_unknown_robot'),
            (([0], [-0.5], [0.1]), 'relpos_negative_range'),
            (([0], [NAN], [0.1]), 'relpos_non_finite'),
            (([0], [0.5], [INF]), 'relpos_non_finite')]


BAD_POSES = [(dict(ids=[0, 1], x=[1.0], y=[1.0, 1.0], theta=[0.0, 0.0], active=[True, True]),
              'poses_length_mismatch'),
             (dict(ids=[0, 0], x=[1.0, 2.0], y=[1.0, 1.0], theta=[0.0, 0.0],
                   active=[True, True]), 'poses_duplicate_ids'),
             (dict(ids=[0, 1], x=[1.0, NAN], y=[1.0, 1.0], theta=[0.0, 0.0],
                   active=[True, True]), 'poses_non_finite')]


def signed_best(fields, signers):
    """A ParticleBest from fields, signed by the robot it names (by robot 0 if none has that
    id: it is rejected as unknown before its signature is looked at)."""
    fields = dict(fields)
    frame_id = fields.pop('frame_id', '')
    m = ParticleBest(**fields)
    m.header.frame_id = frame_id
    return signers.get(m.robot_id, signers[0]).sign(m)


def team_signers(key_dir, robots):
    _, nonce = signing.load_keyring(f'{key_dir}/{signing.KEYRING_FILE}', with_nonce=True)
    return {r: signing.Signer(signing.load_private_key(signing.key_file(key_dir, r)), nonce)
            for r in range(robots)}


def main(robots, swarm, rounds, out_path, key_dir, discovery_timeout=30.0, pause=0.002,
         settle=1.5):
    rclpy.init()
    node = rclpy.create_node('fault_injector')
    best_pub = node.create_publisher(ParticleBest, '/swarm/particle_best', qos.SWARM)
    poses_pub = node.create_publisher(TruePoses, '/arena_sim/true_poses', RELIABLE_10)
    ir = [node.create_publisher(IrProximity, f'/robot_{i}/ir_proximity', qos_profile_sensor_data)
          for i in range(robots)]
    rp = [node.create_publisher(RelativePositions, f'/robot_{i}/relative_positions',
                                qos_profile_sensor_data) for i in range(robots)]
    cmd = [node.create_publisher(TwistStamped, f'/robot_{i}/cmd_vel', RELIABLE_10)
           for i in range(robots)]
    # every receiver must be matched before the first message (else it would not be heard)
    need = [(best_pub, robots + 1), (poses_pub, 1)] + [(p, 1) for p in ir + rp] + \
        [(p, 1) for p in cmd]
    end = time.time() + discovery_timeout
    while time.time() < end and any(p.get_subscription_count() < n for p, n in need):
        rclpy.spin_once(node, timeout_sec=0.05)
    missing = [p.topic_name for p, n in need if p.get_subscription_count() < n]
    if missing:
        print(f'receivers not discovered: {missing}', file=sys.stderr)
        sys.exit(1)
    # our side has matched them; give their side time to match us (discovery is not symmetric)
    end = time.time() + settle
    while time.time() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    # signers made now: their sequences start at the clock, above what the robots sent so far
    signers = team_signers(key_dir, robots)
    expected, may_lose = {}, {}
    # keep-last queues shared with a genuine stream at the control rate: a receiver busy for
    # longer than its queue lasts loses the oldest samples there (sensor data, best effort; the
    # commands and poses, reliable but keep last 10). The bests are kept whole (depth 200).
    lossy = {p.topic_name for p in ir + rp + cmd + [poses_pub]}

    def expect(receiver, reason, topic):
        for counts in (expected, may_lose) if topic in lossy else (expected,):
            d = counts.setdefault(receiver, {})
            d[reason] = d.get(reason, 0) + 1

    sent = 0

    def publish(pub, m):
        nonlocal sent
        pub.publish(m)
        sent += 1
        # a best reaches every robot's keep-last-10 queue: give them time to take it
        time.sleep(3 * pause if pub is best_pub else pause)

    for k in range(rounds):
        # one queue per topic, emptied round-robin: two messages on one best-effort topic are
        # always far apart, so no receiver's keep-last queue overflows
        queues = {}

        def add(pub, m, *receivers_reasons):
            queues.setdefault(pub.topic_name, (pub, []))[1].append((m, receivers_reasons))
        for r in range(robots):
            for fields, reason in bad_bests(r, robots, swarm):
                if fields is None:
                    continue
                recv = [(f'robot_{j}', reason) for j in range(robots) if j != fields['robot_id']]
                add(best_pub, signed_best(fields, signers), *recv, ('monitor', reason))
            for values, reason in BAD_IR:
                m = IrProximity()
                m.proximity = values
                add(ir[r], m, (f'robot_{r}', reason))
            for (ids, ranges, bearings), reason in bad_relpos(robots):
                add(rp[r], RelativePositions(robot_id=r, ids=ids, ranges=ranges,
                                             bearings=bearings), (f'robot_{r}', reason))
            m = TwistStamped()
            m.twist.linear.x = NAN if k % 2 == 0 else 0.1
            m.twist.angular.z = 0.0 if k % 2 == 0 else INF
            add(cmd[r], m, ('arena_sim', 'non_finite_cmd_vel'))
            fields, reason = BAD_POSES[(k * robots + r) % len(BAD_POSES)]
            add(poses_pub, TruePoses(**fields), ('relpos_emulator', reason))
        lists = [(pub, list(items)) for pub, items in queues.values()]
        while any(items for _, items in lists):
            for pub, items in lists:
                if items:
                    m, recv = items.pop(0)
                    publish(pub, m)
                    for receiver, reason in recv:
                        expect(receiver, reason, pub.topic_name)
        rclpy.spin_once(node, timeout_sec=0.0)
    time.sleep(1.0)   # let the last reliable samples be acknowledged before the writer goes
    with open(out_path, 'w') as f:
        json.dump({'sent': sent, 'expected': expected, 'may_lose': may_lose}, f, indent=1)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main(int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], sys.argv[5])
