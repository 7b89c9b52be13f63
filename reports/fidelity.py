"""The fidelity table: behaviour cloning's success on each generated dataset (the suite
`suites/dataset-fidelity.yaml`) beside the figure robomimic published for the public file it
stands for (Table 1, low-dim BC). `harness demos fidelity RUNS/dataset-fidelity` prints it and,
with `--write DIR`, writes it where `harness demos card` reads the measured figure from
(results/dataset-fidelity/bc.json). Reads only the run store, or the published one
(`harness publish`: its unfinished cells, left out, count as not finished)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from harness.dataset_card import PUBLIC
from harness.errors import HarnessError
from harness.output_guard import Output, check_output
from harness.store import FINISHED, read_manifest
from reports.runstore import published, read_suite_run
from reports.tables import markdown_table, per_cell
from reports.variants import dataset_labels

TARGET_POINTS = 10.0  # the calibration's target: within 10 points of Table 1's BC figure


def fidelity_table(suite_dir: str | Path) -> pd.DataFrame:
    """One row per dataset and evaluation protocol (horizon, success held for): each finished
    seed's best evaluation (robomimic reports the best checkpoint), their mean, Table 1's BC
    figure and the gap in points."""
    run = read_suite_run(suite_dir)
    cells = per_cell(run)
    rows = []
    facts = dict(zip(run.cells["cell"], run.cells.get("data_card", [None] * len(run.cells))))
    for cell in cells.itertuples():
        task = run.configs[cell.cell].get("task", {})
        found = facts.get(cell.cell)
        card = found if isinstance(found, dict) else {}
        rows.append(
            {
                "cell": cell.cell,
                "dataset": cell.dataset,
                "horizon": int(task.get("horizon", 0)),
                "hold_steps": int(task.get("hold_steps", 0)),
                "seed": int(cell.seed),
                "status": cell.status,
                "best_success": cell.best_success,
                "generator_version": card.get("generator_version"),
                "samples": card.get("samples"),
            }
        )
    pub = published(run.manifest)
    if pub:  # a published store: its unfinished cells, left out, count as not finished here too
        for cell, status in (pub.get("left_out") or {}).items():
            config = run.manifest["cells"][cell]["config"]
            task = config.get("task", {})
            rows.append(
                {
                    "cell": cell,
                    "dataset": dataset_labels({cell: config})[cell],
                    "horizon": int(task.get("horizon", 0)),
                    "hold_steps": int(task.get("hold_steps", 0)),
                    "seed": int(config["seed"]),
                    "status": status,
                    "best_success": np.nan,
                    "generator_version": None,
                    "samples": None,
                }
            )
        where = {c: i for i, c in enumerate(pub.get("source_cell_order") or [])}
        rows.sort(key=lambda r: where.get(r["cell"], 0))
    per_seed = pd.DataFrame(rows)
    if per_seed.empty:
        raise HarnessError(f"{suite_dir}: no cells to tabulate")
    out = []
    for (ds, horizon, hold), g in per_seed.groupby(
        ["dataset", "horizon", "hold_steps"], sort=False
    ):
        done = g[g["status"].isin(FINISHED) & g["best_success"].notna()]
        public = PUBLIC.get(str(ds))
        mean = float(done["best_success"].mean()) if len(done) else np.nan
        # Table 1's figure is robomimic's protocol (success at its first step); the thesis'
        # (held 20 steps) sits beside it without a gap
        gap = np.nan
        if public is not None and len(done) and hold == 1:
            gap = 100 * mean - public.bc
        out.append(
            {
                "dataset": ds,
                "protocol": f"horizon {horizon}, success held {hold}",
                "version": g["generator_version"].dropna().iloc[0]
                if g["generator_version"].notna().any()
                else None,
                "seeds": f"{len(done)}/{len(g)}",
                "best_success_per_seed": " / ".join(
                    f"{v:.2f}" for v in done.sort_values("seed")["best_success"]
                )
                or "–",
                "mean": mean,
                "public_bc": public.bc / 100 if public is not None else np.nan,
                "gap_points": gap,
                "within_10": ""
                if np.isnan(gap)
                else ("yes" if abs(gap) <= TARGET_POINTS else "no"),
            }
        )
    return pd.DataFrame(out)


def _within(gap: float) -> str:
    return "" if np.isnan(gap) else ("yes" if abs(gap) <= TARGET_POINTS else "no")


EVIDENCE, TABLE = "bc.json", "fidelity.csv"


def _evidence_ours(path: Path) -> bool:
    """A bc.json this command wrote: a JSON object of rows that each name a protocol."""
    try:
        rows = json.loads(path.read_text())
    except (OSError, ValueError):
        return False
    return isinstance(rows, dict) and all(
        isinstance(r, dict) and {"protocol", "success"} <= r.keys() for r in rows.values()
    )


def _table_ours(path: Path) -> bool:
    """A fidelity.csv this command wrote: its header is the table's."""
    try:
        with path.open() as f:
            return f.readline().startswith("dataset,")
    except (OSError, UnicodeDecodeError):
        return False


def _output(ours, what: str) -> Output:
    return Output("--write", "harness demos fidelity", ours, what)


EVIDENCE_OUTPUT = _output(_evidence_ours, "BC evidence, a JSON object of protocol rows")
TABLE_OUTPUT = _output(_table_ours, "a fidelity table, a CSV whose first column is dataset")


def write_evidence(table: pd.DataFrame, folder: Path, source: str, force: bool = False) -> Path:
    """bc.json: per generated dataset, the robomimic-protocol row (hold 1) the card quotes;
    neither it nor fidelity.csv is written over where another command made it (unless force)."""
    check_output(folder / EVIDENCE, EVIDENCE_OUTPUT, force)
    check_output(folder / TABLE, TABLE_OUTPUT, force)
    folder.mkdir(parents=True, exist_ok=True)
    evidence = {}
    for row in table.itertuples():
        if not row.protocol.endswith("held 1") or np.isnan(row.mean):
            continue
        evidence[str(row.dataset)] = {
            "generator_version": None if row.version is None else int(row.version),
            "success": round(float(row.mean), 4),
            "seeds": int(row.seeds.split("/")[0]),
            "per_seed": row.best_success_per_seed,
            "protocol": row.protocol,
            "source": source,
        }
    path = folder / EVIDENCE
    path.write_text(json.dumps(evidence, indent=1, sort_keys=True) + "\n")
    table.to_csv(folder / TABLE, index=False, float_format="%.4g")
    return path


def fidelity_cli(args) -> int:
    table = fidelity_table(args.suite_dir)
    print(markdown_table(table))
    if args.write:
        suite = read_manifest(args.suite_dir).get("suite") or Path(args.suite_dir).name
        path = write_evidence(table, Path(args.write), f"suites/{suite}.yaml", args.force)
        print(f"wrote {path} and {path.with_name(TABLE)}")
    return 0
