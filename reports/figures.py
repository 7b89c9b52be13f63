"""Figures in the thesis' style: one facet per dataset, one colour per variant (an algorithm's
own colour for its first), mean over seeds with a band; per-seed versions for the appendix.
Deterministic bytes: Agg backend, fixed hash salt, no dates or software tags in the files,
fixed orders and colours."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from harness.palette import EXTRA_COLORS, algorithm_color  # noqa: E402

ALGORITHM_ORDER = ("td3", "btd3", "ubtd3", "td3bc", "bc")
DATASET_ORDER = ("lift-ph", "lift-mh", "lift-mg", "can-ph", "can-mh", "can-mg")
RC: Any = {
    "svg.hashsalt": "o2o-harness",
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "figure.dpi": 110,
    "savefig.dpi": 110,
    "legend.fontsize": 8,
}


SMOOTH = 10  # evaluations, as the "learned" rule's last 10 (docs/protocol.md)


@dataclass(frozen=True)
class Figure:
    name: str
    title: str
    metrics: tuple[str, ...]  # first solid, second dashed
    x: str  # grad_step | env_step | episode
    phase: tuple[str, ...]
    ylabel: str
    unit_band: bool = False  # draw the [0, 1] band
    hline: float | None = None
    # sd: mean +-1 sd over seeds (the thesis' Q figures); ci95: Student-t 95% CI of the mean
    band: str = "sd"
    # > 0: each seed's curve is the trailing mean of its last `smooth` values first. Test
    # figures use the "learned" rule's 10 evaluations: of 5 episodes each, one reads in steps
    # of 0.2, and 500 of them on one axis are a solid block.
    smooth: int = 0


FIGURES = (
    Figure(
        "fig_7_1_batch_q_minmax",
        "Q min (dashed) and max (solid) on replay batches",
        ("q1_max", "q1_min"),
        "grad_step",
        ("pretrain", "online"),
        "critic 1: Q(s, a)",
        unit_band=True,
    ),
    Figure(
        "fig_7_2_batch_q_mean",
        "Mean Q on replay batches",
        ("q1_mean",),
        "grad_step",
        ("pretrain", "online"),
        "critic 1: mean Q(s, a)",
        unit_band=True,
    ),
    Figure(
        "fig_7_3_random_q_pretrain",
        "Q on random box pairs during pretraining: max (solid), min (dashed)",
        ("rand_q1_max", "rand_q1_min"),
        "grad_step",
        ("pretrain",),
        "critic 1: Q on random pairs",
        unit_band=True,
    ),
    Figure(
        "fig_7_4_test_return",
        "Average test return",
        ("eval_return",),
        "episode",
        ("eval",),
        "mean return of test episodes",
        band="ci95",
        smooth=SMOOTH,
    ),
    Figure(
        "fig_7_4_test_return_env_steps",
        "Average test return against online env steps",
        ("eval_return",),
        "env_step",
        ("eval",),
        "mean return of test episodes",
        band="ci95",
        smooth=SMOOTH,
    ),
    Figure(
        "fig_test_success",
        "Test success rate",
        ("eval_success",),
        "episode",
        ("eval",),
        "fraction of test episodes successful",
        band="ci95",
        smooth=SMOOTH,
    ),
    Figure(
        "fig_test_success_env_steps",
        "Test success rate against online env steps",
        ("eval_success",),
        "env_step",
        ("eval",),
        "fraction of test episodes successful",
        band="ci95",
        smooth=SMOOTH,
    ),
    Figure(
        "fig_bias",
        "Estimation bias on test episodes",
        ("bias_mean",),
        "episode",
        ("eval",),
        "mean of Q1(s, pi(s)) - G",
        hline=0.0,
    ),
)
XLABELS = {
    "grad_step": "gradient steps",
    "env_step": "online env steps",
    "episode": "training episodes (0 = after pretraining)",
}
# Student-t 0.975 quantiles by degrees of freedom (seeds - 1); 1.96 beyond the table.
T975 = {
    1: 12.706,
    2: 4.303,
    3: 3.182,
    4: 2.776,
    5: 2.571,
    6: 2.447,
    7: 2.365,
    8: 2.306,
    9: 2.262,
    10: 2.228,
    12: 2.179,
    15: 2.131,
    20: 2.086,
    30: 2.042,
}
BAND_TEXT = {"sd": "band = ±1 sd", "ci95": "band = 95% CI of the mean (Student t)"}


def t975(df: int) -> float:
    return T975.get(df) or next((T975[k] for k in sorted(T975) if k >= df), 1.96)


def held(curve: pd.DataFrame, xs: np.ndarray) -> np.ndarray:
    """One run's evaluations (sorted by env_step) read at env steps `xs`: the value of the last
    evaluation at or before each x, NaN before the first."""
    i = np.searchsorted(curve["env_step"].to_numpy(), xs, side="right") - 1
    return np.where(i >= 0, curve["value"].to_numpy()[np.maximum(i, 0)], np.nan)


def trailing_mean(part: pd.DataFrame, n: int) -> pd.DataFrame:
    """Each seed's values replaced by the mean of its last n (fewer at its start), in env-step
    order."""
    part = part.sort_values(["seed", "env_step"], kind="stable")
    rolled = part.groupby("seed", sort=False)["value"].transform(
        lambda v: v.rolling(n, min_periods=1).mean()
    )
    return part.assign(value=rolled)


def over_seeds(
    part: pd.DataFrame, x: str, band: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """x, mean, low, high over seeds, only where every seed has a value: a seed that learns has
    shorter episodes and so more of them, and a mean over the seeds still going would rise by
    survivorship alone. Evaluations fall at different env steps in different seeds, so on env
    steps each seed's curve is held from one evaluation to the next."""
    if x == "env_step":
        curves = [s.sort_values("env_step") for _, s in part.groupby("seed", sort=True)]
        end = min(c["env_step"].iloc[-1] for c in curves)
        start = max(c["env_step"].iloc[0] for c in curves)
        xs = np.unique(np.concatenate([c["env_step"].to_numpy() for c in curves]))
        xs = xs[(xs >= start) & (xs <= end)]
        vals = np.stack([held(c, xs) for c in curves])
    else:
        wide = (
            part.pivot_table(index=x, columns="seed", values="value", aggfunc="last")
            .sort_index()
            .dropna()
        )
        xs, vals = wide.index.to_numpy(), wide.to_numpy().T
    n = vals.shape[0]
    mean = vals.mean(axis=0)
    sd = vals.std(axis=0, ddof=1) if n > 1 else np.zeros_like(mean)
    half = sd if band == "sd" else (t975(n - 1) if n > 1 else 0.0) * sd / np.sqrt(n)
    return xs, mean, mean - half, mean + half


