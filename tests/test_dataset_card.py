"""The dataset card, generated files' filter keys, the calibrated demonstrators' traits, and the
action replay check."""

import json
import subprocess
import sys

import h5py
import numpy as np
import pytest

from harness.data.action_replay import replay_actions
from harness.data.datasets import DIGEST_ATTR, dataset_facts, load_demonstrations, write_dataset
from harness.data.demos import OPERATORS, filter_masks, generate, grasp_yaw_error
from harness.dataset_card import PUBLIC, card_rows, measured_bc, render
from harness.env.tasks import DEFAULT_OBS_KEYS
from harness.errors import HarnessError

KEYS = DEFAULT_OBS_KEYS


def _quat_of_yaw(yaw: float) -> np.ndarray:
    """(x, y, z, w) of a rotation by `yaw` about z."""
    return np.array([0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)])


def test_grasp_yaw_error_takes_the_nearest_face_of_a_cube():
    down = np.array([1.0, 0.0, 0.0, 0.0])  # gripper pointing down: x axis kept, yaw 0
    assert grasp_yaw_error(_quat_of_yaw(0.5), down, np.pi / 2) == pytest.approx(0.5)
    # 1.2 rad is nearer the next face: turn 1.2 - pi/2 = -0.3708 rad.
    assert grasp_yaw_error(_quat_of_yaw(1.2), down, np.pi / 2) == pytest.approx(1.2 - np.pi / 2)
    assert grasp_yaw_error(_quat_of_yaw(-3.0), _quat_of_yaw(0.1), np.pi / 2) == pytest.approx(
        -3.0 - 0.1 + np.pi
    )


