"""Reports keep variants apart: seeds are the only thing averaged over (reports/variants.py)."""

import shutil

import pandas as pd
import pytest

from harness import store
from harness.config import to_mapping, write_yaml
from harness.data.demos import resolve_dataset
from harness.run.runner import _write_manifest
from harness.run.suites import load_suite
from reports.report import write_report
from reports.runstore import read_suite_run
from reports.variants import dataset_labels, variant_labels

SUITE = """\
name: variants
base:
  task: {{horizon: 30, hold_steps: 5}}
  budget: {{pretrain_steps: 100, env_steps: 90}}
matrix:
  algorithm: [td3, ubtd3]
  dataset: ["{a}", "{b}"]
  seed: [0, 1]
  ubtd3.k_state: [1.0, 2.0]
"""


def _fake_run(suite, root):
    """A run store as the runner leaves it, with made-up metrics: each cell's test success is a
    code of its variant (file a/b, algorithm, k_state), identical across its seeds."""
    suite_dir = root / suite.name
    suite_dir.mkdir(parents=True)
    _write_manifest(suite, suite_dir)
    expected = {}
    for cell in suite.cells:
        d = suite_dir / cell.id
        d.mkdir()
        write_yaml(d / store.CONFIG, to_mapping(cell.config))
        store.write_status(d, status="done", env_step=90, grad_step=190)
        code = (0.5 if "/b/" in cell.config.dataset else 0.0) + (
            0.25 if cell.config.algorithm == "ubtd3" else 0.0
        )
        code += 0.125 if cell.config.learner["k_state"] == 2.0 else 0.0
        expected[cell.id] = code
        rows = ["phase,grad_step,env_step,episode,metric,value"]
        for ep, frac in ((0, 0.0), (3, 1.0)):
            rows.append(f"eval,{100 + ep * 30},{ep * 30},{ep},eval_success,{code * frac}")
            rows.append(f"eval,{100 + ep * 30},{ep * 30},{ep},eval_return,{10 * code * frac}")
        (d / store.METRICS).write_text("\n".join(rows) + "\n")
    return suite_dir, expected


@pytest.fixture(scope="module")
def two_files_same_name(tmp_path_factory):
    root = tmp_path_factory.mktemp("variants")
    for folder, name in (("a", "lift-ph"), ("b", "can-ph")):
        (root / folder).mkdir()
        shutil.copy(resolve_dataset(name, 2), root / folder / "low_dim_v15.hdf5")
    (root / "s.yaml").write_text(
        SUITE.format(a=root / "a" / "low_dim_v15.hdf5", b=root / "b" / "low_dim_v15.hdf5")
    )
    return root, load_suite(root / "s.yaml")


def test_two_files_of_one_name_and_a_k_state_sweep_never_merge(two_files_same_name, tmp_path):
    root, suite = two_files_same_name
    assert len(suite.cells) == 2 * 3 * 2  # td3 once per file and seed, ubtd3 per k_state
    suite_dir, expected = _fake_run(suite, tmp_path / "runs")
    out = write_report(suite_dir, tmp_path / "report")
    cells = pd.read_csv(out / "cells.csv", keep_default_na=False)
    summary = pd.read_csv(out / "summary.csv", keep_default_na=False)
    assert len(summary) == 6 and (summary["cells"] == 2).all()  # 3 variants x 2 files, 2 seeds each
    assert (
        summary["dataset"].nunique() == 2
        and summary["dataset"].isin(["lift:low_dim_v15", "can:low_dim_v15"]).all()
    )
    assert set(summary["label"]) == {"td3", "ubtd3[k_state=1.0]", "ubtd3[k_state=2.0]"}
    for _, row in summary.iterrows():  # each row is its own two seeds, nothing else
        members = cells[(cells["label"] == row["label"]) & (cells["dataset"] == row["dataset"])]
        assert len(members) == 2 and sorted(members["seed"]) == [0, 1]
        assert {expected[c] for c in members["cell"]} == {row["final_success_mean"]}
        assert row["final_success_sd"] == 0.0
    html = (out / "index.html").read_text()
    assert "ubtd3[k_state=2.0]" in html and "low_dim_v15" in html


