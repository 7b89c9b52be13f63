"""`harness export RUNS/SUITE`: the run store in the formats other tools read.

- `--tensorboard DIR`: one TensorBoard run (a folder of event files) per cell, named by its
  variant label and seed; every row of metrics.csv a scalar `<phase>/<metric>` (pretrain rows
  against gradient steps, online and eval rows against env steps), the resolved config as text,
  and the hparams dashboard's data: the keys that differ between cells as hparams, final test
  success and env steps to 50% as its metrics.
- `--wandb DIR`: one W&B offline run per cell (project = suite, group = variant label, name =
  cell id, config = resolved config), written with no network; `wandb sync DIR` uploads them.
- `--scores FILE.csv`: one row per cell (algorithm, label, dataset, seed, final_success,
  env_steps_to_50, ...), the tidy per-run table rliable and openrlbenchmark start from.

Every export rewrites its outputs whole from the run store as it is at that moment (a running
suite exports what its cells have logged so far): nothing is appended, so a cell resumed from
a checkpoint, whose metrics.csv was cut back and logged again, never shows a row twice. A folder
is built beside its target and swapped in, so a killed export leaves the previous one whole.
Reads the run store only (reports/runstore.py); tensorboard and wandb are optional extras.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib
import json
import math
import os
import re
import shutil
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from harness import store
from harness.errors import HarnessError
from harness.output_guard import (
    FOLDER,
    Output,
    check_output,
    marked,
    remove_ours,
    starts_with,
    swap_in,
)
from reports.runstore import SuiteRun, read_suite_run
from reports.tables import per_cell
from reports.variants import flatten

MARK = ".harness-export"  # in every folder an export made: the only folders an export replaces
SCORE_COLUMNS = [
    "algorithm",
    "label",
    "dataset",
    "seed",
    "final_success",
    "env_steps_to_50",
    "variant",
    "cell",
    "status",
]
SCORES_OUTPUT = Output(
    "--scores",
    "harness export",
    starts_with((",".join(SCORE_COLUMNS) + "\n").encode()),
    "a score table: its header line is " + ",".join(SCORE_COLUMNS),
)
HPARAM_METRICS = {  # tag -> (per_cell column, what the hparams dashboard calls it)
    "hparams/final_success": ("final_success", "final test success"),
    "hparams/env_steps_to_50": ("env_steps_to_50", "env steps to 50% test success"),
}
SESSION_STATUS = {  # store status -> the hparams dashboard's (pending and interrupted: unknown)
    "done": "STATUS_SUCCESS",
    "budget_exceeded": "STATUS_SUCCESS",
    "diverged": "STATUS_FAILURE",
    "failed": "STATUS_FAILURE",
    "running": "STATUS_RUNNING",
}
STEP_OF_PHASE = {"pretrain": "grad_step", "online": "env_step", "eval": "env_step"}


@dataclass(frozen=True)
class Cell:
    """What every exporter needs of one cell."""

    cell: str
    name: str  # the variant label and seed, safe as a folder name
    algorithm: str
    label: str
    dataset: str
    seed: int
    status: str
    env_step: int
    config: dict
    config_text: str
    hparams: dict[str, bool | float | str]  # the suite's swept keys, this cell's values
    scores: dict[str, float]  # final_success, env_steps_to_50 (NaN where none yet)
    rows: pd.DataFrame  # this cell's metrics.csv rows, in file order


def safe_name(text: str) -> str:
    """A folder name that reads like `text`: path separators, spaces and shell-special
    characters become '_', no leading dot, at most 200 characters."""
    name = re.sub(r"[^A-Za-z0-9._=,+\[\]-]+", "_", text).lstrip(".") or "_"
    if len(name) > 200:
        name = name[:187] + "_" + hashlib.sha1(text.encode()).hexdigest()[:12]
    return name


def _hparam_value(value: Any) -> bool | float | str:
    if isinstance(value, bool):
        return value
    if isinstance(value, (int, float)):
        return float(value)
    return value if isinstance(value, str) else json.dumps(value)


def swept_keys(configs: dict[str, dict]) -> list[str]:
    """The flattened config keys whose values differ between cells (the seed included)."""
    flats = [flatten(c) for c in configs.values()]
    keys = sorted({k for f in flats for k in f})
    return [k for k in keys if len({json.dumps(f.get(k), default=str) for f in flats}) > 1]


def _hparams(flat: dict, keys: list[str], label: str) -> dict[str, bool | float | str]:
    """The cell's swept values, each key of one type across cells (text where types mix)."""
    out: dict[str, bool | float | str] = {"variant": label}
    out.update({k: _hparam_value(flat.get(k)) for k in keys})
    return out


