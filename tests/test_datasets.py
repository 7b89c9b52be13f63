"""robomimic HDF5 reading, writing and validation; the scripted demonstrators."""

import json
import os
import threading
from pathlib import Path

import h5py
import numpy as np
import pytest

from harness.data import demos as demos_mod
from harness.data.catalogue import generator_version
from harness.data.datasets import Episode, dataset_facts, load_demonstrations, write_dataset
from harness.data.demos import generate, make_dataset
from harness.env.tasks import DEFAULT_OBS_KEYS, TaskConfig, default_env_args, make_task
from harness.errors import HarnessError

KEYS = DEFAULT_OBS_KEYS


@pytest.fixture(scope="module")
def lift_ph(tmp_path_factory):
    episodes, env_args, attrs = generate("lift-ph", 3, seed=0)
    path = write_dataset(tmp_path_factory.mktemp("ds") / "lift-ph.hdf5", episodes, env_args, attrs)
    return path, episodes


def _snapshot(folder: Path) -> dict:
    return {p.name: (p.stat().st_size, p.stat().st_mtime_ns) for p in folder.iterdir()}


def test_round_trip_reads_back_what_was_written(lift_ph):
    path, episodes = lift_ph
    d = load_demonstrations(path, KEYS)
    obs = np.concatenate([np.concatenate([e.obs[k] for k in KEYS], axis=1) for e in episodes])
    nobs = np.concatenate([np.concatenate([e.next_obs[k] for k in KEYS], axis=1) for e in episodes])
    np.testing.assert_array_equal(d.transitions.obs, obs.astype(np.float32))
    np.testing.assert_array_equal(d.transitions.next_obs, nobs.astype(np.float32))
    np.testing.assert_array_equal(
        d.transitions.actions, np.concatenate([e.actions for e in episodes]).astype(np.float32)
    )
    np.testing.assert_array_equal(
        d.transitions.dones, (d.transitions.rewards > 0).astype(np.float32)
    )
    assert d.demo_success.all() and d.transitions.obs.shape[1] == 19
    assert list(d.demo_lengths) == [len(e.actions) for e in episodes]
    assert d.env_args["env_name"] == "Lift"
    with h5py.File(path) as f:
        assert f["data"].attrs["total"] == sum(len(e.actions) for e in episodes)
        assert "model_file" in f["data/demo_0"].attrs and f["data/demo_0/states"].shape[1] == 32


def test_statistics_and_bounding_box(lift_ph):
    d = load_demonstrations(lift_ph[0], KEYS)
    t = d.transitions
    both = np.concatenate([t.obs, t.next_obs])
    np.testing.assert_array_equal(d.box.obs_min, both.min(0))
    np.testing.assert_array_equal(d.box.act_max, t.actions.max(0))
    assert (d.obs_std > 0).all()
    np.testing.assert_allclose(d.obs_mean, t.obs.mean(0), rtol=1e-5, atol=1e-6)


def test_restoring_states_reproduces_observations(lift_ph):
    path, episodes = lift_ph
    task = make_task(TaskConfig(name="lift"), default_env_args("Lift"))
    try:
        ep = episodes[1]
        for t in (0, len(ep.actions) // 2, len(ep.actions) - 1):
            obs = task.set_sim_state(ep.states[t])
            expected = np.concatenate([ep.obs[k][t] for k in KEYS])
            np.testing.assert_allclose(obs, expected, atol=1e-5)
    finally:
        task.close()


def test_the_arrays_digest_names_the_data_and_nothing_else(tmp_path):
    """Two files of the same demos whose attributes differ (as the generation's speed and the
    install's asset paths do between machines): other content digests, one arrays digest; one
    action changed by a float32 ulp: another arrays digest."""
    episodes, env_args, attrs = generate("lift-ph", 1, seed=0)
    a = write_dataset(tmp_path / "a.hdf5", episodes, env_args, attrs)
    b = write_dataset(tmp_path / "b.hdf5", episodes, env_args, {**attrs, "steps_per_second": 1.0})
    x = np.float32(episodes[0].actions[3, 0])  # the learner reads float32
    episodes[0].actions[3, 0] = np.nextafter(x, np.float32(2.0))
    c = write_dataset(tmp_path / "c.hdf5", episodes, env_args, attrs)
    facts = [dataset_facts(load_demonstrations(p, KEYS), p) for p in (a, b, c)]
    assert facts[0]["sha256"] != facts[1]["sha256"]
    assert facts[0]["arrays_sha256"] == facts[1]["arrays_sha256"] != facts[2]["arrays_sha256"]


def test_same_seed_same_data():
    a, _, _ = generate("lift-ph", 2, seed=4)
    b, _, _ = generate("lift-ph", 2, seed=4)
    c, _, _ = generate("lift-ph", 2, seed=5)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.actions, y.actions)
        np.testing.assert_array_equal(x.obs["object"], y.obs["object"])
    assert not np.array_equal(a[0].obs["object"][0], c[0].obs["object"][0])


