"""`harness report RUNS/SUITE`: tables, figures, index.html and report.md from the run store.

The same run store gives byte-identical files: CSVs use a fixed float format, figures the
deterministic recipe in reports/figures.py, and nothing reads the clock.
"""

from __future__ import annotations

import base64
import html
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from harness.output_guard import FOLDER, Output, check_output, marked, remove_ours, swap_in
from reports.figures import draw_across_datasets, draw_all
from reports.findings import findings
from reports.runstore import read_suite_run
from reports.tables import (
    across_datasets,
    dataset_cards,
    datasets,
    markdown_table,
    per_cell,
    pretraining,
    rule_tests,
    summary,
)
from reports.variants import value_text

FLOAT = "%.6g"
STATUS_VIEW = [
    "label",
    "dataset",
    "cells",
    "scored",
    "done",
    "diverged",
    "budget_exceeded",
    "failed",
    "in_progress",
]
RESULT_VIEW = [
    "label",
    "dataset",
    "final_success_text",
    "final_success_iqm_ci",
    "final_return_text",
    "best_return_text",
]
SPEED_VIEW = [
    "label",
    "dataset",
    "reached_50",
    "env_steps_to_50_median",
    "reached_80",
    "env_steps_to_80_median",
    "reached_100",
    "env_steps_to_100_median",
]
CRITIC_VIEW = ["label", "dataset", "learned", "not_pretrained", "unstable_online"]
FIRST_VIEW = [
    "label",
    "final_success_iqm_ci",
    "learned",
    "not_pretrained",
    "unstable_online",
    "env_steps_to_50_median",
]
"""The first screen's table, one per dataset: what a variant reached and how its critic held."""
SUMMARY_VIEWS = (RESULT_VIEW, SPEED_VIEW, CRITIC_VIEW, STATUS_VIEW)
HEADERS = {
    "batch_q_min_text": "batch Q min",
    "batch_q_max_text": "batch Q max",
    "batch_q_mean_final_text": "batch Q mean, final",
    "random_q_min_final_text": "random Q min, final",
    "random_q_mean_final_text": "random Q mean, final",
    "random_q_max_final_text": "random Q max, final",
    "final_success_text": "final success (mean ± sd)",
    "final_success_iqm_ci": "final success IQM [95% CI]",
    "final_return_text": "final return (mean ± sd)",
    "best_return_text": "best return (mean ± sd)",
    "not_pretrained": "could not be pretrained",
    "unstable_online": "unstable online",
    "env_steps_to_50_median": "env steps to 50% (median)",
    "env_steps_to_80_median": "env steps to 80% (median)",
    "env_steps_to_100_median": "env steps to 100% (median)",
}
GLOSSARY = {
    "label": (
        "the variant: algorithm, then [the config keys that set it apart from the suite's other "
        "cells of that algorithm and dataset]; seeds are the only thing averaged over"
    ),
    "dataset": (
        "a generated dataset's name, or task:file (with as many folders as tell two files apart)"
    ),
    "cells / scored": (
        "cells of the variant / cells with at least one evaluation (the others have no score and "
        "are left out of every aggregate: see status)"
    ),
    "final success": (
        "fraction of the last evaluation's test episodes that held success for hold_steps steps"
    ),
    "IQM [95% CI]": (
        "interquartile mean over seeds, 95% stratified-bootstrap CI (2000 resamples, seed 0); "
        "n/a with 1 seed"
    ),
    "final / best return": (
        "mean test return at the last / best evaluation (steps with reward 1: at most the hold "
        "plus interrupted holds); a return above 0 where success is 0 counts episodes that "
        "reached success and lost it before holding it for hold_steps (a cube lifted, then "
        "dropped)"
    ),
    "reached_50 / 80 / 100": (
        "cells whose test success reached 50% / 80% / 100% at some evaluation, of all cells"
    ),
    "env steps to 50% / 80% / 100%": (
        "median over the cells that reached it of the first online env step at which they did"
    ),
    "learned": (
        "cells whose mean test success over their last 10 evaluations is >= 0.8, "
        "of the finished cells with an online evaluation (a running cell's is not its result)"
    ),
    "could not be pretrained": (
        "cells whose batch Q (both critics, min/max over every update) left the true interval "
        "widened by half its width ([-0.5, 1.5] on [0, 1]) over the last 10% of pretraining, or "
        "that diverged while pretraining; of the cells the rule reads on once their pretraining "
        "is over (harness/value_range.py)"
    ),
    "unstable online": (
        "cells whose batch Q left the true interval widened by its width ([-1, 2] on [0, 1]) at "
        "some online log interval, or that diverged online"
    ),
    "done / diverged / budget_exceeded / failed / in_progress": (
        "how cells ended (harness/store.py); in_progress = pending, running or interrupted"
    ),
}
PRETRAIN_VIEW = [
    "label",
    "dataset",
    "cells",
    "grad_steps",
    "batch_q_min_text",
    "batch_q_max_text",
    "batch_q_mean_final_text",
    "random_q_min_final_text",
    "random_q_mean_final_text",
    "random_q_max_final_text",
]
PRETRAIN_NOTE = (
    "Batch Q min/max over all pretraining log points (both critics); "
    "final = the last pretraining log point; "
    "random = critic 1 on fresh random pairs from the demonstrations' box (K = 1 for every cell). "
    "Mean ± sd over seeds."
)
DATA_NOTE = (
    "What the cells learnt from (each cell's dataset.json): demos, samples, "
    "the share of demos that succeed, mean demo length, "
    "the content digest (content: our generator's, over every array and attribute; "
    "file: sha256 of the bytes); arrays_digest: sha256 of the arrays the learner read alone, "
    "equal across machines where the data is (blank in stores older than it); "
    "public_* = the public robomimic dataset of that name "
    "(robomimic v0.1 documentation; mg rollouts are 150 steps). "
    "Below, each file's dataset card beside the public file's published figures, as "
    "`harness demos card` prints it; that command also gives the BC success the fidelity suite "
    "measured and an action-replay check (docs/datasets.md)."
)
CELL_VIEW = [
    "cell",
    "label",
    "dataset",
    "seed",
    "status",
    "final_success",
    "best_success",
    "final_return",
    "best_return",
    "env_steps",
    "env_steps_to_100",
]


