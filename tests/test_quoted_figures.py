"""The figures the docs quote equal what the reports compute from the published stores in
results/ (`harness publish`): a quote is a row of QUOTES, a template filled from a source read
from results/<suite>, and the filled text must stand in the doc as it is. A suite joins when it
is published: its rows go here (C4's as its cells on calibrated data are, C5's likewise)."""

from dataclasses import dataclass
from functools import cache
from pathlib import Path

import pandas as pd
import pytest

from reports.fidelity import fidelity_table, write_evidence
from reports.runstore import read_suite_run
from reports.tables import per_cell
from reports.tables import pretraining as pretraining_table

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "results"


@cache
def _fidelity(suite: str = "dataset-fidelity") -> pd.DataFrame:
    return fidelity_table(RESULTS / suite)


def fidelity(dataset: str, protocol: str, suite: str = "dataset-fidelity") -> dict:
    """`harness demos fidelity results/<suite>`'s row, as docs/datasets.md quotes it:
    each of the 3 seeds' best success ('–' for one not finished), mean, Table 1, gap."""
    table = _fidelity(suite)
    row = table[(table["dataset"] == dataset) & (table["protocol"] == protocol)].iloc[0]
    seeds = row["best_success_per_seed"].split(" / ")
    return {
        "per_seed": " / ".join(seeds + ["–"] * (3 - len(seeds))),
        "mean": row["mean"],
        "public": 100 * row["public_bc"],
        "gap": row["gap_points"],
    }


@cache
def _suite(suite: str):
    """The published store, read once for every quote that reads it."""
    return read_suite_run(RESULTS / suite)


def pretraining(suite: str, algorithm: str) -> dict:
    """`harness report results/<suite>`'s pretrain.csv row of one algorithm."""
    table = pretraining_table(_suite(suite))
    return table[table["label"] == algorithm].iloc[0].to_dict()


def cell(suite: str, cell_id: str) -> dict:
    """`harness report results/<suite>`'s cells.csv row of one cell (reports/tables.py per_cell),
    its Q figures to 2 decimals as the docs quote them."""
    table = per_cell(_suite(suite))
    row = table[table["cell"] == cell_id].iloc[0].to_dict()
    rounded = ("online_q", "random_q", "pretrain_tail_q")
    return row | {k: round(v, 2) for k, v in row.items() if k.startswith(rounded)}


def _listed(parts: list[str]) -> str:
    return ", ".join(parts[:-1]) + " and " + parts[-1]


def per_100k(suite: str, cell_id: str) -> dict:
    """A cell's figures per 100k env steps, (k·100k, (k+1)·100k], as docs/results.md's bullets
    quote them: mean test success, successful training episodes and their share."""
    m = _suite(suite).metrics
    m = m[m["cell"] == cell_id]
    part = (m["env_step"] - 1).clip(lower=0) // 100_000
    test = m[m["metric"] == "eval_success"].groupby(part)["value"].mean()
    online = m[(m["metric"] == "train_success") & (m["phase"] == "online")]
    train = online.groupby(part)["value"]
    return {
        "test": _listed([f"{v:.2f}" for v in test]),
        "train_n": _listed([f"{v:.0f}" for v in train.sum()]),
        "train_pct": _listed([f"{100 * v:.0f}%" for v in train.mean()]),
    }


def _steps(v: float) -> str:
    return "–" if v != v else f"{v / 1000:.1f}k"  # NaN: never reached


