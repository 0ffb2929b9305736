"""arena.gif (trajectories.animate): every frame shows each robot where it was at that frame's
time, once, and the animation plays at twice real time."""
import numpy as np
from PIL import Image

from dpso_experiments import trajectories

BLUE = np.array([31, 119, 180])      # tab10's first colour: robot 0


def straight_run(seconds=10.0, dt=0.064):
    """One robot driving along +x at 0.2 m/s from (0.5, 1.5), heading 0."""
    t = np.arange(0.0, seconds + 1e-9, dt)
    poses = np.zeros((len(t), 1, 3))
    poses[:, 0, 0] = 0.5 + 0.2 * t
    poses[:, 0, 1] = 1.5
    return dict(title='straight', t=t, poses=poses, windows={0: (0.0, seconds)}, arena=3.0)


def frames(path):
    with Image.open(path) as im:
        out = []
        for k in range(im.n_frames):
            im.seek(k)
            out.append(np.asarray(im.convert('RGB')).astype(int))
        return out, im.info['duration']


def body_pixels(img):
    """Pixels of robot 0's colour whose four neighbours are too: the disc, not the 1-pixel
    trail."""
    m = (np.abs(img - BLUE).sum(axis=2) < 40)
    inner = m.copy()
    inner[1:-1, 1:-1] &= m[:-2, 1:-1] & m[2:, 1:-1] & m[1:-1, :-2] & m[1:-1, 2:]
    inner[[0, -1], :] = False
    inner[:, [0, -1]] = False
    return np.argwhere(inner)


def wall_columns(img):
    """Pixel columns of the arena's left (x = 0) and right (x = 3 m) walls (grey 0.2; the
    axes' frame is black)."""
    dark = (np.abs(img - 51).max(axis=2) < 12).sum(axis=0)
    cols = np.flatnonzero(dark > 0.5 * dark.max())
    left, right = cols[cols < cols.mean()], cols[cols > cols.mean()]
    return left.mean(), right.mean()


def test_each_frame_shows_the_robot_once_where_it_was(tmp_path):
    panel = straight_run()
    path = trajectories.animate(str(tmp_path / 'arena.gif'), [panel])
    imgs, duration = frames(path)
    step = trajectories.GIF_STEP
    assert len(imgs) == int(10.0 / step + 1e-9) + 1         # one frame per step of the window
    assert duration == 1000 * step / 2                      # played at twice real time
    x0, x3 = wall_columns(imgs[0])
    per_m = (x3 - x0) / 3.0
    radius_px = trajectories.BODY_RADIUS * per_m
    t = panel['t']
    first = len(body_pixels(imgs[0]))
    assert first > 0.25 * np.pi * radius_px ** 2           # the disc, less its rim and tick
    for k, img in enumerate(imgs):
        px = body_pixels(img)
        # one disc: a body left over from an earlier frame would double it
        assert 0.6 * first < len(px) < 1.4 * first, k
        assert np.ptp(px[:, 1]) <= 2 * radius_px, k
        i = int(np.searchsorted(t, k * step + 1e-9, side='right')) - 1
        want = x0 + panel['poses'][i, 0, 0] * per_m          # the pose at the frame's time
        got = (px[:, 1].min() + px[:, 1].max() + 1) / 2       # pixel centres; a mean leans
        assert abs(got - want) < 1.5, (k, got, want)          # a frame's travel is 3.9 px
