"""Signed swarm messages (dpso_robot.signing): keys, signatures, replay, rate limits, and the
checks and file writes that go with them. Messages cross a serialisation round trip, as they
would over DDS."""
import os
import stat
import time

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from dpso_interfaces.msg import EvaluationRecord, IrProximity, LearningStatus, ParticleBest
from dpso_common import rejections
from dpso_common.background import BackgroundWriter, CsvLog, LatestWrite
from dpso_robot import signing, validation

NONCE = '00' * 15 + '01'


@pytest.fixture
def keys(tmp_path):
    d = tmp_path / 'keys'
    signing.provision(d, 3)
    return d


def wire(m):
    return deserialize_message(serialize_message(m), type(m))


def best(robot=0, performance=0.5):
    m = ParticleBest(robot_id=robot, particle_id=robot, iteration=2, performance=performance,
                     evaluations=2)
    m.position = np.linspace(-1.0, 1.0, 24)
    m.header.stamp.sec = 12
    return m


def signer(keys, r, nonce=NONCE, clock_us=1000):
    return signing.Signer(signing.load_private_key(signing.key_file(keys, r)), nonce, clock_us)


def verifier(keys, clock=lambda: 0.0, rates=None):
    return signing.Verifier(signing.load_keyring(os.path.join(keys, signing.KEYRING_FILE)),
                            NONCE, rates, clock)


def test_provisioned_keys_are_private_and_never_overwritten(keys):
    for r in range(3):
        assert stat.S_IMODE(os.stat(signing.key_file(keys, r)).st_mode) == 0o600
    assert stat.S_IMODE(os.stat(keys / signing.KEYRING_FILE).st_mode) == 0o644
    assert sorted(signing.load_keyring(keys / signing.KEYRING_FILE)) == [0, 1, 2]
    with pytest.raises(FileExistsError):
        signing.provision(keys, 3)
    os.chmod(signing.key_file(keys, 1), 0o644)
    with pytest.raises(PermissionError):
        signing.load_private_key(signing.key_file(keys, 1))
    nonce = signing.provision_run(keys, 2)            # a new run: new keys, new nonce
    assert len(bytes.fromhex(nonce)) == signing.NONCE_BYTES
    assert sorted(signing.load_keyring(keys / signing.KEYRING_FILE)) == [0, 1]


@pytest.mark.parametrize('make', [
    best,
    lambda: EvaluationRecord(robot_id=0, particle_id=0, iteration=3, kind=1, performance=0.25,
                             duration=30.0, steps=469, weights=np.arange(24.0)),
    # float32 fields set from doubles: the signer must sign what goes on the wire
    lambda: LearningStatus(robot_id=0, iteration=4, phase=1, elapsed=0.1, neighbours=[2, 0, 1],
                           current_performance=1 / 3, best_performance=0.7)])
def test_a_signed_message_is_accepted_once(keys, make):
    v = verifier(keys)
    m = wire(signer(keys, 0).sign(make()))
    assert v.check(m) is None
    v.commit(m)
    assert v.check(m) == 'replayed'


def test_forgeries_are_rejected_by_reason(keys):
    v = verifier(keys)
    assert v.check(wire(best())) == 'unsigned'
    tampered = signer(keys, 0).sign(best(performance=0.5))
    tampered.performance = 1.0
    assert v.check(wire(tampered)) == 'bad_signature'
    other_run = signer(keys, 0, nonce='ff' * 16).sign(best())
    assert v.check(wire(other_run)) == 'bad_signature'
    liar = signer(keys, 1).sign(best(robot=0))      # robot 1 signs a best in robot 0's name
    assert v.check(wire(liar)) == 'wrong_sender'
    m = signer(keys, 0).sign(best())
    m.header.frame_id = 'x' * 10000
    assert v.check(wire(m)) == 'oversized'
    stranger = signer(keys, 0).sign(best(robot=0))
    stranger.robot_id = 7
    assert v.check(wire(stranger)) == 'unknown_robot'
    assert signing.Verifier(None, '').check(wire(signer(keys, 0).sign(best()))) == 'no_keyring'


def test_replay_window_per_sender_and_type_and_across_restarts(keys):
    v = verifier(keys)
    s0 = signer(keys, 0)
    first, second = wire(s0.sign(best())), wire(s0.sign(best()))
    status = wire(s0.sign(LearningStatus(robot_id=0)))
    for m in (second, status):       # other types have their own sequence
        assert v.check(m) is None
        v.commit(m)
    assert v.check(first) == 'replayed'           # older than one already accepted
    # a message rejected later (content) is not taken as seen
    third = wire(s0.sign(best()))
    assert v.check(third) is None
    assert v.check(third) is None
    restarted = signer(keys, 0, clock_us=10_000)  # its counter starts at the clock again
    assert v.check(wire(restarted.sign(best()))) is None


