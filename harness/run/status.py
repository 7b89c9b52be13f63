"""`harness status RUNS/SUITE`: every cell's status, progress and last evaluation, read from the
run store alone (no torch, robosuite or suite loading: it answers in well under a second)."""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

from harness import store
from harness.config import read_yaml
from harness.errors import HarnessError


def _read(cell_dir: Path) -> tuple[dict, dict, int] | None:
    """(status, budget, pretraining steps planned) of a cell; None where its config or status
    is unreadable (a live view never stops on one cell's damaged file)."""
    try:
        config = read_yaml(cell_dir / store.CONFIG)
        b = config["budget"]
        pre = (b.get("pretrain_steps") or 0) if config.get("dataset") else 0  # no demos: none
        return store.read_status(cell_dir), b, pre
    except (HarnessError, KeyError, TypeError, AttributeError):
        return None


class CellPhase(NamedTuple):
    name: str
    """'pretrain', 'env' or 'grad'."""
    done: int
    total: int | None
    """Steps planned in this phase; None where the budget names none."""
    wall_seconds: float | None
    """The cell's wall time over every resume, written with the step counters."""


def cell_phase(cell_dir: Path) -> CellPhase | None:
    """The cell's current phase and its steps; None where its config is unreadable."""
    return _phase(_read(cell_dir))


def _phase(read: tuple[dict, dict, int] | None) -> CellPhase | None:
    if read is None:
        return None
    st, b, pre = read
    g, e = st.get("grad_step", 0), st.get("env_step", 0)
    wall = st.get("wall_seconds")
    wall = float(wall) if isinstance(wall, (int, float)) else None
    if g < pre and not e:
        return CellPhase("pretrain", g, pre, wall)
    if b.get("env_steps"):
        return CellPhase("env", e, b["env_steps"], wall)
    if b.get("grad_steps"):
        return CellPhase("grad", g, b["grad_steps"], wall)
    return CellPhase("env", e, None, wall)


def cell_progress(cell_dir: Path) -> tuple[str, float | None]:
    """'env 1200/5000' style progress of a cell and its fraction done (pretraining, where there
    is one before env steps, counts as the first half)."""
    return _progress(cell_dir, _read(cell_dir))


def cell_progress_and_phase(cell_dir: Path) -> tuple[str, CellPhase | None]:
    """cell_progress's text and cell_phase from one read of the cell's files (the live view)."""
    read = _read(cell_dir)
    return _progress(cell_dir, read)[0], _phase(read)


def _progress(cell_dir: Path, read: tuple[dict, dict, int] | None) -> tuple[str, float | None]:
    phase = _phase(read)
    if phase is None or read is None:
        try:
            return store.read_status(cell_dir).get("status", "pending"), None
        except HarnessError:
            return "status unreadable", None
    (name, done, total, _), (_, b, pre) = phase, read
    if total is None:
        return f"{name} {done}", None
    share = 0.5 if pre and b.get("env_steps") else 1.0  # of the whole, this phase's
    start = 0.5 if name == "env" and share == 0.5 else 0.0
    return f"{name} {done}/{total}", start + share * done / total


def status_cli(args) -> int:
    suite_dir = Path(args.suite_dir)
    if not (suite_dir / store.MANIFEST).exists():
        if (suite_dir / store.CONFIG).exists():  # one cell
            cells = [suite_dir.name]
            suite_dir = suite_dir.parent
        else:
            raise HarnessError(
                f"{suite_dir}: not a suite run folder (no {store.MANIFEST}); give RUNS/<suite>"
            )
    else:
        manifest = store.read_manifest(suite_dir)
        cells = manifest.get("cell_order") or list(manifest["cells"])
    width = max(len(c) for c in cells)
    print(f"{'cell':<{width}}  {'status':<15} {'progress':<20} {'wall':>8}  last evaluation")
    for c in cells:
        d = suite_dir / c
        st = store.read_status(d)
        prog = cell_progress(d)[0] if d.exists() else "-"
        ev = st.get("last_eval") or {}
        last = f"return {ev['eval_return']:.2f}, success {ev['eval_success']:.0%}" if ev else "-"
        reason = (
            f" ({st['stop_reason']})"
            if st.get("stop_reason") and st.get("status") != "done"
            else ""
        )
        wall = f"{st['wall_seconds']:.0f}s" if "wall_seconds" in st else "-"
        print(
            f"{c:<{width}}  {st.get('status', 'pending') + reason:<15} {prog:<20} {wall:>8}  {last}"
        )
        if st.get("status") == "failed" and st.get("error"):
            print(f"{'':<{width}}  error: {str(st['error']).splitlines()[-1][:300]}")
    return 0
