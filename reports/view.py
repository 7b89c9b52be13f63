"""`harness view RUNS/SUITE`: merge the cells' Rerun recordings and open (or save, or serve) them.

Every cell records under /<panel>/<cell id>/... with one recording id per suite, so the merged
recording shows every seed and algorithm side by side in the thesis' panel layout, one tab per
dataset (harness/panels.py). Each cell's file carries a one-tab layout of its own; the merge
drops those and adds the suite's, since which of several a viewer shows is up to their order."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import urllib.parse
from pathlib import Path

import yaml

from harness import store
from harness.errors import HarnessError
from harness.output_guard import Output, check_output, starts_with
from harness.panels import APP_ID, blueprint
from reports.runstore import cell_configs
from reports.variants import dataset_labels

OTHER = "other"  # the tab of cells whose config cannot be read
RRD_MAGIC = b"RRF2"  # the first bytes of every .rrd file rerun-sdk 0.41 writes
RECORDING_OUTPUT = Output("--save", "harness view", starts_with(RRD_MAGIC), "a Rerun recording")


def _rerun_cli() -> str:
    exe = Path(sys.executable).with_name("rerun")
    found = str(exe) if exe.exists() else shutil.which("rerun")
    if not found:
        raise HarnessError(
            "the `rerun` command is missing (it comes with rerun-sdk); reinstall the package"
        )
    return found


def recordings(target: Path) -> list[Path]:
    if not target.is_dir():
        what = "no such folder" if not target.exists() else "a file, not a folder"
        raise HarnessError(f"{target}: {what}; give RUNS/<suite> or one cell's folder")
    if (target / store.RECORDING).is_file():
        return [target / store.RECORDING]
    found = sorted(target.glob(f"*/{store.RECORDING}"))
    if not found:
        raise HarnessError(
            f"{target}: no Rerun recordings (cells write {store.RECORDING} when record: true)"
        )
    return found


def layout_tabs(target: Path, files: list[Path]) -> dict[str, list[str]]:
    """Dataset label (as the report prints it) -> its cells, in the suite's order: every cell of
    the manifest (one not started yet streams into a live viewer later), then any other cell
    with a recording."""
    configs: dict[str, dict] = {}
    if (target / store.MANIFEST).is_file():
        manifest = store.read_manifest(target)
        order = manifest.get("cell_order") or list(manifest.get("cells", {}))
        configs = cell_configs(target, manifest, order)
    for f in files:
        if f.parent.name not in configs:
            try:
                configs[f.parent.name] = yaml.safe_load((f.parent / store.CONFIG).read_text())
            except (OSError, yaml.YAMLError):
                configs[f.parent.name] = {}
    readable = {c: cfg for c, cfg in configs.items() if isinstance(cfg, dict) and cfg}
    labels = dataset_labels(readable)
    tabs: dict[str, list[str]] = {}
    for cell in configs:
        tabs.setdefault(labels.get(cell, OTHER), []).append(cell)
    return tabs


def _rrd_merge(inputs: list[Path], out: Path) -> None:
    """`rerun rrd merge`: it reads a file cut short by a kill up to its last whole message."""
    res = subprocess.run(
        [_rerun_cli(), "rrd", "merge", "-o", str(out), *map(str, inputs)],
        capture_output=True,
        text=True,
        env={**os.environ, "RERUN_ANALYTICS": "false"},
    )
    if res.returncode != 0:
        last = (res.stderr.strip().splitlines() or ["unknown error"])[-1]
        raise HarnessError(f"could not merge recordings: {last}")


def _without_layouts(merged: Path, tmp: Path) -> list[Path]:
    """The recordings in `merged`, one file each, without the layouts the cells' files carry."""
    from rerun.chunk import RrdReader

    reader = RrdReader(merged)
    out = []
    for i, entry in enumerate(reader.recordings()):
        out.append(tmp / f"recording{i}.rrd")
        reader.stream(store=entry).write_rrd(
            out[-1], application_id=entry.application_id, recording_id=entry.recording_id
        )
    return out


def merge(files: list[Path], out: Path, tabs: dict[str, list[str]]) -> Path:
    """The recordings in one file with the suite's layout (tabs: layout_tabs)."""
    with tempfile.TemporaryDirectory() as tmp:
        _rrd_merge(files, Path(tmp) / "cells.rrd")
        layout = Path(tmp) / "layout.rbl"
        blueprint(tabs, all_cells=True).save(APP_ID, layout)
        _rrd_merge([*_without_layouts(Path(tmp) / "cells.rrd", Path(tmp)), layout], out)
    return out


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def proxy_url(grpc_port: int) -> str:
    """Where SDKs (running cells) and viewers meet the viewer's gRPC server."""
    return f"rerun+http://127.0.0.1:{grpc_port}/proxy"


def web_url(web_port: int, grpc_port: int) -> str:
    """The page that opens the data: Rerun's web viewer alone shows its welcome page, the
    recording comes from its gRPC proxy named in ?url=."""
    return f"http://127.0.0.1:{web_port}/?url=" + urllib.parse.quote(proxy_url(grpc_port), safe="")


def view_cli(args) -> int:
    target = Path(args.target)
    save = args.save and check_output(args.save, RECORDING_OUTPUT, getattr(args, "force", False))
    files = recordings(target)
    tabs = layout_tabs(target, files)
    if save:
        if not save.parent.is_dir():
            raise HarnessError(
                f"--save {args.save}: no folder {save.parent}; create it or give another"
            )
        out = merge(files, save, tabs)
        print(f"merged {len(files)} recordings into {out}")
        return 0
    if (
        not args.web
        and sys.platform.startswith("linux")
        and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    ):
        raise HarnessError(
            "no display here for the native viewer; "
            "use `harness view --web` (then open the URL it prints) or --save FILE"
        )
    live = getattr(args, "live", False)
    if live and not (target / store.MANIFEST).is_file():
        raise HarnessError(f"{target}: --live follows a suite's running cells; give RUNS/<suite>")
    with tempfile.TemporaryDirectory() as tmp:
        merged = merge(files, Path(tmp) / "merged.rrd", tabs)
        grpc = _free_port()
        cmd = [_rerun_cli(), "--port", str(grpc), str(merged)]
        if args.web:
            cmd[1:1] = ["--web-viewer", "--bind", "127.0.0.1", "--web-viewer-port", str(args.port)]
            print(
                f"open {web_url(args.port, grpc)} "
                "(the web viewer with the recording; Ctrl-C to stop)",
                flush=True,
            )
        live_file = target / store.LIVE_FILE
        # running cells see it at their next flush and stream here too (harness/train/recording.py)
        if live:
            live_file.write_text(proxy_url(grpc) + "\n")
            print(
                f"live: running cells of {target.name} stream into this viewer as they train",
                flush=True,
            )
        # SIGTERM ends us through `finally`, so the viewer never outlives the command.
        signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
        # Its own process group: the `rerun` wrapper starts the native viewer as a child.
        viewer = subprocess.Popen(
            cmd, env={**os.environ, "RERUN_ANALYTICS": "false"}, start_new_session=True
        )
        try:
            return viewer.wait()
        finally:
            if live:
                live_file.unlink(missing_ok=True)
            with contextlib.suppress(ProcessLookupError):
                os.killpg(viewer.pid, signal.SIGTERM)
            viewer.wait(timeout=30)
