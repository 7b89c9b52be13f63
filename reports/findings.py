"""The report's first section: what the tables say, computed from them (never hand-written)."""

from __future__ import annotations

import pandas as pd

from reports.tables import rule_tests

RULES = {
    "not_pretrained": "could not be pretrained",
    "unstable_online": "unstable online",
    "learned": "learned",
}


def rule_counts(g: pd.DataFrame) -> str:
    """'could not be pretrained: td3 3/3, btd3 0/3; ...' for the rules read on some variant of
    one dataset's summary rows (the README's critic rules and 'learned'); '' where none is."""
    parts = []
    for rule, name in RULES.items():
        if rule not in g:
            continue
        read = [(r["label"], r[rule]) for _, r in g.iterrows() if r[rule] != "–"]
        if read:
            parts.append(f"{name} {', '.join(f'{label} {k}' for label, k in read)}")
    return "; ".join(parts)


def fisher_line(tests: pd.DataFrame) -> str:
    """The pairs of one dataset's rule tests at p < 0.05, or that there are none, with the
    smallest p the pairs' cell counts allow (the test's power); '' where nothing was tested."""
    if tests.empty:
        return ""
    hits = tests[tests["fisher_p"] < 0.05]
    floor = f"{tests['smallest_p'].min():.2g}"
    if tests["smallest_p"].max() != tests["smallest_p"].min():
        floor += f" to {tests['smallest_p'].max():.2g}"
    if hits.empty:
        return (
            "no pair of variants differs at p < 0.05 on any rule "
            f"(the smallest p their finished cell counts allow: {floor})"
        )
    pairs = (
        f"{RULES[r['rule']]} {r['X']} {r['X yes']} vs {r['Y']} {r['Y yes']}: "
        f"p = {r['fisher_p']:.2g}"
        for _, r in hits.iterrows()
    )
    return "; ".join(pairs) + f" (the smallest p these cell counts allow: {floor})"


def _seeds(scored: str) -> int:
    """Seeds with a score, from the summary's "k/n"."""
    return int(str(scored).split("/")[0])


def _when(median_env_steps: float) -> str:
    """A median first crossing in words; 0 env steps is the evaluation after pretraining."""
    if median_env_steps == 0:
        return "median at the end of pretraining, 0 env steps"
    return f"median {median_env_steps:.0f} env steps"


def findings(summary: pd.DataFrame, cells: pd.DataFrame) -> list[str]:
    """One line per dataset (the best final test success by IQM, and whether its 95% CI stands
    clear of every other variant's), its rule counts and their Fisher tests, then divergences
    and cells that have not finished."""
    lines = []
    tests = rule_tests(cells)
    for ds, g in summary.groupby("dataset", sort=False):
        scored = g[g["final_success_iqm"].notna()].sort_values(
            ["final_success_iqm", "final_success_mean"], ascending=False, kind="stable"
        )
        if scored.empty:
            lines.append(f"{ds}: no variant has been evaluated yet.")
            continue
        best = scored.iloc[0]
        rest = scored.iloc[1:]
        in_ds = cells[cells["dataset"] == ds]
        level = ["final_success_iqm", "final_success_mean"]  # the sort's keys: equal is a tie
        tied = list(rest.loc[(rest[level] == best[level]).all(axis=1), "label"])
        text = (
            f"{ds}: highest final test success (IQM over seeds) is {best['label']} "
            f"at {best['final_success_iqm']:.2f}"
            + (f", tied with {', '.join(tied)}" if tied else "")
        )
        if not (in_ds["final_success"] > 0).any():
            text = (
                f"{ds}: no cell succeeds at its last evaluation "
                f"(final test success 0 for all {len(scored)} variants)"
            )
        elif best["final_success_iqm"] == 0:
            some = in_ds[in_ds["final_success"] > 0]
            text = (
                f"{ds}: every variant's final test success IQM is 0; "
                "cells with some final success: "
                + ", ".join(f"{r['cell']} ({r['final_success']:.2f})" for _, r in some.iterrows())
            )
        elif rest.empty:
            text += " (the only variant)"
        elif _seeds(best["scored"]) < 2:
            text += "; too few seeds for a CI"
        else:  # against the variants with a CI; a one-seed variant is named, not compared
            has_ci = rest["scored"].map(_seeds) >= 2
            with_ci, one_seed = rest[has_ci], list(rest.loc[~has_ci, "label"])
            low = best["final_success_iqm_ci_low"]
            clear = with_ci["final_success_iqm_ci_high"] < low
            ties = list(with_ci.loc[~clear, "label"])
            if with_ci.empty:
                text += "; no other variant has the seeds for a CI"
            elif not ties:
                text += "; its 95% CI is clear of every other variant's"
            else:
                text += f"; its 95% CI overlaps {', '.join(ties)}'s"
            if one_seed and not with_ci.empty:
                text += f" (one seed, no CI: {', '.join(one_seed)})"
        reached = g[g["env_steps_to_50_median"].notna()]  # a median exists once one cell got there
        text += "."
        if not reached.empty:
            firsts = ", ".join(
                f"{r['label']} {r['reached_50']} cells ({_when(r['env_steps_to_50_median'])})"
                for _, r in reached.iterrows()
            )
            text += f" Reached 50% test success at some evaluation: {firsts}."
        else:
            text += " No cell reached 50% test success at any evaluation."
        lines.append(text)
        counts = rule_counts(g)
        if counts:
            lines.append(f"{ds}, cells per rule (README, Critic rules): {counts}.")
        fisher = fisher_line(tests[tests["dataset"] == ds] if len(tests) else tests)
        if fisher:
            lines.append(f"{ds}, Fisher's exact test on those counts (two-sided): {fisher}.")
    diverged = cells[cells["status"] == "diverged"]
    if len(diverged):
        lines.append(
            f"Diverged (critic beyond q_bound or not finite): {len(diverged)} of {len(cells)} "
            f"cells: {', '.join(diverged['cell'])}."
        )
    unfinished = cells[~cells["status"].isin(["done", "diverged", "budget_exceeded"])]
    if len(unfinished):
        counts = unfinished["status"].value_counts()
        lines.append(
            f"Not finished: {len(unfinished)} of {len(cells)} cells "
            f"({', '.join(f'{n} {s}' for s, n in counts.items())}); their numbers are partial."
        )
    missing = cells[
        cells["final_success"].isna()
        & cells["status"].isin(["done", "diverged", "budget_exceeded", "failed"])
    ]
    if len(missing):
        lines.append(
            "Ended without any evaluation, so left out of the aggregates (see cells): "
            f"{', '.join(missing['cell'])}."
        )
    return lines or ["No cells."]
