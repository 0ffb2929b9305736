"""Every custom message crosses real DDS between two OS processes intact."""
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, 'ros_helpers'))


def test_every_message_crosses_dds_intact(processes):
    from messages import SAMPLES, make, to_plain
    processes.start_helper('pubsub.py', 'pub')
    sub = processes.start_helper('pubsub.py', 'sub', stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True)
    out, err = sub.communicate(timeout=60)
    got = {}
    for line in out.splitlines():
        if line.startswith('MSG '):
            got.update(json.loads(line[4:]))
    assert set(got) == set(SAMPLES), f'missing {set(SAMPLES) - set(got)}; stderr: {err[-2000:]}'
    for name in SAMPLES:
        sent = json.loads(json.dumps(to_plain(make(name))))
        assert got[name] == sent, name


def test_float32_fields_round_trip_within_precision():
    """Fields declared float32 keep 7 significant digits (what a driver's readings need)."""
    from dpso_interfaces.msg import IrProximity
    m = IrProximity()
    m.proximity = [0.1234567] * 9
    assert all(abs(v - 0.1234567) < 1e-7 for v in m.proximity)
