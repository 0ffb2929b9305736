"""Records a run's topics to an MCAP bag in rosbag2's layout (bag.py):

    ros2 run dpso_experiments recorder --ros-args -p robots:=10 -p bag:=results/run/bag

Subscribes, with the publishers' QoS (sensor streams best effort), to every robot's
ir_proximity, joint_states, cmd_vel, relative_positions and learning_status, and to
/swarm/particle_best, /swarm/evaluations, /clock, /arena_sim/true_poses; stores the CDR bytes
as delivered (raw subscriptions: nothing is deserialised), log time = reception time (wall
clock, as rosbag2 does), publish time = the sender's source timestamp. A topic enters the bag
with its first message, with the QoS its publishers offer (read from the graph then). Topics
nobody publishes (no simulator on real robots) are simply absent. Ctrl-C closes the bag.

With `tap_dir` (scripts/run --record) the simulator records its own streams (readings, wheel
encoders, poses, clock and every command it receives) into tap files there (dpso_common.tap):
the recorder then subscribes only to the robots' own topics (relative positions, statuses, particle
bests, evaluation records) and, when it closes, adds the taps' messages to the bag, so the bag
holds the same topics while the lockstep's messages cross no extra process boundary. Readers
order an MCAP file's messages by log time through its index.

No executor: every BATCH s the loop takes whatever each subscription's queue holds (queues of
DEPTH messages: at 10 robots and 20 x real time a topic brings ~15 messages per batch), about
15 microseconds per message all told, where an executor's wake-up per message costs several times
the message itself at the thousands of messages per second of a fast lockstep run.
"""
import os
import resource
import signal
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy

from dpso_interfaces.msg import (EvaluationRecord, IrProximity, LearningStatus, ParticleBest,
                                 RelativePositions, TruePoses)
from dpso_common import qos, tap
from dpso_common.params import declare
from geometry_msgs.msg import TwistStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from .bag import BagWriter, qos_dict
from .spec import RECORDER

