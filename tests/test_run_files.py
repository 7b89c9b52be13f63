"""A run's own files are evidence too: a damaged checkpoint, metrics.csv, status.json or
manifest.json is one line and a defined repair (an earlier checkpoint, or starting over), never
a silent resume, a traceback or NUL padding; a dataset value beyond float32 is a data error."""

import errno
import json
import os
import shutil
import signal
import struct
import subprocess
import time
import zipfile
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch
from test_faults import one_line_error
from test_runner import harness, metrics

from harness import store
from harness.checkpoint import DIGEST, content_digest, load_checkpoint, previous_path
from harness.cli import main
from harness.data.datasets import DIGEST_ATTR, load_demonstrations
from harness.errors import HarnessError
from harness.train.training import train
from reports.runstore import read_metrics

SUITE = """\
name: rf
base:
  algorithm: btd3
  dataset: null
  task: {name: Pendulum-v1, horizon: 50}
  learner: {hidden: [32, 32]}
  budget: {env_steps: 600}
  start_steps: 100
  update_after: 100
  eval_every: 2
  eval_episodes: 1
  checkpoint_every: 1
  log_every: 25
  record: false
matrix:
  seed: [0]
"""


def _state(pid: int) -> str:
    """The process' state letter from /proc (T: stopped)."""
    return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]


@pytest.fixture(scope="module")
def cells(tmp_path_factory):
    """A straight run of one cell, and the same cell killed (SIGKILL) after a few checkpoints."""
    root = tmp_path_factory.mktemp("run-files")
    (root / "rf.yaml").write_text(SUITE)
    code, out = harness("run", str(root / "rf.yaml"), "--runs-dir", str(root / "straight"))
    assert code == 0, out
    straight = root / "straight" / "rf" / "seed0"
    cut = root / "cut"
    proc = harness("train", str(straight / store.CONFIG), "--out", str(cut), wait=False)
    t0 = time.time()
    while True:
        assert time.time() - t0 < 120 and proc.poll() is None
        if (
            previous_path(cut / store.CHECKPOINT).exists()
            and (cut / store.METRICS).read_text().count("train_return") >= 5
        ):
            # Stopped first, so the kill cannot land between a rotation's two renames (only
            # checkpoint.prev.pt on disk, as a loaded machine made happen): the tests below
            # damage both files, so both must be there.
            proc.send_signal(signal.SIGSTOP)
            while _state(proc.pid) != "T":  # stopped, not merely signalled
                time.sleep(0.001)
            if (cut / store.CHECKPOINT).exists():
                break
            proc.send_signal(signal.SIGCONT)
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    return straight, cut


def resume(cut: Path, tmp: Path, name: str, damage) -> tuple[Path, str]:
    """A copy of the killed cell, damaged by `damage(copy)`, resumed to the end."""
    cell = tmp / name
    shutil.copytree(cut, cell)
    damage(cell)
    code, out = harness("train", "--out", str(cell))
    assert code == 0 and "Traceback" not in out, out
    assert store.read_status(cell)["status"] == "done"
    assert b"\x00" not in (cell / store.METRICS).read_bytes()
    return cell, out


def flip(path: Path, at: int) -> None:
    data = bytearray(path.read_bytes())
    data[at] ^= 0xFF
    path.write_bytes(bytes(data))


def tensor_byte(path: Path) -> int:
    """The offset of the first data byte of the checkpoint's largest tensor record (torch's
    format is a zip; a flip there changes a tensor, where one in a header may go unread)."""
    with zipfile.ZipFile(path) as z:
        info = max(z.infolist(), key=lambda i: i.file_size)
    with open(path, "rb") as fh:
        fh.seek(info.header_offset + 26)
        name_len, extra_len = struct.unpack("<HH", fh.read(4))
    return info.header_offset + 30 + name_len + extra_len


def test_a_flipped_checkpoint_goes_back_to_the_one_before(cells, tmp_path):
    straight, cut = cells
    ckpt = lambda c: c / store.CHECKPOINT  # noqa: E731
    cell, out = resume(cut, tmp_path, "flip", lambda c: flip(ckpt(c), tensor_byte(ckpt(c))))
    assert "checkpoint.pt" in out and "resuming from checkpoint.prev.pt" in out
    assert metrics(cell) == metrics(straight)


