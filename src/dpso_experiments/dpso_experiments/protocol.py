"""The protocol of one learning run (paper Sec. 3.1), one implementation for the headless engine
(engine.py) and the ROS orchestrator (swarm_run.py, monitor.py). No ROS.

Evaluation plan: every particle is evaluated at iteration 0 (its initial position), twice in
each later iteration (its new position and a re-evaluation of its personal best), and then
final_select_repeats times by the final selection.

History: one row per iteration, when every particle's personal best of it is known: `best` and
`mean` of the particles' personal-best averages (in particle order; the mean is the paper's
"average swarm performance", Fig. 7) and `diversity` of the positions evaluated in it (Fig. 8).

Final protocol: each candidate (personal best) is evaluated final_select_repeats times by its
robot, the team running together; the highest mean wins, ties to the lowest particle id. The
winner is tested final_test_repeats times on one robot alone and on a team all running it,
with the random streams of seeds.final_test_seed(seed, 'alone' / 'team'); a test's run j is
the mean over the robots of their j-th evaluation.

The one result schema of `final` (summary.json and the engine's run files alike):
    best_weights (24), selected_particle, selection_means {particle id (str): mean},
    alone_mean, alone_sem, team_mean, team_sem, alone_runs, team_runs (per run j)
"""
import numpy as np

from dpso_robot.learner import assign_particles
from dpso_robot.swarm_metrics import diversity

FINAL_TESTS = ('alone', 'team')


def evaluations_per_particle(iterations, final_select_repeats=0):
    return 1 + 2 * int(iterations) + int(final_select_repeats)


def evaluation_plan(robots, particles, iterations, final_select_repeats=0):
    """Evaluations each robot makes while learning (final selection included), robot order."""
    per = evaluations_per_particle(iterations, final_select_repeats)
    return [len(pids) * per for pids in assign_particles(robots, particles)]


def standard_error(x, axis=None):
    """Standard error of the mean: sample standard deviation (ddof 1) / sqrt(n); 0 for n = 1."""
    x = np.asarray(x, dtype=float)
    n = x.size if axis is None else x.shape[axis]
    if n > 1:
        return x.std(axis=axis, ddof=1) / np.sqrt(n)
    return 0.0 if axis is None else np.zeros_like(x.mean(axis=axis))


def history_row(iteration, best_performances, positions=None):
    """One history row; best_performances and positions in particle order (positions None:
    not all known, diversity None)."""
    perf = np.asarray(best_performances, dtype=float)
    return {'iteration': int(iteration), 'best': float(perf.max()), 'mean': float(perf.mean()),
            'diversity': None if positions is None else diversity(np.asarray(positions))}


def evaluation_means(evaluations):
    """[{'iteration', 'mean', 'count'}]: per learning iteration, the mean of the performances
    of its evaluations (kinds new and best; evaluations: dicts with iteration, kind,
    performance), the swarm's performance as it goes (never-ending learning)."""
    by = {}
    for e in evaluations:
        if e['kind'] in ('new', 'best'):
            by.setdefault(int(e['iteration']), []).append(float(e['performance']))
    return [{'iteration': k, 'mean': float(np.mean(v)), 'count': len(v)}
            for k, v in sorted(by.items())]


def selected(selection_means):
    """The particle the final selection picks: the highest mean, ties to the lowest id."""
    return min(selection_means, key=lambda p: (-selection_means[p], p))


def final_test_result(scores):
    """One final test from its scores, repeats x robots: {'run_means', 'mean', 'sem'}."""
    run_means = np.asarray(scores, dtype=float).mean(axis=1)
    return {'run_means': run_means.tolist(), 'mean': float(run_means.mean()),
            'sem': float(standard_error(run_means))}


def final_result(weights, particle, selection_means, alone, team):
    """`final` in the one schema above; alone and team: final_test_result() dicts."""
    return {'best_weights': [float(x) for x in weights], 'selected_particle': int(particle),
            'selection_means': {str(k): float(v) for k, v in sorted(selection_means.items())},
            'alone_mean': alone['mean'], 'alone_sem': alone['sem'],
            'team_mean': team['mean'], 'team_sem': team['sem'],
            'alone_runs': alone['run_means'], 'team_runs': team['run_means']}