CELL_COLUMNS = {
    "final_success / best_success / last10_success": (
        "test success at the last evaluation / the best one / the mean over the last 10 "
        "(the 'learned' rule's window)"
    ),
    "env_steps_to_50 / 80 / 100": "the first online env step with test success >= 50/80/100%",
    "env_steps / evaluations": "online env steps run / evaluations logged",
    "train_episodes / train_successes": (
        "online training episodes / those that held success for hold_steps"
    ),
    "learned / not_pretrained / unstable_online": "the rules above, per cell ('' where not read)",
    "pretrain_tail_q_min / max": "batch Q (both critics) over the last 10% of pretraining",
    "online_q_min / max": "batch Q (both critics) over every online update",
    "random_q1_max_pretrain_end / online / last": (
        "critic 1's max Q on random box pairs at the last pretraining log / over the online "
        "logs / at the last log"
    ),
    "bias_first / bias_last": (
        "estimation bias (Q1 - discounted return, mean over test-episode steps) at the first / "
        "last evaluation"
    ),
}
"""The per-cell columns of cells.csv beyond the summary's (the figures a results page quotes)."""


def _code_line(m: dict) -> str:
    """'git C' for a store one commit ran; every commit with the time it took over otherwise
    (the manifest's git_history), so a reader sees which cells may have run which code."""
    history = [h for h in m.get("git_history", []) if isinstance(h, dict) and h.get("commit")]
    if len(history) < 2:
        return f"git {m.get('git_commit') or 'unknown'}"
    runs = [f"{h['commit'][:10]} from {h.get('since') or '?'}" for h in history]
    return "git " + ", then ".join(runs) + " (cells started or resumed after a change ran it)"


