"""What a learned controller does, for the experiment report: the headless engine runs the fixed
controller (engine.evaluate_fixed, poses of every control step) on one robot alone and on the
final team, with the run's own test seeds, and trajectories.py draws the first evaluation of each:
the very first of the 40 alone and 40 team tests the run was scored on."""
import os

from dpso_common import seeds
from dpso_common.config import ROBOTS

from . import trajectories as tj
from .engine import evaluate_fixed


def behaviour_panels(weights, seed, team_robots=ROBOTS.default, eval_seconds=30.0,
                     shuffle_seconds=3.0, shuffle='reposition', ir_model='linear',
                     bumper_radius=0.06):
    """Two panels (trajectories.py): the controller alone, and on team_robots robots, in the
    world the run learned in (IR model, bumper)."""
    from arena_sim.world import WorldConfig
    panels = []
    for label, n, s in (('alone', 1, seeds.final_test_seed(seed, 'alone')),
                        (f'{team_robots} robots', team_robots, seeds.final_test_seed(seed, 'team'))):
        wcfg = WorldConfig(n_robots=n, ir_model=ir_model, bumper_radius=bumper_radius)
        r = evaluate_fixed(weights, s, n, 1, shuffle=shuffle, eval_seconds=eval_seconds,
                           shuffle_seconds=shuffle_seconds, world_config=wcfg, record_poses=True)
        panels.append(dict(title=f'{label}: performance {r["mean"]:.3f}', t=r['t'],
                           poses=r['poses'], windows={i: (0.0, eval_seconds) for i in range(n)},
                           arena=tj.ARENA))
    return panels


def draw_behaviour(path, weights, seed, title=None, **kw):
    """trajectories.png-style picture of one controller (behaviour_panels); returns path."""
    return tj.draw_trajectories(path, behaviour_panels(weights, seed, **kw), title)


def representative(runs):
    """The run whose final team performance is the median of its condition (lower median;
    ties: lowest seed), or None when no run has finished its end protocol."""
    done = sorted((r for r in runs if r.get('final')),
                  key=lambda r: (r['final']['team_mean'], r['config']['seed']))
    return done[(len(done) - 1) // 2] if done else None


def report_section(runs, out):
    """Markdown lines: for every condition, its median run's final controller, alone and with
    the team (behaviour_<condition>.png in out)."""
    lines = ['## Learned behaviour', '',
             'Each picture: the selected best controller of the median run of a condition (by '
             'final ten-robot performance), during the first 30 s test alone and with the team '
             '(start ring, path, end pose with heading; walls in grey).', '']
    for cond in sorted(runs):
        r = representative(runs[cond])
        if r is None:
            continue
        c = r['config']
        name = f'behaviour_{cond}.png'
        draw_behaviour(os.path.join(out, name), r['final']['best_weights'], c['seed'],
                       title=f'{cond}, seed {c["seed"]}', team_robots=c['final_team_robots'],
                       eval_seconds=c['eval_seconds'], shuffle_seconds=c['shuffle_seconds'],
                       shuffle=c['shuffle'], ir_model=c.get('ir_model', 'linear'),
                       bumper_radius=c.get('bumper_radius', 0.06))
        lines += [f'### {cond} (seed {c["seed"]}, ten-robot performance '
                  f'{r["final"]["team_mean"]:.3f})', '', f'![{cond}]({name})', '']
    return lines
