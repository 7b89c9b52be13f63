"""`harness publish`: a published store reports exactly as the store it came from, shows beside a
user's own store, and never costs a file it did not make (reports/publish.py)."""

import json
import random
from pathlib import Path

import pandas as pd
import pytest

from harness import store
from harness.cli import main
from harness.config import to_mapping, write_yaml
from harness.run.runner import _write_manifest
from harness.run.suites import load_suite
from reports.publish import publish
from reports.report import write_report
from reports.runstore import read_suite_run

SUITE = """\
name: {name}
base:
  dataset: lift-mg
  dataset_demos: 4
  task: {{horizon: 30, hold_steps: 5}}
  budget: {{pretrain_steps: 100, env_steps: 90}}
matrix:
  algorithm: [td3, ubtd3]
  seed: [0, 1, 2]
  ubtd3.k_state: [{k}]
"""
Q = ("q1_min", "q1_max", "q1_mean", "q2_min", "q2_max", "q2_mean")
RAND = ("rand_q1_min", "rand_q1_max", "rand_q1_mean")


def _cell_rows(rng: random.Random) -> list[str]:
    """metrics.csv rows of every phase, values with all their digits (repr floats)."""
    rows = []
    for g in (25, 50, 75, 100):
        rows += [f"pretrain,{g},0,0,{m},{rng.uniform(-2, 3)!r}" for m in Q + RAND]
    rows += [f"eval,100,0,0,{m},{rng.random()!r}" for m in ("eval_success", "eval_return")]
    rows.append(f"eval,100,0,0,bias_mean,{rng.uniform(-1, 1)!r}")
    for ep, e in enumerate((30, 60, 90), start=1):
        rows += [f"online,{100 + e},{e},{ep},{m},{rng.uniform(-1, 2)!r}" for m in Q + RAND]
        rows += [f"online,{100 + e},{e},{ep},train_success,{float(rng.random() > 0.5)!r}"]
        rows += [f"online,{100 + e},{e},{ep},train_return,{rng.uniform(0, 5)!r}"]
        rows += [f"eval,{100 + e},{e},{ep},eval_success,{rng.choice([0.0, 0.2, 0.6, 1.0])!r}"]
        rows += [f"eval,{100 + e},{e},{ep},eval_return,{rng.uniform(0, 9)!r}"]
        rows += [f"eval,{100 + e},{e},{ep},bias_mean,{rng.uniform(-1, 1)!r}"]
    rows.append("eval,190,90,3,eval_length,nan")
    return rows


def fake_store(root: Path, name: str = "pub", k: float = 2.0, version: int = 3, running=()):
    """A run store as the runner leaves it, with made-up metrics of every phase, dataset facts,
    and checkpoints, logs and recordings publish must leave behind."""
    root.mkdir(parents=True, exist_ok=True)
    (root / f"{name}.yaml").write_text(SUITE.format(name=name, k=k))
    suite = load_suite(root / f"{name}.yaml")
    suite_dir = root / "runs" / name
    suite_dir.mkdir(parents=True)
    _write_manifest(suite, suite_dir)
    rng = random.Random(name)
    for cell in suite.cells:
        d = suite_dir / cell.id
        d.mkdir()
        write_yaml(d / store.CONFIG, to_mapping(cell.config))
        state = "running" if cell.id in running else "done"
        store.write_status(d, status=state, env_step=90, grad_step=190, wall_seconds=12.5)
        facts = {"demos": 4, "samples": 120, "success_rate": 1.0, "mean_length": 30.0}
        facts |= {"sha256": f"content:{version}", "generator_version": version}
        (d / store.DATASET).write_text(json.dumps(facts))
        rows = ["phase,grad_step,env_step,episode,metric,value", *_cell_rows(rng)]
        (d / store.METRICS).write_text("\n".join(rows) + "\n")
        for junk in (store.CHECKPOINT, store.LOG, store.RECORDING):
            (d / junk).write_bytes(b"x" * 1000)
    return suite_dir


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


@pytest.fixture(scope="module")
def published(tmp_path_factory):
    root = tmp_path_factory.mktemp("pub")
    source = fake_store(root)
    out, cells, left_out = publish(source, root / "results" / "pub")
    assert len(cells) == 6 and left_out == {}
    return root, source, out


def test_a_published_store_holds_what_reports_read_and_nothing_else(published):
    root, source, out = published
    files = _files(out)
    assert not any(
        n.endswith((store.METRICS, store.CHECKPOINT, store.LOG, store.RECORDING)) for n in files
    )
    cells = json.loads((out / store.MANIFEST).read_text())["cell_order"]
    for cell in cells:  # config, status and dataset facts as the cell wrote them
        for name in (store.CONFIG, store.STATUS, store.DATASET):
            assert files[f"{cell}/{name}"] == (source / cell / name).read_bytes()
    table = pd.read_parquet(out / store.PUBLISHED_METRICS)
    assert list(table["cell"].unique()) == cells
    assert len(table) == sum(
        len((source / c / store.METRICS).read_text().splitlines()) - 1 for c in cells
    )


def test_the_published_store_reports_byte_for_byte_as_its_source(published, tmp_path):
    root, source, out = published
    a = _files(write_report(source, tmp_path / "a"))
    b = _files(write_report(out, tmp_path / "b"))
    assert set(a) == set(b)
    tables = [n for n in a if n.endswith((".csv", ".parquet", ".png", ".svg"))]
    assert {"cells.csv", "summary.csv", "pretrain.csv", "metrics.parquet"} <= set(tables)
    for name in tables:
        assert a[name] == b[name], name
    # report.md differs only by the line that says where the published cells came from
    extra = [ln for ln in b["report.md"].decode().splitlines() if ln.startswith("Published from")]
    assert len(extra) == 1 and str(source) in extra[0]
    assert b["report.md"].decode().replace(extra[0] + "\n", "") == a["report.md"].decode()