# The header's two lines of provenance and method (_describe), folded in index.html.
CODE_LINE, METHOD_LINE = "Code: ", "Aggregates over seeds"


def _describe(run, cells: pd.DataFrame) -> list[str]:
    m = run.manifest
    configs = [c["config"] for c in m.get("cells", {}).values()]
    budgets = _budget_line([c.get("budget", {}) for c in configs])
    versions = ", ".join(f"{k} {v}" for k, v in sorted(m.get("versions", {}).items()))
    statuses = cells["status"].value_counts().sort_index()
    lines = [
        f"Suite **{m.get('suite')}**: {m.get('description') or '(no description)'}",
        f"{len(cells)} {'cell' if len(cells) == 1 else 'cells'} "
        f"({', '.join(f'{n} {s}' for s, n in statuses.items())}); "
        f"variants {', '.join(dict.fromkeys(cells['label']))}; "
        f"datasets {', '.join(dict.fromkeys(cells['dataset']))}; "
        f"seeds {', '.join(str(s) for s in sorted(set(cells['seed'])))}.",
        *(
            [
                "Every cell's learner: "
                + ", ".join(f"{k}={value_text(v)}" for k, v in sorted(run.shared_learner.items()))
                + " (said here once, in no label)."
            ]
            if run.shared_learner
            else []
        ),
        "Budget per cell: " + budgets + ".",
        f"{CODE_LINE}{_code_line(m)}; host {m.get('host')}; versions: {versions}.",
        *_joined_lines(m),
        f"{METHOD_LINE}: mean and sd (ddof 1); "
        "IQM with a 95% stratified-bootstrap CI (2000 resamples, seed 0). "
        "Figures: mean over seeds, only where every seed has reached, "
        "with a ±1 sd band (Q values) or a 95% CI of the mean (test success and return, where "
        "each seed's curve is first the mean of its last 10 evaluations); "
        "the grey band is the [0, 1] range of true Q-values under the sparse reward.",
    ]
    return lines


def _joined_lines(m: dict) -> list[str]:
    """What a published store is (where it came from, what it left out), and each store shown
    beside this one (`--with`)."""
    lines = []
    pub = m.get("published")
    if isinstance(pub, dict):
        left = pub.get("left_out") or {}
        own = len(m.get("cell_order", [])) - sum(j["cells"] for j in m.get("joined", []))
        lines.append(
            f"Published from {pub.get('source')} by {pub.get('by')}: the suite's finished cells, "
            f"{own} of {pub.get('source_cells')}"
            + (f" ({len(left)} unfinished left out)." if left else ".")
        )
    for j in m.get("joined", []):
        lines.append(
            f"Beside them: {j['cells']} cells of suite {j['suite']} from {j['dir']}"
            f"{' (published)' if j['published'] else ''}, git {j.get('git_commit') or 'unknown'}, "
            f"named {j['suite']}:<cell>."
        )
    return lines


def _view(df: pd.DataFrame, columns: list[str]) -> pd.DataFrame:
    return df[columns].rename(columns=HEADERS)


BUDGET_TEXT = {
    "pretrain_steps": "{} pretraining steps",
    "env_steps": "{} online env steps",
    "grad_steps": "{} gradient steps in all",
    "wall_seconds": "wall limit {} s",
    "memory_mb": "memory limit {} MB",
}


def _budget_line(budgets: list[dict]) -> str:
    """'10000 pretraining steps; 20000 online env steps; wall limit 1500 s', 'a or b' where
    cells differ."""
    parts = []
    for key, text in BUDGET_TEXT.items():
        values = sorted({float(b[key]) for b in budgets if b.get(key) is not None})
        if values:
            parts.append(text.format(" or ".join(f"{v:g}" for v in values)))
    return "; ".join(parts) or "none"


