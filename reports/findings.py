"""The report's first section: what the tables say, computed from them (never hand-written).

Words only where something differs: a variant that succeeds or reaches 50%, a rule that holds
for some cell, a pair of variants whose rule counts differ at p < 0.05. The per-dataset table
above the findings gives every variant's numbers, so a count of 0 is not repeated here, and
the datasets where no cell succeeds (and nothing else stands out) share one line.
"""

from __future__ import annotations

import pandas as pd

from reports.tables import rule_tests

RULES = {
    "not_pretrained": "could not be pretrained",
    "unstable_online": "unstable online",
    "learned": "learned",
}
RULES_DOC = "docs/protocol.md, Critic rules"
LEVEL = ["final_success_iqm", "final_success_mean"]  # the best variant's sort keys: equal is a tie


def _holds(count: str) -> bool:
    """A summary's rule count 'k/n' with k > 0 ('–' where the rule was read on no cell)."""
    return count != "–" and int(str(count).split("/")[0]) > 0


def rule_counts(g: pd.DataFrame) -> str:
    """'could not be pretrained td3 3/3, others 0; ...' for the rules that hold for some cell of
    one dataset's summary rows; '' where none does."""
    parts = []
    for rule, name in RULES.items():
        if rule not in g:
            continue
        read = [(r["label"], r[rule]) for _, r in g.iterrows() if r[rule] != "–"]
        held = [(label, k) for label, k in read if _holds(k)]
        if held:
            others = ", others 0" if len(held) < len(read) else ""
            parts.append(f"{name} {', '.join(f'{label} {k}' for label, k in held)}{others}")
    return "; ".join(parts)


def fisher_line(tests: pd.DataFrame) -> str:
    """The pairs of one dataset's rule tests at p < 0.05, with the smallest p the pairs' cell
    counts allow (the test's power); '' where no pair differs (rule_tests.csv has them all)."""
    hits = tests[tests["fisher_p"] < 0.05] if len(tests) else tests
    if hits.empty:
        return ""
    floor = f"{tests['smallest_p'].min():.2g}"
    if tests["smallest_p"].max() != tests["smallest_p"].min():
        floor += f" to {tests['smallest_p'].max():.2g}"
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


def _ci_clause(best: pd.Series, rest: pd.DataFrame) -> str:
    """Whether the best variant's 95% CI stands clear of the others' (those with a CI; a
    one-seed variant is named, not compared)."""
    if rest.empty:
        return " (the only variant)"
    if _seeds(best["scored"]) < 2:
        return "; too few seeds for a CI"
    has_ci = rest["scored"].map(_seeds) >= 2
    with_ci, one_seed = rest[has_ci], list(rest.loc[~has_ci, "label"])
    if with_ci.empty:
        return "; no other variant has the seeds for a CI"
    clear = with_ci["final_success_iqm_ci_high"] < best["final_success_iqm_ci_low"]
    ties = list(with_ci.loc[~clear, "label"])  # a NaN bound is no clearance
    text = (
        f"; its 95% CI overlaps {', '.join(ties)}'s"
        if ties
        else "; its 95% CI is clear of every other variant's"
    )
    return text + (f" (one seed, no CI: {', '.join(one_seed)})" if one_seed else "")


def _best_line(ds: str, scored: pd.DataFrame, in_ds: pd.DataFrame) -> str:
    """The dataset's headline: the best variant by final test success IQM and its CI, or which
    cells succeed where every IQM is 0."""
    best, rest = scored.iloc[0], scored.iloc[1:]
    if best["final_success_iqm"] == 0:
        some = in_ds[in_ds["final_success"] > 0]
        return (
            f"{ds}: every variant's final test success IQM is 0; cells with some final success: "
            + ", ".join(f"{r['cell']} ({r['final_success']:.2f})" for _, r in some.iterrows())
        )
    tied = list(rest.loc[(rest[LEVEL] == best[LEVEL]).all(axis=1), "label"])
    return (
        f"{ds}: highest final test success (IQM over seeds) is {best['label']} "
        f"at {best['final_success_iqm']:.2f}"
        + (f", tied with {', '.join(tied)}" if tied else "")
        + _ci_clause(best, rest)
    )


def _reached(g: pd.DataFrame) -> str:
    """The variants with a cell that reached 50% test success at some evaluation; '' if none."""
    reached = g[g["env_steps_to_50_median"].notna()]  # a median exists once one cell got there
    if reached.empty:
        return ""
    firsts = ", ".join(
        f"{r['label']} {r['reached_50']} cells ({_when(r['env_steps_to_50_median'])})"
        for _, r in reached.iterrows()
    )
    return f" Reached 50% test success at some evaluation: {firsts}."


def _dataset_lines(ds: str, g: pd.DataFrame, cells: pd.DataFrame, tests: pd.DataFrame):
    """One dataset's lines: its headline (None where no cell succeeds: the caller says so once
    for all such datasets), its rules that hold for some cell and the Fisher pairs at p < 0.05."""
    scored = g[g["final_success_iqm"].notna()].sort_values(LEVEL, ascending=False, kind="stable")
    in_ds = cells[cells["dataset"] == ds]
    if scored.empty:
        head: str | None = f"{ds}: no variant has been evaluated yet."
    elif not (in_ds["final_success"] > 0).any():
        head = None
    else:
        head = _best_line(ds, scored, in_ds) + "." + _reached(g)
    lines = []
    counts = rule_counts(g)
    if counts:
        lines.append(f"{ds}, cells the rules hold for ({RULES_DOC}): {counts}.")
    fisher = fisher_line(tests[tests["dataset"] == ds] if len(tests) else tests)
    if fisher:
        lines.append(f"{ds}, Fisher's exact test on those counts (two-sided): {fisher}.")
    if head is None and lines:  # something stands out: the dataset keeps a headline of its own
        head = f"{ds}: no cell succeeds at its last evaluation.{_reached(g)}"
    return head, lines


def _status_lines(cells: pd.DataFrame) -> list[str]:
    """Divergences, unfinished cells and cells without any evaluation, where there are any."""
    lines = []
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
    return lines


def findings(summary: pd.DataFrame, cells: pd.DataFrame) -> list[str]:
    """Per dataset where some cell succeeds: the best final test success by IQM and whether its
    95% CI stands clear of the others', the variants that reached 50%; then the rules that hold
    for some cell and the Fisher pairs at p < 0.05; the datasets where no cell succeeds in one
    line; then divergences and cells that have not finished."""
    lines: list[str] = []
    silent: list[str] = []  # datasets where no cell succeeds and nothing else stands out
    tests = rule_tests(cells)
    for ds, g in summary.groupby("dataset", sort=False):
        head, rest = _dataset_lines(str(ds), g, cells, tests)
        if head is None:
            if not silent:
                lines.append("")  # the place of the shared line: where its first dataset stood
            silent.append(f"{ds} ({len(g)} variants)")
        else:
            lines += [head, *rest]
    if silent:
        lines[lines.index("")] = (
            f"No cell succeeds at its last evaluation on {', '.join(silent)}: "
            "final test success 0 everywhere."
        )
    return lines + _status_lines(cells) or ["No cells."]