def test_multi_human_has_six_operators_all_successful():
    episodes, _, attrs = generate("lift-mh", 6, seed=0)
    assert [e.attrs["operator"] for e in episodes] == [s.name for s in demos_mod.OPERATORS]
    assert all(e.rewards.max() > 0 for e in episodes)
    assert attrs["attempts"] >= 6
    # Worse operators are slower than better ones (speed varies by operator).
    lengths = [len(e.actions) for e in episodes]
    assert np.mean(lengths[:2]) > np.mean(lengths[-2:])


def test_machine_generated_is_fixed_length_checkpoints():
    episodes, _, _ = generate("lift-mg", 5, seed=0)
    assert all(len(e.actions) == demos_mod.MG_LENGTH for e in episodes)
    assert [e.attrs["operator"] for e in episodes] == [f"checkpoint_{i}" for i in range(5)]


class _Killed(Exception):
    pass


@pytest.mark.parametrize("name", ["lift-mg", "can-mg"])
def test_a_killed_generation_resumes_to_the_same_episodes(tmp_path, name):
    """Killed after 2 of 3 demos, then called again with the same folder: the episodes are those
    of one uninterrupted call, bit for bit (the placement RNG and the scripted picker's RNG both
    continue where they stopped)."""
    whole, _, whole_attrs = generate(name, 3, seed=7)

    def kill_after_two(done, total, steps, elapsed):
        if done == 2:
            raise _Killed

    partial = tmp_path / "partial"
    with pytest.raises(_Killed):
        generate(name, 3, seed=7, progress=kill_after_two, partial=partial, save_every_s=0.0)
    assert [p.name for p in sorted(partial.iterdir())] == ["chunk-000001.pt", "chunk-000002.pt"]
    resumed, _, attrs = generate(name, 3, seed=7, partial=partial)
    assert attrs["attempts"] == whole_attrs["attempts"]
    for a, b in zip(whole, resumed, strict=True):
        for key in a.obs:
            np.testing.assert_array_equal(a.obs[key], b.obs[key])
            np.testing.assert_array_equal(a.next_obs[key], b.next_obs[key])
        for field_name in ("actions", "rewards", "dones", "states"):
            np.testing.assert_array_equal(getattr(a, field_name), getattr(b, field_name))
        assert a.attrs == b.attrs and a.model_file == b.model_file


def test_make_dataset_clears_its_partial_folder_once_written(tmp_path, monkeypatch):
    monkeypatch.setenv("HARNESS_CACHE", str(tmp_path))
    path = make_dataset("lift-mg", 2, seed=3)
    assert path.exists() and not demos_mod.partial_dir(path).exists()


def test_a_partial_folder_with_a_missing_chunk_is_refused_in_one_line(tmp_path):
    partial = tmp_path / "partial"
    with pytest.raises(_Killed):
        generate(
            "lift-mg",
            3,
            seed=7,
            progress=lambda done, *_: (_ for _ in ()).throw(_Killed) if done == 2 else None,
            partial=partial,
            save_every_s=0.0,
        )
    (partial / "chunk-000001.pt").unlink()
    with pytest.raises(HarnessError, match="delete .* to generate afresh"):
        generate("lift-mg", 3, seed=7, partial=partial)


