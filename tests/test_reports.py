"""Reports and Rerun recordings, read back from a real (tiny) run store."""

import contextlib
import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from harness import store
from harness.errors import HarnessError
from reports.report import write_report

SUITE = """\
name: rep
base:
  dataset_demos: 2
  task: {horizon: 30, hold_steps: 5}
  learner: {hidden: [32, 32]}
  budget: {pretrain_steps: 100, env_steps: 90}
  eval_every: 1
  eval_episodes: 1
  log_every: 25
matrix:
  algorithm: [td3, ubtd3]
  dataset: [lift-ph]
  seed: [0, 1]
"""


@pytest.fixture(scope="module")
def suite_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("rep")
    (root / "rep.yaml").write_text(SUITE)
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "harness.cli",
            "run",
            str(root / "rep.yaml"),
            "--runs-dir",
            str(root / "runs"),
            "--workers",
            "2",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stdout + res.stderr
    return root / "runs" / "rep"


def read_recording(path: Path) -> dict[str, list[tuple[int, float]]]:
    import warnings

    from rerun.chunk import RrdReader

    out: dict[str, list] = {}
    with warnings.catch_warnings():  # a recording cut by SIGKILL has no footer: read it as a stream
        warnings.simplefilter("ignore")
        chunks = list(RrdReader(str(path)).stream())
    for chunk in chunks:
        rb = chunk.to_record_batch()
        if "Scalars:scalars" not in rb.schema.names:
            continue
        steps = rb.column(rb.schema.names.index("grad_step")).to_pylist()
        vals = [v[0] for v in rb.column(rb.schema.names.index("Scalars:scalars")).to_pylist()]
        out.setdefault(chunk.entity_path, []).extend(zip(steps, vals))
    return {k: sorted(v) for k, v in out.items()}


def test_report_files_tables_and_labels(suite_run, tmp_path):
    out = write_report(suite_run, tmp_path / "report")
    for name in (
        "index.html",
        "report.md",
        "metrics.csv",
        "metrics.parquet",
        "summary.csv",
        "cells.csv",
        "rule_tests.csv",
    ):
        assert (out / name).is_file(), name
    for fig in (
        "fig_7_1_batch_q_minmax",
        "fig_7_2_batch_q_mean",
        "fig_7_3_random_q_pretrain",
        "fig_7_4_test_return",
        "fig_bias",
        "appendix_A1_7_1_batch_q_minmax",
    ):
        assert (out / "figures" / f"{fig}.png").stat().st_size > 5000, fig
    summary = pd.read_csv(out / "summary.csv")
    assert (
        list(summary["algorithm"]) == ["td3", "ubtd3"]
        and (summary["cells"] == 2).all()
        and (summary["done"] == 2).all()
    )
    tidy = pd.read_parquet(out / "metrics.parquet")
    assert set(tidy["cell"]) == {"td3__seed0", "td3__seed1", "ubtd3__seed0", "ubtd3__seed1"}
    assert {"pretrain", "online", "eval"} <= set(tidy["phase"])
    html = (out / "index.html").read_text()
    # opens offline
    assert "data:image/png;base64," in html and "http" not in html.replace("http-equiv", "")
    assert "Suite **rep**" in (out / "report.md").read_text()
    # The dataset's facts, as each cell recorded them, beside the public file's figures.
    facts = json.loads((suite_run / "td3__seed0" / store.DATASET).read_text())
    assert (
        facts["demos"] == 2
        and facts["sha256"].startswith("content:")
        and 0 <= facts["success_rate"] <= 1
    )
    data = pd.read_csv(out / "datasets.csv")
    assert len(data) == 1 and data["cells"].iloc[0] == 4 and data["demos"].iloc[0] == 2
    assert data["samples"].iloc[0] == facts["samples"] and data["public_demos"].iloc[0] == 200
    assert "## Datasets" in (out / "report.md").read_text()
    # The critic rules and 'learned', read on every cell with a critic.
    assert set(summary["not_pretrained"]) <= {"0/2", "1/2", "2/2"} and set(summary["learned"]) <= {
        "0/2",
        "1/2",
        "2/2",
    }


def test_report_labels_unfinished_cells(suite_run, tmp_path):
    import shutil

    copy = tmp_path / "rep"
    shutil.copytree(suite_run, copy)
    store.write_status(copy / "td3__seed1", status="failed")
    store.write_status(copy / "ubtd3__seed0", status="running")
    summary = pd.read_csv(write_report(copy, tmp_path / "r") / "summary.csv")
    td3, ub = summary.iloc[0], summary.iloc[1]
    assert (td3["done"], td3["failed"]) == (1, 1) and (ub["done"], ub["in_progress"]) == (1, 1)