def cell_row(suite: str, cell_id: str) -> dict:
    """`cell`, with the text docs/results.md's per-cell tables of the thesis-scale suites
    derive from it: env steps to 50 / 80 / 100% test success and the critic rules' notes."""
    row = cell(suite, cell_id)
    to = " / ".join(_steps(row[f"env_steps_to_{p}"]) for p in (50, 80, 100))
    lo, hi = row["pretrain_tail_q_min"], row["pretrain_tail_q_max"]
    note = ": could not be pretrained" if row["not_pretrained"] == "yes" else ""
    rand = row["random_q1_max_pretrain_end"]
    return row | {
        "env_k": _steps(row["env_steps"]),
        "first_at": to,
        "first_at_50": _steps(row["env_steps_to_50"]),
        "pre_q": "– (no pretraining)" if lo != lo else f"{lo:.2f} to {hi:.2f}{note}",
        "rand_pre": "–" if rand != rand else f"{rand:.2f}",
        "online_note": ": unstable" if row["unstable_online"] == "yes" else "",
    }


# docs/results.md's table of a thesis-scale suite: one row per published cell
CELL_ROW = (
    "| {label} | {status} | {env_k} | {evaluations}: {final_success:.1f} / {last10_success:.2f} / "
    "{best_success:.1f} | {first_at} | {train_successes:,} of {train_episodes:,} | {learned} | "
    "{pre_q} | {online_q_min:.2f} to {online_q_max:.2f}{online_note} | {rand_pre} / "
    "{random_q1_max_online:.2f} / {random_q1_max_last:.2f} | {bias_first:.2f} / {bias_last:.2f} |"
)


@dataclass(frozen=True)
class Quote:
    doc: str  # the file, from the repository's root
    text: str  # as it stands in the doc, {fields} filled from the source
    source: str  # the function that reads results/: fidelity(...)
    args: tuple


HELD1, MH = "horizon 400, success held 1", "horizon 500, success held 1"
THESIS = "horizon 200, success held 20"


def fidelity_row(dataset: str, protocol: str, doc_protocol: str, mean: str) -> Quote:
    """docs/datasets.md's status table: one row of `harness demos fidelity`'s table."""
    text = f"| {dataset} | {doc_protocol} | {{per_seed}} | {{mean:{mean}}}"
    text += " | {public:.1f} | {gap:+.1f} points"
    return Quote("docs/datasets.md", text, "fidelity", (dataset, protocol))