def test_a_foreign_torch_file_as_checkpoint_goes_back_to_the_one_before(cells, tmp_path):
    """Found by a fault sweep: a dict saved by torch (no digest, as a pre-digest checkpoint) was
    loaded unchecked and ended in a KeyError traceback."""
    straight, cut = cells
    foreign = lambda c: torch.save({"weights": torch.zeros(3)}, c / store.CHECKPOINT)  # noqa: E731
    cell, out = resume(cut, tmp_path, "foreign", foreign)
    assert "not a checkpoint of a cell" in out and "resuming from checkpoint.prev.pt" in out
    assert metrics(cell) == metrics(straight)


@pytest.mark.parametrize("name", [store.CHECKPOINT, "checkpoint.prev.pt"])
def test_a_folder_where_a_checkpoint_belongs_is_one_line(cells, tmp_path, name):
    """Found by a fault sweep: the run went on and a later checkpoint's rename failed."""
    _, cut = cells
    cell = tmp_path / "dir"
    shutil.copytree(cut, cell)
    (cell / name).unlink()
    (cell / name).mkdir()
    code, out = harness("train", "--out", str(cell))
    assert code == 2 and "Traceback" not in out, out
    assert f"{cell / name}: not a file where a checkpoint belongs" in out, out


@pytest.mark.slow  # the flipped-checkpoint case covers the fallback in the default run
def test_an_empty_checkpoint_is_one_line_and_the_one_before_serves(cells, tmp_path):
    straight, cut = cells
    cell, out = resume(cut, tmp_path, "empty", lambda c: (c / store.CHECKPOINT).write_bytes(b""))
    assert "not a usable checkpoint" in out and "resuming from checkpoint.prev.pt" in out
    assert metrics(cell) == metrics(straight)


@pytest.mark.slow  # the flipped-checkpoint case covers the fallback in the default run
def test_no_usable_checkpoint_starts_over_and_says_so(cells, tmp_path):
    straight, cut = cells

    def both(c):
        flip(c / store.CHECKPOINT, tensor_byte(c / store.CHECKPOINT))
        (c / "checkpoint.prev.pt").write_bytes(b"nonsense")

    cell, out = resume(cut, tmp_path, "both", both)
    assert "the cell starts over" in out
    assert metrics(cell) == metrics(straight)


@pytest.mark.slow  # the flipped-checkpoint case covers the fallback in the default run
def test_metrics_cut_below_the_checkpoint_never_pads(cells, tmp_path):
    """metrics.csv cut mid-row below the newest checkpoint's offset: that checkpoint is refused
    (the file no longer covers it) and an earlier one, or a fresh start, takes over."""
    straight, cut = cells
    offset = int(load_checkpoint(cut / store.CHECKPOINT)["metrics_offset"])

    def cut_metrics(c):
        with open(c / store.METRICS, "r+b") as fh:
            fh.truncate(offset - 7)

    cell, out = resume(cut, tmp_path, "short", cut_metrics)
    assert "shorter than the checkpoint" in out or "not at a row's end" in out
    assert metrics(cell) == metrics(straight)


def test_byte_flip_sweep_over_a_checkpoint_never_resumes_silently(cells):
    """A flip every ~500 bytes: each copy either fails to load (one line) or loads the very
    same content (a flip in bytes the loader never reads: zip padding, a name it ignores)."""
    _, cut = cells
    path = previous_path(cut / store.CHECKPOINT)
    good = torch.load(path, weights_only=True)[DIGEST]
    data = path.read_bytes()
    refused = same = 0
    for at in range(0, len(data), 499):
        bad = bytearray(data)
        bad[at] ^= 0x55
        path.with_suffix(".flip").write_bytes(bytes(bad))
        try:
            state = load_checkpoint(path.with_suffix(".flip"))
        except HarnessError as err:
            assert "\n" not in str(err)
            refused += 1
            continue
        assert content_digest(state) == good, f"silent change at byte {at}"
        same += 1
    print(f"{len(data)} bytes, {refused + same} flips: {refused} refused, {same} harmless")
    assert refused > 0


