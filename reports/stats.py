"""Aggregates over seeds: mean and standard deviation (as the thesis reports) and the
interquartile mean with a 95% stratified-bootstrap confidence interval (Agarwal et al. 2021,
the rliable recommendation for few runs). A few lines of numpy: rliable itself does not import
beside pandas 3."""

from __future__ import annotations

from math import comb

import numpy as np


def _scored(v) -> np.ndarray:
    """The runs that have a score: float64, NaN dropped."""
    a = np.asarray(v, dtype=np.float64).ravel()
    return a[~np.isnan(a)]


def _strata(runs_by_task: dict[str, np.ndarray]) -> list[np.ndarray]:
    """Each task's scored runs; tasks with none are left out."""
    return [t for t in map(_scored, runs_by_task.values()) if t.size]


def iqm(x) -> float:
    """Mean of the middle 50%: scipy.stats.trim_mean(x, 0.25), cutting int(0.25 n) per end."""
    x = np.sort(_scored(x))
    if x.size == 0:
        return float("nan")
    cut = int(0.25 * x.size)
    return float(x[cut : x.size - cut].mean())


def stratified_bootstrap_ci(
    runs_by_task: dict[str, np.ndarray],
    statistic=iqm,
    reps: int = 2000,
    level: float = 0.95,
    seed: int = 0,
) -> tuple[float, float]:
    """Percentile CI of `statistic` over all runs, resampling runs with replacement within each
    task (stratum) independently; deterministic for a given seed."""
    rng = np.random.default_rng(seed)
    tasks = _strata(runs_by_task)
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
    v = _scored(values)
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


def performance_profile(
    runs_by_task: dict[str, np.ndarray],
    taus: np.ndarray,
    reps: int = 2000,
    level: float = 0.95,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fraction of runs scoring above each tau (the mean over tasks of each task's fraction,
    rliable's run-score distribution), with a stratified-bootstrap CI band."""
    tasks = _strata(runs_by_task)
    taus = np.asarray(taus, dtype=np.float64)
    if not tasks:
        nan = np.full(taus.shape, np.nan)
        return nan, nan, nan

    def stat(ts: list[np.ndarray]) -> np.ndarray:
        return np.mean([(t[:, None] > taus[None, :]).mean(axis=0) for t in ts], axis=0)

    rng = np.random.default_rng(seed)
    boot = np.stack(
        [stat([t[rng.integers(0, t.size, t.size)] for t in tasks]) for _ in range(reps)]
    )
    alpha = (1.0 - level) / 2
    return stat(tasks), np.quantile(boot, alpha, axis=0), np.quantile(boot, 1 - alpha, axis=0)


def probability_of_improvement(
    x_by_task: dict[str, np.ndarray],
    y_by_task: dict[str, np.ndarray],
    reps: int = 2000,
    level: float = 0.95,
    seed: int = 0,
) -> tuple[float, float, float]:
    """P(X > Y): per task, the chance a random run of X beats a random run of Y (ties count
    half: the Mann-Whitney U statistic over n*m), averaged over the tasks both ran; with a
    stratified-bootstrap CI resampling each algorithm's runs within each task. With one run of
    each on every task every resample is the point itself: the CI is NaN (n/a), not [p, p]."""
    pairs = [(_scored(x_by_task[k]), _scored(y_by_task[k])) for k in x_by_task if k in y_by_task]
    pairs = [(a, b) for a, b in pairs if a.size and b.size]
    if not pairs:
        return float("nan"), float("nan"), float("nan")

    def stat(ps) -> float:
        return float(
            np.mean(
                [
                    ((a[:, None] > b[None, :]) + 0.5 * (a[:, None] == b[None, :])).mean()
                    for a, b in ps
                ]
            )
        )

    if all(a.size == 1 and b.size == 1 for a, b in pairs):
        return stat(pairs), float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    boot = [
        stat(
            [
                (a[rng.integers(0, a.size, a.size)], b[rng.integers(0, b.size, b.size)])
                for a, b in pairs
            ]
        )
        for _ in range(reps)
    ]
    alpha = (1.0 - level) / 2
    lo, hi = np.quantile(boot, [alpha, 1 - alpha])
    return stat(pairs), float(lo), float(hi)


def _hypergeometric(n1: int, n2: int, k: int) -> dict[int, float]:
    """P(x of the k 'yes' cells fall in the first group) with group sizes n1, n2 fixed."""
    total = comb(n1 + n2, k)
    return {x: comb(n1, x) * comb(n2, k - x) / total for x in range(max(0, k - n2), min(n1, k) + 1)}


def fisher_exact(k1: int, n1: int, k2: int, n2: int) -> float:
    """Two-sided Fisher's exact test of k1/n1 against k2/n2 (yes / cells): the chance, under no
    difference, of a split no more likely than the one seen (scipy.stats.fisher_exact's rule)."""
    probs = _hypergeometric(n1, n2, k1 + k2)
    seen = probs[k1] * (1 + 1e-7)  # ties within round-off count as as extreme
    return min(1.0, sum(p for p in probs.values() if p <= seen))


def smallest_fisher_p(n1: int, n2: int) -> float:
    """The smallest two-sided p any counts can give with n1 and n2 cells (n1/n1 against 0/n2
    and its mirror): the test's power floor, 0.029 for 4 seeds against 4."""
    return min(fisher_exact(k, n1, k2, n2) for k in range(n1 + 1) for k2 in range(n2 + 1))
