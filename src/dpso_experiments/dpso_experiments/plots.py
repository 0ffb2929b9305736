"""PNG plots of one run's history (learning curve, diversity)."""
import csv
import os

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402


def plot_history(hist, out_dir, title=''):
    """hist: [{iteration, best, mean, diversity}]; writes history.csv and two PNGs."""
    with open(os.path.join(out_dir, 'history.csv'), 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(['iteration', 'best', 'mean', 'diversity'])
        for h in hist:
            w.writerow([h['iteration'], h['best'], h['mean'], h['diversity']])
    it = [h['iteration'] for h in hist]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(it, [h['best'] for h in hist], 'o-', label='best personal best')
    ax.plot(it, [h['mean'] for h in hist], 's-', label='swarm mean of personal bests')
    ax.set(xlabel='iteration', ylabel='performance', ylim=(0, 1), title=title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, 'learning_curve.png'), dpi=120)
    plt.close(fig)
    pts = [(h['iteration'], h['diversity']) for h in hist if h['diversity'] is not None]
    fig, ax = plt.subplots(figsize=(6, 4))
    if pts:
        ax.plot(*zip(*pts), 'o-')
    ax.set(xlabel='iteration', ylabel='diversity D (Sec. 5.2)', title=title)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, 'diversity.png'), dpi=120)
    plt.close(fig)