def test_a_dataset_label_names_one_file():
    configs = {
        "x": {"dataset": "/data/lift/ph/low_dim_v15.hdf5", "task": {"name": "lift"}},
        "y": {"dataset": "/data/lift/mh/low_dim_v15.hdf5", "task": {"name": "lift"}},
        "z": {"dataset": "/data/can/ph/low_dim_v15.hdf5", "task": {"name": "pickplacecan"}},
        "g": {"dataset": "lift-mg", "task": {"name": "lift"}},
        "o": {"dataset": None, "task": {"name": "lift"}},
        "s": {"dataset": "/elsewhere/own.hdf5", "task": {"name": "lift"}},
    }
    labels = dataset_labels(configs)
    assert labels == {
        "x": "lift:ph/low_dim_v15",
        "y": "lift:mh/low_dim_v15",
        "z": "pickplacecan:low_dim_v15",
        "g": "lift-mg",
        "o": "online",
        "s": "lift:own",
    }


def test_variant_labels_name_what_differs_and_nothing_else():
    base = {
        "algorithm": "td3",
        "dataset": "lift-mg",
        "seed": 0,
        "budget": {"pretrain_steps": 1000, "env_steps": 5},
        "learner": {"k_state": 1.0},
    }
    configs = {
        "a0": base,
        "a1": {**base, "seed": 1},
        "b0": {**base, "budget": {"pretrain_steps": 0, "env_steps": 5}},
        "u0": {**base, "algorithm": "ubtd3", "learner": {"k_state": 2.0}},
    }
    labels = variant_labels(configs, dataset_labels(configs))
    assert labels == {
        "a0": "pretrain_steps=1000",
        "a1": "pretrain_steps=1000",
        "b0": "pretrain_steps=0",
        "u0": "",
    }
    bounds = {  # lists as a suite writes them
        "c0": {**base, "algorithm": "calql", "learner": {"target_bounds": None}},
        "c1": {**base, "algorithm": "calql", "learner": {"target_bounds": [0.0, 1.0]}},
    }
    assert variant_labels(bounds, dataset_labels(bounds)) == {
        "c0": "target_bounds=None",
        "c1": "target_bounds=[0.0, 1.0]",
    }
    same_text = {
        "n": {**base, "x": None},
        "s": {**base, "x": "None"},
        "s1": {**base, "x": "None", "seed": 1},
    }
    labels = variant_labels(same_text, dataset_labels(same_text))
    # configs differ: labels do too
    assert labels == {"n": "x=None", "s": "x=None#2", "s1": "x=None#2"}


SHARED = """\
name: shared
base:
  dataset: lift-mg
  dataset_demos: 4
  learner: {bc_alpha: 2.5}
  task: {horizon: 30, hold_steps: 5}
  budget: {pretrain_steps: 100, env_steps: 90}
matrix:
  algorithm: [td3, ubtd3]
  seed: [0, 1]
  ubtd3.k_state: [2.0]
include:
  - {algorithm: btd3, seed: 0}
  - {algorithm: btd3, seed: 0, learner.bc_alpha: null}
"""


