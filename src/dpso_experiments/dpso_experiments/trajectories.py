"""Pictures of what the robots did: poses in, PNG / GIF out (no ROS). Used by scripts/run (true
poses from the simulator), scripts/replay (a bag) and the experiment report (the headless engine).

A panel is one evaluation seen from above: dict(title, t (T,) [s], poses (T, n, 3) [m, m, rad],
windows {robot: (t0, t1)} [s], arena (side [m] or None: no walls known, e.g. dead reckoning),
optionally posts (m, 3) [m]: the obstacles in force, x, y, radius).
Each robot's path is drawn over its own window (its evaluation), start as a ring, end as the body
with a heading tick.
"""
import os

import numpy as np

BODY_RADIUS = 0.06   # [m], Khepera III (arena_sim.world.WorldConfig)
ARENA = 3.0          # [m], side of the simulated arena
GIF_STEP = 0.24      # [s] of sim time between animation frames (at 2 x: 12 cs, GIF's unit)
GIF_SPEED = 2.0      # the animation plays at this many times real time
GIF_MAX_FRAMES = 240
GIF_DPI = 100        # 340 x 360 pixels per panel


def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def eval_windows(evaluations, phase, which, eval_seconds):
    """{robot: (t0, t1)}: the first or last ('first' / 'last') evaluation of each robot in a
    phase; evaluations are dicts with phase, robot, sim_time (its end [s]) and optionally
    duration [s] (else eval_seconds)."""
    out = {}
    for e in evaluations:
        if e['phase'] != phase:
            continue
        end = float(e['sim_time'])
        r = int(e['robot'])
        if r not in out or (end < out[r][1] if which == 'first' else end > out[r][1]):
            out[r] = (end - float(e.get('duration') or eval_seconds), end)
    return out


def _colours(n):
    plt = _plt()
    cmap = plt.get_cmap('tab10' if n <= 10 else 'tab20')
    return [cmap(i % cmap.N) for i in range(n)]


def _frame(ax, arena, title, posts=()):
    for x, y, r in posts:
        ax.add_patch(_plt().Circle((x, y), r, color='0.55', lw=0))
    if arena is not None:
        ax.add_patch(_plt().Rectangle((0, 0), arena, arena, fill=False, lw=3, ec='0.2'))
        pad = 0.05 * arena
        ax.set_xlim(-pad, arena + pad)
        ax.set_ylim(-pad, arena + pad)
    ax.set_aspect('equal')
    ax.set_title(title, fontsize=9)
    ax.set_xlabel('x [m]', fontsize=8)
    ax.set_ylabel('y [m]', fontsize=8)
    ax.tick_params(labelsize=7)


def _body(ax, pose, colour, alpha=1.0):
    plt = _plt()
    x, y, th = pose
    c = ax.add_patch(plt.Circle((x, y), BODY_RADIUS, color=colour, alpha=alpha, zorder=3))
    ln, = ax.plot([x, x + BODY_RADIUS * np.cos(th)], [y, y + BODY_RADIUS * np.sin(th)],
                  color='k', lw=1, zorder=4)
    return c, ln


def _mask(t, window):
    return (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)