@pytest.mark.parametrize(
    "damage",
    [
        "[1, 2]",
        '{"status": "exploded"}',
        # found by a fault sweep: fields of the wrong type reached `harness status` as tracebacks
        '{"status": "done", "wall_seconds": "12"}',
        '{"status": "done", "grad_step": "x"}',
        '{"status": "running", "pid": 1000000000000000000000000000000}',
        '{"status": "done", "last_eval": "x"}',
        '{"status": "done", "last_eval": {"eval_length": 3.0}}',
        '{"status": "done", "time_s": {"env": "slow"}}',
    ],
)
def test_a_status_of_the_wrong_shape_is_one_line_everywhere(cells, tmp_path, damage, capsys):
    straight, _ = cells
    suite = tmp_path / "store"
    shutil.copytree(straight.parent, suite)
    (suite / "seed0" / store.STATUS).write_text(damage)
    for argv in (["status", str(suite)], ["report", str(suite), "--out", str(tmp_path / "r")]):
        one_line_error(main(argv), capsys.readouterr().err, "status.json", "delete it")


def test_a_status_that_is_not_utf8_reads_as_none_yet(cells, tmp_path):
    straight, _ = cells
    cell = tmp_path / "seed0"
    shutil.copytree(straight, cell)
    (cell / store.STATUS).write_bytes(b"\xff\xfe{")
    assert store.read_status(cell) == {"status": "pending"}  # as a half-written one: resumes


def _json_edit(edit):
    """text -> text with `edit` applied to the JSON object it holds."""

    def apply(text: str) -> str:
        data = json.loads(text)
        edit(data)
        return json.dumps(data)

    return apply


