"""The shipped smoke suite, end to end, as a user runs it: `harness run suites/smoke.yaml`, then
`harness report` (twice: byte-identical) and `harness view --save`, each a subprocess, in a
temporary runs dir and dataset cache. CI runs this, so a change that breaks the shipped suite,
its datasets, the report over it or the merged recording does not land green."""

import filecmp
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pandas as pd
import yaml
from test_reports import read_recording

ROOT = Path(__file__).resolve().parents[1]
SUITE = ROOT / "suites" / "smoke.yaml"


def harness(*args, env, timeout=1200):
    res = subprocess.run(
        [sys.executable, "-m", "harness.cli", *map(str, args)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert res.returncode == 0, (
        f"harness {' '.join(map(str, args))}\n{res.stdout[-3000:]}\n{res.stderr[-3000:]}"
    )
    return res


def test_shipped_smoke_suite_end_to_end(tmp_path):
    env = {**os.environ, "HARNESS_CACHE": str(tmp_path / "cache")}
    runs = tmp_path / "runs"
    harness("run", SUITE, "--runs-dir", runs, env=env)
    suite_dir = runs / yaml.safe_load(SUITE.read_text())["name"]
    cells = sorted(p for p in suite_dir.iterdir() if (p / "status.json").exists())
    spec = yaml.safe_load(SUITE.read_text())
    matrix = spec["matrix"]
    assert len(cells) == (
        len(matrix["algorithm"]) * len(matrix["dataset"]) * len(matrix["seed"])
        + len(spec["include"])
    )
    statuses = {c.name: json.loads((c / "status.json").read_text())["status"] for c in cells}
    assert set(statuses.values()) == {"done"}, statuses

    harness("report", suite_dir, "--out", tmp_path / "report1", env=env)
    harness("report", suite_dir, "--out", tmp_path / "report2", env=env)
    for name in ("index.html", "report.md", "metrics.csv", "cells.csv"):
        assert (tmp_path / "report1" / name).is_file(), name
    figures = sorted((tmp_path / "report1" / "figures").iterdir())
    assert figures, "the report has no figures"
    # The cell that learns: a newcomer's first report shows a success, in its findings too.
    scores = pd.read_csv(tmp_path / "report1" / "cells.csv").set_index("cell")["final_success"]
    assert scores["bc__lift-ph__dataset_demos=50"] > 0, scores.to_dict()
    findings = (tmp_path / "report1" / "report.md").read_text()
    best = re.search(
        r"lift-ph: highest final test success \(IQM over seeds\) is .+? at ([\d.]+)", findings
    )
    assert best and float(best.group(1)) > 0, findings[:3000]
    cmp = filecmp.dircmp(tmp_path / "report1", tmp_path / "report2")
    assert not cmp.diff_files and not cmp.left_only and not cmp.right_only
    assert not filecmp.dircmp(
        tmp_path / "report1" / "figures", tmp_path / "report2" / "figures"
    ).diff_files

    for c in cells:
        assert read_recording(c / "recording.rrd"), f"{c.name}: recording unreadable or empty"
    merged = tmp_path / "smoke.rrd"
    harness("view", suite_dir, "--save", merged, env=env)
    # /panel/cell/metric, as Rerun escapes the cell id ('=' in the learning cell's)
    in_merged = {
        re.sub(r"\\(.)", r"\1", p.split("/")[2])
        for p in read_recording(merged)
        if p.count("/") >= 3
    }
    assert in_merged == {c.name for c in cells}