def draw_trajectories(path, panels, suptitle=None):
    """One subplot per panel; returns path (None when no panel has poses)."""
    panels = [p for p in panels if len(p['t'])]
    if not panels:
        return None
    plt = _plt()
    fig, axes = plt.subplots(1, len(panels), figsize=(4.6 * len(panels), 4.8), squeeze=False)
    for ax, p in zip(axes[0], panels):
        t, poses = np.asarray(p['t']), np.asarray(p['poses'])
        _frame(ax, p.get('arena', ARENA), p['title'], p.get('posts', ()))
        if p.get('arena') is None:
            ax.autoscale()
        cols = _colours(poses.shape[1])
        for r in range(poses.shape[1]):
            w = p['windows'].get(r)
            if w is None:
                continue
            m = _mask(t, w)
            if not m.any():
                continue
            xy = poses[m, r]
            ax.plot(xy[:, 0], xy[:, 1], color=cols[r], lw=1.2, label=f'robot {r}')
            ax.plot(xy[0, 0], xy[0, 1], 'o', mfc='none', mec=cols[r], ms=6)
            _body(ax, xy[-1], cols[r])
        if poses.shape[1] <= 10:
            ax.legend(fontsize=6, loc='upper right', framealpha=0.6)
    if suptitle:
        fig.suptitle(suptitle, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def animate(path, panels, step=GIF_STEP, speed=GIF_SPEED, max_frames=GIF_MAX_FRAMES):
    """GIF of the panels side by side, each at the same time into its window (the union of its
    robots' windows), one frame per `step` s of sim time (fewer if over max_frames), trails
    drawn, played at `speed` times real time (to GIF's hundredth of a second a frame). Returns
    path (None when there is nothing to animate).

    The frames are blitted: the still parts (walls, posts, axes, titles) are drawn once and each
    frame draws only the trails, the bodies and the clock over them (a full redraw per frame
    spent most of its time laying out the axes' tick labels), and all frames share one palette,
    the last frame's (an adaptive palette per frame cost more than drawing it)."""
    from PIL import Image
    panels = [p for p in panels if len(p['t']) and p['windows']]
    if not panels:
        return None
    plt = _plt()
    spans = [(min(w[0] for w in p['windows'].values()), max(w[1] for w in p['windows'].values()))
             for p in panels]
    length = max(b - a for a, b in spans)
    step = max(step, length / max_frames)
    offsets = np.arange(0.0, length + 1e-9, step)
    fig, axes = plt.subplots(1, len(panels), figsize=(3.4 * len(panels), 3.6), squeeze=False,
                             dpi=GIF_DPI)
    state = []
    for ax, p, (a, b) in zip(axes[0], panels, spans):
        t, poses = np.asarray(p['t']), np.asarray(p['poses'])
        _frame(ax, p.get('arena', ARENA), p['title'], p.get('posts', ()))
        if p.get('arena') is None:
            m = _mask(t, (a, b))
            xy = poses[m][:, :, :2].reshape(-1, 2)
            lo, hi = xy.min(axis=0) - 0.1, xy.max(axis=0) + 0.1
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
        cols = _colours(poses.shape[1])
        trails = [ax.plot([], [], color=c, lw=1)[0] for c in cols]
        bodies = [_body(ax, poses[0, r], cols[r]) for r in range(poses.shape[1])]
        moving = trails + [c for c, _ in bodies] + [tick for _, tick in bodies]
        for x in moving:
            x.set_animated(True)            # left out of the still background
        state.append((t, poses, a, trails, bodies, ax, moving))
    clock = fig.suptitle(_clock(0.0), fontsize=8)   # the same time into every panel's window
    clock.set_animated(True)
    fig.tight_layout()
    canvas = fig.canvas
    canvas.draw()
    still = canvas.copy_from_bbox(fig.bbox)
    size = canvas.get_width_height()
    frames = []
    for off in offsets:
        canvas.restore_region(still)
        for t, poses, a, trails, bodies, ax, moving in state:
            now = a + off
            k = max(0, min(len(t) - 1, int(np.searchsorted(t, now, side='right')) - 1))
            shown = (t >= a) & (t <= now)
            for r, (tr, (circle, tick)) in enumerate(zip(trails, bodies)):
                xy = poses[shown, r, :2]
                tr.set_data(xy[:, 0], xy[:, 1])
                x, y, th = poses[k, r]
                circle.center = (x, y)
                tick.set_data([x, x + BODY_RADIUS * np.cos(th)],
                              [y, y + BODY_RADIUS * np.sin(th)])
            for x in moving:
                ax.draw_artist(x)
        clock.set_text(_clock(off))
        fig.draw_artist(clock)
        frames.append(Image.frombuffer('RGBA', size, bytes(canvas.buffer_rgba()), 'raw', 'RGBA',
                                       0, 1).convert('RGB'))
    plt.close(fig)
    palette = frames[-1].quantize(256, method=Image.Quantize.FASTOCTREE)
    frames = [f.quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    centis = max(1, round(100 * step / speed))
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=10 * centis, loop=0)
    return path


def _clock(seconds):
    return f't = {seconds:4.1f} s'


def run_panels(track, evaluations, eval_seconds, final):
    """The panels scripts/run and scripts/replay draw: with the end protocol, the first
    evaluation of the final best controller alone and with the team; otherwise the last
    evaluation of learning. track: {phase: (t (T,), poses (T, n, 3))}."""
    wanted = [('alone', 'first', 'final best controller, alone'),
              ('team', 'first', 'final best controller, with the team')] if final else \
        [('learn', 'last', 'last evaluation of learning')]
    panels = []
    for phase, which, title in wanted:
        if phase not in track:
            continue
        t, poses = track[phase]
        w = eval_windows(evaluations, phase, which, eval_seconds)
        if w and len(t):
            panels.append(dict(title=title, t=t, poses=poses, windows=w, arena=ARENA))
    return panels


def write_run_pictures(out, panels, suptitle=None):
    """trajectories.png and arena.gif in out; returns the files written."""
    files = [draw_trajectories(os.path.join(out, 'trajectories.png'), panels, suptitle),
             animate(os.path.join(out, 'arena.gif'), panels)]
    return [f for f in files if f]


def draw_timeseries(path, series, title=None):
    """Stacked time series, one axis per entry of series = [(ylabel, {robot: (t, y)})]."""
    series = [s for s in series if s[1]]
    if not series:
        return None
    plt = _plt()
    fig, axes = plt.subplots(len(series), 1, figsize=(9, 1.9 * len(series)), sharex=True,
                             squeeze=False)
    for ax, (ylabel, per_robot) in zip(axes[:, 0], series):
        cols = _colours(max(per_robot) + 1)
        for r, (t, y) in sorted(per_robot.items()):
            ax.plot(t, y, color=cols[r], lw=0.8, label=f'robot {r}')
        ax.set_ylabel(ylabel, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=6, ncol=5, loc='upper right', framealpha=0.6)
    axes[-1, 0].set_xlabel('time [s]', fontsize=8)
    if title:
        axes[0, 0].set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def dead_reckon(t, v_left, v_right, axle):
    """Poses (T, 3) integrated from wheel rim speeds [m/s] (midpoint rule), starting at (0, 0, 0)
    heading +x: what a robot's odometry knows without an external reference."""
    t = np.asarray(t, dtype=float)
    v = 0.5 * (np.asarray(v_left) + np.asarray(v_right))
    w = (np.asarray(v_right) - np.asarray(v_left)) / axle
    dt = np.diff(t, prepend=t[:1])
    th = np.cumsum(w * dt)
    mid = th - 0.5 * w * dt
    x = np.cumsum(v * np.cos(mid) * dt)
    y = np.cumsum(v * np.sin(mid) * dt)
    return np.column_stack([x, y, th])