@pytest.mark.parametrize(
    "damage",
    [
        lambda text: text[: len(text) // 2],  # cut short
        # found by a fault sweep: shapes that passed the check and failed later as tracebacks
        _json_edit(lambda m: m.pop("cells")),
        _json_edit(lambda m: m.update(cells={}, cell_order=[])),
        _json_edit(lambda m: m.update(cell_order=5)),
        _json_edit(lambda m: m.update(cell_order=[1, 2])),
        _json_edit(lambda m: m.update(cell_order=["seed0", "seed9"])),
        _json_edit(lambda m: m.update(cells={"seed0": [1]})),
        _json_edit(lambda m: m.update(cells={"../../x": {}}, cell_order=["../../x"])),
        _json_edit(lambda m: m.update(git_history=5)),
    ],
)
def test_a_damaged_manifest_is_one_line_everywhere(cells, tmp_path, damage, capsys):
    straight, _ = cells
    suite = tmp_path / "rf"
    shutil.copytree(straight.parent, suite)
    (suite / store.MANIFEST).write_text(damage((suite / store.MANIFEST).read_text()))
    (tmp_path / "rf.yaml").write_text(SUITE)
    for argv in (
        ["status", str(suite)],
        ["report", str(suite), "--out", str(tmp_path / "r")],
        ["run", str(tmp_path / "rf.yaml"), "--runs-dir", str(tmp_path)],
    ):
        one_line_error(main(argv), capsys.readouterr().err, "manifest.json", "delete it")


@pytest.mark.parametrize(
    "damage", [b"algorithm: [btd3", b"\xff\xfe", b"", b"- 1\n", b"seed: 0\n", b"algorithm: x\n"]
)
def test_a_damaged_cell_config_is_one_line_in_a_report(cells, tmp_path, damage, capsys):
    straight, _ = cells
    suite = tmp_path / "rf"
    shutil.copytree(straight.parent, suite)
    (suite / "seed0" / store.CONFIG).write_bytes(damage)
    argv = ["report", str(suite), "--out", str(tmp_path / "r")]
    one_line_error(main(argv), capsys.readouterr().err, "seed0/config.yaml", "delete config.yaml")


@pytest.mark.parametrize("damage", [b"algorithm: [btd3", b"\xff\xfe", b"", b"- 1\n"])
def test_a_damaged_cell_config_is_named_by_run_and_force_new_sets_it_aside(
    cells, tmp_path, damage, capsys
):
    """Found by a fault sweep: `harness run` said 'the suite changed' of a damaged file."""
    straight, _ = cells
    shutil.copytree(straight.parent, tmp_path / "rf")
    (tmp_path / "rf" / "seed0" / store.CONFIG).write_bytes(damage)
    (tmp_path / "rf.yaml").write_text(SUITE.replace("env_steps: 600", "env_steps: 100"))
    argv = ["run", str(tmp_path / "rf.yaml"), "--runs-dir", str(tmp_path)]
    one_line_error(main(argv), capsys.readouterr().err, "seed0/config.yaml", "only record of how")
    assert (tmp_path / "rf" / "seed0" / store.CONFIG).read_bytes() == damage
    assert main([*argv, "--force-new"]) == 0
    assert store.read_status(tmp_path / "rf" / "seed0")["status"] == "done"


def test_a_report_refuses_a_metrics_row_that_does_not_parse(cells, tmp_path):
    straight, _ = cells
    path = tmp_path / "metrics.csv"
    lines = (straight / store.METRICS).read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:5]) + "online,12,x,3,train_return,1.0\n" + "".join(lines[5:]))
    with pytest.raises(HarnessError, match=r"metrics.csv: line 6 is not a metrics row"):
        read_metrics(path)
    path.write_bytes(b"".join(s.encode() for s in lines[:3]) + b"\x00" * 40 + b"\n")
    with pytest.raises(HarnessError, match="line 4 holds NUL bytes"):
        read_metrics(path)
    path.write_text("".join(lines) + "online,12,3")  # a row being written: left out
    assert len(read_metrics(path)) == len(lines) - 1
    for row in ("eval,1,2,3,x,4,5,6", 'eval,1,2,3,"x'):  # two rows run together; a lone quote
        path.write_text("".join(lines[:5]) + row + "\n" + "".join(lines[5:]))
        with pytest.raises(HarnessError, match=r"metrics.csv: line 6 is not a metrics row"):
            read_metrics(path)


def test_a_complete_cached_dataset_reads_from_a_read_only_cache(tmp_path, monkeypatch):
    from test_faults import read_only

    from harness.data.demos import resolve_dataset

    monkeypatch.setenv("HARNESS_CACHE", str(tmp_path / "cache"))
    path = resolve_dataset("lift-ph", 2, 0)
    with read_only(path.parent):
        assert resolve_dataset("lift-ph", 2, 0) == path  # no lock file to create
        assert len(load_demonstrations(path, ("object",)).demo_names) == 2


def test_a_value_beyond_float32_is_a_data_error_naming_the_array(tmp_path):
    from harness.data.demos import resolve_dataset

    src = resolve_dataset("lift-ph", 2, 0)
    path = tmp_path / "big.hdf5"
    shutil.copy(src, path)
    with h5py.File(path, "r+") as f:
        data = f["data"]
        del data.attrs[DIGEST_ATTR]  # a file without our digest, as every public file is
        obs = data["demo_1/obs/object"]
        big = obs[()].astype(np.float64)
        big[3, 2] = 1e300  # finite in float64, inf in float32
        del data["demo_1/obs/object"]
        data["demo_1/obs/object"] = big
    with pytest.raises(HarnessError, match=r"demo_1/obs/object row 3 \(dim 2\) is beyond float32"):
        load_demonstrations(path, ("object", "robot0_eef_pos"))


def test_dataset_demos_below_one_is_refused_when_the_suite_loads(tmp_path, capsys):
    suite = tmp_path / "s.yaml"
    suite.write_text(SUITE.replace("algorithm: btd3", "algorithm: btd3\n  dataset_demos: 0"))
    code = main(["run", str(suite), "--runs-dir", str(tmp_path / "runs")])
    one_line_error(code, capsys.readouterr().err, "s.yaml:", "dataset_demos must be >= 1")
    assert not (tmp_path / "runs").exists()