FIRST = "horizon 400, first success"
QUOTES = [
    fidelity_row("lift-ph", HELD1, FIRST, ".3f"),
    fidelity_row("lift-mh", MH, "horizon 500, first success", ".3f"),
    fidelity_row("lift-mg", HELD1, FIRST, ".3f"),
    fidelity_row("can-ph", HELD1, FIRST, ".3f"),
    fidelity_row("can-mg", HELD1, FIRST, ".3f"),
    fidelity_row("can-mh", MH, "horizon 500, first success", ".3f"),
    *(
        Quote(
            "docs/datasets.md",
            f"| {name} | the thesis': horizon 200, success held 20 | {{per_seed}} | {{mean:.2f}} |",
            "fidelity",
            (name, THESIS),
        )
        for name in ("lift-mh", "can-mg")
    ),
    *(  # the best of 20 evaluations over 30k updates
        Quote(
            "docs/datasets.md",
            f"| {name} | {{per_seed}} | {{mean:.3f}} | {{public:.1f}} | {{gap:+.1f}} points |",
            "fidelity",
            (name, protocol, "dataset-fidelity-evals"),
        )
        for name, protocol in (("lift-mh", MH), ("can-mh", MH), ("can-ph", HELD1))
    ),
    Quote(
        "docs/results.md",
        "BC under robomimic's protocol {mean:.2f} on version-4 lift-mh",
        "fidelity",
        ("lift-mh", MH),
    ),
    Quote(
        "docs/results.md", "{mean:.2f} under the thesis' protocol", "fidelity", ("lift-mh", THESIS)
    ),
]
QUOTES += [
    Quote(
        "docs/results.md",
        "its batch Q mean ends at {batch_q_mean_final_text} (every demo pair valued near the "
        "bound)",
        "pretraining",
        ("probe-pretrain-length-lift-mh", "btd3"),
    ),
    Quote(
        "docs/results.md",
        "UBTD3's random-pair Q stays at 0 (max {random_q_max_final_text} at 100k)",
        "pretraining",
        ("probe-pretrain-length-lift-mh", "ubtd3"),
    ),
]
BOX, ARM = ("probe-box-replay-lift-mh", "seed0"), ("probe-baseline-lift-mh", "ubtd3")
QUOTES += [  # docs/results.md's Probes table, the box row: the probe's cell beside the arm's
    Quote(
        "docs/results.md",
        "UBTD3: {train_successes} of {train_episodes} training episodes successful and no test "
        "success in {evaluations} evaluations in 100k env steps, as with the demonstrations' box; "
        "batch Q online (both critics) {online_q_min:.2f} to {online_q_max:.2f} (the arm:",
        "cell",
        BOX,
    ),
    Quote(
        "docs/results.md",
        "(the arm: {online_q_min:.2f} to {online_q_max:.2f}), random-pair Q max online",
        "cell",
        ARM,
    ),
    Quote(
        "docs/results.md",
        "random-pair Q max online {random_q1_max_online:.2f} (the arm:",
        "cell",
        BOX,
    ),
    Quote(
        "docs/results.md",
        "(the arm: {random_q1_max_online:.2f}). Its pretraining is the arm's",
        "cell",
        ARM,
    ),
]
PH = "probe-lift-ph"
QUOTES += [  # the lift-ph row
    Quote(
        "docs/results.md",
        "UBTD3: {train_successes} of {train_episodes} training episodes on each seed and no test "
        "success in {evaluations} evaluations",
        "cell",
        (PH, "ubtd3__seed0"),
    ),
    Quote("docs/results.md", "(batch Q online {online_q_min:.2f} to", "cell", (PH, "ubtd3__seed0")),
    Quote(
        "docs/results.md",
        "and {online_q_min:.2f} to {online_q_max:.2f})",
        "cell",
        (PH, "ubtd3__seed15"),
    ),
    Quote("docs/results.md", "(batch Q max {online_q_max:.2f} and", "cell", (PH, "btd3__seed0")),
    Quote("docs/results.md", "and {online_q_max:.2f}). TD3 diverged", "cell", (PH, "btd3__seed15")),
    Quote(
        "docs/results.md",
        "TD3 diverged on both seeds (at {env_steps:,} and",
        "cell",
        (PH, "td3__seed0"),
    ),
    Quote(
        "docs/results.md", "and {env_steps:,} env steps) and could not", "cell", (PH, "td3__seed15")
    ),
    Quote(
        "docs/results.md",
        "pretraining's last 10% {pretrain_tail_q_max:.2f} and",
        "cell",
        (PH, "td3__seed0"),
    ),
    Quote("docs/results.md", "and {pretrain_tail_q_max:.2f}) |", "cell", (PH, "td3__seed15")),
]
TD3 = "probe-td3-unpretrained-lift-mh"
QUOTES += [  # the TD3-not-pretrained row
    Quote(
        "docs/results.md",
        "TD3 not pretrained: {train_successes} of {train_episodes} training episodes successful",
        "cell",
        (TD3, "seed0"),
    ),
    Quote("docs/results.md", "of {evaluations} evaluations (best 0.2", "cell", (TD3, "seed15")),
    Quote(
        "docs/results.md",
        "(batch Q online {online_q_min:.2f} to {online_q_max:.2f} and",
        "cell",
        (TD3, "seed0"),
    ),
    Quote(
        "docs/results.md",
        "and {online_q_min:.2f} to {online_q_max:.2f}: unstable online by the rule)",
        "cell",
        (TD3, "seed15"),
    ),
]
K15, K2, K3 = (("probe-k-lift-mh", f"k_state={k}__k_action={k}") for k in ("1.5", "2.0", "3.0"))
QUOTES += [  # the K row
    Quote(
        "docs/results.md",
        "K = 3: {train_successes} of {train_episodes} training episodes successful, test success "
        "in 6 of {evaluations} evaluations (best {best_success:.1f}, first at 65.0k), final "
        "{final_success:.1f}, last 10 {last10_success:.2f}; not learned; unstable online by the "
        "rule (batch Q max {online_q_max:.2f})",
        "cell",
        K3,
    ),
    Quote(
        "docs/results.md",
        "K = 1.5: {train_successes} of {train_episodes} training episodes successful (K = 1: 0 of "
        "500), test success in 27 of {evaluations} evaluations",
        "cell",
        K15,
    ),
    Quote("docs/results.md", "last 10 evaluations {last10_success:.2f};", "cell", K15),
    Quote("docs/results.md", "(batch Q max {online_q_max:.2f}, bound 2)", "cell", K15),
    Quote("docs/results.md", "and K = 1.5 could ({pretrain_tail_q_max:.2f})", "cell", K15),
    Quote(
        "docs/results.md",
        "K = 2: {train_successes} of {train_episodes} training episodes successful, test success "
        "in 5 of {evaluations} evaluations",
        "cell",
        K2,
    ),
    Quote(
        "docs/results.md",
        "final {final_success:.1f}, last 10 {last10_success:.2f}; not learned; within both rules "
        "(pretraining's last 10% up to {pretrain_tail_q_max:.2f}, online {online_q_min:.2f} to "
        "{online_q_max:.2f})",
        "cell",
        K2,
    ),
]
SCHEDULE = "probe-schedule-lift-mh"
QUOTES += [  # the schedule row
    Quote(
        "docs/results.md",
        "UBTD3: {train_successes} of {train_episodes} training episodes successful and no test "
        "success in {evaluations} evaluations, as on Algorithm 3's schedule",
        "cell",
        (SCHEDULE, "ubtd3"),
    ),
    Quote(
        "docs/results.md",
        "BTD3: {train_successes} of {train_episodes} training episodes successful (the arm: 0 of "
        "500), test success in 4 of {evaluations} evaluations",
        "cell",
        (SCHEDULE, "btd3"),
    ),
    Quote(
        "docs/results.md",
        "last 10 {last10_success:.2f}; not learned; unstable online by the rule (batch Q max "
        "{online_q_max:.2f}; the arm:",
        "cell",
        (SCHEDULE, "btd3"),
    ),
    Quote("docs/results.md", "the arm: {online_q_max:.2f}) |", "cell", (ARM[0], "btd3")),
]
QUOTES += [  # C4 and C5 on version-4 data (issue 48): each finished cell's row, as published
    Quote("docs/results.md", CELL_ROW.replace("{label}", label), "cell_row", (suite, cell_id))
    for suite, label, cell_id in (
        ("thesis-lift-mh", "ubtd3 s0", "ubtd3__pretrain_steps=20000__seed0"),
        ("thesis-lift-mh", "btd3 s0", "btd3__pretrain_steps=20000__seed0"),
        ("thesis-lift-mh", "td3 s0", "td3__pretrain_steps=20000__seed0"),
        ("thesis-lift-mh", "td3 unpretrained s0", "td3__pretrain_steps=0__seed0"),
        ("thesis-lift-mh", "ubtd3 K = 1.5 s0", "ubtd3__k_state=1.5__k_action=1.5__seed0"),
        ("thesis-lift-mh", "ubtd3 s15", "ubtd3__pretrain_steps=20000__seed15"),
        ("thesis-lift-mh", "btd3 s15", "btd3__pretrain_steps=20000__seed15"),
        ("thesis-lift-mh", "td3 s15", "td3__pretrain_steps=20000__seed15"),
        ("thesis-lift-mh", "td3 unpretrained s15", "td3__pretrain_steps=0__seed15"),
        ("thesis-can-mg", "ubtd3 s0", "ubtd3__pretrain_steps=20000__seed0"),
        ("thesis-can-mg", "btd3 s0", "btd3__pretrain_steps=20000__seed0"),
        ("thesis-can-mg", "td3 s0", "td3__pretrain_steps=20000__seed0"),
        ("thesis-can-mg", "td3 unpretrained s0", "td3__pretrain_steps=0__seed0"),
        ("thesis-can-mg", "ubtd3 s15", "ubtd3__pretrain_steps=20000__seed15"),
    )
]
QUOTES += [
    Quote(
        "docs/results.md",
        "UBTD3 seed 0 learns, not to the rule's 0.8 (last 10 {last10_success:.2f}, final "
        "{final_success:.1f}, best {best_success:.1f}; 50% first at {first_at_50} env steps; "
        "{train_successes:,} of {train_episodes:,} training episodes successful)",
        "cell_row",
        ("thesis-can-mg", "ubtd3__pretrain_steps=20000__seed0"),
    ),
    Quote(
        "docs/results.md",
        "BTD3 seed 0 learns later to the same level (last 10 {last10_success:.2f}, final "
        "{final_success:.1f}; 50% first at {first_at_50}; {train_successes:,} of "
        "{train_episodes:,})",
        "cell_row",
        ("thesis-can-mg", "btd3__pretrain_steps=20000__seed0"),
    ),
    Quote(
        "docs/results.md",
        "TD3 (pretrained) seed 0 fails ({train_successes:,} of {train_episodes:,} training "
        "episodes successful, {best_success:.1f} at best; its critic {online_q_min:.2f} to "
        "{online_q_max:.2f} online, not diverged)",
        "cell_row",
        ("thesis-can-mg", "td3__pretrain_steps=20000__seed0"),
    ),
]
QUOTES += [
    Quote(
        "docs/results.md",
        "UBTD3 seed 15 starts late and does not learn: {train_successes} of {train_episodes:,} "
        "training episodes successful, the first at 85.5k env steps, {best_success:.1f} at best, "
        "final {final_success:.0f}",
        "cell_row",
        ("thesis-lift-mh", "ubtd3__pretrain_steps=20000__seed15"),
    ),
    Quote(
        "docs/results.md",
        "{train_successes} of its {train_episodes:,} training episodes are successful, the first "
        "at 85.5k env steps and the last at 477.3k",
        "cell_row",
        ("thesis-lift-mh", "ubtd3__pretrain_steps=20000__seed15"),
    ),
    Quote(
        "docs/results.md",
        "Test success is above 0 in 50 of its {evaluations} evaluations (first at 100.9k, last "
        "at 464.9k), {best_success:.1f} at best",
        "cell_row",
        ("thesis-lift-mh", "ubtd3__pretrain_steps=20000__seed15"),
    ),
]
QUOTES += [
    Quote(
        "docs/results.md",
        "TD3 unpretrained seed 0 does not learn either, but starts at the end ({train_successes} "
        "of {train_episodes:,} training episodes successful, 40 of them after 450k env steps; "
        "last 10 {last10_success:.2f}, {best_success:.1f} at best)",
        "cell_row",
        ("thesis-can-mg", "td3__pretrain_steps=0__seed0"),
    ),
    Quote(
        "docs/results.md",
        "{train_successes} of its {train_episodes:,} training episodes are successful",
        "cell_row",
        ("thesis-can-mg", "td3__pretrain_steps=0__seed0"),
    ),
    Quote(
        "docs/results.md",
        "Test success is above 0 in 29 of its {evaluations} evaluations, 19 of them after 450k; "
        '{best_success:.1f} at best, once at {first_at_50} (its "50% first at"), last 10 '
        "{last10_success:.2f}, final {final_success:.0f}",
        "cell_row",
        ("thesis-can-mg", "td3__pretrain_steps=0__seed0"),
    ),
]
QUOTES += [  # the cells of 2026-12-25's afternoon: the claim rows' figures
    Quote(
        "docs/results.md",
        "BTD3 seed 15 does not start: {train_successes} of {train_episodes:,} training episodes "
        "successful, no test success in {evaluations} evaluations",
        "cell_row",
        ("thesis-lift-mh", "btd3__pretrain_steps=20000__seed15"),
    ),
    Quote(
        "docs/results.md",
        "TD3 seed 15 (pretrained) diverged at {env_k} env steps",
        "cell_row",
        ("thesis-lift-mh", "td3__pretrain_steps=20000__seed15"),
    ),
    Quote(
        "docs/results.md",
        "TD3 unpretrained seed 15 in {train_successes} of {train_episodes:,}, "
        "{best_success:.1f} at best",
        "cell_row",
        ("thesis-lift-mh", "td3__pretrain_steps=0__seed15"),
    ),
    Quote(
        "docs/results.md",
        "UBTD3 seed 15 starts early and stalls (50% first at {first_at_50} env steps, best "
        "{best_success:.1f}, then ~0.45: last 10 {last10_success:.2f}, final "
        "{final_success:.1f}; {train_successes:,} of {train_episodes:,} training episodes "
        "successful)",
        "cell_row",
        ("thesis-can-mg", "ubtd3__pretrain_steps=20000__seed15"),
    ),
    Quote(
        "docs/results.md",
        "successful ({train_successes:,} of all {train_episodes:,})",
        "cell_row",
        ("thesis-can-mg", "ubtd3__pretrain_steps=20000__seed15"),
    ),
]
QUOTES += [  # the per-100k figures of the bullets, derived rather than typed
    Quote("docs/results.md", text, "per_100k", (suite, cell_id))
    for suite, cell_id, text in (
        (
            "thesis-lift-mh",
            "ubtd3__k_state=1.5__k_action=1.5__seed0",
            "at 312.8k; per 100k env steps {train_n}.",
        ),
        (
            "thesis-lift-mh",
            "ubtd3__pretrain_steps=20000__seed15",
            "at 477.3k; per 100k env steps {train_n}:",
        ),
        (
            "thesis-can-mg",
            "ubtd3__pretrain_steps=20000__seed0",
            "per 100k env steps, its test success averages {test}, and its training episodes "
            "{train_pct} successful",
        ),
        (
            "thesis-can-mg",
            "btd3__pretrain_steps=20000__seed0",
            "Per 100k env steps its test success averages {test} (UBTD3:",
        ),
        (
            "thesis-can-mg",
            "td3__pretrain_steps=0__seed0",
            "training episodes are successful; per 100k env steps {train_n}.",
        ),
        (
            "thesis-can-mg",
            "ubtd3__pretrain_steps=20000__seed15",
            "Per 100k env steps its test success averages {test}, and its training episodes are "
            "{train_pct} successful",
        ),
    )
]
SOURCES = {
    "fidelity": fidelity,
    "pretraining": pretraining,
    "cell": cell,
    "cell_row": cell_row,
    "per_100k": per_100k,
}


@pytest.mark.parametrize("quote", QUOTES, ids=lambda q: f"{q.doc}:{q.args}")
def test_a_quoted_figure_is_what_the_published_store_gives(quote):
    expected = quote.text.format(**SOURCES[quote.source](*quote.args))
    doc = (ROOT / quote.doc).read_text()
    assert expected in " ".join(doc.split()), f"{quote.doc} should quote: {expected}"


def test_every_published_suite_reads_and_its_evidence_is_its_own(tmp_path):
    """Each results/<suite>/ reads as a store; the fidelity evidence beside it (bc.json,
    fidelity.csv, which `harness demos card` quotes) is what its cells give."""
    suites = [d for d in RESULTS.iterdir() if (d / "manifest.json").is_file()]
    assert suites, "no published suite in results/"
    for suite in suites:
        run = read_suite_run(suite)
        assert run.manifest.get("published") and len(run.cells) > 0
    evidence = RESULTS / "dataset-fidelity"
    write_evidence(_fidelity(), tmp_path, "suites/dataset-fidelity.yaml")
    for name in ("bc.json", "fidelity.csv"):
        assert (tmp_path / name).read_bytes() == (evidence / name).read_bytes(), name
