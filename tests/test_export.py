"""`harness export`: TensorBoard event files, W&B offline runs and the score table, each read back
with its own library's reader and compared, value by value, with the cells' metrics.csv.

The run store is written by hand (no training): a 12-cell suite (td3 and ubtd3 with a k_state
sweep, on a generated dataset and a robomimic file, two seeds), one cell still running, one not
started, one diverged with inf and NaN in its metrics.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from harness import store
from harness.cli import main
from harness.train.metrics import COLUMNS, format_value
from reports.export import export, safe_name

ROOT = Path(__file__).resolve().parents[1]
LIFT, CAN = "lift-mh", "/data/robomimic/can/mg/low_dim_v15.hdf5"
VARIANTS = [("td3", 1.0), ("ubtd3", 1.0), ("ubtd3", 2.0)]
LABELS = {("td3", 1.0): "td3", ("ubtd3", 1.0): "ubtd3[k_state=1.0]"}
LABELS[("ubtd3", 2.0)] = "ubtd3[k_state=2.0]"
DATASET_LABELS = {LIFT: "lift-mh", CAN: "pickplacecan:low_dim_v15"}
RUNNING, PENDING, DIVERGED = "can__ubtd3-k2__seed1", "can__td3-k1__seed1", "lift__td3-k1__seed1"


def _config(algorithm: str, dataset: str, seed: int, k_state: float) -> dict:
    return {
        "algorithm": algorithm,
        "dataset": dataset,
        "seed": seed,
        "budget": {"pretrain_steps": 100, "env_steps": 600},
        "learner": {"k_state": k_state, "hidden": [64, 64], "random_pairs": algorithm == "ubtd3"},
        "task": {"name": "lift" if dataset == LIFT else "pickplacecan", "horizon": 50},
        "q_range": [0.0, 1.0],
    }


def _rows(rng: np.random.Generator, running: bool, diverged: bool) -> list[tuple]:
    """Tidy rows as training logs them: pretraining, the evaluation after it, then training
    episodes with their batch Q and an evaluation every second episode."""

    def v() -> float:
        return float(rng.normal() * 10.0 ** rng.integers(-3, 3))

    rows = []
    for grad in (50, 100):
        rows += [("pretrain", grad, 0, 0, m, v()) for m in ("q1_min", "q1_max", "critic_loss")]
    rows += [("eval", 100, 0, 0, "eval_success", 0.0), ("eval", 100, 0, 0, "eval_return", v())]
    rows.append(("eval", 100, 0, 0, "eval_success", 0.2))  # a metric twice at one point
    if running:
        return rows
    for ep in range(1, 7):
        env = 100 * ep
        q_max = float("inf") if diverged and ep == 6 else v()
        rows += [("online", 100 + env, env, ep, "q1_max", q_max)]
        rows += [("online", 100 + env, env, ep, "critic_loss", float("nan") if diverged else v())]
        rows += [("online", 100 + env, env, ep, "train_return", v())]
        if ep % 2 == 0:
            success = int(rng.integers(0, 6)) / 5
            rows += [("eval", 100 + env, env, ep, "eval_success", success)]
            rows += [("eval", 100 + env, env, ep, "eval_return", v())]
    return rows


def _write_metrics(path: Path, rows: list[tuple]) -> None:
    lines = [",".join(COLUMNS)]
    lines += [f"{p},{g},{e},{ep},{m},{format_value(x)}" for p, g, e, ep, m, x in rows]
    path.write_text("\n".join(lines) + "\n")


def build_store(root: Path) -> Path:
    """RUNS/tiny/ as `harness run` leaves it (manifest, config, status, metrics per cell)."""
    suite = root / "tiny"
    suite.mkdir(parents=True)
    cells, rng = {}, np.random.default_rng(7)
    for ds, short in ((LIFT, "lift"), (CAN, "can")):
        for alg, k in VARIANTS:
            for seed in (0, 1):
                cell = f"{short}__{alg}-k{k:.0f}__seed{seed}"
                config = _config(alg, ds, seed, k)
                keys = {"dataset": ds, "algorithm": alg, "ubtd3.k_state": k, "seed": seed}
                cells[cell] = {"keys": keys, "config": config}
                d = suite / cell
                d.mkdir()
                if cell == PENDING:
                    store.write_status(d, status="pending")
                    continue
                (d / store.CONFIG).write_text(yaml.safe_dump(config, sort_keys=False))
                status = {RUNNING: "running", DIVERGED: "diverged"}.get(cell, "done")
                rows = _rows(rng, cell == RUNNING, cell == DIVERGED)
                store.write_status(d, status=status, env_step=rows[-1][2], grad_step=rows[-1][1])
                _write_metrics(d / store.METRICS, rows)
    manifest = {
        "suite": "tiny",
        "description": "a hand-made store",
        "cells": cells,
        "cell_order": list(cells),
        "first_started": "2026-01-01 00:00:00",
    }
    store.write_json(suite / store.MANIFEST, manifest)
    return suite


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    return build_store(tmp_path_factory.mktemp("store") / "runs")


def _csv(suite: Path, cell: str) -> pd.DataFrame:
    path = suite / cell / store.METRICS
    return pd.read_csv(path) if path.exists() else pd.DataFrame(columns=list(COLUMNS))


def _parts(cell: str) -> tuple[str, str, float]:
    """cell id -> (its variant label, its dataset label, its k_state)."""
    short, variant, _ = cell.split("__")
    alg, k = variant.split("-k")
    return LABELS[(alg, float(k))], DATASET_LABELS[LIFT if short == "lift" else CAN], float(k)


def _folder(cell: str) -> str:
    label, dataset, _ = _parts(cell)
    return safe_name(f"{label}_{dataset}_{cell.split('__')[-1]}")


def _expected_scores(rows: pd.DataFrame) -> tuple[float, float]:
    ev = rows[(rows["phase"] == "eval") & (rows["metric"] == "eval_success")]
    if not len(ev):
        return float("nan"), float("nan")
    hit = ev[ev["value"] >= 0.5]
    return float(ev["value"].iloc[-1]), float(hit["env_step"].iloc[0]) if len(hit) else np.nan


def _cells(suite: Path) -> list[str]:
    return json.loads((suite / store.MANIFEST).read_text())["cell_order"]


# The score table and rliable's input


def _docs_rliable_lines() -> str:
    text = (ROOT / "docs" / "reports.md").read_text()
    section = text.split("\n## Export\n", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_scores_are_one_row_per_cell_and_turn_into_rliable_input_as_the_docs_show(
    tiny, tmp_path, monkeypatch
):
    out = export(tiny, scores=tmp_path / "scores.csv")["scores"]
    scores = pd.read_csv(out)
    assert list(scores.columns[:6]) == [
        "algorithm",
        "label",
        "dataset",
        "seed",
        "final_success",
        "env_steps_to_50",
    ]
    assert scores["cell"].tolist() == _cells(tiny)
    for _, row in scores.iterrows():
        final, to50 = _expected_scores(_csv(tiny, row["cell"]))
        np.testing.assert_equal([row["final_success"], row["env_steps_to_50"]], [final, to50])
        assert (row["label"], row["dataset"]) == _parts(row["cell"])[:2]
    assert scores.loc[scores["cell"] == PENDING, "final_success"].isna().all()

    monkeypatch.chdir(tmp_path)  # docs/reports.md reads "scores.csv"
    namespace: dict = {"pd": pd}
    exec(_docs_rliable_lines(), namespace)
    score_dict = namespace["score_dict"]
    assert sorted(score_dict) == sorted(LABELS.values())
    for label, runs in score_dict.items():
        assert runs.shape == (2, 2)  # (runs: seeds 0 and 1, tasks: the two datasets)
        mine = scores[scores["label"] == label]
        for i, seed in enumerate((0, 1)):
            for j, ds in enumerate(sorted(DATASET_LABELS.values())):
                want = mine[(mine["seed"] == seed) & (mine["dataset"] == ds)]["final_success"]
                np.testing.assert_equal(runs[i, j], want.item())


# TensorBoard


def _accumulator(folder: Path):
    ea_mod = pytest.importorskip("tensorboard.backend.event_processing.event_accumulator")
    ea = ea_mod.EventAccumulator(str(folder), size_guidance={ea_mod.SCALARS: 0, ea_mod.TENSORS: 0})
    return ea.Reload()


def _check_scalars(ea, rows: pd.DataFrame) -> None:
    """Every metrics.csv row is one scalar of tag <phase>/<metric>, in order, at its step."""
    tags = {t for t in ea.Tags()["scalars"] if not t.startswith("hparams/")}
    assert tags == {f"{p}/{m}" for p, m in zip(rows["phase"], rows["metric"])}
    for (phase, metric), want in rows.groupby(["phase", "metric"], sort=False):
        got = ea.Scalars(f"{phase}/{metric}")
        step = want["grad_step"] if phase == "pretrain" else want["env_step"]
        assert [e.step for e in got] == step.tolist()
        np.testing.assert_array_equal(
            np.array([e.value for e in got], dtype=np.float32), want["value"].astype(np.float32)
        )


def test_tensorboard_holds_every_metric_the_config_and_the_hparams(tiny, tmp_path):
    pytest.importorskip("tensorboard")
    from tensorboard.plugins.hparams import plugin_data_pb2
    from tensorboard.util import tensor_util

    out = export(tiny, tensorboard=tmp_path / "tb")["tensorboard"]
    cells = _cells(tiny)
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == sorted(map(_folder, cells))
    assert "ubtd3[k_state=2.0]_pickplacecan_low_dim_v15_seed1" in {_folder(c) for c in cells}
    swept = {"variant", "algorithm", "dataset", "seed", "learner.k_state"}
    swept |= {"learner.random_pairs", "task.name"}
    for cell in cells:
        ea, rows = _accumulator(out / _folder(cell)), _csv(tiny, cell)
        _check_scalars(ea, rows)
        text = tensor_util.make_ndarray(ea.Tensors("config")[0].tensor_proto).item().decode()
        config_file = tiny / cell / store.CONFIG
        want = yaml.safe_load(config_file.read_text()) if config_file.exists() else None
        assert yaml.safe_load(re.sub(r"(?m)^    ", "", text)) == (
            want or json.loads((tiny / store.MANIFEST).read_text())["cells"][cell]["config"]
        )
        content = ea.PluginTagToContent("hparams")["_hparams_/session_start_info"]
        start = plugin_data_pb2.HParamsPluginData.FromString(content).session_start_info
        assert set(start.hparams) == swept and start.group_name == _folder(cell)
        status = store.read_status(tiny / cell)["status"]
        end = ea.PluginTagToContent("hparams").get("_hparams_/session_end_info")
        end_info = (
            plugin_data_pb2.HParamsPluginData.FromString(end).session_end_info if end else None
        )
        # api.proto's Status: 1 success, 2 failure, 3 running; none for a pending cell
        assert (end_info and end_info.status) == {"done": 1, "diverged": 2, "running": 3}.get(
            status
        )
        assert start.hparams["learner.k_state"].number_value == _parts(cell)[2]
        assert start.hparams["variant"].string_value == _parts(cell)[0]
        final, to50 = _expected_scores(rows)
        for tag, want_value in (
            ("hparams/final_success", final),
            ("hparams/env_steps_to_50", to50),
        ):
            got = [e.value for e in ea.Scalars(tag)] if tag in ea.Tags()["scalars"] else []
            assert got == ([] if np.isnan(want_value) else [np.float32(want_value)])
    root = _accumulator(out).PluginTagToContent("hparams")["_hparams_/experiment"]
    experiment = plugin_data_pb2.HParamsPluginData.FromString(root).experiment
    assert {h.name for h in experiment.hparam_infos} == swept
    assert [m.name.tag for m in experiment.metric_infos] == [
        "hparams/final_success",
        "hparams/env_steps_to_50",
    ]


def test_a_second_export_rewrites_what_the_cells_logged_since(tiny, tmp_path):
    pytest.importorskip("tensorboard")
    suite = tmp_path / "runs" / "tiny"
    shutil.copytree(tiny, suite)
    out = tmp_path / "tb"
    export(suite, tensorboard=out)
    more = [("online", 200, 100, 1, "q1_max", 0.5), ("eval", 200, 100, 1, "eval_success", 0.8)]
    with open(suite / RUNNING / store.METRICS, "a") as fh:  # the running cell logs on
        fh.writelines(f"{p},{g},{e},{ep},{m},{format_value(x)}\n" for p, g, e, ep, m, x in more)
    cut = _csv(suite, "lift__td3-k1__seed0").iloc[:7]  # a resumed cell cut back its metrics
    _write_metrics(suite / "lift__td3-k1__seed0" / store.METRICS, list(cut.itertuples(False)))
    export(suite, tensorboard=out)
    for cell in (RUNNING, "lift__td3-k1__seed0"):
        assert len(list((out / _folder(cell)).glob("events.out.tfevents.*"))) == 1
        _check_scalars(_accumulator(out / _folder(cell)), _csv(suite, cell))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs", "tb"]  # no .new / .old left


def test_an_export_refuses_folders_it_did_not_make(tiny, tmp_path, capsys):
    pytest.importorskip("tensorboard")
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep me")
    assert main(["export", str(tiny), "--tensorboard", str(tmp_path / "mine")]) == 2
    assert "not made by `harness export`" in capsys.readouterr().err
    assert (tmp_path / "mine" / "notes.txt").read_text() == "keep me"
    assert main(["export", str(tiny), "--tensorboard", str(tiny / PENDING)]) == 2
    assert "is one of the run store's cells" in capsys.readouterr().err
    assert (
        main(
            ["export", str(tiny), "--tensorboard", str(tmp_path / "x"), "--wandb"]
            + [str(tmp_path / "x")]
        )
        == 2
    )
    assert "two separate folders" in capsys.readouterr().err
    assert main(["export", str(tiny)]) == 2
    assert "nothing to export" in capsys.readouterr().err


def test_without_the_extras_the_command_says_which_to_install(tiny, tmp_path, monkeypatch, capsys):
    for module in [m for m in sys.modules if m.split(".")[0] in ("tensorboard", "wandb")]:
        monkeypatch.setitem(sys.modules, module, None)  # as if never installed: ImportError
    for module in ("tensorboard", "wandb"):
        monkeypatch.setitem(sys.modules, module, None)
    for flag in ("tensorboard", "wandb"):
        assert main(["export", str(tiny), f"--{flag}", str(tmp_path / flag)]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and f"pip install -e '.[{flag}]'" in err, err
        assert not (tmp_path / flag).exists()  # checked before anything is written


def test_folder_names_are_safe():
    assert safe_name("ubtd3[k_state=2.0]_lift:mh/low_dim_v15_seed0") == (
        "ubtd3[k_state=2.0]_lift_mh_low_dim_v15_seed0"
    )
    assert safe_name("../x y") == "_x_y" and safe_name(".hidden") == "hidden"
    assert len(safe_name("td3[" + "a=1," * 100 + "]")) == 200


# Weights & Biases: the run's .wandb file, read record by record with wandb's own protobufs


def wandb_records(path: Path):
    """The records of a .wandb transaction log (LevelDB log blocks of 32 KiB, each record a
    7-byte header: crc32, length, type FULL/FIRST/MIDDLE/LAST), as wandb.proto Records."""
    from wandb.proto import wandb_internal_pb2

    data = path.read_bytes()
    ident, magic, _version = struct.unpack("<4sHB", data[:7])
    assert ident == b":W&B" and magic == 0xBEE1
    i, chunks = 7, b""
    while i + 7 <= len(data):
        if 32768 - i % 32768 < 7:  # block trailer
            i += 32768 - i % 32768
            continue
        crc, length, kind = struct.unpack("<IHB", data[i : i + 7])
        chunk = data[i + 7 : i + 7 + length]
        i += 7 + length
        if kind == 0:
            break
        assert zlib.crc32(chunk, zlib.crc32(bytes([kind]))) == crc
        chunks += chunk
        if kind in (1, 4):  # FULL or LAST: a whole record
            yield wandb_internal_pb2.Record.FromString(chunks)
            chunks = b""


@pytest.fixture(scope="module")
def wandb_export(tiny, tmp_path_factory):
    pytest.importorskip("wandb")
    out = export(tiny, wandb=tmp_path_factory.mktemp("wb") / "wandb-export")["wandb"]
    runs = {}
    for f in out.glob("offline-run-*/run-*.wandb"):
        records = list(wandb_records(f))
        run = next(r.run for r in records if r.HasField("run"))
        runs[run.display_name] = (run, records)
    return out, runs


def test_wandb_offline_runs_hold_every_metric_and_the_config(tiny, wandb_export):
    _, runs = wandb_export
    assert sorted(runs) == sorted(_cells(tiny))
    manifest = json.loads((tiny / store.MANIFEST).read_text())
    for cell, (run, records) in runs.items():
        label, dataset, _ = _parts(cell)
        assert (run.project, run.run_group, run.job_type) == ("tiny", f"{label} {dataset}", dataset)
        config = {u.key: json.loads(u.value_json) for u in run.config.update}
        config.pop("_wandb")
        assert config == manifest["cells"][cell]["config"]
        got: dict[str, list] = {}
        for r in records:
            if r.HasField("history"):
                row = {
                    "/".join(i.nested_key or [i.key]): json.loads(i.value_json)
                    for i in r.history.item
                }
                for key, value in row.items():
                    if key.split("/")[0] in ("pretrain", "online", "eval"):
                        step = row["grad_step" if key.startswith("pretrain/") else "env_step"]
                        got.setdefault(key, []).append((step, value))
        rows = _csv(tiny, cell)
        assert set(got) == {f"{p}/{m}" for p, m in zip(rows["phase"], rows["metric"])}
        for (phase, metric), want in rows.groupby(["phase", "metric"], sort=False):
            steps, values = zip(*got[f"{phase}/{metric}"])
            want_steps = want["grad_step"] if phase == "pretrain" else want["env_step"]
            assert list(steps) == want_steps.tolist()
            np.testing.assert_array_equal(  # JSON keeps every bit of a float64
                np.array(values, dtype=np.float64), want["value"].to_numpy()
            )
        summary = {}
        for r in records:
            if r.HasField("summary"):
                for u in r.summary.update:
                    summary["/".join(u.nested_key or [u.key])] = json.loads(u.value_json)
        final, to50 = _expected_scores(rows)
        assert summary.get("final_success", np.nan) == final or np.isnan(final)
        assert summary.get("env_steps_to_50", np.nan) == to50 or np.isnan(to50)
        assert np.isnan(final) == ("final_success" not in summary)
        assert summary["status"] == store.read_status(tiny / cell)["status"]


def test_wandb_runs_keep_their_id_across_exports_and_need_no_network(tiny, wandb_export):
    out, runs = wandb_export
    from reports.export import run_id
    from reports.runstore import read_suite_run

    suite = read_suite_run(tiny)
    for cell, (run, _) in runs.items():
        assert run.run_id == run_id(suite, cell)
    listed = subprocess.run(
        [sys.executable, "-m", "wandb", "sync", "--dry-run", str(out)],
        capture_output=True,
        text=True,
        env={**os.environ, "WANDB_MODE": "offline"},
        timeout=120,
    )
    assert f"Would sync {len(runs)} run(s)" in listed.stdout + listed.stderr, listed