DEPTH = 2000       # subscription queues: a burst must not overflow before the loop drains it
BATCH = 0.05       # [s] of wall time between drains
BEST_EFFORT = QoSProfile(depth=DEPTH, reliability=QoSReliabilityPolicy.BEST_EFFORT)
RELIABLE = QoSProfile(depth=DEPTH, reliability=QoSReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=DEPTH, reliability=QoSReliabilityPolicy.RELIABLE,
                     durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
assert qos.SWARM.durability == qos.EVALUATIONS.durability == LATCHED.durability
MATCHED_TOPIC = '/dpso_recorder/matched'   # latched: the recorded topics with a publisher matched
MATCHED_QOS = QoSProfile(depth=1, reliability=QoSReliabilityPolicy.RELIABLE,
                         durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
MATCHED_PERIOD = 0.1                       # [s] of wall time between match checks


def topics(robots, tapped=False):
    """[(topic, message class, subscription QoS)] recorded for a team of `robots` (tapped: the
    simulator's taps bring its own streams)."""
    out = [('/swarm/particle_best', ParticleBest, LATCHED),
           ('/swarm/evaluations', EvaluationRecord, LATCHED)]
    if not tapped:
        out += [('/clock', Clock, RELIABLE), ('/arena_sim/true_poses', TruePoses, RELIABLE)]
    for r in range(robots):
        ns = f'/robot_{r}'
        if not tapped:
            out += [(f'{ns}/ir_proximity', IrProximity, BEST_EFFORT),
                    (f'{ns}/joint_states', JointState, BEST_EFFORT),
                    (f'{ns}/cmd_vel', TwistStamped, RELIABLE)]
        out += [(f'{ns}/relative_positions', RelativePositions, BEST_EFFORT),
                (f'{ns}/learning_status', LearningStatus, RELIABLE)]
    return out


def merge_taps(writer, tap_dir):
    """Add every message of the tap files in tap_dir (each phase's simulator) to the bag."""
    if not tap_dir or not os.path.isdir(tap_dir):
        return 0
    n = 0
    for name in sorted(os.listdir(tap_dir)):
        names = {}
        for rec in tap.read(os.path.join(tap_dir, name)):
            if rec[0] == 'topic':
                _, tid, meta = rec
                names[tid] = meta['topic']
                if meta['topic'] not in writer.topics:
                    rel, dur, depth = meta['qos']
                    writer.add_topic(meta['topic'], meta['type'], [qos_dict(rel, dur, depth)])
            else:
                _, tid, log_ns, data = rec
                writer.write(names[tid], data, log_ns)
                n += 1
    return n


def type_name(cls):
    mod = cls.__module__.split('.')
    return f'{mod[0]}/{mod[1]}/{cls.__name__}'


_POLICY = {'RELIABLE': 'reliable', 'BEST_EFFORT': 'best_effort', 'VOLATILE': 'volatile',
           'TRANSIENT_LOCAL': 'transient_local', 'KEEP_LAST': 'keep_last',
           'KEEP_ALL': 'keep_all'}


def _offered(node, topic, fallback):
    """The QoS profiles the topic's publishers offer (rosbag2 stores them for playback)."""
    out = []
    for info in node.get_publishers_info_by_topic(topic):
        q = info.qos_profile
        out.append(qos_dict(_POLICY.get(q.reliability.name, 'reliable'),
                            _POLICY.get(q.durability.name, 'volatile'),
                            q.depth, _POLICY.get(q.history.name, 'keep_last')))
    if not out:
        out.append(qos_dict(_POLICY[fallback.reliability.name],
                            _POLICY[fallback.durability.name], 10))
    return out


class Recorder(Node):
    def __init__(self):
        super().__init__('dpso_recorder')
        p = declare(self, RECORDER)
        robots, compression = p['robots'], p['compression']
        path = p['bag'] or time.strftime('rosbag2_%Y_%m_%d-%H_%M_%S')
        self.tap_dir = p['tap_dir']
        self.writer = BagWriter(path, compression=compression)
        self.subs = []
        for topic, cls, q in topics(robots, tapped=bool(self.tap_dir)):
            sub = self.create_subscription(cls, topic, lambda _m: None, q, raw=True)
            self.subs.append((sub, topic, type_name(cls), q))
        self.matched_pub = self.create_publisher(String, MATCHED_TOPIC, MATCHED_QOS)
        self.matched, self.matched_wall = None, 0.0
        self.get_logger().info(f'recording {len(self.subs)} topics to {self.writer.dir}')

    def report_matched(self):
        """Publish (on change) which topics have a publisher matched, space separated: a
        simulator told to wait for the recorder (arena_sim wait_for_recorder) starts stepping
        only once its own and the robots' streams are matched, so none of it is lost."""
        now = time.monotonic()
        if now - self.matched_wall < MATCHED_PERIOD:
            return
        self.matched_wall = now
        matched = ' '.join(t for s, t, _, _ in self.subs if s.get_publisher_count() > 0)
        if matched != self.matched:
            self.matched = matched
            self.matched_pub.publish(String(data=matched))

    def loop(self, stop):
        """Every BATCH s, drain every subscription's queue into the bag; until stop() is true.
        Taking in batches costs a few microseconds per message; waking for each message would
        cost more than the message (see the module doc)."""
        w = self.writer
        subs = [(s.handle, s.msg_type, topic, tn, q) for s, topic, tn, q in self.subs]
        while not stop() and self.context.ok():
            t0 = time.monotonic()
            self.drain(subs, w)
            self.report_matched()
            time.sleep(max(0.0, BATCH - (time.monotonic() - t0)))
        self.drain(subs, w)

    def drain(self, subs, w):
        for h, cls, topic, tn, q in subs:
            take = h.take_message
            got = take(cls, True)
            while got is not None:
                data, info = got
                if topic not in w.topics:
                    w.add_topic(topic, tn, _offered(self, topic, q))
                w.write(topic, data, info['received_timestamp'], info['source_timestamp'])
                got = take(cls, True)

    def close(self):
        tapped = merge_taps(self.writer, self.tap_dir)
        self.writer.close()
        cpu = resource.getrusage(resource.RUSAGE_SELF)
        self.get_logger().info(
            f'bag closed: {self.writer.count} messages ({tapped} from taps) on '
            f'{len(self.writer.topics)} topics, '
            f'{cpu.ru_utime + cpu.ru_stime:.2f} s of CPU time')


def main(args=None):
    rclpy.init(args=args, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stopping = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stopping.append(True))
    node = Recorder()
    try:
        node.loop(lambda: bool(stopping))
    finally:
        node.close()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
