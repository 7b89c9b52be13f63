"""Where a command may write what a user names for output: the one check every command that
writes a user-named path calls before it writes anything (`harness demos make --out`,
`harness view --save`, `harness export`, `harness train --out`, `harness report --out`).

Two rules, so that a mistyped path never costs a run or someone's file:
- a run store belongs to `harness run` and `harness train`: nothing else writes inside a cell's
  folder or over a suite's manifest, `--force` or not; a folder a command replaces whole is never
  the suite's folder, a cell, a folder holding the store, nor your home or current folder;
- an existing path the command did not make is kept: a file unless `--force` is given, a folder
  replaced whole always (remove it yourself).

A cell folder is one with `status.json`, the cell lock, or `config.yaml` beside a file a cell
writes, or one that its suite's manifest names. "Made by this command" is read from the content,
never from a name or a time (a renamed or copied file keeps it; a foreign file that happens to
have our name does not pass); each caller says what its own look like:
- generated HDF5 datasets: the `harness_generator` attr of the `data` group
  (harness/data/datasets.py, `made_by_generator`);
- Rerun recordings: the .rrd stream's magic bytes (reports/view.py, `RRD_MAGIC`);
- the score table: its first line is the export's CSV header (reports/export.py);
- report and export folders: the marker file their writer puts in first;
- a run folder: `config.yaml` or `status.json`, the files `harness run` and `harness train`
  write before anything else (so a cell resumes in its own folder), or none of the files a cell
  writes (nothing to write over);
- a published store (`harness publish`): its marker file, `store.PUBLISHED_MARK`. It looks like
  a suite (a manifest, cells with status.json), so nothing else writes into it either, but
  publish replaces one it made whole: every file in it is a copy of its source's.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from harness import store
from harness.errors import HarnessError

FILE, FOLDER, RUN_FOLDER = "file", "folder", "run folder"
CELL_FILES = (store.METRICS, store.CHECKPOINT, store.LOG, store.DATASET, store.RECORDING)


@dataclass(frozen=True)
class Output:
    """What a command writes at a user-named path, and how it knows one it made before."""

    flag: str  # the option that names the path, e.g. "--out"
    command: str  # e.g. "harness demos make"
    ours: Callable[[Path], bool]  # an existing path this command may replace
    what: str  # how one of ours looks, for the message, e.g. "a generated dataset"
    kind: str = FILE  # FILE; FOLDER (replaced whole); RUN_FOLDER (written into, resumed)


def check_output(
    path: str | Path, output: Output, force: bool = False, store_dir: Path | None = None
) -> Path:
    """`path` made absolute, or one line saying why `output.command` may not write it.
    `store_dir`: the suite folder the command reads, which a folder output may not hold."""
    path = Path(path).expanduser().absolute()
    target = path.resolve()
    name = f"{output.flag} {path}"
    held = _in_run_store(target, output.kind)
    if held and output.kind == FOLDER and _replaces_published(target, output):
        held = None
    if held:
        what = "file" if output.kind == FILE else "folder"
        raise HarnessError(f"{name}: {held}; give {output.flag} a new {what} elsewhere")
    if output.kind == FOLDER:
        _check_folder(path, target, output, name, store_dir)
    elif output.kind == RUN_FOLDER:
        if path.exists() and not path.is_dir():
            raise HarnessError(f"{name}: a file, not a run folder; give a folder")
        if path.is_dir() and not output.ours(path) and not force:
            found = ", ".join(n for n in CELL_FILES if (path / n).exists())
            raise HarnessError(
                f"{name}: not a run folder (no {store.CONFIG}) but holds {found}, which a run "
                "would write over; give a new folder, or add --force to write over them"
            )
    else:
        if path.is_dir() or (path.exists() and not path.is_file()):
            raise HarnessError(f"{name}: is a folder; give a file name")
        if path.exists() and not output.ours(path) and not force:
            raise HarnessError(
                f"{name}: exists and was not made by `{output.command}` (not {output.what}); "
                "give another file, or add --force to write over it"
            )
    return path


def _check_folder(
    path: Path, target: Path, output: Output, name: str, store_dir: Path | None
) -> None:
    """A folder replaced whole: never one holding the store, home, or the current folder."""
    holds = store_dir is not None and target in store_dir.resolve().parents
    if holds or target in (Path.home().resolve(), Path.cwd().resolve()):
        raise HarnessError(
            f"{name}: holds the run store (or is your home or current folder); "
            f"give {output.flag} a new folder"
        )
    if path.is_symlink() or (path.exists() and not path.is_dir()):
        raise HarnessError(f"{name}: exists and is not a folder; give {output.flag} another")
    if path.is_dir() and any(path.iterdir()) and not output.ours(path):
        raise HarnessError(
            f"{name}: not empty and not made by `{output.command}` (not {output.what}); "
            f"give {output.flag} a new folder or an empty one, or remove it yourself"
        )


def _replaces_published(target: Path, output: Output) -> bool:
    """A published store that the command made and replaces whole (`harness publish`)."""
    return (target / store.PUBLISHED_MARK).is_file() and output.ours(target)


def _in_run_store(target: Path, kind: str) -> str | None:
    """Why `target` belongs to a run store, in words; None where it does not."""
    if target.name == store.MANIFEST and _is_suite(target.parent):
        return "is a suite's manifest, the run store's index"
    for folder in target.parents:
        if _is_cell(folder):
            return (
                f"is inside the cell {folder}, which only `harness run` and `harness train` write"
            )
    if kind == FILE:
        return None
    if _is_suite(target):
        return "is a suite's run folder"
    if kind == FOLDER and _is_cell(target):
        return "is one of the run store's cells, which only `harness run` and `harness train` write"
    return None


def _is_suite(folder: Path) -> bool:
    """A folder with a manifest the runner wrote."""
    if not (folder / store.MANIFEST).is_file():
        return False
    try:
        store.read_manifest(folder)
    except (HarnessError, OSError):
        return False
    return True


def _is_cell(folder: Path) -> bool:
    if (folder / store.STATUS).is_file() or (folder / store.CELL_LOCK).exists():
        return True
    if (folder / store.CONFIG).is_file() and any((folder / n).exists() for n in CELL_FILES):
        return True
    return folder.name in _manifest_cells(folder.parent)


def _manifest_cells(suite: Path) -> set[str]:
    try:
        cells = json.loads((suite / store.MANIFEST).read_text()).get("cells", {})
    except (OSError, ValueError, AttributeError):
        return set()
    return set(cells) if isinstance(cells, dict) else set()


def run_folder_ours(folder: Path) -> bool:
    """A run folder `harness train` may write into: its own (a run's first files are there), or
    one holding nothing a cell writes."""
    return (
        (folder / store.CONFIG).is_file()
        or (folder / store.STATUS).is_file()
        or not any((folder / n).exists() for n in CELL_FILES)
    )


RUN_OUTPUT = Output(
    "--out", "harness train", run_folder_ours, f"a run folder, with {store.CONFIG}", RUN_FOLDER
)


def marked(mark: str) -> Callable[[Path], bool]:
    """Folders a writer made: they hold its marker file."""
    return lambda folder: (folder / mark).is_file()


def starts_with(prefix: bytes) -> Callable[[Path], bool]:
    """Files whose first bytes say which writer made them (a header, a magic number)."""

    def ours(path: Path) -> bool:
        try:
            with open(path, "rb") as fh:
                return fh.read(len(prefix)) == prefix
        except OSError:
            return False

    return ours


def remove_ours(path: Path, mark: str, command: str) -> None:
    """Remove a folder `command` made (it holds `mark`); anything else in the way is one line."""
    if path.is_symlink() or (path.exists() and not (path / mark).is_file()):
        raise HarnessError(
            f"{path}: in the way of `{command}` and not made by it; move it, then rerun"
        )
    if path.exists():
        shutil.rmtree(path)


def swap_in(staging: Path, out: Path, mark: str, command: str) -> None:
    """Replace `out` by `staging` with renames only: killed at any moment, one whole output (old
    or new) is at `out`, or the old one is at `<out>.old` beside it."""
    old = out.with_name(out.name + ".old")
    remove_ours(old, mark, command)
    if out.exists():
        out.rename(old)
    staging.rename(out)
    remove_ours(old, mark, command)