def series_colors(metrics: pd.DataFrame) -> dict[str, str]:
    """label -> colour, in legend order: an algorithm's own colour (harness/palette.py, as in the
    recordings) for its first variant in the suite's cell order, an unused one from the extra
    palette for every further variant (never two alike)."""
    pairs = metrics[["algorithm", "label"]].drop_duplicates()  # in the suite's cell order
    rank = {a: i for i, a in enumerate(ALGORITHM_ORDER)}
    pairs = sorted(
        zip(pairs["algorithm"], pairs["label"]), key=lambda p: (rank.get(p[0], len(rank)), p[0])
    )  # stable
    colors: dict[str, str] = {}
    for alg, label in pairs:
        own = algorithm_color(alg)
        taken = set(colors.values())
        colors[label] = (
            own if own not in taken else next((c for c in EXTRA_COLORS * 10 if c not in taken), own)
        )
    return colors


def _symlog_if_wide(ax, values: np.ndarray, ylabel: str) -> None:
    """Q values beyond +-20 (a diverging critic) go on a symlog axis, and the axis label says
    so."""
    finite = values[np.isfinite(values)]
    if finite.size and np.abs(finite).max() > 20:
        ax.set_yscale("symlog", linthresh=1.0)
        ax.set_ylabel(ylabel + " (symlog scale)")


def _save(fig, out: Path, name: str) -> list[str]:
    files = []
    for ext, meta in (("png", {"Software": None}), ("svg", {"Date": None, "Creator": None})):
        path = out / f"{name}.{ext}"
        fig.savefig(path, metadata=meta, bbox_inches="tight")
        files.append(path.name)
    plt.close(fig)
    return files


def _series(ax, part: pd.DataFrame, spec: Figure, color: str, k: int, label, per_seed: bool):
    """One variant's curve of one metric (the first solid, the second dashed): the mean over
    seeds with its band, or one line per seed."""
    style = "-" if k == 0 else "--"
    raw = part
    if spec.smooth:
        part = trailing_mean(part, spec.smooth)
    if per_seed:
        for j, (seed, s) in enumerate(part.groupby("seed", sort=True)):
            s = s.sort_values(spec.x)
            if spec.smooth:  # the evaluations themselves, faint, under their trailing mean
                r = raw[raw["seed"] == seed].sort_values(spec.x)
                ax.plot(r[spec.x], r["value"], style, color=color, lw=0.4, alpha=0.25)
            ax.plot(
                s[spec.x],
                s["value"],
                style,
                color=color,
                lw=0.8,
                alpha=0.8,
                label=label if j == 0 else None,
            )
        return
    xs, mean, lo, hi = over_seeds(part, spec.x, spec.band)
    ax.plot(xs, mean, style, color=color, lw=1.5, label=label)
    ax.fill_between(xs, lo, hi, color=color, alpha=0.18, lw=0)


