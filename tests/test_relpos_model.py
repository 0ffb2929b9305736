"""Tests for the emulated relative-positioning board (paper Sec. 6.1)."""

import math

import numpy as np
import pytest

from relpos_emulator.model import (
    Measurement,
    RelPosConfig,
    measure,
    true_range_bearing,
    visibility,
)
from dpso_common.angles import wrap_angle


def _line(middle_y=0.0):
    # observer 0 at origin, 1 in the middle, 2 far away along +x
    return np.array([[0.0, 0.0, 0.0], [0.5, middle_y, 1.0], [1.0, 0.0, -2.0]])


def test_defaults_match_spec():
    c = RelPosConfig()
    assert c.max_range == 5.0
    assert c.max_range > math.hypot(3.0, 3.0)  # covers the arena diagonal
    assert c.range_noise == 0.10
    assert c.bearing_noise == pytest.approx(math.radians(3.0))
    assert c.occlusion is True
    assert c.body_radius == 0.06


# ---------------------------------------------------------------- occlusion

def test_occlusion_in_a_line_hides_far_robot_both_ways():
    cfg = RelPosConfig()
    vis = visibility(_line(), cfg)
    assert not vis[0, 2] and not vis[2, 0]
    # the middle one sees and is seen by both ends
    assert vis[0, 1] and vis[1, 0] and vis[1, 2] and vis[2, 1]
    assert not vis.diagonal().any()

    ms = measure(_line(), cfg, np.random.default_rng(0))
    assert list(ms[0].ids) == [1]
    assert list(ms[2].ids) == [1]
    assert list(ms[1].ids) == [0, 2]


def test_occlusion_boundary_at_body_radius():
    cfg = RelPosConfig()
    # still blocking when the middle centre is just inside the body radius of the segment
    assert not visibility(_line(cfg.body_radius - 0.005), cfg)[0, 2]
    # visible again when the middle one moved aside by more than body radius + margin
    moved = visibility(_line(cfg.body_radius + 0.01), cfg)
    assert moved[0, 2] and moved[2, 0]
    ms = measure(_line(-(cfg.body_radius + 0.01)), cfg, np.random.default_rng(1))
    assert list(ms[0].ids) == [1, 2]
    assert list(ms[2].ids) == [0, 1]


def test_occlusion_can_be_disabled():
    vis = visibility(_line(), RelPosConfig(occlusion=False))
    assert vis[0, 2] and vis[2, 0]


def test_robot_beyond_segment_end_does_not_occlude():
    # third robot on the line but behind the observer (outside the segment)
    poses = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [-0.3, 0.0, 0.0]])
    vis = visibility(poses, RelPosConfig())
    assert vis[0, 1] and vis[1, 0]
    # but 2 is hidden from 1 by 0
    assert not vis[1, 2] and not vis[2, 1]


# ---------------------------------------------------------------- range limit

@pytest.mark.parametrize("max_range", [2.0, 5.0])
def test_range_limit(max_range):
    cfg = RelPosConfig(max_range=max_range)
    rng = np.random.default_rng(42)
    beyond = np.array([[0.0, 0.0, 0.3], [max_range + 1e-3, 0.0, 0.0]])
    inside = np.array([[0.0, 0.0, 0.3], [max_range - 1e-3, 0.0, 0.0]])
    assert not visibility(beyond, cfg).any()
    v = visibility(inside, cfg)
    assert v[0, 1] and v[1, 0]
    for _ in range(500):
        mb = measure(beyond, cfg, rng)
        assert len(mb[0]) == 0 and len(mb[1]) == 0
        mi = measure(inside, cfg, rng)
        assert list(mi[0].ids) == [1] and list(mi[1].ids) == [0]


# ---------------------------------------------------------------- range noise

def test_range_noise_statistics():
    cfg = RelPosConfig()
    r_true = 1.5
    poses = np.array([[0.0, 0.0, 0.0], [r_true, 0.0, 0.0]])
    rng = np.random.default_rng(123)
    r = np.array([measure(poses, cfg, rng)[0].ranges[0] for _ in range(10_000)])
    assert np.all(r >= 0.0)
    # mean within 1 % of the truth (standard error is ~0.1 %)
    assert abs(r.mean() - r_true) < 0.01 * r_true
    # std dev 10 % of the range, +- 0.5 percentage points (sampling error ~0.07 pp)
    assert abs(r.std(ddof=1) / r_true - 0.10) < 0.005


