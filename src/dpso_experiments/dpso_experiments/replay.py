"""scripts/replay BAG [--out DIR]: the pictures of a recorded run, drawn from its bag alone.

    trajectories.png, arena.gif  the evaluations scripts/run draws (the final best controller
                                 alone and with the team; without an end protocol, the last
                                 evaluation of learning): true poses from /arena_sim/true_poses,
                                 or, when the bag has none (real robots), every robot's path
                                 dead-reckoned from its wheel encoders (joint_states), each from
                                 (0, 0) heading +x since nothing tells where it started
    timeseries.png               over the last of those evaluations, per robot: the largest IR
                                 reading, the commanded linear and angular speeds, the number of
                                 neighbours relative positioning saw and the nearest one's range

Phases are told apart by the simulator's clock starting again (learning, alone, team each start
a simulator); evaluations belong to the phase during which they arrived.
"""
import argparse
import os
import sys

import numpy as np

from dpso_common.khepera import AXLE_LENGTH, WHEEL_RADIUS

from . import trajectories as tj
from .bag import read_messages

LEARN_KINDS = (0, 1, 3)   # EvaluationRecord KIND_NEW, KIND_BEST, KIND_SELECT


def _t(h):
    return h.stamp.sec + h.stamp.nanosec * 1e-9


def _segments(bag):
    """Pass 1: true-pose segments (one per simulator start) and evaluation records."""
    segs, evals = [], []
    for topic, log, m in read_messages(bag, ['/arena_sim/true_poses', '/swarm/evaluations']):
        if topic == '/swarm/evaluations':
            evals.append(dict(log=log, robot=m.robot_id, kind=m.kind, sim_time=_t(m.header),
                              duration=m.duration, particle=m.particle_id,
                              iteration=m.iteration, performance=m.performance))
            continue
        t = _t(m.header)
        if not segs or t < segs[-1]['t'][-1] or len(m.x) != segs[-1]['n']:
            segs.append(dict(log0=log, t=[], logs=[], poses=[], n=len(m.x),
                             arena=float(m.arena_size) or tj.ARENA))
        s = segs[-1]
        if s['t'] and t == s['t'][-1]:
            continue                                      # a re-published step
        s['t'].append(t)
        s['logs'].append(log)
        s['poses'].append(np.column_stack([m.x, m.y, m.theta]))
    return segs, evals


def _label(segs, evals):
    """Phase of every segment and evaluation; the last segment of each phase is kept."""
    starts = [s['log0'] for s in segs]
    for e in evals:
        e['seg'] = max(0, int(np.searchsorted(starts, e['log'], side='right')) - 1)
    fixed_only = 0
    for i, s in enumerate(segs):
        kinds = {e['kind'] for e in evals if e['seg'] == i}
        if kinds & set(LEARN_KINDS) or i == 0:
            s['phase'] = 'learn'
        elif kinds:
            s['phase'] = ('alone', 'team')[min(fixed_only, 1)]
            fixed_only += 1
        else:
            s['phase'] = segs[i - 1]['phase']
    for e in evals:
        e['phase'] = segs[e['seg']]['phase'] if segs else 'learn'
    last = {s['phase']: s for s in segs}
    return last


def _series(bag, robots_windows, log_range):
    """Pass 2: per robot (t, values) of the window's IR, commands, wheels, relative positions."""
    ir, v, w, nb, near, wheels = {}, {}, {}, {}, {}, {}
    topics = []
    for r in robots_windows:
        topics += [f'/robot_{r}/{x}' for x in ('ir_proximity', 'cmd_vel', 'joint_states',
                                               'relative_positions')]

    def add(d, r, t, y):
        d.setdefault(r, ([], []))
        d[r][0].append(t)
        d[r][1].append(y)
    for topic, log, m in read_messages(bag, topics, *log_range):
        r = int(topic.split('/')[1].split('_')[1])
        t = _t(m.header)
        a, b = robots_windows[r]
        if not a - 1e-6 <= t <= b + 1e-6:
            continue
        kind = topic.rsplit('/', 1)[1]
        if kind == 'ir_proximity':
            add(ir, r, t, max(m.proximity) if len(m.proximity) else 0.0)
        elif kind == 'cmd_vel':
            add(v, r, t, m.twist.linear.x)
            add(w, r, t, m.twist.angular.z)
        elif kind == 'joint_states':
            if len(m.velocity) >= 2:
                add(wheels, r, t, (m.velocity[0] * WHEEL_RADIUS, m.velocity[1] * WHEEL_RADIUS))
        else:
            add(nb, r, t, len(m.ids))
            add(near, r, t, min(m.ranges) if len(m.ranges) else np.nan)
    arr = lambda d: {r: (np.array(t), np.array(y)) for r, (t, y) in d.items()}  # noqa: E731
    return dict(ir=arr(ir), v=arr(v), w=arr(w), neighbours=arr(nb), nearest=arr(near),
                wheels=arr(wheels))


