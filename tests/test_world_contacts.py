"""Finite traction and contact friction of the arena (arena_sim.world), against first principles;
the real-robot stand-in's IR response and bumper; batched arenas equal single ones."""
import math

import numpy as np
import pytest

from arena_sim.sensors import KHEPERA3_TABLE
from arena_sim.world import Arenas, World, WorldConfig
from dpso_common.khepera import DS_HEADINGS_DEG

R = 0.06
V = 0.25
HEAD = np.deg2rad(DS_HEADINGS_DEG)


def push_wall(angle_deg, mu, steps=100):
    """A robot driven at full speed into the east wall, heading angle_deg from its normal.
    Returns (sliding speed along the wall over the last 20 steps, deepest penetration)."""
    a = math.radians(angle_deg)
    w = World(WorldConfig(n_robots=1, slip_noise=0.0, contact_friction=mu),
              np.random.default_rng(0), poses=[(3.0 - R - 0.001, 1.0, a)])
    ys, xs = [], []
    for _ in range(steps):
        w.step([[V, V]])
        ys.append(w.poses()[0, 1])
        xs.append(w.poses()[0, 0])
    return (ys[-1] - ys[-21]) / (20 * 0.064), max(xs) - (3.0 - R)


@pytest.mark.parametrize('mu', [0.3, 0.6])
@pytest.mark.parametrize('angle', [0, 15, 25, 45, 60, 75])
def test_pushing_a_wall_stalls_below_the_friction_angle_and_slides_above(angle, mu):
    """Coulomb friction with a saturated drive: the drive pushes with F along the desired
    velocity error, the wall's normal force is F cos a and friction holds up to mu F cos a, so
    the robot stalls when tan a <= mu and slides at v (sin a - mu cos a) otherwise."""
    slide, pen = push_wall(angle, mu)
    a = math.radians(angle)
    expect = V * max(0.0, math.sin(a) - mu * math.cos(a))
    if math.tan(a) < mu - 0.05:
        assert abs(slide) < 1e-6
    assert slide == pytest.approx(expect, abs=0.012)
    assert pen < 0.002                       # pressed, never through


@pytest.mark.parametrize('phi', [0, 10, 20, 25, 40, 55])
def test_two_robots_meeting_at_an_angle_lock_or_slide_past(phi):
    """Two robots driving at each other, offset so that the contact normal is phi off their
    headings: friction mu holds the tangential push F sin phi while tan phi <= mu (they lock,
    stuck together as the paper's real robots got), and they slide past each other above."""
    mu = 0.6
    h = 2 * R * math.sin(math.radians(phi))
    w = World(WorldConfig(n_robots=2, slip_noise=0.0, contact_friction=mu),
              np.random.default_rng(0), poses=[(1.0, 1.5, 0.0), (2.0, 1.5 + h, math.pi)])
    for _ in range(120):
        w.step([[V, V], [V, V]])
    p0 = w.poses()
    for _ in range(30):
        w.step([[V, V], [V, V]])
    p1 = w.poses()
    gap = math.hypot(*(p1[0, :2] - p1[1, :2])) - 2 * R
    if math.tan(math.radians(phi)) < mu - 0.05:
        assert abs(gap) < 0.002                              # in contact...
        assert np.abs(p1[:, :2] - p0[:, :2]).max() < 1e-6     # ...and stuck
    else:
        assert gap > 0.5                                     # they got past each other


def test_bumper_is_the_contact_circle_and_sensors_stay_on_the_body():
    """With a 6.5 cm bumper ring on a 6 cm body, a robot pressed against a wall stops with its
    centre 6.5 cm from it, so the sensor facing the wall reads 1 - 0.005 / 0.1 (linear model)."""
    k = 3
    w = World(WorldConfig(n_robots=1, slip_noise=0.0, ir_noise=0.0, bumper_radius=0.065),
              np.random.default_rng(0), poses=[(2.7, 1.5, -HEAD[k])])
    for _ in range(100):
        w.step([[V, V]])
    x = w.poses()[0, 0]
    assert x == pytest.approx(3.0 - 0.065, abs=0.002)
    sensor_gap = 3.0 - (x + R)          # the sensor at the body edge looks straight at the wall
    assert w.ir_readings()[0, k] == pytest.approx(1.0 - sensor_gap / 0.1, abs=1e-6)
    with pytest.raises(ValueError):
        WorldConfig(bumper_radius=0.05)


@pytest.mark.parametrize('row', [1, 6, 10, 16, 18])
def test_khepera3_response_follows_the_calibrated_table(row):
    """The real-robot stand-in reads the Webots Khepera III table, normalised by its 0 cm value,
    with the table's relative Gaussian noise: mean within 4 standard errors, spread as listed."""
    d, raw, rel = KHEPERA3_TABLE[row]
    k = 3
    w = World(WorldConfig(n_robots=1, ir_model='khepera3'), np.random.default_rng(row),
              poses=[(3.0 - R - d, 1.5, -HEAD[k])])
    r = np.array([w.ir_readings()[0, k] for _ in range(400)])
    mean = raw / KHEPERA3_TABLE[0, 1]
    sd = rel * mean
    assert abs(r.mean() - mean) < 4 * sd / 20 + 1e-6
    if mean + 3 * sd < 1.0 and mean - 3 * sd > 0.0:          # clipping does not bias the spread
        assert r.std() == pytest.approx(sd, rel=0.2)


def test_khepera3_response_falls_off_much_faster_than_linear():
    """At 5 cm the calibrated sensor gives about a tenth of its 0 cm value; the linear model a half."""
    k = 3
    lin = World(WorldConfig(n_robots=1, ir_noise=0.0), np.random.default_rng(0),
                poses=[(3.0 - R - 0.0495, 1.5, -HEAD[k])])
    exp = World(WorldConfig(n_robots=1, ir_model='khepera3'), np.random.default_rng(0),
                poses=[(3.0 - R - 0.0495, 1.5, -HEAD[k])])
    assert lin.ir_readings()[0, k] == pytest.approx(0.505, abs=1e-6)
    assert np.mean([exp.ir_readings()[0, k] for _ in range(200)]) == \
        pytest.approx(420 / 3983, rel=0.1)


def test_batched_arenas_give_each_arena_its_own_single_world_numbers():
    """Arenas steps A spaces together: every arena's poses, readings and encoder speeds are
    bit-identical to a World with the same seed and commands (an arena never sees the others)."""
    A, n, steps = 3, 4, 300
    cfg = WorldConfig(n_robots=n, arena_size=1.0)
    batch = Arenas(cfg, [np.random.default_rng(s) for s in range(A)])
    singles = [World(cfg, np.random.default_rng(s)) for s in range(A)]
    crng = np.random.default_rng(9)
    for k in range(steps):
        cmd = crng.uniform(-V, V, (A, n, 2)) + 0.1
        rb = batch.ir_readings()
        for a, w in enumerate(singles):
            assert np.array_equal(rb[a], w.ir_readings())
            w.step(cmd[a])
        batch.step(cmd)
        if k == 100:
            batch.teleport_random(1, 2, np.random.default_rng(5))
            singles[1].teleport_random(2, np.random.default_rng(5))
    for a, w in enumerate(singles):
        assert np.array_equal(batch.poses()[a], w.poses())
        assert np.array_equal(batch.wheel_speeds()[a], w.wheel_speeds())