def _html_table(df: pd.DataFrame, columns: list[str] | None = None) -> str:
    columns = list(df.columns) if columns is None else columns

    def fmt(v):
        if isinstance(v, (float, np.floating)):
            return "–" if np.isnan(v) else format(float(v), ".3g")
        return html.escape(str(v))

    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = "".join(
        "<tr>" + "".join(f"<td>{fmt(r[c])}</td>" for c in columns) + "</tr>"
        for _, r in df[columns].iterrows()
    )
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _glossary_md(terms: dict[str, str]) -> list[str]:
    return [f"- **{k}**: {v}" for k, v in terms.items()]


def _glossary_html(summary: str, terms: dict[str, str]) -> str:
    items = "".join(f"<dt>{html.escape(k)}</dt><dd>{html.escape(v)}</dd>" for k, v in terms.items())
    return f"<details><summary>{html.escape(summary)}</summary><dl>{items}</dl></details>"


def _tables_md(summ: pd.DataFrame) -> list[str]:
    views = [_view(summ, v) for v in SUMMARY_VIEWS]
    return [markdown_table(v) + "\n" for v in views] + ["Columns:", ""] + _glossary_md(GLOSSARY)


def _tables_html(summ: pd.DataFrame) -> list[str]:
    return [
        *(_html_table(_view(summ, v)) for v in SUMMARY_VIEWS),
        _glossary_html("Columns", GLOSSARY),
    ]


def _first_screen(summ: pd.DataFrame) -> tuple[list[str], list[str]]:
    """Per dataset one compact table of its variants (FIRST_VIEW), markdown and HTML."""
    md: list[str] = []
    parts: list[str] = []
    for ds, g in summ.groupby("dataset", sort=False):
        view = _view(g, FIRST_VIEW)
        md += [f"### {ds}", "", markdown_table(view), ""]
        parts += [f"<div><h3>{html.escape(str(ds))}</h3>{_html_table(view)}</div>"]
    return md, ["<div class='first'>", *parts, "</div>"]  # side by side where the page is wide


def _folded(title: str, parts: list[str]) -> list[str]:
    """A long section below the first screen, folded: its title opens it."""
    if not parts:
        return []
    return [f"<details><summary><b>{html.escape(title)}</b></summary>", *parts, "</details>"]


MARK = ".harness-report"  # in every folder the report writer made: the only folders it replaces


REPORT_OUTPUT = Output(
    "--out", "harness report", marked(MARK), f"a report folder, with {MARK}", FOLDER
)


ACROSS_NOTE = (
    "Each variant over every dataset it ran on (Agarwal et al. 2021): "
    "the IQM of final test success over all its runs, "
    "with a 95% CI from a bootstrap stratified by dataset; "
    "P(X > Y) is the chance that a run of X ends with higher final "
    "test success than a run of Y on the same dataset (ties count half), "
    "averaged over the datasets both ran."
)


RULE_TESTS_NOTE = (
    "Per dataset and rule (docs/protocol.md, Critic rules; 'learned': last 10 evaluations' mean "
    "test success >= 0.8), each pair of variants' finished cells: how many the rule holds for, "
    "Fisher's exact test of the two counts (two-sided) and the smallest p those cell counts "
    "could give at all (with 4 seeds against 4 only a 4/4 against 0/4 split reaches p < 0.05)."
)


def _img(out: Path, png: str, caption: str) -> str:
    data = base64.b64encode((out / "figures" / png).read_bytes()).decode()
    return (
        f"<figure><img src='data:image/png;base64,{data}' alt='{html.escape(caption)}'>"
        f"<figcaption>{html.escape(caption)}</figcaption></figure>"
    )