def _marks(
    ax, sub: pd.DataFrame, spec: Figure, hold_steps: float | None, pretrain_steps: float | None
) -> None:
    """A facet's reference marks: the [0, 1] band, the end of pretraining, the zero line and
    the return of a success held at once."""
    if spec.unit_band:
        ax.axhspan(0.0, 1.0, color="0.85", alpha=0.5, zorder=0, label="[0, 1]")
    if (
        pretrain_steps
        and spec.x == "grad_step"
        and "online" in spec.phase
        and sub["grad_step"].max() > pretrain_steps
    ):
        ax.axvline(
            pretrain_steps, color="0.3", lw=0.8, ls=":", zorder=0, label="end of pretraining"
        )
    if spec.hline is not None:
        ax.axhline(spec.hline, color="0.3", lw=0.8, zorder=0)
    if spec.metrics == ("eval_return",) and hold_steps:
        # a success held at once; an interrupted hold counts every success step and can exceed it
        ax.axhline(
            hold_steps,
            color="0.3",
            lw=0.8,
            ls=":",
            zorder=0,
            label=f"held at once ({hold_steps:g})",
        )


def _axes(ax, ds: str, sub: pd.DataFrame, spec: Figure) -> None:
    """A facet's title, labels and scale (symlog where a critic diverges)."""
    ax.set_title(ds)
    ax.set_xlabel(XLABELS[spec.x])
    ax.set_ylabel(spec.ylabel)
    if spec.metrics == ("eval_success",):
        ax.set_ylim(-0.03, 1.03)
    elif spec.metrics != ("eval_return",):  # a return is bounded by the horizon: never symlog
        _symlog_if_wide(ax, sub["value"].to_numpy(), spec.ylabel)
    if spec.x == "episode":
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))


def _legend(fig, axes) -> None:
    """One legend under the facets: every facet's entries once (a variant may run on one
    dataset only)."""
    by_label: dict = {}
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            by_label.setdefault(lab, h)
    labels = list(by_label)
    handles = [by_label[lab] for lab in labels]
    fig.legend(handles, labels, loc="outside lower center", ncol=len(labels), frameon=False)


def draw(
    metrics: pd.DataFrame,
    fig_spec: Figure,
    out: Path,
    per_seed: bool = False,
    hold_steps: float | None = None,
    pretrain_steps: float | None = None,
) -> list[str] | None:
    """One figure; returns the files written (None if the suite has no such metric, or all of
    it at one x)."""
    df = metrics[metrics["metric"].isin(fig_spec.metrics) & metrics["phase"].isin(fig_spec.phase)]
    if df.empty or df[fig_spec.x].nunique() < 2:
        return None  # no curve: absent, or one point (a suite of pretraining only evaluates once)
    present = list(dict.fromkeys(df["dataset"]))
    datasets = [d for d in DATASET_ORDER if d in present] + sorted(
        d for d in present if d not in DATASET_ORDER
    )
    colors = series_colors(metrics)
    with plt.rc_context(RC):
        fig, axes = plt.subplots(
            1,
            len(datasets),
            figsize=(4.6 * len(datasets), 3.4),
            squeeze=False,
            layout="constrained",
        )
        for ax, ds in zip(axes[0], datasets):
            sub = df[df["dataset"] == ds]
            for series, color in colors.items():
                for k, metric in enumerate(fig_spec.metrics):
                    part = sub[(sub["label"] == series) & (sub["metric"] == metric)]
                    if not part.empty:
                        label = series if k == 0 else None
                        _series(ax, part, fig_spec, color, k, label, per_seed)
            _marks(ax, sub, fig_spec, hold_steps, pretrain_steps)
            _axes(ax, ds, sub, fig_spec)
        fig.suptitle(_title(fig_spec, per_seed))
        _legend(fig, axes[0])
        return _save(fig, out, fig_spec.name)


def _title(spec: Figure, per_seed: bool) -> str:
    """The figure's title, with how its curves were made: per seed, or the mean over seeds and
    its band; a smoothed one says over how many values."""
    if per_seed:
        title = "Per seed: " + spec.title
        if spec.smooth:
            title += f"\n(faint: each evaluation; line: the mean of its last {spec.smooth})"
        return title
    how = f"mean over seeds, {BAND_TEXT[spec.band]}"
    if spec.smooth:
        how = f"each seed: mean of its last {spec.smooth} evaluations; " + how
    return f"{spec.title}\n({how})" if spec.smooth else f"{spec.title} ({how})"