def _minimal_public_like(path: Path, n_demos=3, T=5, dones_mark_last=True):
    """A hand-built file shaped like lift/mh/low_dim_v15.hdf5: extra keys robosuite 1.5.1 does not
    produce (robot0_eef_vel_lin), none of those it adds (robot0_joint_acc), a train/valid mask."""
    rng = np.random.default_rng(0)
    dims = {
        "object": 10,
        "robot0_eef_pos": 3,
        "robot0_eef_quat": 4,
        "robot0_gripper_qpos": 2,
        "robot0_eef_vel_lin": 3,
    }
    with h5py.File(path, "w") as f:
        data = f.create_group("data")
        data.attrs["env_args"] = json.dumps(
            {"env_name": "Lift", "env_version": "1.5.1", "type": 1, "env_kwargs": {}}
        )
        data.attrs["total"] = n_demos * T
        for i in range(n_demos):
            g = data.create_group(f"demo_{i}")
            g.attrs["num_samples"] = T
            for grp in ("obs", "next_obs"):
                for k, dim in dims.items():
                    g.create_dataset(f"{grp}/{k}", data=rng.normal(size=(T, dim)))
            g.create_dataset("actions", data=rng.uniform(-1, 1, size=(T, 7)))
            rewards = np.zeros(T)
            rewards[-2:] = 1.0
            g.create_dataset("rewards", data=rewards)
            dones = np.zeros(T, dtype=np.int64)
            dones[-1] = 1
            g.create_dataset("dones", data=dones)
            g.create_dataset("states", data=rng.normal(size=(T, 32)))
        f.create_dataset("mask/train", data=np.array([b"demo_0", b"demo_2"]))
        f.create_dataset("mask/valid", data=np.array([b"demo_1"]))


def test_reader_accepts_public_shaped_file_and_filter_key(tmp_path):
    path = tmp_path / "low_dim_v15.hdf5"
    _minimal_public_like(path)
    d = load_demonstrations(path, KEYS)
    assert len(d.transitions) == 15 and d.transitions.obs.shape[1] == 19
    # done is recomputed as reward > 0: both success steps are terminal, not only the last step.
    assert (
        d.transitions.dones.reshape(3, 5)[:, -2:].all()
        and not d.transitions.dones.reshape(3, 5)[:, :3].any()
    )
    train = load_demonstrations(path, KEYS, filter_key="train")
    assert train.demo_names == ("demo_0", "demo_2")
    with pytest.raises(HarnessError, match="no filter key 'test'.*available: train, valid"):
        load_demonstrations(path, KEYS, filter_key="test")


def test_demos_sort_numerically(tmp_path):
    path = tmp_path / "many.hdf5"
    _minimal_public_like(path, n_demos=11, T=2)
    assert load_demonstrations(path, KEYS).demo_names[-2:] == ("demo_9", "demo_10")


def _replace(f, name, value):
    del f[name]
    f[name] = value


def _mutate(tmp_path, fn):
    path = tmp_path / "bad.hdf5"
    _minimal_public_like(path)
    with h5py.File(path, "a") as f:
        fn(f)
    return path