def _across_sections(
    overall: pd.DataFrame, improvement: pd.DataFrame, figs: list, out: Path
) -> tuple[list[str], list[str]]:
    if overall.empty:
        return [], []
    o = overall[["label", "datasets", "scored", "final_success_iqm_ci"]].rename(
        columns={"final_success_iqm_ci": "final success IQM [95% CI]"}
    )
    md = ["## Across datasets", "", ACROSS_NOTE, "", markdown_table(o), ""]
    parts = ["<h2>Across datasets</h2>", f"<p>{html.escape(ACROSS_NOTE)}</p>", _html_table(o)]
    if not improvement.empty:
        p = improvement[["X", "Y", "P(X > Y) [95% CI]"]]
        md += [markdown_table(p), ""]
        parts.append(_html_table(p))
    for caption, files in figs:
        png = next(f for f in files if f.endswith(".png"))
        md += [f"**{caption}**", "", f"![{caption}](figures/{png})", ""]
        parts.append(_img(out, png, caption))
    return md, parts


def _new_folder(run, out: str | Path | None) -> tuple[Path, Path]:
    """The report's folder, checked (harness/output_guard.py), and the empty `.new` folder beside
    it that the report is built in before it is swapped in."""
    default = out is None
    final = Path(os.path.abspath(run.dir / "report" if out is None else out))
    old = final.with_name(final.name + ".old")
    if not final.exists() and (old / MARK).is_file():
        # killed between the two renames of swap_in: the previous report comes back
        old.rename(final)
    if (
        default
        and final.is_dir()
        and not (final / MARK).exists()
        and {"index.html", "report.md"} <= {p.name for p in final.iterdir()}
    ):
        # the default report folder is ours
        (final / MARK).write_text("made by an earlier harness version\n")
    check_output(final, REPORT_OUTPUT, store_dir=run.dir)
    new = final.with_name(final.name + ".new")
    remove_ours(new, MARK, "harness report")  # a half-made report of a killed run
    new.mkdir(parents=True)
    (new / MARK).write_text(
        f"report of suite {run.manifest.get('suite')} at {run.dir}; "
        "`harness report` replaces this folder\n"
    )
    (new / "figures").mkdir()
    return final, new


@dataclass(frozen=True)
class Tables:
    """What the report's sections read, each also written as a CSV (or Parquet) file."""

    cells: pd.DataFrame
    summary: pd.DataFrame
    pretraining: pd.DataFrame
    datasets: pd.DataFrame
    cards: list
    overall: pd.DataFrame
    improvement: pd.DataFrame
    tests: pd.DataFrame


def _write_tables(run, out: Path) -> Tables:
    """Every table of the report, each to its file in `out`."""
    tidy = run.metrics.sort_values(
        ["cell", "phase", "grad_step", "env_step", "metric"], kind="stable"
    ).reset_index(drop=True)
    tidy.to_csv(out / "metrics.csv", index=False, float_format=FLOAT)
    tidy.to_parquet(out / "metrics.parquet", index=False)
    cells = per_cell(run)
    overall, improvement = across_datasets(cells)
    t = Tables(
        cells,
        summary(cells),
        pretraining(run),
        datasets(run),
        dataset_cards(run),
        overall,
        improvement,
        rule_tests(cells),
    )
    files = {
        "cells.csv": t.cells,
        "summary.csv": t.summary,
        "pretrain.csv": t.pretraining,
        "datasets.csv": t.datasets,
        "across_datasets.csv": t.overall,
        "probability_of_improvement.csv": t.improvement,
        "rule_tests.csv": t.tests,
    }
    kept_when_empty = {"cells.csv", "summary.csv", "across_datasets.csv"}
    kept_when_empty |= {"probability_of_improvement.csv", "rule_tests.csv"}
    for name, df in files.items():
        if not df.empty or name in kept_when_empty:
            df.to_csv(out / name, index=False, float_format=FLOAT)
    return t


def _shared(run, section: str, key: str):
    """A config setting every cell of the suite shares, or None where they differ."""
    values = {c["config"].get(section, {}).get(key) for c in run.manifest.get("cells", {}).values()}
    return values.pop() if len(values) == 1 else None


