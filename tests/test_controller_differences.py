"""A dataset file's controller settings: where they differ from robosuite's default, key by key
(harness/env/controller_differences.py, written into the cell's train.log), and a robosuite
error while building the env from them is one line naming the file and the key."""

from __future__ import annotations

import copy
import json
import shutil

import h5py
import pytest

from harness.cli import main
from harness.data.datasets import COMPLETE_ATTR, DIGEST_ATTR, GENERATOR_ATTR
from harness.data.demos import make_dataset
from harness.env.controller_differences import controller_differences
from harness.env.tasks import default_env_args

ARM = "controller_configs.body_parts.right"


def test_the_datasets_controller_differs_from_robosuites_default_in_its_frame_only():
    """The public v1.5 files' controller (ours too) is robosuite's BASIC Panda default but for
    the world frame of its input."""
    assert controller_differences(default_env_args("Lift")) == [
        f'{ARM}.input_ref_frame: "world" (robosuite\'s default: "base")'
    ]


def test_each_kind_of_difference_is_one_line_naming_its_key():
    args = copy.deepcopy(default_env_args("PickPlaceCan"))
    arm = args["env_kwargs"]["controller_configs"]["body_parts"]["right"]
    arm["input_ref_frame"] = "base"  # as robosuite's: no line
    arm["kp"] = 300
    del arm["ramp_ratio"]
    arm["gripper"] = {"typ": "GRIP"}
    assert controller_differences(args) == [
        f"{ARM}.kp: 300 (robosuite's default: 150)",
        f'{ARM}.gripper.typ: "GRIP", a key robosuite\'s default does not have (it has: type)',
        f'{ARM}.gripper.type: not set (robosuite\'s default: "GRIP")',
        f"{ARM}.ramp_ratio: not set (robosuite's default: 0.2)",
    ]
    parts = args["env_kwargs"]["controller_configs"]["body_parts"]
    parts["rihgt"] = parts.pop("right")
    [line] = controller_differences(args)
    assert line == (
        "controller_configs.body_parts.rihgt: {17 keys}, a key robosuite's default does not "
        "have (it has: right, left, torso, head, base, legs)"
    )
    del args["env_kwargs"]["controller_configs"]
    assert controller_differences(args) == []  # robosuite builds its own default


@pytest.fixture(scope="module")
def foreign_file(tmp_path_factory):
    """A generated file made to look like one we did not write (no generator attrs), with its
    arm's body-part name mangled in env_args."""
    path = tmp_path_factory.mktemp("foreign") / "mangled.hdf5"
    shutil.copy(make_dataset("lift-ph", 2, 0), path)
    with h5py.File(path, "r+") as f:
        data = f["data"]
        for attr in (GENERATOR_ATTR, DIGEST_ATTR, COMPLETE_ATTR):
            if attr in data.attrs:
                del data.attrs[attr]
        env_args = json.loads(data.attrs["env_args"])
        parts = env_args["env_kwargs"]["controller_configs"]["body_parts"]
        parts["rihgt"] = parts.pop("right")
        data.attrs["env_args"] = json.dumps(env_args)
    return path


def test_a_robosuite_key_error_is_one_line_naming_the_file_and_the_key(
    foreign_file, tiny_config, tmp_path, capsys
):
    config = tiny_config(dataset=str(foreign_file))
    assert main(["train", str(config), "--out", str(tmp_path / "cell")]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert err.count("\n") == 0 and "Traceback" not in err, err
    assert str(foreign_file) in err and "'right'" in err, err
    assert "controller_configs.body_parts.rihgt" in err, err
    # the differences went to the cell's log (the runner sends a cell's stdout to train.log)
    assert "controller_configs.body_parts.rihgt" in captured.out, captured.out