def test_rate_limit_per_sender(keys):
    now = [0.0]
    v = verifier(keys, clock=lambda: now[0], rates={'ParticleBest': (10.0, 5)})
    s0, s1 = signer(keys, 0), signer(keys, 1)
    got = [v.check(wire(s0.sign(best()))) for _ in range(7)]
    assert got == [None] * 5 + ['rate_limited'] * 2
    assert v.check(wire(s1.sign(best(robot=1)))) is None      # another sender is not held up
    now[0] = 0.5                                              # 5 tokens back
    assert [v.check(wire(s0.sign(best()))) for _ in range(6)] == [None] * 5 + ['rate_limited']


def test_fixed_size_arrays_cannot_carry_another_length():
    """The lengths test_faults once injected (23 or 25 weights, 8 or 10 readings) no longer
    exist on the wire: the types carry exactly 24 weights and 9 readings."""
    for n in (23, 25):
        m = ParticleBest()
        m.position = [0.1] * n
        assert len(wire(m).position) == validation.NUM_WEIGHTS
    for n in (8, 10):
        m = IrProximity()
        m.proximity = [0.5] * n
        assert len(wire(m).proximity) == validation.NUM_SENSORS


def test_record_and_status_content_checks():
    owner = {0: 0, 1: 1}
    ok = dict(robot_id=0, particle_id=0, iteration=2, kind=1, performance=0.5,
              weights=[0.1] * 24, owner_of=owner, robots=2)
    assert validation.check_evaluation_record(**ok) is None
    for change, reason in [(dict(robot_id=5), 'unknown_robot'), (dict(kind=9), 'unknown_kind'),
                           (dict(particle_id=1), 'not_owner'), (dict(particle_id=7),
                                                                 'unknown_particle'),
                           (dict(performance=1.5), 'performance_out_of_range'),
                           (dict(weights=[np.nan] * 24), 'non_finite_position'),
                           (dict(iteration=9, iterations=3), 'iteration_out_of_window'),
                           (dict(learning=False), 'not_fixed'),
                           (dict(kind=2), 'fixed_while_learning')]:
        assert validation.check_evaluation_record(**dict(ok, **change)) == reason, change
    assert validation.check_evaluation_record(**dict(ok, learning=False, kind=2,
                                                     particle_id=validation.NO_PARTICLE)) is None
    assert validation.check_evaluation_record(**dict(ok, kind=3)) is None     # select
    assert validation.check_status(0, 1, [0, 1], (0.0, 0.5, 0.5), 2, 2) is None
    assert validation.check_status(0, 1, list(range(50)), (0.0,), 2, 2) == 'oversized'
    assert validation.check_status(0, 9, [], (0.0,), 2, 2) == 'unknown_phase'
    assert validation.check_status(0, 1, [], (np.nan,), 2, 2) == 'non_finite_status'


def test_a_full_disk_is_counted_never_raised(tmp_path, monkeypatch):
    w = BackgroundWriter()
    log = CsvLog('/dev/full', ['a'], w)          # every write fails with ENOSPC
    for i in range(3):
        log.write([i])
    assert w.flush()
    assert w.errors == 3 and 'No space left' in w.last_error

    def full(*_a, **_k):
        raise OSError(28, 'No space left on device')
    monkeypatch.setattr(rejections, 'write_json_atomic', full)
    rl = rejections.RejectionLog(str(tmp_path / 'r.json'), period=0.0, writer=w)
    rl.count('unsigned')
    assert w.flush()
    assert rl.write_errors == 1 and rl.counts == {'unsigned': 1}
    w.close()


def test_background_rows_arrive_in_order(tmp_path):
    w = BackgroundWriter()
    log = CsvLog(str(tmp_path / 'e.csv'), ['i'], w)
    for i in range(100):
        log.write([i])
    log.close()
    w.close()
    assert (tmp_path / 'e.csv').read_text().split() == ['i'] + [str(i) for i in range(100)]


def test_only_the_newest_checkpoint_waits_for_a_slow_disk(tmp_path):
    """Checkpoints and counts files come faster than a loaded disk takes their fsyncs: while
    one waits in the writer's queue a newer one replaces it, so the queue never grows and a
    stop waits for two writes at most, the newest state last."""
    import threading
    w = BackgroundWriter()
    disk = threading.Event()
    w.submit(disk.wait, 10.0)                # the disk is busy
    while not w._busy:
        time.sleep(0.001)
    written = []
    latest = LatestWrite(w, written.append)
    for i in range(200):
        latest.submit(i)
    assert len(w._jobs) == 1                 # one write waits, not 200
    disk.set()
    assert w.flush()
    latest.submit(200)
    assert w.flush()
    w.close()
    assert written == [199, 200]


def test_the_search_for_a_wrong_sender_is_bounded(keys, monkeypatch):
    monkeypatch.setattr(signing, 'SENDER_SEARCHES', (1.0, 2))
    v = verifier(keys)
    liar = wire(signer(keys, 1).sign(best(robot=0)))
    assert [v.check(liar) for _ in range(3)] == ['wrong_sender'] * 2 + ['bad_signature']