def test_same_store_gives_byte_identical_reports(suite_run, tmp_path):
    a, b = write_report(suite_run, tmp_path / "a"), write_report(suite_run, tmp_path / "b")
    files = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    assert len(files) > 10
    for rel in files:
        assert (a / rel).read_bytes() == (b / rel).read_bytes(), rel


def test_bad_report_input_is_one_line(tmp_path):
    with pytest.raises(HarnessError, match="not a run store"):
        write_report(tmp_path)
    (tmp_path / "manifest.json").write_text(
        '{"cells": {"x": {"config": {"algorithm": "td3", "seed": 0, "dataset": null}}}, '
        '"cell_order": ["x"]}'
    )
    with pytest.raises(HarnessError, match="no metrics yet"):
        write_report(tmp_path)


def test_recordings_hold_the_metrics_table(suite_run):
    cell = suite_run / "ubtd3__seed1"
    rec = read_recording(cell / store.RECORDING)
    with open(cell / store.METRICS) as fh:
        rows = list(csv.DictReader(fh))
    for metric, panel in (
        ("q1_min", "batch_q_minmax"),
        ("rand_q1_max", "random_q"),
        ("eval_return", "test_return"),
        ("bias_mean", "estimation_bias"),
    ):
        expected = sorted(
            (int(r["grad_step"]), float(r["value"])) for r in rows if r["metric"] == metric
        )
        assert rec[f"/{panel}/ubtd3__seed1/{metric}"] == expected, metric
    from rerun.chunk import RrdReader

    paths = {c.entity_path for c in RrdReader(str(cell / store.RECORDING)).store().stream()}
    assert any(p.startswith("/trajectories/ubtd3__seed1/eef/") for p in paths)


def test_view_save_merges_every_cell(suite_run, tmp_path):
    from harness.cli import main

    out = tmp_path / "merged.rrd"
    assert main(["view", str(suite_run), "--save", str(out)]) == 0
    cells = {p.split("/")[2] for p in read_recording(out) if p.startswith("/batch_q_minmax/")}
    assert cells == {"td3__seed0", "td3__seed1", "ubtd3__seed0", "ubtd3__seed1"}
    assert main(["view", str(tmp_path), "--save", str(out)]) == 2