def test_status_reads_a_published_store(published, capsys):
    root, source, out = published
    assert main(["status", str(source)]) == 0
    from_source = capsys.readouterr().out
    assert main(["status", str(out)]) == 0
    assert capsys.readouterr().out == from_source and "6 done" in from_source


def test_unfinished_cells_are_left_out_and_named(tmp_path):
    source = fake_store(tmp_path, running=("td3__seed1",))
    out, cells, left_out = publish(source, tmp_path / "results" / "pub")
    assert left_out == {"td3__seed1": "running"} and "td3__seed1" not in cells
    manifest = json.loads((out / store.MANIFEST).read_text())
    assert manifest["published"]["left_out"] == left_out
    assert manifest["published"]["source_cells"] == 6
    assert "td3__seed1" not in manifest["cell_order"] and not (out / "td3__seed1").exists()
    assert "td3__seed1" in manifest["cells"]  # what the suite planned, for a report's header
    run = read_suite_run(out)
    assert set(run.metrics["cell"]) == set(cells)
    assert (
        "finished cells, 5 of 6 (1 unfinished left out)."
        in (write_report(out, tmp_path / "r") / "report.md").read_text()
    )


def test_publish_keeps_the_fidelity_evidence_and_replaces_only_its_own(tmp_path, capsys):
    source = fake_store(tmp_path)
    results = tmp_path / "results" / "pub"
    results.mkdir(parents=True)
    (results / "bc.json").write_text("{}\n")
    assert main(["publish", str(source), "--out", str(results)]) == 0
    assert "published 6 cells" in capsys.readouterr().out
    assert (results / "bc.json").read_text() == "{}\n"
    assert (results / store.PUBLISHED_MARK).is_file()
    first = _files(results)
    assert main(["publish", str(source), "--out", str(results)]) == 0  # again: its own, replaced
    assert _files(results) == first
    assert not list(results.parent.glob("pub.*"))  # no staging or old folder left
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    assert main(["publish", str(source), "--out", str(foreign)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not made by `harness publish`" in err
    assert (foreign / "notes.txt").read_text() == "mine"
    for inside in (source / "td3__seed0" / "pub", source):  # a cell, the store itself
        assert main(["publish", str(source), "--out", str(inside)]) == 2
        assert capsys.readouterr().err.count("\n") == 1
    # nothing else writes into a published store: a report --out over it is refused, and so is
    # a run of its suite into it
    assert main(["report", str(source), "--out", str(results)]) == 2
    assert "suite's run folder" in capsys.readouterr().err
    before = _files(results)
    for extra in ([], ["--force-new"]):
        run = ["run", str(tmp_path / "pub.yaml"), "--runs-dir", str(results.parent), *extra]
        assert main(run) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "a published store" in err
    assert _files(results) == before


def test_a_report_puts_published_cells_beside_a_users_own(published, tmp_path):
    """A new variant (ubtd3 with k_state 3, on version-4 data) beside the published cells: every
    published cell is there under its suite's name, the key that differs names the variant,
    data of another generator version is another dataset, and the same config in both stores
    is two variants."""
    root, source, out = published
    mine = fake_store(tmp_path, name="mine", k=3.0, version=4)
    run = read_suite_run(mine, (out,))
    cells = run.cells.set_index("cell")
    assert len(cells) == 12 and cells.index.str.startswith("pub:").sum() == 6
    assert cells.loc["pub:ubtd3__seed0", "dataset"] == "lift-mg v3"
    assert cells.loc["ubtd3__seed0", "dataset"] == "lift-mg v4"
    published_alone = read_suite_run(out).metrics
    beside = run.metrics[run.metrics["cell"].str.startswith("pub:")]
    assert beside["value"].reset_index(drop=True).equals(published_alone["value"])
    same_data = fake_store(tmp_path / "v3", name="mine", k=3.0, version=3)
    labels = read_suite_run(same_data, (out,)).cells.set_index("cell")["label"]
    assert labels["ubtd3__seed0"] == "ubtd3[k_state=3.0]"
    assert labels["pub:ubtd3__seed0"] == "ubtd3[k_state=2.0]"
    report = write_report(same_data, tmp_path / "r", (out,))
    md = (report / "report.md").read_text()
    assert f"Beside them: 6 cells of suite pub from {out} (published)" in md
    summary = pd.read_csv(report / "summary.csv")
    # td3 alike in both stores: kept apart, never averaged as seeds of one variant
    assert set(summary["label"]) == {
        "td3",
        "td3[store=pub]",
        "ubtd3[k_state=2.0]",
        "ubtd3[k_state=3.0]",
    }
    assert (summary["cells"] == 3).all()


def test_a_damaged_published_metrics_file_is_one_line(published, tmp_path, capsys):
    root, source, out = published
    copy = tmp_path / "pub"
    publish(out, copy)  # a published store publishes again
    assert read_suite_run(copy).metrics.equals(read_suite_run(out).metrics)
    (copy / store.PUBLISHED_METRICS).write_bytes(b"not parquet")
    assert main(["report", str(copy), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "metrics.parquet" in err
