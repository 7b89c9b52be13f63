"""Rerun recordings of a cell's training (written while it trains, batched with send_columns).

Entity layout, shared by every cell so that a suite's recordings merge side by side:

    /<panel>/<cell id>/<metric>        scalars on the grad_step and env_step timelines
    /trajectories/<cell id>/eef/<k>    evaluation episode k's end-effector path (3D line strip)
    /trajectories/<cell id>/object/<k> the object's path in the same episode

The panels follow the thesis' figures (see PANELS); `blueprint()` lays them out. On resume the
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

APP_ID = "o2o-harness"
PANELS: dict[str, tuple[str, ...]] = {
    "batch_q_minmax": ("q1_min", "q1_max", "q2_min", "q2_max"),  # Fig. 7-1
    "batch_q_mean": ("q1_mean", "q2_mean"),  # Fig. 7-2
    "random_q": (
        "rand_q1_min",
        "rand_q1_max",
        "rand_q2_min",
        "rand_q2_max",
        "rand_q1_mean",
        "rand_q2_mean",
    ),  # Fig. 7-3
    "test_return": ("eval_return",),  # Fig. 7-4
    "test_success": ("eval_success",),
    "test_length": ("eval_length",),
    "estimation_bias": ("bias_mean", "bias_std"),
    "losses": ("critic_loss", "actor_loss", "random_loss"),
    "td_target": ("target_min", "target_max"),
    "td_target_clipped": ("target_clip_frac",),
    "training_return": ("train_return",),
    "training_success": ("train_success",),
    "training_length": ("train_length",),
    "speed": ("env_steps_per_s",),
}  # one scale per panel: a 0-1 rate never shares a y axis with an episode length
PANEL_OF = {m: p for p, ms in PANELS.items() for m in ms}
TITLES = {
    "batch_q_minmax": "Q min / max on replay batches (Fig. 7-1)",
    "batch_q_mean": "Q mean on replay batches (Fig. 7-2)",
    "random_q": "Q on random box pairs (Fig. 7-3)",
    "test_return": "Average test return (Fig. 7-4)",
    "test_success": "Test success rate",
    "test_length": "Test episode length",
    "estimation_bias": "Estimation bias Q - G on test episodes",
    "losses": "Losses",
    "td_target": "TD target range before clipping",
    "td_target_clipped": "Fraction of TD targets clipped (BTD3, UBTD3)",
    "training_return": "Training episode return",
    "training_success": "Training episode success",
    "training_length": "Training episode length",
    "speed": "Env steps per second",
}


def blueprint():
    """Panels laid out like the thesis' figures, with the evaluation trajectories beside them."""
    import rerun.blueprint as rrb

    series = [rrb.TimeSeriesView(origin=f"/{p}", name=TITLES[p]) for p in PANELS]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Grid(*series),
            rrb.Spatial3DView(
                origin="/trajectories", name="Test episodes: end-effector and object"
            ),
            column_shares=[3, 1],
        ),
        collapse_panels=True,
    )


def recording_id(run_dir: Path) -> str:
    """Cells of one suite share a recording id, so their files merge into one recording."""
    return f"{APP_ID}/{run_dir.resolve().parent.name}"


class CellRecorder:
    """Buffers scalar rows and sends them as columns every `flush_every` rows."""

    def __init__(self, run_dir: Path, algorithm: str = "", flush_every: int = 200):
        import rerun as rr

        self._rr = rr
        self.cell = run_dir.name
        self.color = rgb(algorithm_color(algorithm))  # fixed per algorithm, in every cell's file
        self._styled: set[str] = set()
        self.rec = rr.RecordingStream(APP_ID, recording_id=recording_id(run_dir))
        self.rec.save(run_dir / store.RECORDING, default_blueprint=blueprint())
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
                        f"/trajectories/{self.cell}/{part.removesuffix('_pos')}/{k}",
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
                self.rec.log(
                    entity,
                    self._rr.SeriesLines(colors=[self.color], names=[entity.split("/", 2)[2]]),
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