@pytest.mark.parametrize(
    ("target", "save", "needle"),
    [
        ("nowhere", "m.rrd", "nowhere: no such folder; give RUNS/<suite>"),
        ("afile", "m.rrd", "afile: a file, not a folder"),
        (None, "no/such/m.rrd", "--save {tmp}/no/such/m.rrd: no folder {tmp}/no/such"),
    ],
)
def test_view_errors_name_the_path(suite_run, tmp_path, capsys, target, save, needle):
    """Found by a fault sweep: a missing folder said 'no Rerun recordings', a --save into a
    missing folder was rerun's own message."""
    from harness.cli import main

    (tmp_path / "afile").write_text("x")
    where = str(suite_run) if target is None else str(tmp_path / target)
    code = main(["view", where, "--save", str(tmp_path / save)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and needle.format(tmp=tmp_path) in err, err


def test_view_web_serves_the_merged_recording_on_localhost(suite_run):
    import socket
    import urllib.parse
    import urllib.request

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    proc = subprocess.Popen(
        [sys.executable, "-m", "harness.cli", "view", str(suite_run), "--web", "--port", str(port)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        env={**os.environ, "BROWSER": "true"},
    )
    try:
        line = proc.stdout.readline().decode()
        assert line.startswith(
            f"open http://127.0.0.1:{port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A"
        ), line
        url = line.split()[1]
        grpc = int(urllib.parse.unquote(url.split("?url=")[1]).rsplit(":", 1)[1].split("/")[0])
        t0, status = time.time(), None
        while status != 200 and time.time() - t0 < 60:
            time.sleep(0.5)
            with contextlib.suppress(OSError):
                status = urllib.request.urlopen(url, timeout=2).status
        assert status == 200
        # the proxy the URL points the viewer at
        with socket.create_connection(("127.0.0.1", grpc), timeout=5):
            pass
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    time.sleep(1)
    with pytest.raises(OSError):  # the viewer went with the command
        urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=2)


def test_recording_cut_by_sigkill_is_readable_up_to_its_last_flush(tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text(
        "algorithm: td3\ndataset: null\ntask: {name: Pendulum-v1, horizon: 50}\n"
        "learner: {hidden: [32, 32]}\nbudget: {env_steps: 100000}\nlog_every: 5\neval_every: 1000\n"
    )
    run = tmp_path / "suite" / "cell"
    proc = subprocess.Popen(
        [sys.executable, "-m", "harness.cli", "train", str(cfg), "--out", str(run)],
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    t0 = time.time()
    while not ((run / store.METRICS).exists() and (run / store.METRICS).stat().st_size > 60_000):
        assert time.time() - t0 < 120
        time.sleep(0.1)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    rec = read_recording(run / store.RECORDING)
    got = rec["/batch_q_minmax/cell/q1_max"]
    with open(run / store.METRICS) as fh:
        expected = [
            (int(r["grad_step"]), float(r["value"]))
            for r in csv.DictReader(fh)
            if r["metric"] == "q1_max"
        ]
    # a prefix of what was logged, nothing corrupt
    assert len(got) >= 10 and got == expected[: len(got)]


def test_per_cell_steps_to_success():
    from reports.tables import per_cell

    class Run:
        cells = pd.DataFrame(
            [
                {
                    "cell": "c",
                    "algorithm": "td3",
                    "variant": "",
                    "label": "td3",
                    "dataset": "lift-ph",
                    "seed": 0,
                    "status": "done",
                    "env_step": 900,
                }
            ]
        )
        metrics = pd.DataFrame(
            [
                {
                    "cell": "c",
                    "phase": "eval",
                    "grad_step": g,
                    "env_step": e,
                    "metric": "eval_success",
                    "value": v,
                }
                for g, e, v in (
                    (0, 0, 0.0),
                    (10, 200, 0.8),
                    (20, 400, 0.6),
                    (30, 600, 1.0),
                    (40, 800, 1.0),
                )
            ]
            + [
                {
                    "cell": "c",
                    "phase": "eval",
                    "grad_step": 40,
                    "env_step": 800,
                    "metric": "eval_return",
                    "value": 5.0,
                }
            ]
        )

    row = per_cell(Run).iloc[0]
    assert (row["env_steps_to_80"], row["env_steps_to_100"]) == (200.0, 600.0)
    assert row["learned"] == ""  # no online phase: 'learned' is not read
    episode = {"cell": "c", "phase": "online", "grad_step": 40, "env_step": 800}
    online = pd.concat(
        [Run.metrics, pd.DataFrame([{**episode, "metric": "train_return", "value": 0}])]
    )
    went_online = type("R", (), {"cells": Run.cells, "metrics": online})
    assert per_cell(went_online).iloc[0]["learned"] == "no"  # mean of the 5 evaluations: 0.68
    running = type("R", (), {"cells": Run.cells.assign(status="running"), "metrics": online})
    assert per_cell(running).iloc[0]["learned"] == ""  # not its result yet
    assert (row["final_success"], row["best_success"], row["final_return"]) == (1.0, 1.0, 5.0)
    assert np.isnan(
        per_cell(
            type("R", (), {"cells": Run.cells, "metrics": Run.metrics[Run.metrics["value"] < 0.7]})
        ).iloc[0]["env_steps_to_80"]
    )


def test_per_cell_counts_episodes_and_reads_random_pair_q_and_bias():
    from reports.tables import per_cell

    cells = pd.DataFrame(
        [
            {
                "cell": "c",
                "algorithm": "ubtd3",
                "variant": "",
                "label": "ubtd3",
                "dataset": "lift-mh",
                "seed": 0,
                "status": "running",
                "env_step": 600,
            }
        ]
    )
    rows = [  # (phase, grad_step, env_step, metric, value), logged out of order on purpose
        ("pretrain", 100, 0, "rand_q1_max", 0.4),
        ("pretrain", 200, 0, "rand_q1_max", 0.3),  # the last pretraining log
        ("pretrain", 200, 0, "rand_q2_max", 9.0),  # critic 2: not read
        ("online", 400, 200, "rand_q1_max", 1.7),  # the online max
        ("online", 600, 400, "rand_q1_max", 0.05),  # the last log
        ("online", 300, 100, "train_success", 0.0),
        ("online", 400, 200, "train_success", 1.0),
        ("online", 500, 300, "train_success", 1.0),
        ("eval", 600, 400, "bias_mean", -0.2),  # the last evaluation
        ("eval", 200, 0, "bias_mean", 0.9),  # the first
        ("eval", 200, 0, "eval_success", 0.0),
        ("eval", 600, 400, "eval_success", 0.2),
    ]
    metrics = pd.DataFrame(
        [
            {"cell": "c", "phase": p, "grad_step": g, "env_step": e, "metric": k, "value": v}
            for p, g, e, k, v in rows
        ]
    )
    row = per_cell(type("R", (), {"cells": cells, "metrics": metrics})).iloc[0]
    assert (row["evaluations"], row["train_episodes"], row["train_successes"]) == (2, 3, 2)
    assert (
        row["random_q1_max_pretrain_end"],
        row["random_q1_max_online"],
        row["random_q1_max_last"],
    ) == (0.3, 1.7, 0.05)
    assert (row["bias_first"], row["bias_last"]) == (0.9, -0.2)


@pytest.mark.parametrize("where", ["suite", "cell", "parent", "cwd", "foreign"])
def test_report_never_writes_over_what_it_did_not_make(suite_run, tmp_path, where, monkeypatch):
    from harness.cli import main

    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("days of work")
    monkeypatch.chdir(foreign if where == "cwd" else tmp_path)
    out = {
        "suite": suite_run,
        "cell": suite_run / "td3__seed0",
        "parent": suite_run.parent,
        "cwd": Path("."),
        "foreign": foreign,
    }[where]
    before = sorted(str(p.relative_to(out)) for p in out.rglob("*"))
    with pytest.raises(HarnessError, match="give --out a new folder|not a report folder"):
        write_report(suite_run, out)
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*")) == before
    assert (foreign / "thesis.tex").read_text() == "days of work"
    assert main(["report", str(suite_run), "--out", str(out)]) == 2  # one line, no traceback


def test_a_killed_report_leaves_the_previous_one_whole(suite_run, tmp_path):
    out = write_report(suite_run, tmp_path / "report")
    reference = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    cmd = [sys.executable, "-m", "harness.cli", "report", str(suite_run), "--out", str(out)]
    for delay in (0.5, 1.5, 2.5, 3.5, 5.0):
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(delay)
        proc.kill()
        proc.wait()
        if not out.exists():  # killed between the swap's two renames: the next run restores it
            write_report(suite_run, out)
        got = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
        assert got == reference, delay
    assert (
        write_report(suite_run, out) == out
        and not (tmp_path / "report.new").exists()
        and not (tmp_path / "report.old").exists()
    )


def test_view_live_streams_a_running_cell_into_the_viewer(tmp_path):
    """`harness view SUITE --live` leaves the viewer's address in the suite folder; a cell that
    trains there finds it at its next flush and streams to it as well as to its file."""
    import socket

    LIVE_FILE = store.LIVE_FILE

    (tmp_path / "l.yaml").write_text(
        "name: l\nbase:\n  algorithm: td3\n  dataset: null\n"
        "  task: {name: Pendulum-v1, horizon: 50}\n"
        "  learner: {hidden: [16]}\n  budget: {env_steps: 100}\n  log_every: 10\n"
        "matrix:\n  seed: [0]\n"
    )
    runs = tmp_path / "runs"
    assert (
        subprocess.run(
            [
                sys.executable,
                "-m",
                "harness.cli",
                "run",
                str(tmp_path / "l.yaml"),
                "--runs-dir",
                str(runs),
            ],
            capture_output=True,
        ).returncode
        == 0
    )
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    viewer = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "harness.cli",
            "view",
            str(runs / "l"),
            "--live",
            "--web",
            "--port",
            str(port),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        env={**os.environ, "BROWSER": "true"},
    )
    try:
        t0 = time.time()
        while not (runs / "l" / LIVE_FILE).exists():
            assert time.time() - t0 < 60 and viewer.poll() is None
            time.sleep(0.2)
        url = (runs / "l" / LIVE_FILE).read_text().strip()
        assert url.startswith("rerun+http://127.0.0.1:") and url.endswith("/proxy")
        cfg = tmp_path / "c.yaml"
        cfg.write_text(
            "algorithm: td3\ndataset: null\ntask: {name: Pendulum-v1, horizon: 50}\n"
            "learner: {hidden: [16]}\nbudget: {env_steps: 600}\nlog_every: 5\n"
        )
        res = subprocess.run(
            [
                sys.executable,
                "-m",
                "harness.cli",
                "train",
                str(cfg),
                "--out",
                str(runs / "l" / "by_hand"),
            ],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert res.returncode == 0 and f"streaming to the live viewer at {url}" in res.stdout, (
            res.stdout + res.stderr
        )
        assert read_recording(runs / "l" / "by_hand" / store.RECORDING)  # the file is whole as well
        # What the viewer's proxy holds, as a second viewer would get it: the streamed cell's
        # series.
        from reports.view import _rerun_cli

        got = tmp_path / "got.rrd"
        client = subprocess.Popen(
            [_rerun_cli(), "--connect", url, "--save", str(got), "--bind", "127.0.0.1"],
            start_new_session=True,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            env={**os.environ, "RERUN_ANALYTICS": "false"},
        )
        key = "/training_return/by_hand/train_return"
        expected = read_recording(runs / "l" / "by_hand" / store.RECORDING)[key]
        try:
            t0, streamed = time.time(), {}
            while streamed.get(key) != expected and time.time() - t0 < 90:
                time.sleep(1)
                with contextlib.suppress(Exception):  # the file is still being written
                    streamed = read_recording(got) if got.exists() else {}
        finally:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(client.pid, signal.SIGKILL)
            client.wait(timeout=30)
        assert streamed.get(key) == expected and len(expected) == 12, (
            len(streamed.get(key, [])),
            len(expected),
        )
    finally:
        viewer.terminate()
        viewer.wait(timeout=30)
    assert not (runs / "l" / LIVE_FILE).exists()  # the address goes with the viewer


PRETRAIN_ONLY = """\
name: pre
base:
  dataset_demos: 2
  dataset: lift-ph
  task: {horizon: 30, hold_steps: 5}
  learner: {hidden: [32, 32]}
  budget: {pretrain_steps: 60, grad_steps: 60, env_steps: null}
  eval_episodes: 1
  log_every: 20
matrix:
  algorithm: [td3]
  seed: [0, 1]
"""


def test_a_pretraining_only_report_leads_with_pretraining_and_draws_no_empty_curves(tmp_path):
    """No online phase: the pretraining table comes right after the findings, and no figure is
    drawn over test episodes or online env steps (one evaluation per cell: no curve)."""
    (tmp_path / "pre.yaml").write_text(PRETRAIN_ONLY)
    cmd = [sys.executable, "-m", "harness.cli", "run", str(tmp_path / "pre.yaml")]
    res = subprocess.run(
        [*cmd, "--runs-dir", str(tmp_path / "runs"), "--workers", "2"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stdout + res.stderr
    out = write_report(tmp_path / "runs" / "pre")
    md = (out / "report.md").read_text()
    assert md.index("## Pretraining") < md.index("## Summary per variant x dataset")
    figures = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert "fig_7_1_batch_q_minmax.png" in figures
    online = ("test_", "bias", "profile", "iqm")  # test return/success, bias, across datasets
    assert not [f for f in figures if any(k in f for k in online)], figures
    html_page = (out / "index.html").read_text()
    assert html_page.index("Pretraining (demonstrations only)") < html_page.index(
        "Summary per variant x dataset"
    )


def test_the_first_screen_is_one_compact_table_per_dataset_then_the_figures(suite_run, tmp_path):
    """The header says once what every cell shares (base.learner's hidden), then per dataset
    one table of its variants, the findings and the figures; the long tables come after (in
    index.html folded)."""
    out = write_report(suite_run, tmp_path / "r")
    md = (out / "report.md").read_text()
    heads = ["## Per dataset", "### lift-ph", "## Findings", "## Figures", "## Summary per"]
    at = [md.index(h) for h in heads]
    assert at == sorted(at), at
    assert "Every cell's learner: hidden=[32, 32] (said here once, in no label)." in md
    first = md[md.index("### lift-ph") : md.index("## Findings")]
    header = first.splitlines()[2]
    assert header == (
        "| label | final success IQM [95% CI] | learned | could not be pretrained "
        "| unstable online | env steps to 50% (median) |"
    ), header
    assert [ln.split(" | ")[0] for ln in first.splitlines()[4:6]] == ["| td3", "| ubtd3"]
    page = (out / "index.html").read_text()
    assert page.index("<h2>Figures</h2>") < page.index("<details><summary><b>Cells</b></summary>")
