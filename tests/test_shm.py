"""The cleaner of Fast DDS files in /dev/shm (dpso_experiments.shm): only a dead process's,
never a live or a just-created one's."""
import fcntl
import os

from dpso_experiments.shm import clean_stale_fastdds_shm


def _segment(d, name, age, now):
    for f in (name, name + '_el', f'sem.{name}_mutex'):
        (d / f).write_bytes(b'x')
        os.utime(d / f, (now - age, now - age))


def test_only_old_unlocked_files_go(tmp_path):
    now = 1e9
    _segment(tmp_path, 'fastrtps_port7411', 3600, now)      # its process died long ago
    _segment(tmp_path, 'fastrtps_0123abcd', 3600, now)
    _segment(tmp_path, 'fastrtps_port7413', 5, now)          # just created, not yet locked
    _segment(tmp_path, 'fastrtps_port7415', 3600, now)       # a live process holds its lock
    held = os.open(tmp_path / 'fastrtps_port7415_el', os.O_RDONLY)
    fcntl.flock(held, fcntl.LOCK_SH)
    (tmp_path / 'other_file_el').write_bytes(b'x')           # not Fast DDS's
    os.utime(tmp_path / 'other_file_el', (now - 3600, now - 3600))
    try:
        assert clean_stale_fastdds_shm(str(tmp_path), now=now) == 2
    finally:
        os.close(held)
    assert sorted(os.listdir(tmp_path)) == sorted(
        ['other_file_el'] + [f for n in ('fastrtps_port7413', 'fastrtps_port7415')
                             for f in (n, n + '_el', f'sem.{n}_mutex')])
    assert clean_stale_fastdds_shm(str(tmp_path), now=now) == 1     # the lock was let go
    assert clean_stale_fastdds_shm(str(tmp_path), now=now + 3600) == 1   # grown old
    assert os.listdir(tmp_path) == ['other_file_el']



def test_empty_files_of_dead_creators_go(tmp_path):
    """A port or segment file left empty (its creator killed before sizing it) makes every
    participant that opens it wait forever: it goes once old, unless a live process holds its
    lock. A port some sender re-created, sized, without a lock file, stays (it works)."""
    now = 1e9

    def empty(name, age, lock=False):
        (tmp_path / name).write_bytes(b'')
        os.utime(tmp_path / name, (now - age, now - age))
        if lock:
            (tmp_path / (name + '_el')).write_bytes(b'')

    empty('fastrtps_port7004', 3600)                         # killed while creating it
    empty('fastrtps_5e9a0c1d2b3f4e5a', 3600, lock=True)      # its lock free: dead too
    (tmp_path / 'sem.fastrtps_port7004_mutex').write_bytes(b'x' * 32)
    empty('fastrtps_port7006', 5)                            # being created now
    empty('fastrtps_port7008', 3600, lock=True)              # a live process holds it
    held = os.open(tmp_path / 'fastrtps_port7008_el', os.O_RDONLY)
    fcntl.flock(held, fcntl.LOCK_SH)
    (tmp_path / 'fastrtps_port7010').write_bytes(b'x' * 64)  # sized: a sender's, it works
    os.utime(tmp_path / 'fastrtps_port7010', (now - 3600, now - 3600))
    try:
        assert clean_stale_fastdds_shm(str(tmp_path), now=now) == 2
    finally:
        os.close(held)
    assert sorted(os.listdir(tmp_path)) == ['fastrtps_port7006', 'fastrtps_port7008',
                                            'fastrtps_port7008_el', 'fastrtps_port7010']


def _port(d, port):
    (d / f'fastrtps_port{port}').write_bytes(b'x')
    (d / f'fastrtps_port{port}_el').write_bytes(b'x')


def test_a_reservation_holds_the_domains_free_ports_only(tmp_path):
    from dpso_experiments.shm import PortReservation, domain_ports
    assert domain_ports(3) == range(8150, 8400)          # 7400 + 250 d, 250 numbers
    for port in (8160, 8161, 8163, 7410, 8400):          # 7410, 8400: domains 0 and 4
        _port(tmp_path, port)
    live = os.open(tmp_path / 'fastrtps_port8163_el', os.O_RDONLY)
    fcntl.flock(live, fcntl.LOCK_EX)                     # a live listener's
    res = PortReservation(3, shm_dir=str(tmp_path), limit=3)
    try:
        assert res.hold_free() == [8160, 8161]
        assert res.hold_free() == []                     # held already
        # a new process of the domain (as Fast DDS does) cannot lock them
        probe = os.open(tmp_path / 'fastrtps_port8160_el', os.O_RDONLY)
        try:
            fcntl.flock(probe, fcntl.LOCK_EX | fcntl.LOCK_NB)
            raise AssertionError('a held port could be locked')
        except BlockingIOError:
            pass
        finally:
            os.close(probe)
        os.close(live)                                   # that process died too
        _port(tmp_path, 8165)
        assert res.hold_free() == [8163, 8165]
        assert list(res.held) == [8161, 8163, 8165]      # at most 3: the oldest let go
    finally:
        res.release()
    assert res.held == {}
