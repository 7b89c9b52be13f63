"""The summary tables per variant x dataset (reports/variants.py), aggregated over seeds only."""

from __future__ import annotations

import numpy as np
import pandas as pd

from harness.dataset_card import PUBLIC, card_rows
from harness.store import FINISHED
from harness.value_range import ONLINE_MARGIN, PRETRAIN_MARGIN, PRETRAIN_TAIL, outside
from reports.runstore import GROUP
from reports.stats import aggregate

STATUS_COLUMNS = ("done", "diverged", "budget_exceeded", "failed")
LEARNED_EVALS, LEARNED_LEVEL = 10, 0.8
"""'Learned' (fixed before the thesis-scale runs): mean test success over the cell's last
LEARNED_EVALS evaluations (50 test episodes under the thesis' protocol) >= LEARNED_LEVEL."""


def _first_step_reaching(evals: pd.DataFrame, level: float) -> float:
    hit = evals[evals["value"] >= level - 1e-9]
    return float(hit["env_step"].iloc[0]) if len(hit) else float("nan")


def _batch_q_range(m: pd.DataFrame) -> tuple[float, float]:
    """The lowest q*_min and highest q*_max among these rows (both critics); NaN where none."""
    lo = m[m["metric"].isin(["q1_min", "q2_min"])]["value"]
    hi = m[m["metric"].isin(["q1_max", "q2_max"])]["value"]
    return (float(lo.min()), float(hi.max())) if len(lo) and len(hi) else (np.nan, np.nan)


def critic_rules(cell: pd.Series, m: pd.DataFrame) -> dict:
    """The two rules of harness/value_range.py on one cell's logged batch Q: 'could not be
    pretrained' (the last PRETRAIN_TAIL of pretraining's updates, or diverged there) and
    'unstable online' (any online log interval, or diverged online). '' where a rule cannot be
    read: no q_range (reward range unknown, or a soft value: SAC's entropy backup), no critic
    in that phase (IBRL pretrains none), or the phase has not run; pretraining's rule only once
    pretraining is over (the online phase begun, or the cell finished), so a partial report
    judges no tail before it exists."""
    pre, onl = m[m["phase"] == "pretrain"], m[m["phase"] == "online"]
    has_q = m["metric"].isin(["q1_min"]).any()
    pretrains_critic = pre["metric"].isin(["q1_min"]).any()  # IBRL pretrains its BC actor alone
    diverged = cell["status"] == "diverged"
    diverged_online = diverged and (onl["metric"] == "q1_min").any()
    # None reads back as NaN
    q_range = cell.get("q_range") if isinstance(cell.get("q_range"), tuple) else None
    out: dict = {"not_pretrained": "", "unstable_online": ""}
    if len(pre):
        tail_from = pre["grad_step"].max() * (1.0 - PRETRAIN_TAIL)
        lo, hi = _batch_q_range(pre[pre["grad_step"] > tail_from])
        out.update(pretrain_tail_q_min=lo, pretrain_tail_q_max=hi)
        pretrain_over = len(onl) > 0 or cell["status"] in FINISHED
        if q_range is not None and pretrains_critic and pretrain_over:
            bad = (diverged and not diverged_online) or outside(lo, hi, q_range, PRETRAIN_MARGIN)
            out["not_pretrained"] = "yes" if bad else "no"
    if len(onl):
        lo, hi = _batch_q_range(onl)
        out.update(online_q_min=lo, online_q_max=hi)
        if q_range is not None and has_q:
            out["unstable_online"] = (
                "yes" if diverged_online or outside(lo, hi, q_range, ONLINE_MARGIN) else "no"
            )
    return out


def _count_yes(col: pd.Series) -> str:
    """'k/n' of the cells a rule could be read on; '–' where it could be read on none."""
    read = col[col != ""]
    return f"{int((read == 'yes').sum())}/{len(read)}" if len(read) else "–"


def _first_last(rows: pd.DataFrame) -> tuple[float, float]:
    rows = rows.sort_values(["grad_step", "env_step"])
    return (
        (float(rows["value"].iloc[0]), float(rows["value"].iloc[-1]))
        if len(rows)
        else (np.nan,) * 2
    )


def _random_pair_q(mc: pd.DataFrame) -> dict:
    """Critic 1's max Q on random box pairs: at the last pretraining log, over the online logs
    and at the cell's last log (UBTD3's claim: near 0 outside the data; TD3's: far above 1)."""
    r = mc[mc["metric"] == "rand_q1_max"]
    pre, onl = r[r["phase"] == "pretrain"], r[r["phase"] == "online"]
    return {
        "random_q1_max_pretrain_end": _first_last(pre)[1],
        "random_q1_max_online": float(onl["value"].max()) if len(onl) else np.nan,
        "random_q1_max_last": _first_last(r)[1],
    }


