"""The output guard (harness/output_guard.py): every command that writes a path the user names
refuses, in one line and before writing anything, a path inside a run store's cells or over its
manifest, and an existing file it did not make unless --force is given; what it made itself
(a generated HDF5, a .rrd, its own score table, its own run folder) it replaces without asking."""

from __future__ import annotations

from pathlib import Path

import h5py
import pytest
from test_export import PENDING, build_store

from harness import store
from harness.cli import main

CELL = "lift__td3-k1__seed0"  # a done cell of build_store's suite
FOREIGN = b"days of work\n"


@pytest.fixture
def runs(tmp_path) -> Path:
    return build_store(tmp_path / "runs")


def _refused(argv: list[str], capsys, *needles: str) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "Traceback" not in err, err
    for needle in needles:
        assert needle in err, err
    return err


def _store_files(suite: Path) -> dict[Path, bytes]:
    return {p: p.read_bytes() for p in suite.rglob("*") if p.is_file()}


def _targets_in_store(suite: Path) -> list[Path]:
    """Paths no command but the runner and `harness train` may write."""
    return [
        suite / CELL / store.METRICS,
        suite / CELL / "new.file",
        suite / PENDING / "new.file",  # a cell with only its status.json yet
        suite / store.MANIFEST,
    ]


def _refused_in_store(runs: Path, capsys, argv: list[str]) -> None:
    """`argv` ending in its output flag, given each path of the store: refused, --force or not,
    and nothing in the store changed."""
    before = _store_files(runs)
    for target in _targets_in_store(runs):
        for force in ([], ["--force"]):
            _refused([*argv, str(target), *force], capsys, argv[-1])
    assert _store_files(runs) == before


@pytest.fixture
def no_generation(monkeypatch) -> list:
    """`harness demos make` with the generator replaced: what passed the guard is recorded."""
    made: list = []
    monkeypatch.setattr(
        "harness.data.demos.make_dataset", lambda name, demos, seed, out, progress: made.append(out)
    )
    return made


def test_demos_make_never_writes_into_a_run_store(runs, capsys, no_generation):
    _refused_in_store(runs, capsys, ["demos", "make", "lift-ph", "--out"])
    assert no_generation == []


def test_demos_make_keeps_a_foreign_file_unless_forced_and_replaces_its_own(
    tmp_path, capsys, no_generation
):
    foreign = tmp_path / "thesis.hdf5"
    foreign.write_bytes(FOREIGN)
    err = _refused(["demos", "make", "lift-ph", "--out", str(foreign)], capsys, "--force")
    assert str(foreign) in err and "harness_generator" in err
    assert foreign.read_bytes() == FOREIGN and no_generation == []
    assert main(["demos", "make", "lift-ph", "--out", str(foreign), "--force"]) == 0
    ours = tmp_path / "ours.hdf5"
    with h5py.File(ours, "w") as f:
        f.create_group("data").attrs["harness_generator"] = "lift-ph"
    assert main(["demos", "make", "lift-ph", "--out", str(ours)]) == 0
    assert main(["demos", "make", "lift-ph", "--out", str(tmp_path / "new.hdf5")]) == 0
    assert [Path(p).name for p in no_generation] == ["thesis.hdf5", "ours.hdf5", "new.hdf5"]


def test_view_save_never_writes_into_a_run_store_nor_over_a_foreign_file(runs, tmp_path, capsys):
    _refused_in_store(runs, capsys, ["view", str(runs), "--save"])
    foreign = tmp_path / "notes.rrd"
    foreign.write_bytes(FOREIGN)
    _refused(["view", str(runs), "--save", str(foreign)], capsys, "not made by", "--force")
    # past the guard, this store (no recordings) is the next refusal: the guard let it through
    _refused(["view", str(runs), "--save", str(foreign), "--force"], capsys, "no Rerun recordings")
    recording = tmp_path / "old.rrd"
    recording.write_bytes(b"RRF2" + bytes(12))
    _refused(["view", str(runs), "--save", str(recording)], capsys, "no Rerun recordings")
    assert foreign.read_bytes() == FOREIGN


def test_export_scores_never_writes_into_a_run_store_and_keeps_a_foreign_file(
    runs, tmp_path, capsys
):
    _refused_in_store(runs, capsys, ["export", str(runs), "--scores"])
    foreign = tmp_path / "scores.csv"
    foreign.write_bytes(FOREIGN)
    _refused(["export", str(runs), "--scores", str(foreign)], capsys, "not made by", "--force")
    assert foreign.read_bytes() == FOREIGN
    assert main(["export", str(runs), "--scores", str(foreign), "--force"]) == 0
    first = foreign.read_bytes()
    assert first != FOREIGN
    assert main(["export", str(runs), "--scores", str(foreign)]) == 0  # its own: no --force
    assert foreign.read_bytes() == first


@pytest.fixture
def no_training(monkeypatch) -> list:
    """`harness train` with the trainer replaced: the folders that passed the guard."""
    trained: list = []

    def run_cell(run_dir, cfg, resuming):
        trained.append(Path(run_dir))
        return "done"

    monkeypatch.setattr("harness.train.training.cell_config", lambda *args: (None, False))
    monkeypatch.setattr("harness.train.training.run_cell", run_cell)
    return trained


def test_train_keeps_a_foreign_metrics_csv_unless_forced_and_resumes_its_own(
    runs, tmp_path, capsys, no_training
):
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / store.METRICS).write_bytes(FOREIGN)
    err = _refused(["train", "cfg.yaml", "--out", str(folder)], capsys, "metrics.csv", "--force")
    assert str(folder) in err and (folder / store.METRICS).read_bytes() == FOREIGN
    assert no_training == []
    for target in (runs / CELL / "sub", runs):  # inside a cell; the suite folder
        _refused(["train", "cfg.yaml", "--out", str(target), "--force"], capsys, "--out")
    assert not (runs / CELL / "sub").exists() and no_training == []
    assert main(["train", "--out", str(runs / CELL)]) == 0  # its own run folder: resumed
    assert main(["train", "cfg.yaml", "--out", str(tmp_path / "new")]) == 0
    assert main(["train", "cfg.yaml", "--out", str(folder), "--force"]) == 0
    assert not (folder / store.METRICS).exists()  # the foreign file went, not appended to
    assert no_training == [runs / CELL, tmp_path / "new", folder]


def test_report_out_goes_through_the_guard(runs, tmp_path, capsys):
    before = _store_files(runs)
    for target in (runs / CELL, runs / CELL / "report", runs / PENDING, runs, runs.parent):
        _refused(["report", str(runs), "--out", str(target)], capsys, "--out")
    assert _store_files(runs) == before
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_bytes(FOREIGN)
    _refused(["report", str(runs), "--out", str(mine)], capsys, "not made by `harness report`")
    assert (mine / "notes.txt").read_bytes() == FOREIGN


def test_a_run_folder_of_harness_train_alone_is_a_cell_too(tmp_path, capsys, no_generation):
    """No suite around it: its config.yaml beside metrics.csv says what it is."""
    cell = tmp_path / "cell"
    cell.mkdir()
    (cell / store.CONFIG).write_text("algorithm: td3\n")
    (cell / store.METRICS).write_bytes(FOREIGN)
    _refused(["demos", "make", "lift-ph", "--out", str(cell / "d.hdf5")], capsys, "inside the cell")
    assert no_generation == [] and not (cell / "d.hdf5").exists()
