"""Statistics (mean and standard error, Mann-Whitney U) and figures drawn like the paper's."""
import numpy as np

from .protocol import standard_error


def mean_sem(x):
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return float('nan'), float('nan')
    return float(x.mean()), float(standard_error(x))


def mwu(x, y):
    """Two-sided Mann-Whitney U test p-value (nan when a side is empty or all values tie)."""
    from scipy.stats import mannwhitneyu
    x, y = np.asarray(x, float), np.asarray(y, float)
    if x.size == 0 or y.size == 0:
        return float('nan')
    try:
        return float(mannwhitneyu(x, y, alternative='two-sided').pvalue)
    except ValueError:
        return float('nan')


def finals(runs, key='team_mean'):
    return [r['final'][key] for r in runs]


def curve(runs, key):
    """(runs, iterations + 1) array; one row of nan when there is no run."""
    if not runs:
        return np.full((1, 2), np.nan)
    return np.array([[h[key] for h in r['history']] for r in runs], dtype=float)


def _argmax(vals, labels):
    v = np.asarray(vals, dtype=float)
    return 'nan' if not np.isfinite(v).any() else labels[int(np.nanargmax(v))]


def _fmt(x, nd=3):
    return 'nan' if x is None or not np.isfinite(x) else f'{x:.{nd}f}'


def _write_csv(path, header, rows):
    import csv
    with open(path, 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow([f'{v:.6g}' if isinstance(v, float) else v for v in r])


# ----------------------------------------------------------------------------- plotting
def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def bar_figure(path, labels, means, sems, xlabel, title, groups=None):
    """Paper-style bars with standard-error bars. groups: {legend: (means, sems)} side by side."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.2, 3.8))
    x = np.arange(len(labels))
    if groups:
        k = len(groups)
        wdt = 0.8 / k
        shades = ['0.35', '0.75', '0.55', '0.9']
        for j, (name, (m, s)) in enumerate(groups.items()):
            ax.bar(x - 0.4 + wdt * (j + 0.5), m, wdt, yerr=s, capsize=3, color=shades[j % 4],
                   edgecolor='black', label=name)
        ax.legend(frameon=False, loc='upper center', ncol=len(groups), fontsize=8)
    else:
        ax.bar(x, means, 0.6, yerr=sems, capsize=4, color='0.6', edgecolor='black')
    ax.set_xticks(x, labels)
    ax.set_xlabel(xlabel)
    ax.set_ylabel('Performance')
    allm = [v for g in (groups or {'': (means, sems)}).values() for v in g[0]]
    finite = [v for v in allm if np.isfinite(v)]
    lo = max(0.0, min(finite) - 0.15) if finite else 0.0
    ax.set_ylim(lo, min(1.0, max(finite) + (0.12 if groups else 0.08)) if finite else 1.0)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def curve_figure(path, curves, ylabel, title, hline=None, marks=()):
    """curves {label: (runs, iterations+1) array}: mean across runs with standard-error band;
    marks: (iteration, text) pairs drawn as dashed vertical lines."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.2, 3.8))
    styles = ['-', '--', ':', '-.']
    for j, (name, a) in enumerate(curves.items()):
        m = a.mean(axis=0)
        s = standard_error(a, axis=0)
        it = np.arange(a.shape[1])
        ax.plot(it, m, styles[j % 4], color='black', label=name)
        ax.fill_between(it, m - s, m + s, color='0.8', alpha=0.6, linewidth=0)
    if hline is not None:
        ax.axhline(hline, color='0.5', linewidth=0.8)
    for x, text in marks:
        ax.axvline(x, color='0.4', linestyle='--', linewidth=0.8)
        ax.annotate(text, (x, 1.0), xycoords=('data', 'axes fraction'), xytext=(2, -10),
                    textcoords='offset points', fontsize=7, color='0.3')
    from matplotlib.ticker import MaxNLocator
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel('Iteration')
    ax.set_ylabel(ylabel)
    ax.legend(frameon=False)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# ----------------------------------------------------------------------------- analyses