def _training_episodes(mc: pd.DataFrame) -> dict:
    ep = mc[(mc["phase"] == "online") & (mc["metric"] == "train_success")]
    return {"train_episodes": len(ep), "train_successes": int((ep["value"] > 0).sum())}


def per_cell(run) -> pd.DataFrame:
    """One row per cell: final and best success/return, env steps to 50% / 80% / 100% success,
    the critic rules and the figures a results page quotes per cell (report.CELL_COLUMNS)."""
    m = run.metrics
    rows = []
    for _, cell in run.cells.iterrows():
        mc = m[m["cell"] == cell["cell"]]
        ev = mc[mc["phase"] == "eval"]
        online = (mc["phase"] == "online").any()  # 'learned' speaks of online learning only
        succ = ev[ev["metric"] == "eval_success"].sort_values(["grad_step", "env_step"])
        ret = ev[ev["metric"] == "eval_return"].sort_values(["grad_step", "env_step"])
        rows.append(
            {
                **{
                    k: cell[k]
                    for k in ("cell", "algorithm", "variant", "label", "dataset", "seed", "status")
                },
                "final_success": float(succ["value"].iloc[-1]) if len(succ) else np.nan,
                "best_success": float(succ["value"].max()) if len(succ) else np.nan,
                "final_return": float(ret["value"].iloc[-1]) if len(ret) else np.nan,
                "best_return": float(ret["value"].max()) if len(ret) else np.nan,
                "env_steps_to_50": _first_step_reaching(succ, 0.5),
                "env_steps_to_80": _first_step_reaching(succ, 0.8),
                "env_steps_to_100": _first_step_reaching(succ, 1.0),
                "env_steps": cell["env_step"],
                "last10_success": float(succ["value"].iloc[-LEARNED_EVALS:].mean())
                if len(succ)
                else np.nan,
                # a running cell's last 10 evaluations are not its result (rule_tests alike)
                "learned": ""
                if not len(succ) or not online or cell["status"] not in FINISHED
                else "yes"
                if succ["value"].iloc[-LEARNED_EVALS:].mean() >= LEARNED_LEVEL - 1e-9
                else "no",
                "evaluations": len(succ),
                **_training_episodes(mc),
                **critic_rules(cell, mc),
                **_random_pair_q(mc),
                **dict(
                    zip(("bias_first", "bias_last"), _first_last(ev[ev["metric"] == "bias_mean"]))
                ),
            }
        )
    return pd.DataFrame(rows)


def summary(cells: pd.DataFrame, seed: int = 0) -> pd.DataFrame:
    rows = []
    for (alg, variant, ds), g in cells.groupby(GROUP, sort=False):
        row = {
            "algorithm": alg,
            "variant": variant,
            "label": g["label"].iloc[0],
            "dataset": ds,
            "cells": len(g),
            "scored": f"{int(g['final_success'].notna().sum())}/{len(g)}",
        }
        for s in STATUS_COLUMNS:
            row[s] = int((g["status"] == s).sum())
        row["in_progress"] = int((~g["status"].isin(STATUS_COLUMNS)).sum())
        for col in ("final_success", "best_success", "final_return", "best_return"):
            agg = aggregate(g[col].to_numpy(), seed=seed)
            for k in ("mean", "sd", "iqm", "iqm_ci_low", "iqm_ci_high"):
                row[f"{col}_{k}"] = agg[k]
            row[f"{col}_text"] = _mean_sd(agg)
            row[f"{col}_iqm_ci"] = _ci_text(agg)
        for rule in ("learned", "not_pretrained", "unstable_online"):
            row[rule] = _count_yes(g[rule]) if rule in g else "–"
        for level in ("50", "80", "100"):
            reached = g[f"env_steps_to_{level}"].dropna()
            row[f"reached_{level}"] = f"{len(reached)}/{len(g)}"
            row[f"env_steps_to_{level}_median"] = (
                float(reached.median()) if len(reached) else np.nan
            )
        rows.append(row)
    return pd.DataFrame(rows)


def _mean_sd(agg: dict) -> str:
    if agg["n"] == 0:
        return "–"
    return f"{agg['mean']:.3g}" + ("" if agg["n"] < 2 else f" ± {agg['sd']:.2g}")


def _ci_text(agg: dict) -> str:
    """The IQM and its CI, or why there is none: one seed gives a degenerate interval."""
    if agg["n"] == 0:
        return "–"
    if agg["n"] < 2:
        return f"{agg['iqm']:.3g}, CI n/a (1 seed)"
    return f"{agg['iqm']:.3g} [{agg['iqm_ci_low']:.3g}, {agg['iqm_ci_high']:.3g}]"


