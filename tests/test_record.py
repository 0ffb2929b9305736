"""scripts/run --record: a real distributed run recorded to an MCAP bag in rosbag2's layout, read
back with the mcap library; the run's pictures; scripts/replay on that bag and on the same bag
without the simulator's topics (what a run on real robots leaves)."""
import csv
import json
import os
import subprocess
import sys
from collections import defaultdict

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from PIL import Image

ROBOTS, ITERATIONS, DT_NS = 3, 1, 64_000_000
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    out = tmp_path_factory.mktemp('recorded')
    env = dict(os.environ, ROS_DOMAIN_ID=str(60 + os.getpid() % 30),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    cmd = [sys.executable, '-m', 'dpso_experiments.run', '--robots', str(ROBOTS),
           '--particles', str(ROBOTS), '--iterations', str(ITERATIONS), '--eval-seconds', '2',
           '--skip-final', '--seed', '3', '--record', '--out', str(out),
           '--neighborhood', 'model_b']     # robots read relative positions: they are recorded
    p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300,
                       start_new_session=True)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    msgs = defaultdict(list)                     # topic -> [(log time, decoded)], file order
    with open(out / 'bag' / 'bag_0.mcap', 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            assert schema.encoding == 'ros2msg' and channel.message_encoding == 'cdr'
            msgs[channel.topic].append((message.log_time, decoded))
    with open(out / 'summary.json') as f:
        summary = json.load(f)
    with open(out / 'evaluations.csv') as f:
        evals = list(csv.DictReader(f))
    return out, env, msgs, summary, evals


def stamp_ns(m):
    return m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec


def test_bag_has_rosbag2_layout_and_metadata(recorded):
    out, _, msgs, _, _ = recorded
    with open(out / 'bag' / 'metadata.yaml') as f:
        info = yaml.safe_load(f)['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['relative_file_paths'] == ['bag_0.mcap']
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in info['topics_with_message_count']}
    assert counts == {t: len(v) for t, v in msgs.items()}
    assert info['message_count'] == sum(counts.values())
    meta = {t['topic_metadata']['name']: t['topic_metadata']
            for t in info['topics_with_message_count']}
    assert meta['/robot_0/ir_proximity']['type'] == 'dpso_interfaces/msg/IrProximity'
    assert meta['/robot_0/ir_proximity']['type_description_hash'].startswith('RIHS01_')
    # the QoS the publishers offered: sensor streams best effort, particle bests latched
    assert meta['/robot_0/ir_proximity']['offered_qos_profiles'][0]['reliability'] == \
        'best_effort'
    assert meta['/swarm/particle_best']['offered_qos_profiles'][0]['durability'] == \
        'transient_local'
    for r in range(ROBOTS):
        for topic in ('ir_proximity', 'joint_states', 'cmd_vel', 'relative_positions',
                      'learning_status'):
            assert counts.get(f'/robot_{r}/{topic}', 0) > 0, topic
    assert counts['/arena_sim/true_poses'] > 0 and counts['/clock'] > 0


def test_every_ir_reading_and_command_is_in_the_bag_in_order(recorded):
    _, _, msgs, summary, evals = recorded
    for r in range(ROBOTS):
        last_end = max(round(float(e['sim_time']) * 1e9) for e in evals if int(e['robot']) == r)
        ir = [stamp_ns(m) for _, m in msgs[f'/robot_{r}/ir_proximity']]
        cmd = [stamp_ns(m) for _, m in msgs[f'/robot_{r}/cmd_vel']]
        assert ir == sorted(ir) and cmd == sorted(cmd)             # in order
        # no step missing up to the robot's last evaluation (after it, the robots have stopped
        # answering and the simulator steps on at its own pace); step 0 is re-published
        steps = sorted(set(t for t in ir if t <= last_end))
        assert steps == list(range(0, last_end + 1, DT_NS))
        # an answer to every step (and to each re-publication of step 0)
        assert sorted(set(cmd)) == list(range(0, cmd[-1] + 1, DT_NS))
        assert len(cmd) - cmd.count(0) == len(set(cmd)) - 1
        assert cmd[-1] >= last_end and set(cmd) <= set(ir)
        for _, m in msgs[f'/robot_{r}/ir_proximity']:
            assert len(m.proximity) == 9 and all(0.0 <= p <= 1.0 for p in m.proximity)
    # poses (and wheel speeds) are published once per step; step 0's only once, at the
    # simulator's start, before anyone can have matched it
    for topic in ['/arena_sim/true_poses'] + [f'/robot_{r}/joint_states' for r in range(ROBOTS)]:
        got = sorted(set(stamp_ns(m) for _, m in msgs[topic]))
        assert got[:len(steps) - 1] == steps[1:] or got[:len(steps)] == steps, topic


def test_every_particle_best_and_evaluation_is_in_the_bag(recorded):
    _, _, msgs, summary, evals = recorded
    bests = [m for _, m in msgs['/swarm/particle_best']]
    assert sorted((b.particle_id, b.iteration) for b in bests) == \
        [(p, k) for p in range(ROBOTS) for k in range(ITERATIONS + 1)]
    for r in range(ROBOTS):
        its = [b.iteration for b in bests if b.robot_id == r]
        assert its == sorted(its)
    for h in summary['history']:
        perf = [b.performance for b in bests if b.iteration == h['iteration']]
        assert max(perf) == h['best'] and np.mean(perf) == pytest.approx(h['mean'], abs=1e-15)
    recs = [m for _, m in msgs['/swarm/evaluations']]
    for r in range(ROBOTS):
        got = [(m.particle_id, m.iteration, m.performance) for m in recs if m.robot_id == r]
        want = [(int(e['particle']), int(e['iteration']), float(e['performance']))
                for e in evals if int(e['robot']) == r]
        assert got == want


def check_image(path, frames=1):
    assert os.path.getsize(path) < 5e6
    with Image.open(path) as im:
        im.verify()
    with Image.open(path) as im:
        assert im.size[0] > 200 and getattr(im, 'n_frames', 1) >= frames


def test_run_draws_trajectories_and_animation(recorded):
    out = recorded[0]
    check_image(out / 'trajectories.png')
    check_image(out / 'arena.gif', frames=5)


def replay(env, bag, out):
    p = subprocess.run([sys.executable, '-m', 'dpso_experiments.replay', str(bag), '--out',
                        str(out)], env=env, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    return p.stdout.split()


def test_replay_draws_the_pictures_from_the_bag(recorded, tmp_path):
    out, env, *_ = recorded
    files = replay(env, out / 'bag', tmp_path)
    assert sorted(os.path.basename(f) for f in files) == \
        ['arena.gif', 'timeseries.png', 'trajectories.png']
    check_image(tmp_path / 'trajectories.png')
    check_image(tmp_path / 'arena.gif', frames=5)
    check_image(tmp_path / 'timeseries.png')


def test_replay_of_a_run_without_simulator_dead_reckons(recorded, tmp_path):
    """Only the robots' own topics (what real robots publish): paths from the encoders."""
    from dpso_experiments.bag import BagWriter
    out, env, *_ = recorded
    w = BagWriter(tmp_path / 'robots_only')
    with open(out / 'bag' / 'bag_0.mcap', 'rb') as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if channel.topic in ('/arena_sim/true_poses', '/clock'):
                continue
            if channel.topic not in w.topics:
                w.add_topic(channel.topic, schema.name,
                            yaml.safe_load(channel.metadata['offered_qos_profiles']))
            w.write(channel.topic, message.data, message.log_time, message.publish_time)
    w.close()
    files = replay(env, tmp_path / 'robots_only', tmp_path / 'pictures')
    assert sorted(os.path.basename(f) for f in files) == \
        ['arena.gif', 'timeseries.png', 'trajectories.png']
    check_image(tmp_path / 'pictures' / 'trajectories.png')


def test_dead_reckoning_of_constant_wheel_speeds_is_a_circle():
    from dpso_experiments.trajectories import dead_reckon
    axle, vl, vr = 0.09, 0.05, 0.10
    t = np.arange(0, 20, 0.001)
    p = dead_reckon(t, np.full_like(t, vl), np.full_like(t, vr), axle)
    radius = axle / 2 * (vr + vl) / (vr - vl)       # centre at (0, radius)
    assert np.allclose(np.hypot(p[:, 0], p[:, 1] - radius), radius, atol=1e-4)
    assert p[-1, 2] == pytest.approx((vr - vl) / axle * t[-1], rel=1e-3)


def test_replay_tells_learning_alone_and_team_apart(tmp_path):
    """A run with the end protocol: one bag through three simulator starts."""
    from dpso_experiments import replay as rp
    env = dict(os.environ, ROS_DOMAIN_ID=str(30 + os.getpid() % 30),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    cmd = [sys.executable, '-m', 'dpso_experiments.run', '--robots', '2', '--particles', '2',
           '--iterations', '1', '--eval-seconds', '2', '--final-test-repeats', '2', '--seed', '1',
           '--record', '--out', str(tmp_path)]
    p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300,
                       start_new_session=True)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    # what the learning robots sent while the recorder's settle let them run on is the learning
    # phase's: none of it reaches the alone phase, where robot 1 is no team member
    with open(tmp_path / 'summary.json') as f:
        assert json.load(f)['rejected']['monitor'] == {}
    segs, evals = rp._segments(str(tmp_path / 'bag'))
    last = rp._label(segs, evals)
    assert sorted(last) == ['alone', 'learn', 'team']
    assert [last[k]['n'] for k in ('learn', 'alone', 'team')] == [2, 1, 2]
    with open(tmp_path / 'evaluations.csv') as f:
        want = [(e['phase'], int(e['robot']), float(e['performance'])) for e in csv.DictReader(f)]
    assert sorted((e['phase'], e['robot'], e['performance']) for e in evals) == sorted(want)
    check_image(tmp_path / 'trajectories.png')
    files = replay(env, tmp_path / 'bag', tmp_path / 'replay')
    assert len(files) == 3
