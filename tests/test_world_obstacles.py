"""Obstacles of the changing arena (arena_sim.obstacles, World.set_obstacles): seen by the IR
rays like the walls, solid to the robots, never under a placed or repositioned robot."""
import math

import numpy as np
import pytest

from arena_sim import obstacles as obst
from arena_sim.world import World, WorldConfig
from dpso_common.khepera import DS_HEADINGS_DEG

R = 0.06
HEAD = np.deg2rad(DS_HEADINGS_DEG)


def world(poses, n=None, seed=0):
    poses = np.asarray(poses, dtype=float)
    return World(WorldConfig(n_robots=len(poses)), np.random.default_rng(seed), poses=poses)


@pytest.mark.parametrize('k', [0, 3, 4, 8])
@pytest.mark.parametrize('d', [0.01, 0.04, 0.08])
def test_a_post_reads_like_a_wall_at_the_same_distance(k, d):
    """Sensor k pointing at a post d m away reads 1 - d / 0.1 within the noise band, in the
    middle of the arena where no wall is in reach; without the post it reads ~0."""
    theta = -HEAD[k]                        # the sensor looks along +x
    w = world([(1.0, 1.5, theta)])
    before = w.ir_readings()[0, k]
    r = 0.1
    w.set_obstacles([(1.0 + R + d + r, 1.5, r)], np.random.default_rng(1))
    got = w.ir_readings()[0, k]
    assert before <= 0.05 + 1e-6
    assert abs(got - (1 - d / 0.1)) <= 0.05 * d / 0.1 + 1e-6


def test_a_robot_driving_at_a_post_is_stopped_by_it():
    w = world([(1.0, 1.5, 0.0)])
    w.set_obstacles([(1.4, 1.5, 0.1)], np.random.default_rng(1))
    for _ in range(200):                    # 12.8 s at full speed: 1.6 m if nothing stopped it
        w.step([[0.127, 0.127]])
    x = w.poses()[0, 0]
    assert x <= 1.4 - 0.1 - R + 2e-3        # touching the post, not through it
    assert x > 1.2                          # and it did drive up to it
    assert np.all(np.abs(w.wheel_speeds()) < 0.03)   # stalled: the encoders read ~0
    w.set_obstacles([], np.random.default_rng(1))    # the post removed: it drives on
    for _ in range(50):
        w.step([[0.127, 0.127]])
    assert w.poses()[0, 0] > x + 0.2


def test_a_post_placed_on_a_robot_moves_it_out_and_teleports_avoid_posts():
    w = world([(1.0, 1.0, 0.0), (2.0, 2.0, 0.0), (0.5, 2.5, 0.0)])
    layout = [(1.0, 1.0, 0.3), (2.05, 2.0, 0.2)]
    moved = w.set_obstacles(layout, np.random.default_rng(3))
    assert moved == [0, 1]
    p = w.poses()
    assert tuple(p[2]) == (0.5, 2.5, 0.0)                      # the one not hit stays
    assert not obst.overlapping(np.array(layout), p[:, :2], R).any()
    rng = np.random.default_rng(4)
    big = [(1.5, 1.5, 1.0)]                                    # most of the arena
    w.set_obstacles(big, rng)
    for _ in range(300):
        w.teleport_random(0, rng)
        assert not obst.overlapping(np.array(big), w.poses()[:1, :2], R).any()


def test_random_placement_keeps_clear_of_posts():
    cfg = WorldConfig(n_robots=10)
    w = World(cfg, np.random.default_rng(0))
    w.set_obstacles([(1.5, 1.5, 0.8)], np.random.default_rng(1))
    for s in range(20):
        w.rngs[0] = np.random.default_rng(s)
        w.place_randomly()
        assert not obst.overlapping(w.obstacles(), w.poses()[:, :2], R).any()


def test_no_obstacles_give_the_plain_arenas_numbers():
    """An empty layout changes nothing: the same readings and poses, step for step."""
    a = World(WorldConfig(n_robots=4), np.random.default_rng(5))
    b = World(WorldConfig(n_robots=4), np.random.default_rng(5))
    b.set_obstacles([], np.random.default_rng(0))
    cmd = np.tile([0.1, 0.12], (4, 1))
    for _ in range(100):
        assert np.array_equal(a.ir_readings(), b.ir_readings())
        a.step(cmd)
        b.step(cmd)
    assert np.array_equal(a.poses(), b.poses())


@pytest.mark.parametrize('layout,why', [
    ([(1.0, 1.0)], 'rows of'), ([(1.0, 1.0, 0.0)], 'radius'), ([(0.05, 1.0, 0.1)], 'inside'),
    ([(1.0, math.nan, 0.1)], 'finite'), ([(2.95, 1.0, 0.1)], 'inside')])
def test_bad_layouts_are_refused_and_change_nothing(layout, why):
    w = world([(1.0, 1.0, 0.0)])
    w.set_obstacles([(2.0, 2.0, 0.1)], np.random.default_rng(0))
    with pytest.raises(obst.ObstacleError, match=why):
        w.set_obstacles(layout, np.random.default_rng(0))
    assert w.obstacles().tolist() == [[2.0, 2.0, 0.1]]


def test_schedule_layouts_keep_their_gaps():
    s = obst.schedule(np.random.default_rng(0), 40, 70, 5, 0.1, 3.0, 0.15)
    assert sorted(s) == [40, 70]
    for lay in s.values():
        assert lay.shape == (5, 3)
        assert np.all(lay[:, :2] >= 0.25 - 1e-12) and np.all(lay[:, :2] <= 2.75 + 1e-12)
        d = np.hypot(*(lay[:, None, :2] - lay[None, :, :2]).transpose(2, 0, 1))
        assert d[~np.eye(5, dtype=bool)].min() >= 0.35 - 1e-12
    assert not np.array_equal(s[40], s[70])
    with pytest.raises(obst.ObstacleError, match='do not fit'):
        obst.random_layout(np.random.default_rng(0), 30, 0.5, 3.0, 0.1)


def test_posts_that_leave_no_room_change_nothing():
    w = world([(1.5, 1.5, 0.0), (0.5, 0.5, 0.0)])
    p = w.poses()
    grid = np.linspace(0.25, 2.75, 7)      # 49 posts that cover the whole floor
    with pytest.raises(obst.ObstacleError, match='no free place'):
        w.set_obstacles([(x, y, 0.25) for x in grid for y in grid], np.random.default_rng(0))
    assert np.array_equal(w.poses(), p) and len(w.obstacles()) == 0


def test_an_arenas_posts_do_not_touch_the_other_arenas_of_a_batch():
    """Arenas stepped together: each reads as it would alone, posts or none."""
    from arena_sim.world import Arenas
    cfg = WorldConfig(n_robots=3)
    both = Arenas(cfg, [np.random.default_rng(1), np.random.default_rng(2)])
    one = World(cfg, np.random.default_rng(1))
    other = World(cfg, np.random.default_rng(2))
    layout = [(1.0, 1.0, 0.3), (2.0, 2.2, 0.2)]
    both.set_obstacles(0, layout, np.random.default_rng(9))
    one.set_obstacles(layout, np.random.default_rng(9))
    cmd = np.tile([0.12, 0.1], (3, 1))
    for _ in range(300):
        r = both.ir_readings()
        assert np.array_equal(r[0], one.ir_readings())
        assert np.array_equal(r[1], other.ir_readings())
        both.step(np.stack([cmd, cmd]))
        one.step(cmd)
        other.step(cmd)
    assert np.array_equal(both.poses()[0], one.poses())
    assert np.array_equal(both.poses()[1], other.poses())