def _section(title: str, note: str, table: pd.DataFrame) -> tuple[list[str], list[str]]:
    """A titled section of a note and one table, markdown and HTML."""
    md = [f"## {title}", "", note, "", markdown_table(table), ""]
    return md, [f"<h2>{html.escape(title)}</h2>", f"<p>{html.escape(note)}</p>", _html_table(table)]


def _figure_sections(figures: list, out: Path) -> tuple[list[str], list[str]]:
    """The thesis-style figures, then the per-seed appendix, with their captions."""
    md, parts = ["## Figures", ""], ["<h2>Figures</h2>"]
    for label, spec, files in figures:
        png = next(f for f in files if f.endswith(".png"))
        caption = (
            spec.title if label == "main" else f"Appendix {label}: {spec.title}, one line per seed"
        )
        md += [f"**{caption}**", "", f"![{caption}](figures/{png})", ""]
        parts.append(_img(out, png, caption))
    return md, parts


@dataclass(frozen=True)
class Sections:
    """The report's sections, each as markdown lines and HTML parts."""

    first: tuple[list[str], list[str]]
    figures: tuple[list[str], list[str]]
    pretraining: tuple[list[str], list[str]]
    across: tuple[list[str], list[str]]
    tests: tuple[list[str], list[str]]
    online: bool  # False: a suite of pretraining only, whose result is its pretraining section


def _sections(run, t: Tables, out: Path) -> Sections:
    """Draw the figures and lay out every section but the header and findings."""
    figures = draw_all(
        run.metrics,
        out / "figures",
        _shared(run, "task", "hold_steps"),
        _shared(run, "budget", "pretrain_steps"),
    )
    # a suite of pretraining only: its result is the pretraining section, shown first, and
    # curves over online env steps would be empty axes
    online = bool((run.metrics.get("phase", pd.Series(dtype=str)) == "online").any())
    overall_figs = (
        draw_across_datasets(t.cells, run.metrics, out / "figures")
        if online and t.cells["final_success"].notna().any()
        else []
    )
    tested = t.tests.rename(columns={"fisher_p": "Fisher p", "smallest_p": "smallest p possible"})
    none: tuple[list[str], list[str]] = ([], [])
    return Sections(
        first=_first_screen(t.summary),
        figures=_figure_sections(figures, out),
        pretraining=(
            none
            if t.pretraining.empty
            else _section(
                "Pretraining (demonstrations only)",
                PRETRAIN_NOTE,
                _view(t.pretraining, PRETRAIN_VIEW),
            )
        ),
        across=_across_sections(t.overall, t.improvement, overall_figs, out),
        tests=none if t.tests.empty else _section("Rule counts, tested", RULE_TESTS_NOTE, tested),
        online=online,
    )


def _markdown(run, t: Tables, s: Sections, desc: list[str], found: list[str]) -> str:
    """report.md: header, first screen, findings, figures, then the long tables in full."""
    md = [
        "# Report: " + str(run.manifest.get("suite")),
        "",
        *[f"{d}  " for d in desc],
        "",
        "## Per dataset",
        "",
        *s.first[0],
        "## Findings",
        "",
        *[f"- {f}" for f in found],
        "",
        *([] if s.online else s.pretraining[0]),
        *s.figures[0],
        "## Summary per variant x dataset",
        "",
        *_tables_md(t.summary),
        "",
        *s.across[0],
        *s.tests[0],
        "## Cells",
        "",
        markdown_table(t.cells, CELL_VIEW),
        "",
        "cells.csv has every cell's figures; beyond the columns above:",
        "",
        *_glossary_md(CELL_COLUMNS),
        "",
        *(s.pretraining[0] if s.online else []),
    ]
    if not t.datasets.empty:
        md += ["## Datasets", "", DATA_NOTE, "", markdown_table(t.datasets), ""]
        for title, card in t.cards:
            md += [f"**{title}**", "", markdown_table(card), ""]
    md += [
        "## Files",
        "",
        "metrics.csv / metrics.parquet (tidy, every logged value), cells.csv, summary.csv, "
        "across_datasets.csv, probability_of_improvement.csv, rule_tests.csv, figures/*.png|svg",
        "",
    ]
    return "\n".join(md)