def _one_type(cells: list[Cell]) -> list[Cell]:
    """Where a key's values mix types across cells (None and 2.0), every value becomes text:
    TensorBoard's hparams need one type per key."""
    keys = {k for c in cells for k in c.hparams}
    mixed = {k for k in keys if len({type(c.hparams.get(k)) for c in cells}) > 1}
    for c in cells:
        for k in mixed & set(c.hparams):
            v = c.hparams[k]
            c.hparams[k] = v if isinstance(v, str) else json.dumps(v)
    return cells


def read_cells(run: SuiteRun) -> list[Cell]:
    """Every cell of the suite, in the manifest's order, with what it has logged so far."""
    texts: dict[str, str] = {}
    for cell in run.cells["cell"]:
        path = run.dir / cell / store.CONFIG
        # the file as it is; a cell not started yet: the manifest's copy (runstore.cell_configs)
        texts[cell] = (
            path.read_text()
            if path.is_file()
            else yaml.safe_dump(run.configs[cell], sort_keys=False)
        )
    keys = swept_keys(run.configs)
    several_datasets = run.cells["dataset"].nunique() > 1
    scores = per_cell(run).set_index("cell")
    rows = {c: g for c, g in run.metrics.groupby("cell", sort=False)}
    empty = run.metrics.iloc[:0]
    cells, taken = [], set()
    for _, r in run.cells.iterrows():
        parts = [r["label"], r["dataset"]] if several_datasets else [r["label"]]
        name = safe_name("_".join([*parts, f"seed{r['seed']}"]))
        stem, n = name, 2
        while name in taken:  # two labels alike once made safe: keep them apart
            name, n = f"{stem}_{n}", n + 1
        taken.add(name)
        cells.append(
            Cell(
                cell=r["cell"],
                name=name,
                algorithm=str(r["algorithm"]),
                label=str(r["label"]),
                dataset=str(r["dataset"]),
                seed=int(r["seed"]),
                status=str(r["status"]),
                env_step=int(r["env_step"] or 0),
                config=run.configs[r["cell"]],
                config_text=texts[r["cell"]],
                hparams=_hparams(flatten(run.configs[r["cell"]]), keys, str(r["label"])),
                scores={
                    col: float(scores.at[r["cell"], col]) for col, _ in HPARAM_METRICS.values()
                },
                rows=rows.get(r["cell"], empty),
            )
        )
    return _one_type(cells)


# Output folders: refused where a rewrite could lose what the export did not make.


def _check_folder(out: Path, run: SuiteRun, flag: str) -> None:
    folder = Output(flag, "harness export", marked(MARK), f"a folder with {MARK}", kind=FOLDER)
    check_output(out, folder, store_dir=run.dir)


@contextlib.contextmanager
def _staged(out: Path, what: str) -> Iterator[Path]:
    """A fresh folder beside `out`, swapped in with renames once the block succeeds."""
    new = out.with_name(out.name + ".new")
    remove_ours(new, MARK, "harness export")  # a half-made export of a killed run
    new.mkdir(parents=True)
    (new / MARK).write_text(f"{what}; `harness export` rewrites this folder whole\n")
    yield new
    swap_in(new, out, MARK, "harness export")