def test_a_learner_key_every_cell_shares_is_in_the_label(tmp_path):
    """A key the suite sets on all of an algorithm's cells varies nowhere, yet makes the
    variant: `ubtd3` with TD3+BC's actor term must not read as the thesis' ubtd3."""
    (tmp_path / "s.yaml").write_text(SHARED)
    suite = load_suite(tmp_path / "s.yaml")
    sets = {c.id: c.learner_set for c in suite.cells}
    assert sets["td3__seed0"] == {"bc_alpha": 2.5}
    assert sets["ubtd3__k_state=2.0__seed1"] == {"bc_alpha": 2.5, "k_state": 2.0}  # its preset's
    assert sets["btd3__seed0__1"] == {}  # set, but to the preset's own value
    suite_dir, _ = _fake_run(suite, tmp_path / "runs")
    run = read_suite_run(suite_dir)
    labels = run.cells.set_index("cell")["label"].to_dict()
    assert labels == {
        "td3__seed0": "td3[bc_alpha=2.5]",
        "td3__seed1": "td3[bc_alpha=2.5]",
        "ubtd3__k_state=2.0__seed0": "ubtd3[bc_alpha=2.5,k_state=2.0]",
        "ubtd3__k_state=2.0__seed1": "ubtd3[bc_alpha=2.5,k_state=2.0]",
        "btd3__seed0": "btd3[bc_alpha=2.5]",
        "btd3__seed0__1": "btd3[bc_alpha=None]",
    }
    # a store whose manifest predates learner_set: the varying keys alone, as before
    assert variant_labels(run.configs, {c: "g" for c in labels}) == {
        **{c: "" for c in labels if not c.startswith("btd3")},
        "btd3__seed0": "bc_alpha=2.5",
        "btd3__seed0__1": "bc_alpha=None",
    }


def test_a_learner_key_set_alike_on_every_cell_is_said_once_in_the_header(tmp_path):
    """`hidden: [64, 64]` in base.learner sets every cell apart from its preset alike: the
    report's header says it once and no label repeats it; a key set on some cells only stays
    in theirs."""
    from reports.report import _describe

    text = SHARED.replace("learner: {bc_alpha: 2.5}", "learner: {bc_alpha: 2.5, hidden: [64, 64]}")
    (tmp_path / "s.yaml").write_text(text)
    suite = load_suite(tmp_path / "s.yaml")
    suite_dir, _ = _fake_run(suite, tmp_path / "runs")
    run = read_suite_run(suite_dir)
    assert run.shared_learner == {"hidden": [64, 64]}
    labels = run.cells.set_index("cell")["label"].to_dict()
    assert labels["td3__seed0"] == "td3[bc_alpha=2.5]"  # not td3[bc_alpha=2.5,hidden=[64, 64]]
    assert labels["btd3__seed0__1"] == "btd3[bc_alpha=None]"
    assert "Every cell's learner: hidden=[64, 64] (said here once, in no label)." in _describe(
        run, run.cells
    )
    one = run.cells.iloc[:1]  # a store published with one cell finished
    assert any(line.startswith("1 cell (") for line in _describe(run, one))


def test_an_observation_set_reads_as_its_preset_and_what_it_drops_or_adds():
    from harness.obs_presets import OBS_PRESETS

    thesis = list(OBS_PRESETS["thesis"]["lift"])
    base = {"algorithm": "btd3", "dataset": "lift-mh", "seed": 0, "task": {"name": "lift"}}
    configs = {
        "full": {**base, "task": {"name": "lift", "obs_keys": thesis}},
        "less": {**base, "task": {"name": "lift", "obs_keys": thesis[:-1]}},
        "more": {**base, "task": {"name": "lift", "obs_keys": [*thesis, "robot0_eef_pos"]}},
        "mimic": {
            **base,
            "task": {"name": "lift", "obs_keys": list(OBS_PRESETS["robomimic"]["lift"])},
        },
        "odd": {**base, "task": {"name": "lift", "obs_keys": ["cube_pos"]}},
        "shuffled": {**base, "task": {"name": "lift", "obs_keys": thesis[::-1]}},
    }
    labels = variant_labels(configs, dataset_labels(configs))
    assert labels["full"] == "obs_keys=thesis"
    assert labels["less"] == f"obs_keys=thesis-{thesis[-1]}"
    assert labels["more"] == "obs_keys=thesis+robot0_eef_pos"
    assert labels["mimic"] == "obs_keys=robomimic"
    assert labels["odd"] == "obs_keys=[cube_pos]"  # shorter as the list itself
    assert labels["shuffled"] == "obs_keys=[" + ", ".join(thesis[::-1]) + "]"  # not the preset
    assert len(set(labels.values())) == len(labels)