def _html_parts(run, t: Tables, s: Sections, desc: list[str], found: list[str]) -> list[str]:
    """index.html's body: the same order as report.md, the long tables folded."""
    parts = [
        f"<h1>Report: {html.escape(str(run.manifest.get('suite')))}</h1>",
        *[f"<p>{html.escape(d).replace('**', '')}</p>" for d in desc if not _method_line(d)],
        *_folded(
            "Code, versions and method",
            [f"<p>{html.escape(d).replace('**', '')}</p>" for d in desc if _method_line(d)],
        ),
        "<h2>Per dataset</h2>",
        *s.first[1],
        "<h2>Findings</h2>",
        "<ul>" + "".join(f"<li>{html.escape(f)}</li>" for f in found) + "</ul>",
        *([] if s.online else s.pretraining[1]),
        *s.figures[1],
        *_folded("Summary per variant x dataset", _tables_html(t.summary)),
        *_folded("Across datasets", s.across[1][1:]),
        *_folded("Rule counts, tested", s.tests[1][1:]),
        *_folded(
            "Cells",
            [
                _html_table(t.cells, CELL_VIEW),
                _glossary_html("cells.csv's other columns", CELL_COLUMNS),
            ],
        ),
        *(_folded("Pretraining (demonstrations only)", s.pretraining[1][1:]) if s.online else []),
    ]
    if not t.datasets.empty:
        card_html = [
            html_part
            for title, card in t.cards
            for html_part in (f"<h3>{html.escape(title)}</h3>", _html_table(card))
        ]
        parts += _folded(
            "Datasets", [f"<p>{html.escape(DATA_NOTE)}</p>", _html_table(t.datasets), *card_html]
        )
    return parts


def _method_line(line: str) -> bool:
    """A header line a reader looks up rather than reads first (folded in index.html)."""
    return line.startswith((CODE_LINE, METHOD_LINE))


STYLE = (
    "body{font-family:sans-serif;max-width:1400px;margin:2em auto;padding:0 1em}"
    ".first{display:flex;flex-wrap:wrap;column-gap:2em}.first h3{margin:0.5em 0 0}"
    ".first th{max-width:7em;font-weight:normal}.first td,.first th{padding:2px 5px}"
    "table{border-collapse:collapse;font-size:12px;margin:1em 0}"
    "td,th{border:1px solid #ccc;padding:3px 6px;text-align:right}th{background:#f3f3f3}"
    "img{max-width:100%}figure{margin:2em 0}"
)


def _page(suite: str, parts: list[str]) -> str:
    title = html.escape(suite)
    return (
        "<!doctype html><html><head><meta charset='utf-8'>"
        f"<title>Report: {title}</title><style>{STYLE}</style></head>"
        f"<body>{''.join(parts)}</body></html>"
    )


def write_report(
    suite_dir: str | Path, out: str | Path | None = None, joined: tuple[str | Path, ...] = ()
) -> Path:
    """Build the report of one run store (and any published beside it) beside its folder, then
    swap it in whole."""
    run = read_suite_run(suite_dir, joined)
    final, new = _new_folder(run, out)
    tables = _write_tables(run, new)
    sections = _sections(run, tables, new)
    desc = _describe(run, run.cells)
    found = findings(tables.summary, tables.cells)
    (new / "report.md").write_text(_markdown(run, tables, sections, desc, found))
    page = _page(str(run.manifest.get("suite")), _html_parts(run, tables, sections, desc, found))
    (new / "index.html").write_text(page)
    swap_in(new, final, MARK, "harness report")
    return final


def report_cli(args) -> int:
    out = write_report(args.suite_dir, args.out, tuple(getattr(args, "joined", ())))
    print(f"report: {out / 'index.html'}")
    print(f"        {out / 'report.md'}")
    return 0