@pytest.mark.slow
def test_a_stop_inside_a_long_evaluation_is_acted_on_within_seconds(tmp_path):
    """SIGTERM while a cell evaluates (400 test episodes, seconds): it stops at once,
    the last checkpoint stands, and the resume equals a straight run."""
    cfg = tmp_path / "cell.yaml"
    cfg.write_text(
        "algorithm: btd3\ndataset: null\ntask: {name: Pendulum-v1, horizon: 50}\n"
        "learner: {hidden: [32, 32]}\nbudget: {env_steps: 250}\nstart_steps: 100\n"
        "update_after: 100\neval_every: 4\neval_episodes: 400\ncheckpoint_every: 1\n"
        "log_every: 25\nrecord: false\n"
    )
    straight = tmp_path / "straight"
    assert train(straight, str(cfg)) == "done"
    cut = tmp_path / "cut"
    proc = harness("train", str(cfg), "--out", str(cut), wait=False)
    t0 = time.time()
    while store.read_status(cut).get("phase") != "online" or not (cut / store.CHECKPOINT).exists():
        assert time.time() - t0 < 120 and proc.poll() is None
        time.sleep(0.02)
    while "eval_return" not in (cut / store.METRICS).read_text():  # the first evaluation is done
        time.sleep(0.02)
    while store.read_status(cut).get("episode", 0) < 4:  # the second one has begun
        time.sleep(0.01)
    sent = time.time()
    proc.send_signal(signal.SIGTERM)
    while store.read_status(cut)["status"] != "interrupted":  # the cell has stopped and said so
        assert time.time() - sent < 60 and proc.poll() in (None, 3)
        time.sleep(0.01)
    waited = time.time() - sent
    assert waited < 3, f"stopped {waited:.1f} s after SIGTERM"  # the evaluation runs for longer
    proc.wait(timeout=60)  # (the interpreter's own exit, torch's teardown, takes seconds more)
    code, out = harness("train", "--out", str(cut))
    assert code == 0, out
    assert metrics(cut) == metrics(straight)


@pytest.fixture
def small_disk(tmp_path):
    """A 24 MB tmpfs: the test fills it and frees it. Skips where mounting is not allowed."""
    mnt = tmp_path / "disk"
    mnt.mkdir()
    res = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=24m", "tmpfs", str(mnt)], capture_output=True
    )
    if res.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {res.stderr.decode().strip()}")
    yield mnt
    subprocess.run(["umount", "-l", str(mnt)], check=False)


def _fill(mnt: Path, leave: int) -> Path:
    ballast = mnt / "ballast"
    free = os.statvfs(mnt).f_bavail * os.statvfs(mnt).f_frsize
    try:  # the write or the close's flush meets the full disk, whichever the cells leave it to
        with open(ballast, "wb") as fh:
            fh.write(b"\0" * max(0, free - leave))
    except OSError as err:
        assert err.errno == errno.ENOSPC
    return ballast


@pytest.mark.slow
def test_a_full_disk_mid_suite_is_one_line_starts_no_further_cell_and_a_rerun_is_exact(
    cells, small_disk, tmp_path
):
    straight, _ = cells
    (tmp_path / "rf.yaml").write_text(SUITE.replace("seed: [0]", "seed: [0, 1, 2]"))
    runs = small_disk / "runs"
    proc = harness(
        "run", str(tmp_path / "rf.yaml"), "--runs-dir", str(runs), "--workers", "1", wait=False
    )
    t0 = time.time()
    first = runs / "rf" / "seed0"
    while not (first / store.CHECKPOINT).exists():
        assert time.time() - t0 < 120 and proc.poll() is None
        time.sleep(0.02)
    ballast = _fill(small_disk, leave=0)
    out = proc.communicate(timeout=120)[0].decode()
    assert proc.returncode == 2 and "Traceback" not in out, out
    assert "harness: error: no space left on device" in out, out
    assert out.count("starting no more cells") == 1, out
    for later in ("seed1", "seed2"):  # never started: no process wrote its log
        assert not (runs / "rf" / later / store.LOG).exists(), out
        assert store.read_status(runs / "rf" / later)["status"] == "pending"
    ballast.unlink()
    code, out = harness("run", str(tmp_path / "rf.yaml"), "--runs-dir", str(runs))
    assert code == 0, out
    assert [store.read_status(runs / "rf" / f"seed{i}")["status"] for i in range(3)] == ["done"] * 3
    assert metrics(first) == metrics(straight)


