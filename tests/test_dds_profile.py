"""config/fastdds.xml and fastdds_localhost.xml: scripts/run gives one to every process of a run
(unless the user set a profile of their own), the second with localhost discovery, and Fast DDS
reads both without complaint (it prints XMLPARSER errors for a profile it cannot read, as the bad
one here shows)."""
import subprocess
import sys

from dpso_experiments import run, run_nodes

NODE = ('import rclpy; rclpy.init(); n = rclpy.create_node("profile_check"); '
        'n.destroy_node(); rclpy.shutdown(); print("up")')


def participant(env, profile):
    p = subprocess.run([sys.executable, '-c', NODE], env=dict(env, **{run_nodes.DDS_PROFILES: profile}),
                       capture_output=True, text=True, timeout=60)
    return p.returncode, p.stdout + p.stderr


def test_scripts_run_gives_its_profile_unless_one_is_set(monkeypatch):
    monkeypatch.delenv(run_nodes.DDS_PROFILES, raising=False)
    monkeypatch.delenv('ROS_AUTOMATIC_DISCOVERY_RANGE', raising=False)
    local = run.ros_env()[run_nodes.DDS_PROFILES]       # scripts/run's default: LOCALHOST
    assert local == run_nodes.dds_profiles('LOCALHOST')
    assert local.endswith('fastdds_localhost.xml')
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'SUBNET')    # robots on other hosts
    assert run.ros_env()[run_nodes.DDS_PROFILES].endswith('/fastdds.xml')
    monkeypatch.setenv(run_nodes.DDS_PROFILES, '/etc/mine.xml')
    assert run.ros_env()[run_nodes.DDS_PROFILES] == '/etc/mine.xml'


def test_only_the_localhost_profile_announces_more_often():
    """Over a network (the multihost links are rate-limited to 112 kbit/s a robot) the
    announcements keep Fast DDS's 3 s; the two profiles differ in that only."""
    net = open(run_nodes.dds_profiles('SUBNET')).read()
    local = open(run_nodes.dds_profiles('LOCALHOST')).read()
    assert 'leaseAnnouncement' not in net and 'leaseAnnouncement' in local
    def lines(text):                    # past the comment; the profile's name aside
        return [x for x in text[text.index('<dds'):].replace('_localhost', '').splitlines()
                if 'leaseAnnouncement' not in x]
    assert lines(local) == lines(net)


def test_fast_dds_reads_the_profiles(ros_env, tmp_path):
    bad = tmp_path / 'bad.xml'
    bad.write_text(open(run_nodes.dds_profiles()).read().replace('<count>30</count>',
                                                           '<count>thirty</count>'))
    code, out = participant(ros_env, str(bad))
    assert code == 0 and 'XMLPARSER' in out, out           # the check sees a bad profile
    for discovery in ('SUBNET', 'LOCALHOST'):
        code, out = participant(ros_env, run_nodes.dds_profiles(discovery))
        assert code == 0 and out.strip() == 'up', (discovery, out)


LATE = r'''
import os, subprocess, sys, threading, time
import rclpy
from dpso_experiments.shm import PortReservation
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64
QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
JOINER = """
import time, rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64
rclpy.init(); n = rclpy.create_node('late_joiner'); t = time.time()
pub = n.create_publisher(Float64, 'late_join', QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
while pub.get_subscription_count() < 1: time.sleep(0.001)
pub.publish(Float64(data=t))
time.sleep(5)
"""
rclpy.init()
node = rclpy.create_node('old_timer')
heard = []
node.create_subscription(Float64, 'late_join', lambda m: heard.append(time.time() - m.data), QOS)
ex = SingleThreadedExecutor(); ex.add_node(node)
threading.Thread(target=ex.spin, daemon=True).start()
ports = PortReservation(os.environ['ROS_DOMAIN_ID'])
time.sleep(3.5)              # past this participant's initial announcements
for k in range(int(sys.argv[1])):
    n0, t0 = len(heard), time.time()
    p = subprocess.Popen([sys.executable, '-c', JOINER], stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL)   # a held port's Fast DDS error line
    while len(heard) == n0 and time.time() - t0 < 10:
        time.sleep(0.005)
    p.kill(); p.wait()
    ports.hold_free()       # as scripts/run does before it restarts a killed child
print(' '.join(f'{x:.3f}' for x in heard))
'''


def test_a_node_that_joins_a_running_graph_is_heard_within_a_second(ros_env):
    """A robot of a new phase, a restarted node: its participant joins participants that are
    past their initial announcements. Fast DDS's default leaves such a pair undiscovered until
    the old one's next periodic announcement, up to 3 s later (measured here: 9 of 20 joiners
    took 1.4 to 3.0 s); the profile's 0.5 s period bounds that. Latency: the joiner's creation
    to its first message's arrival. Each joiner is killed once heard, and the ports it leaves
    are held before the next starts, as scripts/run does (shm.PortReservation; without,
    some joiners took the dead one's port and were heard late, or not within 10 s)."""
    p = subprocess.run([sys.executable, '-c', LATE, '10'], capture_output=True, text=True,
                       timeout=150, env=dict(ros_env, **{run_nodes.DDS_PROFILES:
                                                         run_nodes.dds_profiles('LOCALHOST')}))
    assert p.returncode == 0, p.stderr[-2000:]
    lat = [float(x) for x in p.stdout.split()]
    assert len(lat) == 10, p.stdout
    assert sum(x > 1.0 for x in lat) <= 2, lat