def markdown_table(
    df: pd.DataFrame, columns: list[str] | None = None, floatfmt: str = ".3g"
) -> str:
    """A GitHub markdown table (no tabulate dependency); all of df's columns by default."""
    columns = list(df.columns) if columns is None else columns

    def fmt(v):
        if isinstance(v, float):
            return "–" if np.isnan(v) else format(v, floatfmt)
        return str(v)

    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for _, r in df[columns].iterrows():
        lines.append("| " + " | ".join(fmt(r[c]) for c in columns) + " |")
    return "\n".join(lines)


def pretraining(run) -> pd.DataFrame:
    """The thesis' pretraining question per algorithm x dataset (mean and sd over seeds): how far
    batch Q leaves [0, 1] while learning from demonstrations only, and what random box pairs end
    at."""
    m = run.metrics[run.metrics["phase"] == "pretrain"]
    if m.empty:
        return pd.DataFrame()
    per = []
    for cell, g in m.groupby("cell", sort=False):
        last = g[g["grad_step"] == g["grad_step"].max()].set_index("metric")["value"]
        q = g[g["metric"].isin(["q1_min", "q2_min", "q1_max", "q2_max"])]
        per.append(
            {
                "cell": cell,
                **{k: g[k].iloc[0] for k in ("algorithm", "variant", "label", "dataset")},
                "grad_steps": int(g["grad_step"].max()),
                "batch_q_min": float(q[q["metric"].str.endswith("min")]["value"].min()),
                "batch_q_max": float(q[q["metric"].str.endswith("max")]["value"].max()),
                "batch_q_mean_final": float(last.get("q1_mean", np.nan)),
                "random_q_max_final": float(last.get("rand_q1_max", np.nan)),
                "random_q_mean_final": float(last.get("rand_q1_mean", np.nan)),
                "random_q_min_final": float(last.get("rand_q1_min", np.nan)),
            }
        )
    per = pd.DataFrame(per)
    rows = []
    for (alg, variant, ds), g in per.groupby(GROUP, sort=False):
        row = {
            "algorithm": alg,
            "variant": variant,
            "label": g["label"].iloc[0],
            "dataset": ds,
            "cells": len(g),
            "grad_steps": int(g["grad_steps"].max()),
        }
        for col in (
            "batch_q_min",
            "batch_q_max",
            "batch_q_mean_final",
            "random_q_min_final",
            "random_q_mean_final",
            "random_q_max_final",
        ):
            row[f"{col}_mean"] = float(g[col].mean())
            row[f"{col}_sd"] = float(g[col].std(ddof=1)) if len(g) > 1 else np.nan
            row[f"{col}_text"] = _mean_sd(
                {"n": len(g), "mean": row[f"{col}_mean"], "sd": row[f"{col}_sd"]}
            )
        rows.append(row)
    return pd.DataFrame(rows)


def scores_by_label(
    cells: pd.DataFrame, column: str = "final_success"
) -> dict[str, dict[str, np.ndarray]]:
    """label -> dataset -> the cells' scores (NaN where a cell has none)."""
    out: dict[str, dict[str, np.ndarray]] = {}
    for (label, ds), g in cells.groupby(["label", "dataset"], sort=False):
        out.setdefault(label, {})[ds] = g[column].to_numpy(dtype=np.float64)
    return out