def _all_arrays(path: Path) -> dict[str, bytes]:
    """Every dataset's bytes and every attribute's repr, by name."""
    out: dict[str, bytes] = {}

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            out[name] = obj[()].tobytes()
        for k, v in obj.attrs.items():
            out[f"{name}@{k}"] = repr(v).encode()

    with h5py.File(path, "r") as f:
        f.visititems(visit)
        for k, v in f["data"].attrs.items():
            out[f"data@{k}"] = repr(v).encode()
    return out


def test_byte_flip_sweep_over_a_dataset_without_a_digest_is_never_a_traceback(tmp_path, capsys):
    """A flip every ~1 kB of a file without our digest (as every public robomimic file is):
    each load is a one-line refusal, the same data (bytes the reader never uses), a change in an
    attribute the learner never reads (a demo's MJCF text, an operator's name), or data that
    changed yet stays valid (finite, actions in [-1, 1], rewards in [0, 1]: nothing can tell
    such a flip from a real value without a digest); never a traceback, never inf or NaN."""
    from harness.data.demos import resolve_dataset

    path = tmp_path / "plain.hdf5"
    shutil.copy(resolve_dataset("lift-ph", 2, 0), path)
    with h5py.File(path, "r+") as f:
        del f["data"].attrs[DIGEST_ATTR]
    keys = ("object", "robot0_eef_pos", "robot0_eef_quat", "robot0_gripper_qpos")
    good = load_demonstrations(path, keys).transitions
    data = path.read_bytes()
    counts = {"refused": 0, "same": 0, "changed, valid": 0, "changed elsewhere": 0}
    for at in range(0, len(data), 997):
        bad = bytearray(data)
        bad[at] ^= 0x55
        flipped = tmp_path / "flipped.hdf5"
        flipped.write_bytes(bytes(bad))
        try:
            t = load_demonstrations(flipped, keys).transitions
        except HarnessError as err:
            assert "\n" not in str(err)
            counts["refused"] += 1
            continue
        arrays = (t.obs, t.next_obs, t.actions, t.rewards)
        assert all(np.isfinite(a).all() for a in arrays), f"non-finite data after a flip at {at}"
        assert np.abs(t.actions).max() <= 1 + 1e-6 and 0 <= t.rewards.min() <= t.rewards.max() <= 1
        same = len(t) == len(good) and all(
            np.array_equal(a, b)
            for a, b in zip(arrays, (good.obs, good.next_obs, good.actions, good.rewards))
        )
        if not same:
            counts["changed, valid"] += 1
            continue
        before = _all_arrays(path)
        try:
            after = _all_arrays(flipped)
        except (RuntimeError, OSError, KeyError):
            # h5py cannot walk the whole file (e.g. "addr overflow" in a symbol table), yet the
            # loader read every array it uses unchanged: a flip in structure it never reads
            counts["changed elsewhere"] += 1
            continue
        changed = {
            k.rsplit("@", 1)[-1] for k in set(before) | set(after) if before.get(k) != after.get(k)
        }
        # what the learner never reads: the MJCF text of a demo, an operator's name, the file's
        # sample count (`total`; the loader counts the arrays). Which bytes a flip hits depends
        # on the file's layout, so on the generation of this host (an Intel host's hit `total`)
        assert changed <= {"model_file", "operator", "total"}, (at, changed)
        counts["changed elsewhere" if changed else "same"] += 1
    print(f"{len(data)} bytes, {sum(counts.values())} flips: {counts}")
    assert counts["refused"] > 0


