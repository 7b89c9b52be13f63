"""`harness status RUNS/SUITE`: every cell's status, progress and last evaluation, read from the
run store alone (no torch, robosuite or suite loading: it answers in well under a second)."""

from __future__ import annotations

from collections import Counter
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


def cells_text(n: int) -> str:
    """'1 cell' or '3 cells'."""
    return f"{n} cell" if n == 1 else f"{n} cells"


def duration_text(secs: float) -> str:
    """'42.0 min' or '3.5 h'."""
    return f"{secs / 3600:.1f} h" if secs >= 5400 else f"{secs / 60:.1f} min"


def time_left(cells: list[tuple[str, str, float | None]]) -> float | None:
    """Cell time (seconds of one worker) the unfinished cells still need, from (variant, status,
    wall seconds) rows: each needs the mean wall time of its variant's done cells (all done
    cells' where its variant has none), less the wall time it has already run. None before any
    cell is done or once none is left to run (finished, or failed: a rerun does not retry it).
    A crude figure (a cell's cost varies with how often it succeeds), but the one a researcher
    planning the next sitting needs."""
    done = [(v, float(w)) for v, st, w in cells if st == "done" and w]
    todo = [(v, ran) for v, st, ran in cells if st not in store.FINISHED and st != "failed"]
    if not done or not todo:
        return None
    overall = sum(w for _, w in done) / len(done)
    by_variant: dict[str, list[float]] = {}
    for v, w in done:
        by_variant.setdefault(v, []).append(w)
    left = 0.0
    for v, ran in todo:
        ws = by_variant.get(v)
        left += max(0.0, (sum(ws) / len(ws) if ws else overall) - (ran or 0.0))
    return left


def status_cli(args) -> int:
    suite_dir = Path(args.suite_dir)
    if not (suite_dir / store.MANIFEST).exists():
        if (suite_dir / store.CONFIG).exists():  # one cell
            cells = [suite_dir.name]
            suite_dir = suite_dir.parent
            manifest = None
        else:
            raise HarnessError(
                f"{suite_dir}: not a suite run folder (no {store.MANIFEST}); give RUNS/<suite>"
            )
    else:
        manifest = store.read_manifest(suite_dir)
        cells = manifest.get("cell_order") or list(manifest["cells"])
    listed = (manifest or {}).get("cells") or {}
    keys = {c: (listed.get(c) or {}).get("keys") or {} for c in cells}
    width = max(len(c) for c in cells)
    rows: list[tuple[str, str, float | None]] = []
    lines: list[tuple[str, str, str, str, str, str | None]] = []
    for c in cells:
        d = suite_dir / c
        st = store.read_status(d)
        prog = cell_progress(d)[0] if d.exists() else "-"
        ev = st.get("last_eval") or {}
        last = f"return {ev['eval_return']:.2f}, success {ev['eval_success']:.0%}" if ev else "-"
        gone = store.process_gone(st)
        if gone:  # a rerun resumes it from its last checkpoint
            st = {**st, "status": "stopped", "stop_reason": gone}
        reason = (
            f" ({st['stop_reason']})"
            if st.get("stop_reason") and st.get("status") != "done"
            else ""
        )
        wall = f"{st['wall_seconds']:.0f}s" if "wall_seconds" in st else "-"
        error = None
        if st.get("status") == "failed" and st.get("error"):
            error = str(st["error"]).splitlines()[-1][:300]
        lines.append((c, st.get("status", "pending") + reason, prog, wall, last, error))
        variant = ",".join(f"{k}={v}" for k, v in sorted(keys.get(c, {}).items()) if k != "seed")
        rows.append((variant, st.get("status", "pending"), st.get("wall_seconds")))
    # a stop reason ("diverged (q1_max = 105.9, beyond q_bound 100)") widens its column, so
    # the columns after it still line up
    sw = max([15] + [len(line[1]) for line in lines])
    print(f"{'cell':<{width}}  {'status':<{sw}} {'progress':<20} {'wall':>8}  last evaluation")
    for c, status, prog, wall, last, error in lines:
        print(f"{c:<{width}}  {status:<{sw}} {prog:<20} {wall:>8}  {last}")
        if error:
            print(f"{'':<{width}}  error: {error}")
    if len(rows) > 1:
        counts = Counter(st_ for _, st_, _ in rows)
        line = f"{len(rows)} cells: " + ", ".join(f"{v} {k}" for k, v in counts.items())
        left = time_left(rows)
        if left is not None:
            line += (
                f"; about {duration_text(left)} of cell time left at the done cells' wall times "
                "(per variant; divide by the workers)"
            )
        print(line)
    return 0