@pytest.mark.parametrize(
    "mutation, message",
    [
        (lambda f: f["data/demo_1"].__delitem__("actions"), r"data/demo_1 is missing 'actions'"),
        (lambda f: f["data"].attrs.__delitem__("env_args"), r"missing attribute data.env_args"),
        (
            lambda f: f["data/demo_0/obs"].__delitem__("object"),
            r"obs key 'object' not in data/demo_0/obs; available: robot0_eef_pos",
        ),
        (lambda f: f["data/demo_2/actions"].__setitem__((0, 0), 1.5), r"outside \[-1, 1\]"),
        (lambda f: f["data/demo_0/obs/robot0_eef_pos"].__setitem__((1, 1), np.nan), r"NaN/inf"),
        (lambda f: f["data/demo_0/rewards"].__setitem__(0, np.inf), r"NaN/inf"),
        (
            lambda f: [f["data"].__delitem__(f"demo_{i}") for i in range(3)],
            r"holds no demonstrations",
        ),
        (lambda f: f.__delitem__("data"), r"missing group 'data'"),
        (
            lambda f: _replace(f, "data/demo_0/obs/object", np.zeros((1, 10))),
            r"obs/object must be 5 rows of numbers",
        ),
        (
            lambda f: _replace(f, "data/demo_0/actions", np.zeros(3)),
            r"actions must be a \(T, action_dim\) array of numbers",
        ),
        (
            lambda f: _replace(f, "data/demo_0/actions", np.array([[b"a"] * 7] * 5)),
            r"actions must be a \(T, action_dim\) array of numbers",
        ),
        (
            lambda f: (
                f["data/demo_0"].__delitem__("actions"),
                f["data/demo_0"].create_group("actions"),
            ),
            r"demo_0/actions must be an array",
        ),
        (
            lambda f: f["data"].attrs.__setitem__("env_args", "[1, 2]"),
            r"env_args must be a JSON object",
        ),
        (lambda f: f["data/demo_1/rewards"].__setitem__(0, 5.0), r"rewards lie outside \[0, 1\]"),
    ],
)
def test_bad_files_are_one_clear_line_and_touch_nothing(tmp_path, mutation, message):
    path = _mutate(tmp_path, mutation)
    before = _snapshot(tmp_path)
    with pytest.raises(HarnessError, match=message) as err:
        load_demonstrations(path, KEYS)
    assert "\n" not in str(err.value) and str(path) in str(err.value)
    assert _snapshot(tmp_path) == before