def draw_all(
    metrics: pd.DataFrame, out: Path, hold_steps: float | None, pretrain_steps: float | None = None
) -> list[tuple[str, Figure, list[str]]]:
    """Main figures, then the per-seed appendix (A-1, A-2, ...)."""
    written = []
    for spec in FIGURES:
        files = draw(metrics, spec, out, hold_steps=hold_steps, pretrain_steps=pretrain_steps)
        if files:
            written.append(("main", spec, files))
    for i, spec in enumerate(FIGURES, start=1):
        appendix = replace(spec, name=f"appendix_A{i}_{spec.name.split('_', 1)[1]}")
        files = draw(
            metrics,
            appendix,
            out,
            per_seed=True,
            hold_steps=hold_steps,
            pretrain_steps=pretrain_steps,
        )
        if files:
            written.append((f"A-{i}", appendix, files))
    return written


def draw_across_datasets(
    cells: pd.DataFrame, metrics: pd.DataFrame, out: Path
) -> list[tuple[str, list[str]]]:
    """Performance profiles of final test success and the IQM of test success against env
    steps, each over every dataset a variant ran on (stratified bootstrap 95% CI bands)."""
    from reports.stats import iqm, performance_profile, stratified_bootstrap_ci
    from reports.tables import scores_by_label

    colors = series_colors(metrics)
    written = []
    taus = np.linspace(0.0, 1.0, 51)
    with plt.rc_context(RC):
        fig, ax = plt.subplots(figsize=(5.2, 3.6), layout="constrained")
        for label, by_ds in scores_by_label(cells).items():
            point, lo, hi = performance_profile(by_ds, taus)
            if np.isnan(point).all():
                continue
            ax.plot(
                taus,
                point,
                color=colors.get(label, "0.3"),
                lw=1.5,
                label=label,
                drawstyle="steps-post",
            )
            ax.fill_between(
                taus, lo, hi, color=colors.get(label, "0.3"), alpha=0.18, lw=0, step="post"
            )
        ax.set_xlabel("final test success τ")
        ax.set_ylabel("fraction of runs with success > τ")
        ax.set_ylim(-0.03, 1.03)
        ax.legend(frameon=False)
        fig.suptitle("Performance profiles over all datasets (band = 95% stratified-bootstrap CI)")
        written.append(
            (
                "Performance profiles of final test success, all datasets",
                _save(fig, out, "fig_performance_profile"),
            )
        )

        ev = metrics[(metrics["phase"] == "eval") & (metrics["metric"] == "eval_success")]
        if not ev.empty:
            fig, ax = plt.subplots(figsize=(5.2, 3.6), layout="constrained")
            for label in colors:
                part = ev[ev["label"] == label]
                runs = [
                    (ds, c.sort_values("env_step"))
                    for (ds, _), c in part.groupby(["dataset", "cell"], sort=True)
                ]
                if not runs:
                    continue
                end = min(c["env_step"].iloc[-1] for _, c in runs)
                grid = np.linspace(0, end, 21) if end > 0 else np.array([0.0])
                points, los, his = [], [], []
                curves: dict[str, list[np.ndarray]] = {}
                for ds, c in runs:
                    curves.setdefault(ds, []).append(held(c, grid))
                wide = {ds: np.stack(v) for ds, v in curves.items()}  # dataset -> runs x grid
                for j in range(grid.size):
                    at_x = {ds: v[:, j] for ds, v in wide.items()}
                    ci_lo, ci_hi = stratified_bootstrap_ci(at_x, reps=500)
                    points.append(iqm(np.concatenate(list(at_x.values()))))
                    los.append(ci_lo)
                    his.append(ci_hi)
                ax.plot(grid, points, color=colors[label], lw=1.5, label=label)
                ax.fill_between(grid, los, his, color=colors[label], alpha=0.18, lw=0)
                # A curve stops where its least advanced run stands (an IQM needs every run):
                # the end mark says so, where a bare line end reads as the runs' length.
                ax.plot(grid[-1], points[-1], "|", color=colors[label], ms=9, mew=1.5)
            ax.set_xlabel(XLABELS["env_step"])
            ax.set_ylabel("IQM of test success over runs")
            ax.set_ylim(-0.03, 1.03)
            fig.legend(loc="outside lower center", ncol=4, frameon=False)
            fig.suptitle(
                "IQM test success over all datasets (band = 95% stratified-bootstrap CI,\n"
                "500 resamples; | = the env step every run of the variant has reached)"
            )
            written.append(
                (
                    "IQM of test success against online env steps, all datasets",
                    _save(fig, out, "fig_iqm_success_env_steps"),
                )
            )
    return written
