"""Aggregates over seeds: mean and standard deviation (as the thesis reports) and the
interquartile mean with a 95% stratified-bootstrap confidence interval (Agarwal et al. 2021,
the rliable recommendation for few runs). A few lines of numpy: rliable itself does not import
beside pandas 3."""

from __future__ import annotations

import numpy as np


def iqm(x) -> float:
    """Mean of the middle 50%: scipy.stats.trim_mean(x, 0.25), cutting int(0.25 n) per end."""
    x = np.sort(np.asarray(x, dtype=np.float64).ravel())
    x = x[~np.isnan(x)]
    if x.size == 0:
        return float("nan")
    cut = int(0.25 * x.size)
    return float(x[cut : x.size - cut].mean())


def stratified_bootstrap_ci(runs_by_task: dict[str, np.ndarray], statistic=iqm, reps: int = 2000, level: float = 0.95, seed: int = 0) -> tuple[float, float]:
    """Percentile CI of `statistic` over all runs, resampling runs with replacement within each
    task (stratum) independently; deterministic for a given seed."""
    rng = np.random.default_rng(seed)
    tasks = [np.asarray(v, dtype=np.float64)[~np.isnan(np.asarray(v, dtype=np.float64))] for v in runs_by_task.values()]
    tasks = [t for t in tasks if t.size]
    if not tasks:
        return float("nan"), float("nan")
    stats = np.empty(reps)
    for r in range(reps):
        stats[r] = statistic(np.concatenate([t[rng.integers(0, t.size, t.size)] for t in tasks]))
    alpha = (1.0 - level) / 2
    lo, hi = np.quantile(stats, [alpha, 1.0 - alpha])
    return float(lo), float(hi)


def aggregate(values, seed: int = 0) -> dict[str, float]:
    """mean, sd (ddof 1, as across seeds), IQM and its 95% bootstrap CI for one group of runs."""
    v = np.asarray(values, dtype=np.float64)
    v = v[~np.isnan(v)]
    n = int(v.size)
    lo, hi = stratified_bootstrap_ci({"all": v}, seed=seed) if n else (float("nan"), float("nan"))
    return {
        "n": n,
        "mean": float(v.mean()) if n else float("nan"),
        "sd": float(v.std(ddof=1)) if n > 1 else float("nan"),
        "iqm": iqm(v),
        "iqm_ci_low": lo,
        "iqm_ci_high": hi,
    }
