"""Behaviour of the pymunk arena (arena_sim.world) against the paper (Section 3.1) and first principles."""

import math

import numpy as np
import pytest

from arena_sim.world import World, WorldConfig
from dpso_common.angles import wrap_angle
from dpso_common.khepera import DS_HEADINGS_DEG

R = 0.06
RANGE = 0.10
F32 = 1e-6          # float32 rounding of readings (values in [0, 1])
HEAD = np.deg2rad(DS_HEADINGS_DEG)


def far_poses(n, x0=0.5, y0=0.5, dx=0.5):
    """n robots on a grid, far from each other and from (1.5, 1.5)."""
    pts = [(x0 + dx * (k % 5), y0 + 2.0 * (k // 5)) for k in range(n)]
    return np.array([(x, y, 0.0) for x, y in pts])


def make(n=1, seed=0, poses=None, **kw):
    cfg = WorldConfig(n_robots=n, **kw)
    if poses is None:
        poses = far_poses(n)
    return World(cfg, np.random.default_rng(seed), poses=poses)


def overlaps(world):
    """(worst wall penetration, worst robot-robot penetration) in m over active robots."""
    p = world.poses()[world.active]
    S = world.cfg.arena_size
    wall = max(np.max(R - p[:, 0]), np.max(R - p[:, 1]),
               np.max(p[:, 0] + R - S), np.max(p[:, 1] + R - S))
    if len(p) < 2:
        return wall, -np.inf
    d = np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])
    d[np.eye(len(p), dtype=bool)] = np.inf
    return wall, 2 * R - d.min()


# ---------------------------------------------------------------------------- IR sensing

@pytest.mark.parametrize('k', range(9))
@pytest.mark.parametrize('d', [0.0, 0.02, 0.05, 0.09])
def test_wall_reading_linear_with_bounded_noise(k, d):
    """Sensor k's ray perpendicular to the east wall at distance d reads 1 - d/0.1 +- 0.05 d/0.1."""
    theta = -HEAD[k]                                   # heading + sensor angle = 0 -> +x, east wall
    x = 3.0 - R - d
    expect = 1.0 - d / RANGE
    bound = 0.05 * d / RANGE + F32
    reads = []
    for seed in range(40):
        w = make(seed=seed, poses=[(x, 1.5, theta)])
        r = w.ir_readings()[0]
        assert abs(r[k] - expect) <= bound
        # sensors looking away from the east wall (other walls are > 1 m away) see nothing:
        # 0 plus at most +0.05 noise
        for j in range(9):
            if math.cos(HEAD[j] - HEAD[k]) <= 0.0:     # ray pointing away from the east wall
                assert 0.0 <= r[j] <= 0.05 + F32
        reads.append(r[k])
    if d > 0:   # noise is really there, and it is zero mean-ish
        assert np.std(reads) > 0.1 * 0.05 * d / RANGE
        assert abs(np.mean(reads) - expect) < 0.05 * d / RANGE * 0.5
    else:
        assert np.all(np.asarray(reads) == 1.0)


def test_noise_free_wall_reading_exact_at_oblique_angle():
    """A ray hitting the wall obliquely measures the slant distance along the ray."""
    k, alpha = 3, math.radians(30.0)
    gap = 0.03                                         # sensor-to-wall perpendicular distance
    theta = alpha - HEAD[k]                            # ray direction at 30 deg from +x
    sx = 3.0 - gap                                     # sensor x
    x = sx - R * math.cos(alpha)
    w = make(poses=[(x, 1.5, theta)], ir_noise=0.0)
    r = w.ir_readings()[0, k]
    assert r == pytest.approx(1.0 - gap / math.cos(alpha) / RANGE, abs=F32)


def test_robot_reading_head_on_and_off_centre():
    """Ray against another robot's body: centre hit at distance d, and a grazing chord hit."""
    d = 0.04
    k = 0                                              # ds0, +129.2 deg
    theta = -HEAD[k]                                   # ray along +x
    ax, ay = 1.0, 1.5
    bx = ax + R + d + R
    w = make(n=2, poses=[(ax, ay, theta), (bx, ay, 0.0)], ir_noise=0.0)
    assert w.ir_readings()[0, k] == pytest.approx(1.0 - d / RANGE, abs=F32)
    # off-centre by h: hit distance = (bx - sensor_x) - sqrt(R^2 - h^2)
    h = 0.05
    w.set_pose(1, bx, ay + h, 0.0)
    t = (bx - (ax + R)) - math.sqrt(R * R - h * h)
    assert w.ir_readings()[0, k] == pytest.approx(1.0 - t / RANGE, abs=F32)
    # miss by a hair: nothing in range
    w.set_pose(1, bx, ay + R + 1e-3, 0.0)
    assert w.ir_readings()[0, k] == 0.0


def test_readings_are_float32_exact_and_in_unit_interval():
    w = World(WorldConfig(), np.random.default_rng(3))
    for _ in range(50):
        w.step(np.full((10, 2), 0.25))
        r = w.ir_readings()
        assert r.dtype == np.float64 and r.shape == (10, 9)
        assert np.array_equal(r, r.astype(np.float32).astype(np.float64))
        assert r.min() >= 0.0 and r.max() <= 1.0


# ---------------------------------------------------------------------------- drive

def test_straight_full_speed_about_one_metre():
    """62 steps x 64 ms x 0.25 m/s = 0.992 m; slip is zero-mean, so within ~2 % (>> 4 sigma)."""
    steps = 62
    expect = steps * 0.064 * 0.25
    dists = []
    for seed in range(5):
        w = make(seed=seed, poses=[(0.7, 1.5, 0.0)])
        for _ in range(steps):
            w.step([[0.25, 0.25]])
            ws = w.wheel_speeds()
            assert np.all(np.abs(ws / 0.25 - 1.0) <= 0.10 + 1e-12)   # slip within +-10 %
        p = w.poses()[0]
        dists.append(math.hypot(p[0] - 0.7, p[1] - 1.5))
        assert abs(dists[-1] - expect) < 0.02 * expect
    assert len(set(dists)) > 1                         # slip actually perturbs the runs


def test_commands_clipped_and_steady_motion_follows_the_unicycle_exactly():
    """Without slip, once the robot has accelerated (traction bounded by drive_force), every
    control step advances it by the exact chord of the commanded unicycle arc."""
    w = make(poses=[(0.7, 1.5, 0.0)], slip_noise=0.0)
    xs = []
    for _ in range(62):
        w.step([[1.0, 5.0]])                           # both clipped to 0.25
        xs.append(w.poses()[0, 0])
    assert np.allclose(w.wheel_speeds(), 0.25)          # encoders: the clipped command
    assert np.diff(xs[2:]) == pytest.approx(0.25 * 0.064, abs=1e-12)
    # start-up: at most v^2 / (2 F/m) lost accelerating, plus one substep of delay
    cfg = w.cfg
    lost = 62 * 0.064 * 0.25 - (xs[-1] - 0.7)
    bound = 0.25 ** 2 / (2 * cfg.drive_force / cfg.mass) + 0.25 * cfg.control_dt / cfg.substeps
    assert 0.0 < lost <= bound + 1e-9

    vl, vr = 0.10, 0.20
    w = make(poses=[(1.5, 1.0, 0.3)], slip_noise=0.0)
    poses = []
    for _ in range(40):
        w.step([[vl, vr]])
        poses.append(w.poses()[0].copy())
    v, om = (vl + vr) / 2, (vr - vl) / 0.09
    chord = v * 0.064 * np.sinc(om * 0.064 / 2 / math.pi)
    for p0, p1 in zip(poses[5:], poses[6:]):
        # the first substep of a step still moves along the previous step's chord direction
        assert math.hypot(*(p1[:2] - p0[:2])) == pytest.approx(chord, rel=1e-3)
        assert wrap_angle(p1[2] - p0[2]) == pytest.approx(om * 0.064, abs=1e-9)
    assert w.time == pytest.approx(40 * 0.064) and w.step_count == 40


def test_acceleration_bounded_by_the_drive_force():
    """From rest at full command, no control step's speed change exceeds (F / m) dt."""
    w = make(poses=[(0.7, 1.5, 0.0)], slip_noise=0.0)
    body = w.arenas[0].parts[0][0]
    prev = 0.0
    for _ in range(5):
        w.step([[0.25, 0.25]])
        speed = abs(body.velocity)
        assert speed - prev <= w.cfg.drive_force / w.cfg.mass * w.cfg.control_dt + 1e-12
        prev = speed
    assert prev == pytest.approx(0.25)


def test_spin_in_place_keeps_position():
    # no slip: exactly in place, the angle advancing by omega dt each step once spun up
    w = make(poses=[(1.5, 1.5, 0.0)], slip_noise=0.0)
    th = []
    for _ in range(10):
        w.step([[-0.25, 0.25]])
        th.append(w.raw_poses()[0, 2])
    p = w.poses()[0]
    assert p[:2] == pytest.approx([1.5, 1.5], abs=1e-9)
    assert np.diff(th[2:]) == pytest.approx(0.5 / 0.09 * 0.064, abs=1e-9)
    # with slip the centre random-walks by ~0.65 mm/step (std) -> a couple of cm at most in 100 steps
    w = make(seed=1, poses=[(1.5, 1.5, 0.0)])
    for _ in range(100):
        w.step([[-0.25, 0.25]])
    p = w.poses()[0]
    assert math.hypot(p[0] - 1.5, p[1] - 1.5) < 0.03


# ---------------------------------------------------------------------------- collisions

OVERLAP_TOL = 0.008   # m; measured worst over 20k steps: 3.6 mm wall, 6.0 mm robot (4 substeps; 8: 1.6 / 2.6 mm)


def test_ten_robots_never_overlap_under_random_commands():
    """20,000 steps of 10 robots with forward-biased random commands held for 30 steps (~2 s)."""
    cfg = WorldConfig(arena_size=1.5)                 # smaller arena: many more collisions
    w = World(cfg, np.random.default_rng(7))
    crng = np.random.default_rng(8)
    worst_wall = worst_robot = -np.inf
    contacts = 0
    for k in range(20000):
        if k % 30 == 0:
            cmd = crng.uniform(-0.25, 0.25, (10, 2)) + 0.12
        w.step(cmd)
        a, b = overlaps(w)
        worst_wall, worst_robot = max(worst_wall, a), max(worst_robot, b)
        contacts += b > -1e-3
    assert worst_wall < OVERLAP_TOL
    assert worst_robot < OVERLAP_TOL
    assert contacts > 500                             # the test really exercised collisions


def test_robot_pushed_against_wall_stops_and_reads_one():
    k = 3                                             # ds3 at +13.3 deg
    theta = -HEAD[k]                                  # ds3 looks straight at the east wall
    w = make(seed=2, poses=[(2.6, 1.5, theta)])
    xs = []
    for _ in range(150):                              # 9.6 s at full speed: would travel 2.4 m
        w.step([[0.25, 0.25]])
        xs.append(w.poses()[0, 0])
    xs = np.array(xs)
    assert xs.max() < 3.0 - R + OVERLAP_TOL
    assert xs[-50:].min() > 3.0 - R - 0.01            # it is at the wall, not bounced off
    assert np.ptp(xs[-50:]) < 0.005                   # and stays there (x stopped)
    # the motors stall: the encoders count only the slip's residue (|cmd| x slip at most)
    assert np.all(np.abs(w.wheel_speeds()[0]) <= 0.25 * 0.1 + 1e-9)
    # slip turns it a little against the wall; ds3's ray then meets the wall at phi from the
    # normal, R (1 - cos phi) / cos phi from the sensor on the touching body's edge
    p = w.poses()[0]
    phi = p[2] + HEAD[k]
    d = R * (1.0 - math.cos(phi)) / math.cos(phi)
    r = w.ir_readings()[0]
    assert abs(r[k] - (1.0 - d / RANGE)) <= 0.05 * d / RANGE + OVERLAP_TOL / RANGE
    assert r[8] <= 0.05 + F32                         # rear sensor sees nothing


def test_robots_collide_head_on_and_do_not_pass_through():
    # without slip a perfectly head-on pair pushes symmetrically and stops, touching, forever
    w = make(n=2, poses=[(1.0, 1.5, 0.0), (2.0, 1.5, math.pi)], slip_noise=0.0)
    for _ in range(150):
        w.step([[0.25, 0.25], [0.25, 0.25]])
        p = w.poses()
        assert p[0, 0] < p[1, 0]
        assert overlaps(w)[1] < OVERLAP_TOL
    assert p[:, 0] == pytest.approx([1.5 - R, 1.5 + R], abs=OVERLAP_TOL)
    assert p[:, 1] == pytest.approx([1.5, 1.5], abs=1e-9)
    # with slip they meet slightly off-centre, may slide past each other, but never overlap
    w = make(n=2, seed=3, poses=[(1.0, 1.5, 0.0), (2.0, 1.5, math.pi)])
    met = False
    for _ in range(150):
        w.step([[0.25, 0.25], [0.25, 0.25]])
        o = overlaps(w)[1]
        assert o < OVERLAP_TOL
        met |= o > -1e-3
    assert met


# ---------------------------------------------------------------------------- determinism

def run_commands(seed, steps=500):
    w = World(WorldConfig(arena_size=1.5), np.random.default_rng(seed))
    crng = np.random.default_rng(99)
    irs = []
    for k in range(steps):
        w.step(crng.uniform(-0.25, 0.25, (10, 2)) + 0.1)
        irs.append(w.ir_readings())
    return w.poses(), np.array(irs)


def test_same_seed_identical_different_seed_differs():
    p1, ir1 = run_commands(5)
    p2, ir2 = run_commands(5)
    assert np.array_equal(p1, p2) and np.array_equal(ir1, ir2)
    p3, _ = run_commands(6)
    assert not np.array_equal(p1, p3)


# ---------------------------------------------------------------------------- activity / placement

def test_set_active_false_removes_robot_from_sensing_and_motion():
    k = 0
    ax = 1.0
    w = make(n=2, poses=[(ax, 1.5, -HEAD[k]), (ax + 2 * R + 0.03, 1.5, 0.0)], ir_noise=0.0)
    assert w.ir_readings()[0, k] == pytest.approx(0.7, abs=F32)
    w.set_active(1, False)
    assert list(w.active) == [True, False]
    r = w.ir_readings()
    assert r[0, k] == 0.0 and np.all(r[1] == 0.0)
    before = w.poses()[1].copy()
    for _ in range(20):
        w.step([[0.0, 0.0], [0.25, 0.25]])
    assert np.array_equal(w.poses()[1], before)
    assert np.all(w.wheel_speeds()[1] == 0.0)
    # robot 0 may drive through where robot 1 stands: it is not in the space
    w.set_pose(0, ax, 1.5, 0.0)
    for _ in range(20):
        w.step([[0.25, 0.25], [0.0, 0.0]])
    assert w.poses()[0, 0] > before[0]
    w.set_active(1, True)
    w.set_pose(1, 2.5, 1.5, 0.0)
    assert w.active.all()


@pytest.mark.parametrize('seed', range(30))
def test_place_randomly_never_overlaps(seed):
    w = World(WorldConfig(), np.random.default_rng(seed))
    w.place_randomly()
    m = w.cfg.placement_margin
    wall, robot = overlaps(w)
    assert wall <= -m + 1e-12 and robot <= -m + 1e-12
    p = w.poses()
    assert np.all((p[:, 2] > -math.pi) & (p[:, 2] <= math.pi))
    # crowded arena still works
    w = World(WorldConfig(arena_size=0.8), np.random.default_rng(seed))
    wall, robot = overlaps(w)
    assert wall <= -m + 1e-12 and robot <= -m + 1e-12


def test_teleport_random_is_free_and_moves_only_that_robot():
    w = World(WorldConfig(arena_size=1.0), np.random.default_rng(4))
    for i in range(10):
        before = w.poses()
        w.teleport_random(i)
        after = w.poses()
        others = np.arange(10) != i
        assert np.array_equal(before[others], after[others])
        wall, robot = overlaps(w)
        assert wall <= -w.cfg.placement_margin + 1e-12
        assert robot <= -w.cfg.placement_margin + 1e-12


def test_poses_theta_wrapped():
    w = make(poses=[(1.5, 1.5, 3 * math.pi)], slip_noise=0.0)
    assert w.poses()[0, 2] == pytest.approx(math.pi)
    for _ in range(50):
        w.step([[-0.25, 0.25]])
        th = w.poses()[0, 2]
        assert -math.pi < th <= math.pi
    assert float(wrap_angle(-math.pi)) == math.pi


def test_bad_command_shape_rejected():
    w = make(n=2)
    with pytest.raises(ValueError):
        w.step(np.zeros((3, 2)))
    with pytest.raises(ValueError):
        w.step([[np.nan, 0.0], [0.0, 0.0]])
