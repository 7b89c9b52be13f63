"""`harness view RUNS/SUITE`: merge the cells' Rerun recordings and open (or save, or serve) them.

Every cell records under /<panel>/<cell id>/... with one recording id per suite, so the merged
recording shows every seed and algorithm side by side in the thesis' panel layout."""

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

from harness import store
from harness.errors import HarnessError


def _rerun_cli() -> str:
    exe = Path(sys.executable).with_name("rerun")
    found = str(exe) if exe.exists() else shutil.which("rerun")
    if not found:
        raise HarnessError(
            "the `rerun` command is missing (it comes with rerun-sdk); reinstall the package"
        )
    return found


def recordings(target: Path) -> list[Path]:
    if (target / store.RECORDING).is_file():
        return [target / store.RECORDING]
    found = sorted(target.glob(f"*/{store.RECORDING}"))
    if not found:
        raise HarnessError(
            f"{target}: no Rerun recordings (cells write {store.RECORDING} when record: true)"
        )
    return found


def merge(files: list[Path], out: Path) -> Path:
    env = {**os.environ, "RERUN_ANALYTICS": "false"}
    res = subprocess.run(
        [_rerun_cli(), "rrd", "merge", "-o", str(out), *map(str, files)],
        capture_output=True,
        text=True,
        env=env,
    )
    if res.returncode != 0:
        last = (res.stderr.strip().splitlines() or ["unknown error"])[-1]
        raise HarnessError(f"could not merge recordings: {last}")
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
    files = recordings(target)
    if args.save:
        out = merge(files, Path(args.save))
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
        merged = merge(files, Path(tmp) / "merged.rrd")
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