def test_missing_not_hdf5_and_truncated_files(tmp_path):
    with pytest.raises(HarnessError, match="no such file"):
        load_demonstrations(tmp_path / "nope.hdf5", KEYS)
    junk = tmp_path / "junk.hdf5"
    junk.write_text("not an hdf5 file")
    with pytest.raises(HarnessError, match="not an HDF5 file"):
        load_demonstrations(junk, KEYS)
    full = tmp_path / "full.hdf5"
    _minimal_public_like(full)
    cut = tmp_path / "cut.hdf5"
    cut.write_bytes(full.read_bytes()[: full.stat().st_size // 2])
    with pytest.raises(HarnessError, match="truncated or corrupted|corrupted"):
        load_demonstrations(cut, KEYS)


def test_flipped_byte_is_caught_by_checksum(lift_ph, tmp_path):
    path = tmp_path / "flipped.hdf5"
    path.write_bytes(lift_ph[0].read_bytes())
    with h5py.File(path) as f:
        info = f["data/demo_1/actions"].id.get_chunk_info(0)
    raw = bytearray(path.read_bytes())
    raw[info.byte_offset + info.size // 2] ^= 0xFF
    path.write_bytes(bytes(raw))
    with pytest.raises(HarnessError, match="demo_1/actions is corrupted"):
        load_demonstrations(path, KEYS)


def _flip_sweep(path: Path, tmp_path: Path, flips: int) -> dict[str, int]:
    """Flip single bytes (x ^= 0xFF) at `flips` evenly spaced offsets of the file; each must be
    caught as one line or leave the transitions, demo names and env settings exactly as written."""
    original = load_demonstrations(path, KEYS)
    raw = path.read_bytes()
    outcomes = {"digest": 0, "chunk checksum": 0, "malformed": 0, "other line": 0, "unchanged": 0}
    flipped_path = tmp_path / "flip.hdf5"
    for offset in range(0, len(raw), max(1, len(raw) // flips)):
        flipped = bytearray(raw)
        flipped[offset] ^= 0xFF
        flipped_path.write_bytes(bytes(flipped))
        try:
            got = load_demonstrations(flipped_path, KEYS)
        except HarnessError as err:
            msg = str(err)
            assert "\n" not in msg and str(flipped_path) in msg
            kind = (
                "digest"
                if "digest" in msg
                else "chunk checksum"
                if "is corrupted and cannot be read" in msg
                else "malformed"
                if "corrupted or not" in msg
                else "other line"
            )
            outcomes[kind] += 1
            continue
        assert got.env_args == original.env_args, offset
        for name in ("obs", "actions", "rewards", "next_obs", "dones"):
            assert np.array_equal(
                getattr(got.transitions, name), getattr(original.transitions, name)
            ), (offset, name)
        assert got.demo_names == original.demo_names and np.array_equal(
            got.demo_lengths, original.demo_lengths
        )
        outcomes["unchanged"] += 1
    return outcomes


def test_no_byte_flip_changes_what_training_reads_unseen(lift_ph, tmp_path):
    from harness.data.datasets import DIGEST_ATTR

    with h5py.File(lift_ph[0]) as f:
        assert len(f["data"].attrs[DIGEST_ATTR]) == 64
    outcomes = _flip_sweep(lift_ph[0], tmp_path, 250)
    assert outcomes["digest"] > 0 and outcomes["chunk checksum"] > 0, outcomes


@pytest.mark.slow
def test_byte_flip_sweep_of_1151_offsets(lift_ph, tmp_path):
    outcomes = _flip_sweep(lift_ph[0], tmp_path, 1151)
    print(f"byte flips over {lift_ph[0].stat().st_size} bytes: {outcomes}")
    assert outcomes["digest"] > 0


def test_half_written_generated_file_is_rejected(lift_ph, tmp_path):
    path = tmp_path / "half.hdf5"
    path.write_bytes(lift_ph[0].read_bytes())
    with h5py.File(path, "a") as f:
        del f["data"].attrs["harness_complete"]
    with pytest.raises(HarnessError, match="incomplete"):
        load_demonstrations(path, KEYS)


def test_writer_leaves_no_file_when_killed_midway(tmp_path, monkeypatch):
    ep = Episode(
        {"a": np.zeros((2, 1))},
        {"a": np.zeros((2, 1))},
        np.zeros((2, 7)),
        np.zeros(2),
        np.zeros(2),
        np.zeros((2, 3)),
        "<mujoco/>",
    )

    class Boom(Exception):
        pass

    real = np.asarray

    def explode_on_states(x, *a, **k):
        if getattr(x, "shape", None) == (2, 3):
            raise Boom()
        return real(x, *a, **k)

    monkeypatch.setattr("harness.data.datasets.np.asarray", explode_on_states)
    with pytest.raises(Boom):
        write_dataset(tmp_path / "out.hdf5", [ep], {"env_name": "Lift"})
    assert not (tmp_path / "out.hdf5").exists()


def test_cache_generates_once_even_when_asked_concurrently(tmp_path, monkeypatch):
    monkeypatch.setenv("HARNESS_CACHE", str(tmp_path))
    calls = []
    real = demos_mod.generate

    def counting(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(demos_mod, "generate", counting)
    paths = []
    threads = [
        threading.Thread(target=lambda: paths.append(make_dataset("lift-ph", 1, seed=0)))
        for _ in range(2)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(calls) == 1 and len(set(paths)) == 1 and paths[0].exists()
    assert (
        paths[0].parent == tmp_path / "datasets"
        and f"lift-ph-v{generator_version('lift-ph')}-n1-s0" in paths[0].name
    )
    assert not any(p.name.endswith(".tmp") for p in paths[0].parent.iterdir())


def test_unknown_dataset_name_suggests_nearest():
    from harness.data.demos import resolve_dataset

    with pytest.raises(HarnessError, match="unknown dataset 'lfit-mh'.*did you mean 'lift-mh'"):
        resolve_dataset("lfit-mh")


def test_demos_info_cli(lift_ph, capsys):
    from harness.cli import main

    assert main(["demos", "info", str(lift_ph[0])]) == 0
    out = capsys.readouterr().out
    assert "demos         3" in out and "success rate  100.0%" in out and "Lift" in out
    assert main(["demos", "info", os.devnull + "x"]) == 2