def test_range_noise_scales_with_range():
    cfg = RelPosConfig()
    rng = np.random.default_rng(7)
    for r_true in (0.3, 3.0):
        poses = np.array([[0.0, 0.0, 0.0], [0.0, r_true, 0.0]])
        r = np.array([measure(poses, cfg, rng)[1].ranges[0] for _ in range(4000)])
        assert abs(r.std(ddof=1) / r_true - 0.10) < 0.01


def test_zero_noise_is_exact():
    cfg = RelPosConfig(range_noise=0.0, bearing_noise=0.0)
    poses = np.array([[0.2, -0.4, 1.1], [1.0, 0.7, -0.5]])
    ms = measure(poses, cfg, np.random.default_rng(0))
    rt, bt = true_range_bearing(poses)
    assert ms[0].ranges[0] == pytest.approx(rt[0, 1])
    assert ms[0].bearings[0] == pytest.approx(bt[0, 1])


# ---------------------------------------------------------------- bearings

# one target per quadrant of the observer's frame (local bearing, distance)
_LOCAL = [(0.3, 1.0), (2.0, 0.8), (-2.5, 1.2), (-0.9, 0.6)]


def _quadrant_poses(theta=0.7, origin=(0.4, -0.2)):
    ox, oy = origin
    rows = [[ox, oy, theta]]
    for b, d in _LOCAL:
        a = theta + b
        rows.append([ox + d * math.cos(a), oy + d * math.sin(a), 0.0])
    return np.array(rows)


def test_true_bearings_all_quadrants_rotated_observer():
    poses = _quadrant_poses()
    ranges, bearings = true_range_bearing(poses)
    for j, (b, d) in enumerate(_LOCAL, start=1):
        assert bearings[0, j] == pytest.approx(b, abs=1e-12)
        assert ranges[0, j] == pytest.approx(d, abs=1e-12)
    # symmetric ranges, zero diagonal, bearings in (-pi, pi]
    assert np.allclose(ranges, ranges.T)
    assert np.all(ranges.diagonal() == 0.0)
    assert np.all((bearings > -math.pi) & (bearings <= math.pi))


