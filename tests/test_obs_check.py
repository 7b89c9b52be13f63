"""Observations are one function of the MuJoCo state: in generated files and online alike."""

import shutil

import h5py
import numpy as np
import pytest

from harness.cli import main
from harness.data.catalogue import DATASET_NAMES
from harness.data.demos import make_dataset
from harness.data.obs_check import check_observations


@pytest.mark.parametrize("name", DATASET_NAMES)
def test_generated_files_match_their_states(name):
    worst, missing, samples = check_observations(make_dataset(name, 2, 0))
    assert samples > 100 and not missing
    assert {k: float(v.max()) for k, v in worst.items()} == pytest.approx(
        dict.fromkeys(worst, 0.0), abs=1e-6
    )


def test_check_finds_a_stale_feature_and_names_its_dims(tmp_path, capsys):
    path = tmp_path / "tampered.hdf5"
    shutil.copy(make_dataset("can-ph", 2, 0), path)
    with h5py.File(path, "r+") as f:
        f["data/demo_0/obs/object"][5, 1] += 0.01  # a lagging Can_to_robot0_eef_pos.y
        for demo in f["data"]:  # a key the task's default obs set switches off, stored as zeros
            n = len(f["data"][demo]["actions"])
            f["data"][demo]["obs"].create_dataset("robot0_joint_pos", data=np.zeros((n, 7)))
    worst, missing, _ = check_observations(path)
    assert worst["object"][1] == pytest.approx(0.01, rel=1e-3)
    assert not missing and worst["robot0_joint_pos"].max() > 0.1  # checked, and found wrong
    assert worst["robot0_eef_pos"].max() <= 1e-6
    assert main(["demos", "check", str(path)]) == 1
    out = capsys.readouterr().out
    assert "object" in out and "MISMATCH in dims 1" in out and "robot0_eef_pos" in out


@pytest.mark.parametrize("name", ["lift", "can"])
def test_step_and_reset_observations_are_recomputable_from_the_state(name):
    from harness.env.tasks import TaskConfig, make_task

    task = make_task(TaskConfig(name=name))
    rng = np.random.default_rng(0)
    obs, _ = task.reset(seed=2)
    observed = [(obs, task.sim_state())]
    for _ in range(30):
        obs = task.step(rng.uniform(-1, 1, 7))[0]
        observed.append((obs, task.sim_state()))
    for obs, state in observed:
        np.testing.assert_array_equal(task.set_sim_state(state), obs)
    task.close()