def _title(bag):
    parts = os.path.abspath(bag.rstrip('/')).split(os.sep)
    return 'replay of ' + '/'.join(parts[-2:])


def _dedupe(t, y):
    t, idx = np.unique(t, return_index=True)
    return t, y[idx]


def replay(bag, out, eval_seconds=30.0):
    """Draw the pictures of a bag into out; returns the files written."""
    os.makedirs(out, exist_ok=True)
    segs, evals = _segments(bag)
    last = _label(segs, evals)
    final = any(e['phase'] in ('alone', 'team') for e in evals)
    if not evals:
        raise ValueError(f'{bag}: no /swarm/evaluations in the bag: nothing to draw')
    files = []
    if segs:                                                    # a simulated run
        track = {p: (np.array(s['t']), np.array(s['poses'])) for p, s in last.items()}
        panels = tj.run_panels(track, evals, eval_seconds, final)
        for p in panels:
            p['arena'] = segs[-1]['arena']
        files += tj.write_run_pictures(out, panels, _title(bag))
        ph = 'team' if final else 'learn'
        s = last[ph]
        windows = tj.eval_windows(evals, ph, 'first' if final else 'last', eval_seconds)
        lo, hi = min(a for a, _ in windows.values()), max(b for _, b in windows.values())
        log_of = lambda t: np.interp(t, s['t'], s['logs'])  # noqa: E731
        log_range = (int(log_of(lo)) - 2 * 10**9, int(log_of(hi)) + 2 * 10**9)
        series = _series(bag, windows, log_range)
    else:                                                       # real robots: no simulator
        for e in evals:
            e['phase'] = 'learn'
        windows = tj.eval_windows(evals, 'learn', 'last', eval_seconds)
        offs = [e['log'] - e['sim_time'] * 1e9 for e in evals]
        lo, hi = min(a for a, _ in windows.values()), max(b for _, b in windows.values())
        off = float(np.median(offs))
        series = _series(bag, windows, (int(lo * 1e9 + off) - 10 * 10**9,
                                        int(hi * 1e9 + off) + 10 * 10**9))
        n = max(windows) + 1
        t_all = np.unique(np.concatenate([t for t, _ in series['wheels'].values()])) \
            if series['wheels'] else np.array([])
        if len(t_all):
            poses = np.zeros((len(t_all), n, 3))
            for r, (t, vw) in series['wheels'].items():
                t, vw = _dedupe(t, vw)
                pr = tj.dead_reckon(t, vw[:, 0], vw[:, 1], AXLE_LENGTH)
                for k in range(3):
                    poses[:, r, k] = np.interp(t_all, t, pr[:, k])
            panel = dict(title='last evaluation of learning, dead-reckoned (start poses unknown)',
                         t=t_all, poses=poses, windows=windows, arena=None)
            files += tj.write_run_pictures(out, [panel], _title(bag))
    ts = tj.draw_timeseries(os.path.join(out, 'timeseries.png'), [
        ('largest IR reading', series['ir']), ('command v [m/s]', series['v']),
        ('command ω [rad/s]', series['w']), ('neighbours seen', series['neighbours']),
        ('nearest neighbour [m]', series['nearest'])],
        title='the evaluation drawn last in trajectories.png')
    if ts:
        files.append(ts)
    return files


def main(argv=None):
    ap = argparse.ArgumentParser(prog='scripts/replay', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('bag', help='bag directory (with metadata.yaml) or .mcap file')
    ap.add_argument('--out', help='output directory (default: replay/ beside the bag)')
    ap.add_argument('--eval-seconds', type=float, default=30.0,
                    help='evaluation length when the records do not say (default 30)')
    a = ap.parse_args(argv)
    if not os.path.exists(a.bag):
        ap.error(f'no such bag: {a.bag}')
    out = a.out or os.path.join(os.path.dirname(os.path.abspath(a.bag.rstrip('/'))), 'replay')
    try:
        files = replay(a.bag, out, a.eval_seconds)
    except (ValueError, FileNotFoundError) as e:
        print(f'replay: {e}', file=sys.stderr)
        sys.exit(2)
    for f in files:
        print(f)


if __name__ == '__main__':
    main()
