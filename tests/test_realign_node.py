"""A robot node that falls behind realigns (ROS). The test is robot 0's driver and the two other
robots of its team: it feeds readings one at a time (each answered before the next), loses five
of them (a short gap: bridged), sends one stamped far in the future (rejected), then pauses the
readings while the other two robots go on for six iterations and broadcast their signed bests.
When the readings come back the robot is so far behind that its iteration window rejects the
swarm's latest bests; they still tell it where the swarm is: it joins the swarm's exchange
window of iteration 7 and starts iteration 8 with the others."""
import sys
import time

import numpy as np
import pytest

DT = 0.064
NS = 10**9
# 10-reading evaluations, 3-reading shuffles: the swarm broadcasts iteration k >= 1 at reading
# 10 + 26 k (36, 62, ..., 192 for iteration 7) and moves 3 readings later
EVAL_S, SHUFFLE_S = 0.64, 0.192


def test_a_robot_that_fell_behind_realigns_with_the_swarm(processes, ros_env, tmp_path,
                                                          monkeypatch):
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import TwistStamped
    from rclpy.qos import QoSProfile, QoSReliabilityPolicy, qos_profile_sensor_data

    from dpso_common import qos
    from dpso_interfaces.msg import EvaluationRecord, IrProximity, LearningStatus, ParticleBest
    from dpso_robot import signing

    for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE'):
        monkeypatch.setenv(k, ros_env[k])
    keys = tmp_path / 'keys'
    nonce = signing.provision_run(str(keys), 3)
    signers = {r: signing.Signer(signing.load_private_key(signing.key_file(str(keys), r)), nonce)
               for r in (1, 2)}
    robot = processes.start(
        [sys.executable, '-m', 'dpso_robot.robot_node', '--ros-args', '-r', '__ns:=/robot_0',
         '-p', 'robot_id:=0', '-p', 'robots:=3', '-p', 'particles:=3', '-p', 'iterations:=10',
         '-p', f'eval_seconds:={EVAL_S}', '-p', f'shuffle_seconds:={SHUFFLE_S}',
         '-p', 'shuffle:=none', '-p', 'final_select_repeats:=0', '-p', 'status_every:=1',
         '-p', 'max_reading_gap:=1.0', '-p', 'future_tolerance:=5.0',
         '-p', f'key_dir:={keys}'], log_path=str(tmp_path / 'robot.log'))
    # readings stamped well in the past of this machine's clock (the node has no sim time):
    # going faster than real time, they never come near its future_tolerance
    t0 = time.time_ns() - 1000 * NS
    stamp = lambda k: t0 + round(k * DT * NS)               # noqa: E731

    rclpy.init()
    node = rclpy.create_node('swarm_and_driver')
    ir = node.create_publisher(IrProximity, '/robot_0/ir_proximity', qos_profile_sensor_data)
    best_pub = node.create_publisher(ParticleBest, '/swarm/particle_best', qos.SWARM)
    answers, statuses, bests, evals, diag = {}, [], [], [], {}
    ns_of = lambda h: h.stamp.sec * NS + h.stamp.nanosec    # noqa: E731
    node.create_subscription(TwistStamped, '/robot_0/cmd_vel', lambda m: answers.setdefault(
        ns_of(m.header), m), QoSProfile(depth=100, reliability=QoSReliabilityPolicy.RELIABLE))
    node.create_subscription(LearningStatus, '/robot_0/learning_status', lambda m: statuses.append(
        (ns_of(m.header), m.iteration, m.phase)), qos.STATUS_SUB)
    node.create_subscription(ParticleBest, '/swarm/particle_best', lambda m: bests.append(
        (ns_of(m.header), m.robot_id, m.iteration)) if m.robot_id == 0 else None, qos.SWARM_SUB)
    node.create_subscription(EvaluationRecord, '/swarm/evaluations', lambda m: evals.append(
        (ns_of(m.header), m.iteration, m.kind)), qos.EVALUATIONS_SUB)
    node.create_subscription(DiagnosticArray, '/diagnostics', lambda m: [
        diag.update({v.key: v.value for v in s.values}) for s in m.status
        if s.name == 'dpso_robot: robot_0'], 10)

    def spin_until(cond, timeout):
        end = time.monotonic() + timeout
        while not cond() and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.01)
        return cond()

    def reading(k, s=None):
        """Reading k (nothing near the robot), sent until it is answered."""
        s = stamp(k) if s is None else s
        m = IrProximity(proximity=[0.0] * 9)
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(s, NS)
        for _ in range(20):
            ir.publish(m)
            if spin_until(lambda: s in answers, 0.5):
                return
        raise AssertionError(f'reading {k} never answered')

    def swarm_best(r, iteration, k):
        """Robot r's best of `iteration`, broadcast at the swarm's reading k."""
        m = ParticleBest(robot_id=r, particle_id=r, iteration=iteration,
                         position=list(np.full(24, 0.1 * r)), performance=0.5,
                         evaluations=1)
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(stamp(k), NS)
        best_pub.publish(signers[r].sign(m))

    try:
        assert spin_until(lambda: node.count_subscribers('/robot_0/ir_proximity') >= 1 and
                          node.count_subscribers('/swarm/particle_best') >= 2 and
                          node.count_publishers('/robot_0/cmd_vel') >= 1, 30.0)
        assert robot.poll() is None
        for k in list(range(0, 5)) + list(range(10, 20)):   # readings 5..9 lost: 0.38 s
            reading(k)
        m = IrProximity(proximity=[0.0] * 9)                # 100 s ahead of the node's clock
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(time.time_ns() + 100 * NS, NS)
        ir.publish(m)
        # the readings stop at 19 (the robot is in iteration 1); the swarm goes on
        swarm_best(1, 0, 10), swarm_best(2, 0, 10)
        swarm_best(1, 1, 36), swarm_best(2, 1, 36)
        swarm_best(1, 7, 192), swarm_best(2, 7, 192)       # 6 ahead: out of the window (5)
        spin_until(lambda: False, 2.0)
        for k in range(192, 220):                           # back at the swarm's reading 192
            reading(k)
        assert spin_until(lambda: any(e[0] == stamp(205) for e in evals), 10.0)
        assert spin_until(lambda: diag.get('realignments') == '1', 10.0), diag
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    log = (tmp_path / 'robot.log').read_text()
    assert robot.poll() is None, log
    # the short gap was bridged: the first evaluation still ended at reading 10
    assert evals[0] == (stamp(10), 0, EvaluationRecord.KIND_NEW)
    assert diag['gaps_bridged'] == '1' and diag['gaps_restarted'] == '1', diag
    # the reading from the future was rejected, and answered by nothing
    assert diag['rejected.ir_future_stamp'] == '1' and len(answers) == 15 + 28, diag
    # the swarm's bests of iteration 7 were rejected (not kept), yet counted towards realigning
    assert diag['rejected.iteration_out_of_window'] == '2', diag
    # at reading 192 it broadcast its best again, as of iteration 7, in the swarm's window ...
    assert (stamp(192), 0, 7) in bests, bests
    assert [s for s in statuses if s[0] == stamp(192)][-1][1:] == \
        (7, LearningStatus.PHASE_EXCHANGING)
    # ... moved with the others at reading 195, and evaluated iteration 8 on the swarm's time
    assert [s for s in statuses if s[0] == stamp(195)][-1][1] == 8
    assert (stamp(205), 8, EvaluationRecord.KIND_NEW) in evals, evals
    assert {e[1] for e in evals} == {0, 8}          # iterations 1 (cut short) to 7: skipped
    assert 'realigned from iteration 1 to the exchange window of iteration 7' in log, log
