"""Rerun recordings of a cell's training (written while it trains, batched with send_columns).

Entity layout, shared by every cell so that a suite's recordings merge side by side:

    /<panel>/<cell id>/<metric>        scalars on the grad_step and env_step timelines
    /trajectories/<cell id>/eef/<k>    evaluation episode k's end-effector path (3D line strip)
    /trajectories/<cell id>/object/<k> the object's path in the same episode

The panels follow the thesis' figures (harness/panels.py, which lays them out: the cell's own file
holds a one-tab layout of its dataset, `harness view` lays a whole suite out). On resume the
scalars are rebuilt from metrics.csv (already cut back to the checkpoint), so the recording
always agrees with the metrics table; trajectories logged before a resume are not carried over.
"""

from __future__ import annotations

import csv
from collections import defaultdict
from pathlib import Path

import numpy as np

from harness import store
from harness.palette import FAILURE_RGB, SUCCESS_RGB, algorithm_color, rgb
from harness.panels import (
    APP_ID,
    MARKED,
    PANEL_OF,
    TRAJECTORIES,
    blueprint,
    suite_recording_id,
)


def recording_id(run_dir: Path) -> str:
    """Cells of one suite share a recording id, so their files merge into one recording."""
    return suite_recording_id(run_dir.resolve().parent.name)


class CellRecorder:
    """Buffers scalar rows and sends them as columns every `flush_every` rows."""

    def __init__(
        self,
        run_dir: Path,
        algorithm: str = "",
        dataset: str | None = None,
        flush_every: int = 200,
    ):
        import rerun as rr

        self._rr = rr
        self.cell = run_dir.name
        self.color = rgb(algorithm_color(algorithm))  # fixed per algorithm, in every cell's file
        self._styled: set[str] = set()
        self.rec = rr.RecordingStream(APP_ID, recording_id=recording_id(run_dir))
        # alone, the file opens on its dataset's tab (a generated name, a file's stem)
        tab = Path(dataset).stem if dataset is not None else "online"
        self.rec.save(run_dir / store.RECORDING, default_blueprint=blueprint({tab: [self.cell]}))
        self._buf: dict[str, list[tuple[int, int, float]]] = defaultdict(list)
        self._rows = 0
        self.flush_every = flush_every
        self._live_file = run_dir.parent / store.LIVE_FILE
        self._live: tuple[str, object] | None = None  # (url, stream) while a live viewer listens
        self._metrics_csv = run_dir / store.METRICS

    def log(self, phase: str, grad_step: int, env_step: int, row: dict[str, float]) -> None:
        for name, value in row.items():
            self._buf[f"/{PANEL_OF.get(name, 'other')}/{self.cell}/{name}"].append(
                (grad_step, env_step, value)
            )
            self._rows += 1
        if self._rows >= self.flush_every:
            self.flush()

    def trajectories(
        self, grad_step: int, env_step: int, paths: list[dict], succeeded: list[bool] | None = None
    ) -> None:
        """Each test episode's end-effector path, green where it succeeded and orange where not,
        and the object's path in grey-blue."""
        rr = self._rr
        self.rec.set_time("grad_step", sequence=grad_step)
        self.rec.set_time("env_step", sequence=env_step)
        for k, path in enumerate(paths):
            eef = SUCCESS_RGB if succeeded is not None and succeeded[k] else FAILURE_RGB
            for part, color in (("eef_pos", eef), ("object_pos", (90, 110, 150))):
                pts = [p for p in path[part] if p is not None]
                if len(pts) > 1:
                    self.rec.log(
                        f"/{TRAJECTORIES}/{self.cell}/{part.removesuffix('_pos')}/{k}",
                        rr.LineStrips3D(
                            [np.asarray(pts, dtype=np.float32)], colors=[color], radii=0.002
                        ),
                    )

    def _follow_live_viewer(self) -> bool:
        """Connect a second stream to a `harness view --live` viewer that has appeared (sending
        the cell's history first), drop it when the viewer has gone. The file is never touched,
        and a viewer failing never stops training."""
        try:
            url = self._live_file.read_text().strip() if self._live_file.is_file() else None
        except OSError:
            url = None
        if self._live and self._live[0] != url:
            self._live[1].disconnect()  # type: ignore[attr-defined]
            self._live = None
        if not url or self._live:
            return False
        try:
            live = self._rr.RecordingStream(APP_ID, recording_id=self.rec.get_recording_id())
            live.connect_grpc(url)
            self._live = (url, live)
            print(f"harness: streaming to the live viewer at {url}", flush=True)
            if self._metrics_csv.is_file():
                self._send(live, self._rows_of(self._metrics_csv))
            return True
        except Exception as err:  # noqa: BLE001 (a viewer's trouble is never the cell's)
            print(
                f"harness: live viewer at {url} unreachable ({err.__class__.__name__}); "
                "recording to the file only",
                flush=True,
            )
            self._live = None
        return False

    def _rows_of(self, metrics_csv: Path) -> dict[str, list[tuple[int, int, float]]]:
        rows: dict[str, list[tuple[int, int, float]]] = defaultdict(list)
        with open(metrics_csv, newline="") as fh:
            for r in csv.DictReader(fh):
                rows[f"/{PANEL_OF.get(r['metric'], 'other')}/{self.cell}/{r['metric']}"].append(
                    (int(r["grad_step"]), int(r["env_step"]), float(r["value"]))
                )
        return rows

    def _send(self, stream, buf: dict[str, list[tuple[int, int, float]]]) -> None:
        rr = self._rr
        for entity, rows in buf.items():
            if not rows:
                continue
            arr = np.asarray(rows, dtype=np.float64)
            stream.send_columns(
                entity,
                indexes=[
                    rr.TimeColumn("grad_step", sequence=arr[:, 0].astype(np.int64)),
                    rr.TimeColumn("env_step", sequence=arr[:, 1].astype(np.int64)),
                ],
                columns=rr.Scalars.columns(scalars=arr[:, 2]),
            )

    def flush(self) -> None:
        # if so, it was sent all of metrics.csv, these rows too
        just_connected = self._follow_live_viewer()
        if self._live and not just_connected:
            try:
                self._send(self._live[1], self._buf)
            except Exception:  # noqa: BLE001 (a viewer's trouble is never the cell's)
                self._live = None
        for entity in self._buf:
            if entity not in self._styled:  # the series' colour and name, once, static
                name = entity.split("/", 2)[2]
                self.rec.log(
                    entity, self._rr.SeriesLines(colors=[self.color], names=[name]), static=True
                )
                if entity.split("/")[1] in MARKED:
                    self.rec.log(
                        entity,
                        self._rr.SeriesPoints(colors=[self.color], names=[name], marker_sizes=[3]),
                        static=True,
                    )
                self._styled.add(entity)
        self._send(self.rec, self._buf)
        self._buf.clear()
        self._rows = 0
        self.rec.flush()

    def rebuild_from(self, metrics_csv: Path) -> None:
        """Resume: send every row already in metrics.csv (cut back to the checkpoint)."""
        self._buf.update(self._rows_of(metrics_csv))
        self.flush()

    def close(self) -> None:
        self.flush()
        self.rec.flush()
        self.rec.disconnect()
        if self._live:
            self._live[1].flush()  # type: ignore[attr-defined]
            self._live[1].disconnect()  # type: ignore[attr-defined]