def test_true_bearing_simple_cases():
    # observer facing +y: a robot at +x is on its right (-pi/2), at -x on its left (+pi/2)
    poses = np.array([[0.0, 0.0, math.pi / 2], [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    _, b = true_range_bearing(poses)
    assert b[0, 1] == pytest.approx(-math.pi / 2)
    assert b[0, 2] == pytest.approx(math.pi / 2)
    assert b[0, 3] == pytest.approx(0.0)


def test_noisy_bearings_all_quadrants():
    cfg = RelPosConfig()
    poses = _quadrant_poses()
    rng = np.random.default_rng(5)
    sig = cfg.bearing_noise
    draws = []
    for _ in range(2000):
        m = measure(poses, cfg, rng)[0]
        assert list(m.ids) == [1, 2, 3, 4]
        assert np.all((m.bearings > -math.pi) & (m.bearings <= math.pi))
        err = wrap_angle(m.bearings - np.array([b for b, _ in _LOCAL]))
        assert np.all(np.abs(err) < 6 * sig)
        draws.append(err)
    err = np.array(draws)
    assert np.all(np.abs(err.mean(axis=0)) < 0.1 * sig)
    assert np.allclose(err.std(axis=0, ddof=1), sig, rtol=0.1)


def test_bearing_wraps_near_pi():
    # target right behind the observer, noise must wrap, never leave (-pi, pi]
    cfg = RelPosConfig(bearing_noise=0.2)
    poses = np.array([[0.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    rng = np.random.default_rng(11)
    b = np.array([measure(poses, cfg, rng)[0].bearings[0] for _ in range(2000)])
    assert np.all((b > -math.pi) & (b <= math.pi))
    assert (b > 0).any() and (b < 0).any()
    assert np.all(np.abs(wrap_angle(b - math.pi)) < 6 * 0.2)


def test_wrap_angle_range():
    assert wrap_angle(math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(-7.0) == pytest.approx(-7.0 + 2 * math.pi)


# ---------------------------------------------------------------- active mask

def test_inactive_robots_neither_observe_nor_are_observed():
    cfg = RelPosConfig()
    poses = _quadrant_poses()
    active = np.array([True, True, False, True, True])
    vis = visibility(poses, cfg, active)
    assert not vis[2].any() and not vis[:, 2].any()
    ms = measure(poses, cfg, np.random.default_rng(3), active=active)
    assert len(ms) == 5
    assert len(ms[2]) == 0
    for i in (0, 1, 3, 4):
        assert 2 not in ms[i].ids
    assert list(ms[0].ids) == [1, 3, 4]


def test_inactive_robot_does_not_occlude():
    cfg = RelPosConfig()
    vis = visibility(_line(), cfg, active=[True, False, True])
    assert vis[0, 2] and vis[2, 0]
    assert not vis[1].any() and not vis[:, 1].any()


# ---------------------------------------------------------------- determinism

def _random_swarm(seed, n=10):
    r = np.random.default_rng(seed)
    return np.column_stack([r.uniform(-1.5, 1.5, (n, 2)), r.uniform(-math.pi, math.pi, n)])


def test_same_seed_same_output():
    cfg = RelPosConfig()
    poses = _random_swarm(99)
    a = measure(poses, cfg, np.random.default_rng(2024))
    b = measure(poses, cfg, np.random.default_rng(2024))
    c = measure(poses, cfg, np.random.default_rng(2025))
    assert all(isinstance(m, Measurement) for m in a)
    for ma, mb in zip(a, b):
        assert ma.observer == mb.observer
        np.testing.assert_array_equal(ma.ids, mb.ids)
        np.testing.assert_array_equal(ma.ranges, mb.ranges)
        np.testing.assert_array_equal(ma.bearings, mb.bearings)
    assert any(not np.array_equal(ma.ranges, mc.ranges) for ma, mc in zip(a, c) if len(ma))


def test_measure_matches_visibility_on_random_swarm():
    # cross-check the vectorised occlusion against a plain triple loop
    cfg = RelPosConfig(max_range=1.5, body_radius=0.1)
    for seed in range(20):
        poses = _random_swarm(seed, n=12)
        active = np.random.default_rng(seed + 100).random(12) > 0.2
        vis = visibility(poses, cfg, active)
        xy = poses[:, :2]
        for i in range(12):
            for j in range(12):
                exp = active[i] and active[j] and i != j and np.linalg.norm(xy[j] - xy[i]) <= cfg.max_range
                if exp:
                    for k in range(12):
                        if k in (i, j) or not active[k]:
                            continue
                        s = xy[j] - xy[i]
                        t = np.clip(np.dot(xy[k] - xy[i], s) / np.dot(s, s), 0.0, 1.0)
                        if np.linalg.norm(xy[k] - (xy[i] + t * s)) < cfg.body_radius:
                            exp = False
                            break
                assert vis[i, j] == exp, (seed, i, j)
        ms = measure(poses, cfg, np.random.default_rng(seed), active)
        for i, m in enumerate(ms):
            np.testing.assert_array_equal(m.ids, np.flatnonzero(vis[i]))
            assert m.ranges.shape == m.ids.shape == m.bearings.shape


def test_small_and_bad_inputs():
    cfg = RelPosConfig()
    assert measure(np.zeros((0, 3)), cfg, np.random.default_rng(0)) == []
    ms = measure(np.zeros((1, 3)), cfg, np.random.default_rng(0))
    assert len(ms) == 1 and len(ms[0]) == 0
    with pytest.raises(ValueError):
        measure(np.zeros((3, 2)), cfg, np.random.default_rng(0))
    with pytest.raises(ValueError):
        visibility(np.zeros((3, 3)), cfg, active=[True, False])