def _as_version_0(cell: Path) -> None:
    """The cell's files as written before schema versions: config.yaml without its first line,
    the checkpoints without `schema` and without the buffer's mc_return column."""
    from harness.checkpoint import save_checkpoint

    text = (cell / store.CONFIG).read_text()
    assert text.startswith("# o2o-harness run config, schema 1\n")
    (cell / store.CONFIG).write_text(text.split("\n", 1)[1])
    for p in (cell / store.CHECKPOINT, previous_path(cell / store.CHECKPOINT)):
        state = load_checkpoint(p)
        del state[store.SCHEMA_KEY], state["buffer"]["mc_return"]
        tmp = p.with_name("old.pt")
        save_checkpoint(tmp, state)
        tmp.replace(p)


def test_a_cell_of_schema_version_0_resumes_to_the_straight_runs_metrics(cells, tmp_path):
    straight, cut = cells
    assert store.config_schema(straight) == store.CONFIG_SCHEMA
    assert load_checkpoint(straight / store.CHECKPOINT)[store.SCHEMA_KEY] == 1
    cell, _ = resume(cut, tmp_path, "v0", _as_version_0)
    assert store.config_schema(cell) == 0  # read, not rewritten
    assert metrics(cell) == metrics(straight)


def test_a_version_0_checkpoint_upgrades_to_todays_layout(tmp_path):
    from harness.train.resume import upgrade_checkpoint

    old = {"counters": {"grad_step": 3}, "buffer": {"rew": torch.ones(4)}, "agent": {}}
    new = upgrade_checkpoint(tmp_path / "c.pt", old)
    assert new[store.SCHEMA_KEY] == store.CHECKPOINT_SCHEMA
    assert new["counters"] == {"evaluations": 0, "grad_step": 3}
    assert torch.equal(new["buffer"]["mc_return"], torch.zeros(4))
    assert "mc_return" not in old["buffer"]  # the state read is left as it was


def test_files_of_a_newer_schema_are_one_line_each(tmp_path):
    from harness.train.resume import upgrade_checkpoint

    (tmp_path / store.CONFIG).write_text("# o2o-harness run config, schema 9\nseed: 0\n")
    with pytest.raises(
        HarnessError, match=r"config.yaml: written by a newer o2o-harness \(schema 9"
    ):
        store.config_schema(tmp_path)
    with pytest.raises(HarnessError, match=r"c.pt: written by a newer o2o-harness \(schema 9"):
        upgrade_checkpoint(tmp_path / "c.pt", {store.SCHEMA_KEY: 9})
    manifest = {store.SCHEMA_KEY: 9, "cells": {"a": {}}}
    (tmp_path / store.MANIFEST).write_text(json.dumps(manifest))
    with pytest.raises(HarnessError, match=r"manifest.json: written by a newer o2o-harness"):
        store.read_manifest(tmp_path)


def test_a_version_0_manifest_reads_its_one_commit_as_the_history(tmp_path):
    old = {"cells": {"a": {}}, "git_commit": "b" * 40, "first_started": "2026-01-01T00:00:00"}
    (tmp_path / store.MANIFEST).write_text(json.dumps(old))
    manifest = store.read_manifest(tmp_path)
    assert manifest["git_history"] == [{"commit": "b" * 40, "since": "2026-01-01T00:00:00"}]
    assert manifest[store.SCHEMA_KEY] == store.MANIFEST_SCHEMA


def test_a_schema_1_config_missing_a_resolved_setting_is_one_line(cells, tmp_path):
    from harness.train.cell_config import read_run_config

    straight, _ = cells
    text = (straight / store.CONFIG).read_text()
    (tmp_path / store.CONFIG).write_text(text.replace("q_bound:", "q_boundary_was:"))
    with pytest.raises(HarnessError, match="unknown"):  # strict loading first
        read_run_config(None, tmp_path)
    lines = [ln for ln in text.splitlines() if not ln.startswith("q_bound:")]
    (tmp_path / store.CONFIG).write_text("\n".join(lines) + "\n")
    with pytest.raises(HarnessError, match=r"config.yaml: q_bound is missing or null"):
        read_run_config(None, tmp_path)
