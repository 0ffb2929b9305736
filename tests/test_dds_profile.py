"""config/fastdds.xml and fastdds_localhost.xml: scripts/run gives one to every process of a run
(unless the user set a profile of their own), the second with localhost discovery, and Fast DDS
reads both without complaint (it prints XMLPARSER errors for a profile it cannot read, as the bad
one here shows)."""
import re
import select
import subprocess
import sys

from dpso_experiments import run, run_nodes

NODE = ('import rclpy; rclpy.init(); n = rclpy.create_node("profile_check"); '
        'n.destroy_node(); rclpy.shutdown(); print("up")')


def participant(env, profile):
    p = subprocess.run([sys.executable, '-c', NODE], env=dict(env, **{run_nodes.DDS_PROFILES: profile}),
                       capture_output=True, text=True, timeout=60)
    return p.returncode, p.stdout + p.stderr


def test_scripts_run_gives_its_profile_unless_one_is_set(monkeypatch, tmp_path):
    monkeypatch.delenv(run_nodes.DDS_PROFILES, raising=False)
    monkeypatch.delenv('ROS_AUTOMATIC_DISCOVERY_RANGE', raising=False)
    monkeypatch.setenv('ROS_DOMAIN_ID', '7')
    out = tmp_path / 'out'
    opts = run.parse_args(['--robots', '10', '--out', str(out)])
    local = run.ros_env(opts)[run_nodes.DDS_PROFILES]       # scripts/run's default: LOCALHOST
    assert local == str(out / 'fastdds_localhost.xml')
    text = open(local).read()
    # 10 robots and 4 more nodes, 24 spare ids: ids 32 .. 37 named, from 7400 + 250 x 7 + 10 + 64
    assert re.findall(r'<port>(\d+)</port>', text) == [str(9224 + 2 * k) for k in range(6)]
    template = open(run_nodes.dds_profiles('LOCALHOST')).read()
    start, end = text.index('\n          <!-- participant ids'), text.index('</initialPeersList>')
    assert text[:start] + text[end + len('</initialPeersList>'):] == template
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'SUBNET')    # robots on other hosts
    assert run.ros_env(opts)[run_nodes.DDS_PROFILES].endswith('/fastdds.xml')
    monkeypatch.setenv(run_nodes.DDS_PROFILES, '/etc/mine.xml')
    assert run.ros_env(opts)[run_nodes.DDS_PROFILES] == '/etc/mine.xml'


def test_a_run_of_few_participants_gets_the_profile_as_installed(tmp_path):
    assert run_nodes.run_dds_profile('LOCALHOST', 3, 8, str(tmp_path)) == \
        run_nodes.dds_profiles('LOCALHOST')          # 8 + 24 spare: rmw's ids 0 .. 31 do
    last = run_nodes.run_dds_profile('LOCALHOST', 3, 200, str(tmp_path))
    ports = [int(p) for p in re.findall(r'<port>(\d+)</port>', open(last).read())]
    assert ports[-1] == run_nodes.discovery_port(3, 119) < 7400 + 250 * 4    # within domain 3
    assert len(ports) == 120 - 32


FILLER = (
    'import sys, time, rclpy\n'
    'ctxs, nodes = [rclpy.Context() for _ in range(32)], []\n'
    'for i, c in enumerate(ctxs):\n'
    '    rclpy.init(context=c); nodes.append(rclpy.create_node(f"filler_{i}", context=c))\n'
    'print("up", flush=True); time.sleep(120)\n')
PROBE = (
    'import sys, time, rclpy\n'
    'rclpy.init(); n = rclpy.create_node(sys.argv[1]); t0 = time.time()\n'
    'while sys.argv[2] not in n.get_node_names() and time.time() - t0 < 8: time.sleep(0.05)\n'
    'print(sys.argv[2] in n.get_node_names(), len(n.get_node_names()), flush=True)\n'
    'time.sleep(1)\n')


def _probe_pair(env):
    """Two participants started after 32 others: whether each discovered the other within 8 s,
    and how many nodes each saw by then."""
    a = subprocess.Popen([sys.executable, '-c', PROBE, 'probe_a', 'probe_b'], env=env,
                         stdout=subprocess.PIPE, text=True)
    b = subprocess.run([sys.executable, '-c', PROBE, 'probe_b', 'probe_a'], env=env,
                       capture_output=True, text=True, timeout=60)
    out_a, _ = a.communicate(timeout=60)
    return [line.split() for line in (out_a, b.stdout)]


def test_participants_past_the_32_of_localhost_discovery_find_each_other(ros_env, tmp_path):
    """rmw_fastrtps's localhost discovery sends to participant ids 0 .. 31 only: two
    participants past them see those 32 and never each other (a 30-robot run with its
    emulator, recorder and a ros2 tool has 35). The run's profile names the ports of the ids
    past them."""
    env = dict(ros_env, **{run_nodes.DDS_PROFILES: run_nodes.dds_profiles('LOCALHOST')})
    filler = subprocess.Popen([sys.executable, '-c', FILLER], env=env, stdout=subprocess.PIPE,
                              text=True)
    try:
        ready, _, _ = select.select([filler.stdout], [], [], 60)
        assert ready and filler.stdout.readline().strip() == 'up'     # ids 0 .. 31 taken
        assert _probe_pair(env) == [['False', '33']] * 2, 'rmw now tries more than 32 ids?'
        profile = run_nodes.run_dds_profile('LOCALHOST', ros_env['ROS_DOMAIN_ID'], 10,
                                            str(tmp_path))
        pair = _probe_pair(dict(env, **{run_nodes.DDS_PROFILES: profile}))
        assert [seen for seen, _ in pair] == ['True'] * 2, pair
    finally:
        filler.kill()
        filler.wait()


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