def across_datasets(cells: pd.DataFrame, seed: int = 0) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Per variant over every dataset it ran on: IQM of final test success with a CI stratified
    by dataset (Agarwal et al. 2021); and P(X > Y) for every pair of variants (once each)."""
    from reports.stats import iqm, probability_of_improvement, stratified_bootstrap_ci

    scores = scores_by_label(cells)
    rows = []
    for label, by_ds in scores.items():
        allv = np.concatenate(list(by_ds.values()))
        scored = int((~np.isnan(allv)).sum())
        lo, hi = stratified_bootstrap_ci(by_ds, seed=seed) if scored > 1 else (np.nan, np.nan)
        point = iqm(allv)
        text = (
            "–"
            if scored == 0
            else f"{point:.3g}, CI n/a (1 run)"
            if scored == 1
            else f"{point:.3g} [{lo:.3g}, {hi:.3g}]"
        )
        rows.append(
            {
                "label": label,
                "datasets": len(by_ds),
                "scored": f"{scored}/{allv.size}",
                "final_success_iqm": point,
                "iqm_ci_low": lo,
                "iqm_ci_high": hi,
                "final_success_iqm_ci": text,
            }
        )
    pairs = []
    labels = list(scores)
    for i, x in enumerate(labels):
        for y in labels[i + 1 :]:  # P(Y > X) = 1 - P(X > Y)
            p, lo, hi = probability_of_improvement(scores[x], scores[y], seed=seed)
            if not np.isnan(p):
                pairs.append(
                    {
                        "X": x,
                        "Y": y,
                        "p_improvement": p,
                        "ci_low": lo,
                        "ci_high": hi,
                        "P(X > Y) [95% CI]": f"{p:.2f}, CI n/a (1 run each)"
                        if np.isnan(lo)
                        else f"{p:.2f} [{lo:.2f}, {hi:.2f}]",
                    }
                )
    return pd.DataFrame(rows), pd.DataFrame(pairs)


RULE_COLUMNS = ("learned", "not_pretrained", "unstable_online")


def rule_tests(cells: pd.DataFrame) -> pd.DataFrame:
    """Per dataset and rule, every pair of variants whose finished cells both read the rule:
    their counts, Fisher's exact test (two-sided) and the smallest p those cell counts allow
    (4 seeds against 4: 0.029, only a 4/4 against 0/4 split gets below 0.05). Unfinished cells
    are left out: a running cell's 'learned' is not yet its result."""
    from reports.stats import fisher_exact, smallest_fisher_p

    rows = []
    done = cells[cells["status"].isin(FINISHED)]
    for ds, g in done.groupby("dataset", sort=False):
        for rule in RULE_COLUMNS:
            if rule not in g:
                continue
            read = g[g[rule].isin(["yes", "no"])]
            counts = [
                (label, int((v[rule] == "yes").sum()), len(v))
                for label, v in read.groupby("label", sort=False)
            ]
            for i, (x, kx, nx) in enumerate(counts):
                for y, ky, ny in counts[i + 1 :]:
                    rows.append(
                        {
                            "dataset": ds,
                            "rule": rule,
                            "X": x,
                            "X yes": f"{kx}/{nx}",
                            "Y": y,
                            "Y yes": f"{ky}/{ny}",
                            "fisher_p": fisher_exact(kx, nx, ky, ny),
                            "smallest_p": smallest_fisher_p(nx, ny),
                        }
                    )
    return pd.DataFrame(rows)


def _files(run):
    """Per dataset, one group of cells per distinct file content (its digest)."""
    c = run.cells
    col = "data_sha256"
    if col not in c.columns or c[col].isna().all():
        return []
    return list(c[c[col].notna()].groupby(["dataset", col], sort=False))


def _text(value) -> str:
    """A fact as text, blank where a cell did not record it (None, or NaN beside cells that did)."""
    return str(value) if isinstance(value, str) else ""


def _public(ds: str, facts: dict):
    return PUBLIC.get(str(facts.get("generator") or ds))


def datasets(run) -> pd.DataFrame:
    """Per dataset the facts its cells recorded (dataset.json), one row per distinct file
    content, beside the public robomimic file's figures for a generated name."""
    rows = []
    for (ds, digest), g in _files(run):
        first = g.iloc[0]
        facts = first.get("data_card")
        facts = facts if isinstance(facts, dict) else {}
        public = _public(ds, facts)
        rows.append(
            {
                "dataset": ds,
                "cells": len(g),
                "demos": int(first["data_demos"]),
                "samples": int(first["data_samples"]),
                "success_rate": float(first["data_success_rate"]),
                "mean_length": float(first["data_mean_length"]),
                "generator_version": facts.get("generator_version"),
                "digest": str(digest)[:20],
                "arrays_digest": _text(first.get("data_arrays_sha256"))[:16],
                "public_demos": public.demos if public else np.nan,
                "public_samples": public.samples if public and public.samples else np.nan,
            }
        )
    return pd.DataFrame(rows)


def dataset_cards(run) -> list[tuple[str, pd.DataFrame]]:
    """The dataset card (harness/dataset_card.py) of each distinct file the cells learnt from,
    as `harness demos card` prints it, without the figures that need more than the run store
    (the measured BC success, the action replay)."""
    cards = []
    for (ds, digest), g in _files(run):
        facts = g.iloc[0].get("data_card")
        if not isinstance(facts, dict):  # a store from before the card's facts
            continue
        public = _public(ds, facts)
        version = facts.get("generator_version")
        made = f"generated v{version}" if version is not None else "a file"
        cells = f"{len(g)} cell{'s' if len(g) != 1 else ''}"
        title = f"{ds} ({made}, {cells}, digest {str(digest)[:20]})"
        rows = card_rows(facts, public, with_bc=False)
        cards.append((title, pd.DataFrame(rows, columns=["figure", "this file", "public file"])))
    return cards