def _need(module: str, extra: str) -> Any:
    """The optional library behind an option, or one line saying which extra brings it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise HarnessError(
            f"--{extra} needs the {extra} extra: pip install -e '.[{extra}]' "
            f"(or pip install {extra})"
        ) from None


# Scores


def write_scores(run: SuiteRun, path: Path) -> Path:
    """One row per cell: the tidy per-run score table (NaN, an empty field, where a cell has no
    evaluation yet or never reached 50%)."""
    cells = per_cell(run)[SCORE_COLUMNS]
    tmp = path.with_name(path.name + ".tmp")
    path.parent.mkdir(parents=True, exist_ok=True)
    cells.to_csv(tmp, index=False)
    os.replace(tmp, path)
    return path


# TensorBoard


def _tag(phase: str, metric: str) -> str:
    return f"{phase}/{metric}"


def _indented(text: str) -> str:
    """Markdown code block (TensorBoard's text plugin renders markdown)."""
    return "\n".join("    " + line for line in text.splitlines())


def _tb_cell(tb: Any, folder: Path, cell: Cell, wall: float) -> None:
    from tensorboard.compat.proto import event_pb2, summary_pb2
    from tensorboard.plugins.hparams import summary_v2 as hp
    from tensorboard.plugins.text.summary_v2 import text_pb

    writer = tb.EventFileWriter(str(folder), max_queue_size=1000, flush_secs=3600)

    def emit(step: int, summary: Any) -> None:
        writer.add_event(event_pb2.Event(wall_time=wall, step=int(step), summary=summary))

    about = (
        f"cell `{cell.cell}`: {cell.label} on {cell.dataset}, seed {cell.seed}, "
        f"status {cell.status} at {cell.env_step} env steps"
    )
    emit(0, text_pb("cell", about))
    emit(0, text_pb("config", _indented(cell.config_text)))
    emit(0, hp.hparams_pb(cell.hparams, trial_id=cell.name, start_time_secs=wall))
    for phase, grad, env, value, metric in zip(
        cell.rows["phase"],
        cell.rows["grad_step"],
        cell.rows["env_step"],
        cell.rows["value"],
        cell.rows["metric"],
    ):
        step = grad if STEP_OF_PHASE.get(phase) == "grad_step" else env
        value_pb = summary_pb2.Summary.Value(tag=_tag(phase, metric), simple_value=value)
        emit(step, summary_pb2.Summary(value=[value_pb]))
    for tag, (column, _) in HPARAM_METRICS.items():
        if not math.isnan(cell.scores[column]):
            value_pb = summary_pb2.Summary.Value(tag=tag, simple_value=cell.scores[column])
            emit(cell.env_step, summary_pb2.Summary(value=[value_pb]))
    if cell.status in SESSION_STATUS:
        emit(cell.env_step, _session_end(SESSION_STATUS[cell.status], wall))
    writer.close()


def _session_end(status: str, wall: float) -> Any:
    """The hparams dashboard's Status column (summary_v2 has no writer for it without TF)."""
    from tensorboard.compat.proto import summary_pb2
    from tensorboard.plugins.hparams import api_pb2, metadata, plugin_data_pb2

    info = plugin_data_pb2.SessionEndInfo(status=api_pb2.Status.Value(status), end_time_secs=wall)
    data = plugin_data_pb2.HParamsPluginData(session_end_info=info)
    summary = summary_pb2.Summary()
    summary.value.add(
        tag=metadata.SESSION_END_INFO_TAG,
        metadata=metadata.create_summary_metadata(data),
        tensor=metadata.NULL_TENSOR,
    )
    return summary


def write_tensorboard(run: SuiteRun, out: Path, cells: list[Cell] | None = None) -> Path:
    """DIR/<label>_seed<seed>/ per cell (the dataset too where the suite has several) and the
    hparams dashboard's experiment (every swept key, both score metrics) in DIR itself."""
    tb = _need("tensorboard.summary.writer.event_file_writer", "tensorboard")
    from tensorboard.compat.proto import event_pb2
    from tensorboard.plugins.hparams import summary_v2 as hp

    cells = read_cells(run) if cells is None else cells
    wall = time.time()
    with _staged(out, f"TensorBoard export of {run.dir}") as new:
        for cell in cells:
            (new / cell.name).mkdir()
            _tb_cell(tb, new / cell.name, cell, wall)
        domains: dict[str, list] = {}
        for cell in cells:
            for k, v in cell.hparams.items():
                if v not in domains.setdefault(k, []):
                    domains[k].append(v)
        experiment = hp.hparams_config_pb(
            hparams=[hp.HParam(k, hp.Discrete(sorted(vs))) for k, vs in domains.items()],
            metrics=[
                hp.Metric(tag, display_name=name) for tag, (_, name) in HPARAM_METRICS.items()
            ],
            time_created_secs=wall,
        )
        writer = tb.EventFileWriter(str(new))
        writer.add_event(event_pb2.Event(wall_time=wall, step=0, summary=experiment))
        writer.close()
    return out


# Weights & Biases


@contextlib.contextmanager
def _offline_env(root: Path) -> Iterator[None]:
    """WANDB_MODE=offline and WANDB_DIR for the export's runs (and the wandb service they
    start), the caller's environment restored afterwards."""
    saved = {k: os.environ.get(k) for k in ("WANDB_MODE", "WANDB_DIR", "WANDB_SILENT")}
    os.environ.update(WANDB_MODE="offline", WANDB_DIR=str(root), WANDB_SILENT="true")
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def run_id(run: SuiteRun, cell: str) -> str:
    """Stable across exports of one run store (a later export syncs into the same W&B run,
    not a new one), new for a new store of the same suite (`harness run --force-new`)."""
    key = f"{run.manifest.get('suite')}\0{run.manifest.get('first_started')}\0{cell}"
    return hashlib.sha256(key.encode()).hexdigest()[:16]


def _history(rows: pd.DataFrame) -> Iterator[dict[str, float | int]]:
    """One W&B history row per logging point (phase, grad step, env step, episode): a new one
    where any of those changes or a metric comes again, so every CSV row is logged once."""
    current: dict[str, float | int] = {}
    at: tuple | None = None
    for phase, grad, env, ep, metric, value in zip(
        rows["phase"],
        rows["grad_step"],
        rows["env_step"],
        rows["episode"],
        rows["metric"],
        rows["value"],
    ):
        tag = _tag(phase, metric)
        if (phase, grad, env, ep) != at or tag in current:
            if current:
                yield current
            at = (phase, grad, env, ep)
            current = {"grad_step": int(grad), "env_step": int(env), "episode": int(ep)}
        current[tag] = float(value)
    if current:
        yield current


def _wandb_settings(wandb: Any) -> Any:
    fields: dict[str, Any] = {"console": "off", "disable_git": True, "save_code": False}
    fields["silent"] = True
    newer = {"x_disable_stats": True, "x_disable_machine_info": True, "x_save_requirements": False}
    known = getattr(wandb.Settings, "model_fields", {})  # older releases lack these
    fields.update({k: v for k, v in newer.items() if k in known})
    return wandb.Settings(**fields)


def write_wandb(run: SuiteRun, out: Path, cells: list[Cell] | None = None) -> Path:
    """DIR/offline-run-*-<id>/ per cell: an offline run, as `wandb.init(mode='offline')`
    writes it; `wandb sync DIR` uploads them all."""
    wandb = _need("wandb", "wandb")
    cells = read_cells(run) if cells is None else cells
    several_datasets = len({c.dataset for c in cells}) > 1
    suite = str(run.manifest.get("suite") or run.dir.name)
    with _staged(out, f"W&B offline export of {run.dir}") as new, _offline_env(new):
        settings = _wandb_settings(wandb)
        try:
            for cell in cells:
                wb = wandb.init(
                    project=suite,
                    group=f"{cell.label} {cell.dataset}" if several_datasets else cell.label,
                    job_type=cell.dataset,
                    name=cell.cell,
                    id=run_id(run, cell.cell),
                    config=cell.config,
                    dir=str(new),
                    mode="offline",
                    settings=settings,
                )
                for step in ("grad_step", "env_step", "episode"):
                    wb.define_metric(step)
                for phase, step in STEP_OF_PHASE.items():
                    wb.define_metric(f"{phase}/*", step_metric=step)
                for row in _history(cell.rows):
                    wb.log(row)
                scored = {k: v for k, v in cell.scores.items() if not math.isnan(v)}
                wb.summary.update({**scored, "status": cell.status, "variant": cell.label})
                wb.finish()
        finally:
            teardown = getattr(wandb, "teardown", None)
            if teardown is not None:
                teardown()  # stops the wandb service process this export started
        _flatten_wandb_dir(new)
    return out


def _flatten_wandb_dir(folder: Path) -> None:
    """wandb writes its runs to DIR/wandb/offline-run-*/; they move up to DIR/offline-run-*/,
    where `wandb sync DIR` looks (a run folder holds all it needs and may be moved, as runs
    copied off a cluster are), and wandb's own symlinks to its latest run and logs go."""
    inner = folder / "wandb"
    for run_dir in sorted(inner.glob("offline-run-*")):
        run_dir.rename(folder / run_dir.name)
    shutil.rmtree(inner)


# The command


def export(
    suite_dir: str | Path,
    tensorboard: str | Path | None = None,
    wandb: str | Path | None = None,
    scores: str | Path | None = None,
    force: bool = False,
) -> dict[str, Path]:
    """`force`: write --scores over a file that is not a score table."""
    if tensorboard is None and wandb is None and scores is None:
        raise HarnessError(
            "nothing to export: give --tensorboard DIR, --wandb DIR and/or --scores FILE.csv"
        )
    run = read_suite_run(suite_dir)
    folders = {
        flag: Path(os.path.abspath(p))
        for flag, p in (("--tensorboard", tensorboard), ("--wandb", wandb))
        if p is not None
    }
    if len(folders) == 2:
        a, b = folders.values()
        if a == b or a in b.parents or b in a.parents:
            raise HarnessError(
                f"--tensorboard {tensorboard} and --wandb {wandb}: give two separate folders "
                "(each export rewrites its folder whole)"
            )
    for flag, path in folders.items():
        _check_folder(path, run, flag)
        extra = flag.lstrip("-")
        _need(
            "tensorboard.summary.writer.event_file_writer" if extra == "tensorboard" else extra,
            extra,
        )
    if scores is not None:
        scores = check_output(scores, SCORES_OUTPUT, force)
    written: dict[str, Path] = {}
    cells = read_cells(run) if folders else []
    if "--tensorboard" in folders:
        written["tensorboard"] = write_tensorboard(run, folders["--tensorboard"], cells)
    if "--wandb" in folders:
        written["wandb"] = write_wandb(run, folders["--wandb"], cells)
    if scores is not None:
        written["scores"] = write_scores(run, Path(scores))
    return written


def export_cli(args) -> int:
    written = export(
        args.suite_dir, args.tensorboard, args.wandb, args.scores, getattr(args, "force", False)
    )
    if "tensorboard" in written:
        tb = written["tensorboard"]
        print(f"tensorboard: {tb}  (view: tensorboard --logdir {tb})")
    if "wandb" in written:
        wb = written["wandb"]
        print(f"wandb:       {wb}  (upload: wandb sync {wb})")
    if "scores" in written:
        print(f"scores:      {written['scores']}")
    return 0