def test_masks_split_every_demo_once_and_group_the_operators():
    operators = [OPERATORS[i * 6 // 300].name for i in range(300)]
    m = filter_masks("mh", operators, seed=0)
    names = {f"demo_{i}" for i in range(300)}
    assert set(m["train"]) | set(m["valid"]) == names and not set(m["train"]) & set(m["valid"])
    assert len(m["valid"]) == 30 and len(m["20_percent"]) == 60 and len(m["50_percent"]) == 150
    assert set(m["20_percent_train"]) | set(m["20_percent_valid"]) == set(m["20_percent"])
    # Tiers by operator: worse_1/worse_2 are demos 0-99, better 200-299.
    assert m["worse"] == [f"demo_{i}" for i in range(100)]
    assert m["better_operator_2"] == [f"demo_{i}" for i in range(250, 300)]
    assert set(m["worse_better"]) == set(m["worse"]) | set(m["better"])
    assert set(PUBLIC["lift-mh"].filter_keys) <= set(m)
    ph = filter_masks("ph", ["proficient"] * 200, seed=0)
    assert set(ph) == set(PUBLIC["lift-ph"].filter_keys)  # no tier keys on a ph file


@pytest.fixture(scope="module")
def small_mh(tmp_path_factory):
    """12 generated lift-mh demos (2 per operator) written as `harness demos make` writes them."""
    episodes, env_args, attrs = generate("lift-mh", 12, seed=0)
    masks = filter_masks("mh", [e.attrs["operator"] for e in episodes], 0)
    path = tmp_path_factory.mktemp("card") / "lift-mh.hdf5"
    return write_dataset(path, episodes, env_args, attrs, masks), episodes


def test_operators_turn_to_the_cube_and_tiers_are_ordered_by_length(small_mh):
    path, episodes = small_mh
    yaw_actions = np.concatenate([e.actions[:, 5] for e in episodes])
    assert np.abs(yaw_actions).max() > 0.05  # they turn the gripper (v3 never did)
    # roll and pitch: a tremor and its correction back to upright, small beside the yaw turns
    tilt = np.concatenate([e.actions[:, 3:5] for e in episodes])
    assert 0 < np.abs(tilt).std() < np.abs(yaw_actions).max()
    facts = dataset_facts(load_demonstrations(path, KEYS), path)
    tiers = facts["tiers"]
    assert set(tiers) == {"better", "okay", "worse"} and all(
        t["demos"] == 4 for t in tiers.values()
    )
    assert tiers["better"]["mean_length"] < tiers["worse"]["mean_length"]
    assert facts["generator"] == "lift-mh" and facts["generator_version"] == 4


def test_a_filter_key_selects_its_demos_and_an_empty_or_missing_one_names_the_keys(small_mh):
    path, _ = small_mh
    better = load_demonstrations(path, KEYS, filter_key="better")
    assert better.demo_names == tuple(f"demo_{i}" for i in range(8, 12))
    with pytest.raises(HarnessError, match=r"no filter key 'best'.*available: 20_percent"):
        load_demonstrations(path, KEYS, filter_key="best")
    copy = path.with_name("empty-mask.hdf5")
    copy.write_bytes(path.read_bytes())
    with h5py.File(copy, "a") as f:
        f.create_dataset("mask/nobody", data=np.array([b"demo_99"]))
        del f["data"].attrs[DIGEST_ATTR]  # a user's edit: no longer our generator's file
    with pytest.raises(HarnessError, match=r"'nobody' selects no demonstration.*available:"):
        load_demonstrations(copy, KEYS, filter_key="nobody")


def test_card_rows_put_ours_beside_the_public_figures():
    facts = {
        "demos": 200,
        "samples": 9_749,
        "mean_length": 48.7,
        "length_sd": 6.4,
        "length_min": 38,
        "length_max": 67,
        "success_rate": 1.0,
        "tiers": None,
        "filter_keys": ["train", "valid"],
    }
    bc = {"success": 0.98, "seeds": 3, "source": "suites/dataset-fidelity.yaml"}
    replay = {"recorded_success": 10, "replay_success": 9, "engine": "fast"}
    rows = {r[0]: r[1:] for r in card_rows(facts, PUBLIC["lift-ph"], bc, replay)}
    assert rows["samples"] == ("9,749", "9,666")
    assert rows["lengths"] == ("mean 48.7 (sd 6.4), 38-67", "mean 48.3 (sd 6.1), 36-64")
    assert "lacks 20_percent" in rows["filter keys"][1]
    assert rows["BC success"][0].startswith("98.0% (3 seeds")
    assert rows["BC success"][1].startswith("100.0% (robomimic Table 1, horizon 400")
    assert rows["action replay"][0].startswith("9 of 10 successful demos succeed again (90%")
    text = render("t", card_rows(facts, None), with_public=False)
    assert "public" not in text and "not measured" in text  # a file of one's own stands alone


def test_measured_bc_is_read_only_for_its_generator_version(tmp_path):
    path = tmp_path / "bc.json"
    path.write_text(json.dumps({"lift-ph": {"generator_version": 4, "success": 1.0}}))
    assert measured_bc(path, "lift-ph", 4) == {"generator_version": 4, "success": 1.0}
    assert measured_bc(path, "lift-ph", 3) is None and measured_bc(path, "lift-mh", 4) is None
    assert measured_bc(tmp_path / "none.json", "lift-ph", 4) is None


def test_replayed_actions_succeed_again_on_both_steps(small_mh):
    path, _ = small_mh
    for engine in ("fast", "robosuite"):
        r = replay_actions(path, max_demos=3, engine=engine)
        assert (r.replayed, r.recorded_success, r.replay_success) == (3, 3, 3)
        assert r.max_state_gap < 0.05  # the controller re-anchored; 0.44 without (measured)


def test_card_cli_prints_the_card_and_refuses_a_foreign_public_name(small_mh):
    path, _ = small_mh
    run = [sys.executable, "-m", "harness.cli", "demos", "card", str(path), "--replay", "2"]
    out = subprocess.run(run, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "beside the public robomimic lift-mh" in out.stdout
    assert "2 of 2 successful demos succeed again" in out.stdout
    assert "better: 4 demos" in out.stdout
    # the controller as recorded beside robosuite's default (the public v1.5 files: world frame)
    assert 'input_ref_frame: "world" (robosuite\'s default: "base")' in out.stdout
    bad = subprocess.run(
        [*run[:5], str(path), "--like", "lift-xx"], capture_output=True, text=True, timeout=300
    )
    assert bad.returncode != 0 and "Traceback" not in bad.stderr
    assert "--like 'lift-xx': not a public dataset" in bad.stderr


def test_upright_correction_points_the_gripper_back_down_and_grasp_turn_is_continuous():
    from harness.data.demos import grasp_turn, upright_correction

    assert np.allclose(upright_correction(np.array([1.0, 0.0, 0.0, 0.0])), 0.0)  # straight down
    # Turned 0.1 rad about world y from pointing down: the correction turns it back about -y,
    # by sin(0.1).
    tilt = 0.1
    down = np.array([1.0, 0.0, 0.0, 0.0])
    about_y = np.array([0.0, np.sin(tilt / 2), 0.0, np.cos(tilt / 2)])

    def mul(a, b):  # (x, y, z, w) quaternion product a * b
        ax, ay, az, aw = a
        bx, by, bz, bw = b
        return np.array(
            [
                aw * bx + ax * bw + ay * bz - az * by,
                aw * by - ax * bz + ay * bw + az * bx,
                aw * bz + ax * by - ay * bx + az * bw,
                aw * bw - ax * bx - ay * by - az * bz,
            ]
        )

    roll, pitch = upright_correction(mul(about_y, down))
    assert roll == pytest.approx(0.0, abs=1e-12) and pitch == pytest.approx(-np.sin(tilt))
    # All of a small misalignment, none at the diagonal, continuous between.
    assert grasp_turn(0.3) == pytest.approx(0.3) and grasp_turn(np.pi / 4) == pytest.approx(0.0)
    xs = np.linspace(-np.pi / 4, np.pi / 4, 2001)
    assert np.abs(np.diff([grasp_turn(x) for x in xs])).max() < 0.01


def test_the_best_mg_checkpoint_lifts_cubes_it_never_turns_to():
    """mg policies never turn the gripper; they must not wait for the cube's yaw to line up
    (v4's first draft did, and its lift-mg hovered over 6 of 6 of these cubes)."""
    from harness.data.demos import MG_LENGTH, checkpoint_style, rollout
    from harness.env.tasks import TaskConfig, default_env_args, make_task

    task = make_task(
        TaskConfig(name="lift", horizon=10_000, hold_steps=10_000), default_env_args("Lift")
    )
    rng = np.random.default_rng(0)
    task.reset(seed=3)
    ok = []
    for i in range(6):
        if i:
            task.reset()
        ok.append(rollout(task, checkpoint_style(4, 5), rng, MG_LENGTH, fixed_length=True)[1])
    task.close()
    assert all(ok)


def test_fidelity_evidence_keeps_robomimics_protocol_rows_and_the_card_reads_them(tmp_path):
    import pandas as pd

    from reports.fidelity import write_evidence

    table = pd.DataFrame(
        [
            {
                "dataset": "lift-mh",
                "protocol": "horizon 500, success held 1",
                "version": 4,
                "seeds": "2/3",
                "best_success_per_seed": "0.88 / 0.92",
                "mean": 0.9,
            },
            {
                "dataset": "lift-mh",
                "protocol": "horizon 200, success held 20",
                "version": 4,
                "seeds": "3/3",
                "best_success_per_seed": "0.5 / 0.6 / 0.7",
                "mean": 0.6,
            },
            {
                "dataset": "can-mg",
                "protocol": "horizon 400, success held 1",
                "version": None,
                "seeds": "0/3",
                "best_success_per_seed": "–",
                "mean": float("nan"),
            },
        ]
    )
    path = write_evidence(table, tmp_path / "fid", "suites/dataset-fidelity.yaml")
    entry = measured_bc(path, "lift-mh", 4)
    assert entry["success"] == 0.9 and entry["seeds"] == 2  # the thesis' protocol is not Table 1's
    assert measured_bc(path, "can-mg", None) is None  # nothing finished: no figure
    assert (tmp_path / "fid" / "fidelity.csv").read_text().count("\n") == 4


def test_fidelity_evidence_never_writes_over_a_file_it_did_not_make(tmp_path):
    import pandas as pd

    from harness.errors import HarnessError
    from reports.fidelity import write_evidence

    table = pd.DataFrame(
        [
            {
                "dataset": "lift-ph",
                "protocol": "horizon 400, success held 1",
                "version": 4,
                "seeds": "1/3",
                "best_success_per_seed": "1.00",
                "mean": 1.0,
            }
        ]
    )
    folder = tmp_path / "fid"
    write_evidence(table, folder, "suites/dataset-fidelity.yaml")
    write_evidence(table, folder, "suites/dataset-fidelity.yaml")  # its own: rewritten
    (folder / "fidelity.csv").write_text("someone's notes\n")
    with pytest.raises(HarnessError, match=r"--write .*fidelity.csv: exists and was not made"):
        write_evidence(table, folder, "suites/dataset-fidelity.yaml")
    assert (folder / "fidelity.csv").read_text() == "someone's notes\n"
    (folder / "bc.json").write_text('{"x": 1}\n')
    with pytest.raises(HarnessError, match="bc.json: exists and was not made"):
        write_evidence(table, folder, "suites/dataset-fidelity.yaml", force=False)
    assert (folder / "bc.json").read_text() == '{"x": 1}\n'  # checked before anything is written
    write_evidence(table, folder, "suites/dataset-fidelity.yaml", force=True)
    assert (folder / "fidelity.csv").read_text().startswith("dataset,")
