"""`harness`: the command line. Each subcommand's handler imports its module lazily so that
`harness --help` is instant; a `HarnessError` anywhere is printed as one line, exit code 2."""

from __future__ import annotations

import argparse
import errno
import importlib
import sys

from harness.errors import HarnessError


def _lazy(module: str, function: str):
    """A handler that imports its module only when its subcommand runs (instant --help)."""

    def handler(args: argparse.Namespace) -> int:
        return getattr(importlib.import_module(module), function)(args)

    return handler


class _VersionAction(argparse.Action):
    """--version: the package version and git commit (the manifest records the same)."""

    def __init__(self, option_strings, dest, **kwargs):
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        from harness.version import version_line

        print(version_line())
        parser.exit()


def _whole_number(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got '{text}'") from None


def _positive_int(text: str) -> int:
    value = _whole_number(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _count(text: str) -> int:
    value = _whole_number(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def _seed(text: str) -> int:
    """A numpy seed: a whole number in [0, 2^32)."""
    value = _whole_number(text)
    if not 0 <= value < 2**32:
        raise argparse.ArgumentTypeError(f"must be in [0, 2^32), got {value}")
    return value


def _force(parser: argparse.ArgumentParser, what: str) -> None:
    """--force: the one way past the output guard's refusal of a path the command did not make."""
    parser.add_argument(
        "--force", action="store_true", help=f"write over {what} not made by this command"
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="harness",
        description="Offline-to-online RL benchmark harness (TD3 / BTD3 / UBTD3 on robosuite).",
    )
    parser.add_argument(
        "--version", action=_VersionAction, help="package version and git commit, and exit"
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_demos(sub)
    _add_train(sub)
    _add_run(sub)
    _add_store_readers(sub)
    return parser


def _add_demos(sub: argparse._SubParsersAction) -> None:
    """`harness demos ACTION`: make, read and check datasets."""
    demos = sub.add_parser("demos", help="make or inspect robomimic-format demonstration datasets")
    demos_sub = demos.add_subparsers(dest="demos_command", required=True, metavar="ACTION")
    make = demos_sub.add_parser("make", help="generate a dataset with scripted demonstrators")
    make.add_argument("name", help="lift-ph, lift-mh, lift-mg, can-ph, can-mh or can-mg")
    make.add_argument(
        "--demos",
        type=_positive_int,
        default=None,
        help="number of episodes (default: the public dataset's size)",
    )
    make.add_argument("--seed", type=_seed, default=0, help="generator seed (same seed, same data)")
    make.add_argument("--out", default=None, help="output file (default: the dataset cache)")
    _force(make, "an existing --out file")
    make.set_defaults(handler=_lazy("harness.data.demos", "make_dataset_cli"))
    info = demos_sub.add_parser("info", help="summarise a robomimic HDF5 file")
    info.add_argument("file", help="a robomimic low-dim HDF5 file or a generated dataset name")
    info.add_argument("--filter-key", default=None, help="only the demos in mask/<filter-key>")
    info.set_defaults(handler=_lazy("harness.data.demos", "dataset_info_cli"))
    card = demos_sub.add_parser(
        "card", help="a file's figures beside the public robomimic file it stands for"
    )
    card.add_argument("file", help="a generated dataset name (lift-mh, ...) or a robomimic file")
    card.add_argument(
        "--demos", type=_positive_int, default=None, help="a generated dataset's size"
    )
    card.add_argument("--seed", type=_seed, default=0, help="a generated dataset's seed")
    card.add_argument(
        "--like", default=None, help="the public dataset a file of your own stands for (lift-mh)"
    )
    card.add_argument(
        "--replay",
        type=_count,
        default=20,
        help="replay the stored actions of N demos spread over the file (default 20; 0: none)",
    )
    card.add_argument(
        "--engine", choices=("fast", "robosuite"), default="fast", help="the replay's step"
    )
    card.set_defaults(handler=_lazy("harness.data.card", "card_cli"))
    fidelity = demos_sub.add_parser(
        "fidelity", help="BC success per generated dataset beside robomimic's published figure"
    )
    fidelity.add_argument("suite_dir", help="RUNS/dataset-fidelity (suites/dataset-fidelity.yaml)")
    fidelity.add_argument(
        "--write", default=None, help="also write bc.json and fidelity.csv into this folder"
    )
    fidelity.add_argument(
        "--force", action="store_true", help="write over a bc.json or fidelity.csv made otherwise"
    )
    fidelity.set_defaults(handler=_lazy("reports.fidelity", "fidelity_cli"))
    check = demos_sub.add_parser(
        "check", help="recompute a file's observations from its states and compare, key by key"
    )
    check.add_argument("file", help="a robomimic low-dim HDF5 file or a generated dataset name")
    check.add_argument(
        "--demos", type=_positive_int, default=None, help="only the first N demos (default: all)"
    )
    check.add_argument(
        "--tolerance",
        type=float,
        default=1e-6,
        help="largest difference that passes (default 1e-6)",
    )
    check.set_defaults(handler=_lazy("harness.data.obs_check", "check_cli"))
    obs = demos_sub.add_parser(
        "obs", help="a copy of a file with other obs keys, recomputed from its states (cached)"
    )
    obs.add_argument("file", help="a robomimic low-dim HDF5 file")
    obs.add_argument("--keys", required=True, help="obs keys, comma-separated, in order")
    obs.set_defaults(handler=_lazy("harness.data.obs_from_states", "recompute_cli"))


def _add_train(sub: argparse._SubParsersAction) -> None:
    train = sub.add_parser("train", help="train one cell (pretrain on demos, then online)")
    train.add_argument("config", nargs="?", default=None, help="config YAML (omit to resume --out)")
    train.add_argument("--out", required=True, help="run folder; an existing one is resumed")
    train.add_argument("--device", default=None, help="cpu or cuda (default: the config's)")
    _force(train, "a metrics.csv, checkpoint.pt, ... in --out")
    train.set_defaults(handler=_lazy("harness.train.training", "train_cli"))


def _add_run(sub: argparse._SubParsersAction) -> None:
    run = sub.add_parser("run", help="run a suite: every cell of its matrix, under budgets")
    run.add_argument("suite", help="suite YAML (see suites/)")
    run.add_argument(
        "--runs-dir",
        default="runs",
        help="run store root (default: runs/); cells go to RUNS/<suite name>/",
    )
    run.add_argument(
        "--dry-run", action="store_true", help="print the cells and their budgets, run nothing"
    )
    run.add_argument(
        "--workers",
        type=_positive_int,
        default=None,
        help="local executor: cells at a time (default: the suite's, else the number of cores)",
    )
    run.add_argument(
        "--executor",
        choices=("local", "ray"),
        default=None,
        help="where cells run (default: the suite's, else local)",
    )
    run.add_argument(
        "--address", default=None, help="ray executor: cluster address (auto or HOST:PORT)"
    )
    run.add_argument(
        "--cells",
        default=None,
        metavar="PATTERNS",
        help="run only the cells whose folder name matches one of these comma-separated "
        "shell patterns (e.g. 'ibrl__*,*__seed15'); the others are left as they are",
    )
    run.add_argument(
        "--retry-failed",
        action="store_true",
        help="rerun cells that failed (finished ones are always skipped)",
    )
    run.add_argument(
        "--retry-exceeded",
        action="store_true",
        help="continue cells that ended budget_exceeded from their last checkpoint, under the "
        "same budget (after a fix of what cut them, e.g. memory creep)",
    )
    run.add_argument(
        "--from",
        dest="from_published",
        default=None,
        metavar="PUBLISHED",
        help="first take the finished cells of this published store (results/<suite>) whose "
        "config equals this suite's, as finished: only the rest run (a lost store restarted)",
    )
    run.add_argument(
        "--force-new",
        action="store_true",
        help="the suite changed: move the old runs aside and start anew",
    )
    run.set_defaults(handler=_lazy("harness.run.runner", "run_suite"))


def _add_store_readers(sub: argparse._SubParsersAction) -> None:
    """The commands that read a run store: status, report, export, view."""
    status = sub.add_parser(
        "status", help="show every cell of a suite run: status, progress, last evaluation"
    )
    status.add_argument("suite_dir", help="RUNS/<suite> (or one cell's folder)")
    status.set_defaults(handler=_lazy("harness.run.status", "status_cli"))

    report = sub.add_parser(
        "report", help="tables, figures, index.html and report.md from a suite's run store"
    )
    report.add_argument("suite_dir", help="RUNS/<suite>")
    report.add_argument("--out", default=None, help="report folder (default: RUNS/<suite>/report)")
    report.add_argument(
        "--with",
        dest="joined",
        action="append",
        default=[],
        metavar="STORE",
        help="also show this store's cells (a published results/<suite>, or another run "
        "store), named <its suite>:<cell>, beside the suite's own (repeatable)",
    )
    report.set_defaults(handler=_lazy("reports.report", "report_cli"))

    publish = sub.add_parser(
        "publish",
        help="a suite's finished cells as a small store to commit: configs, statuses, dataset "
        "facts, every metric in one Parquet file",
    )
    publish.add_argument("suite_dir", help="RUNS/<suite>")
    publish.add_argument(
        "--out", default=None, help="the published store (default: results/<suite>)"
    )
    publish.set_defaults(handler=_lazy("reports.publish", "publish_cli"))

    export = sub.add_parser(
        "export",
        help="the run store as TensorBoard event files, W&B offline runs and/or a score table",
        description="Every export rewrites its outputs whole from the run store as it is now "
        "(a running suite exports what it has logged so far; nothing is appended).",
    )
    export.add_argument("suite_dir", help="RUNS/<suite>")
    export.add_argument(
        "--tensorboard", metavar="DIR", help="one TensorBoard run per cell (the tensorboard extra)"
    )
    export.add_argument(
        "--wandb", metavar="DIR", help="W&B offline runs, no network (the wandb extra)"
    )
    export.add_argument(
        "--scores", metavar="FILE.csv", help="one row per cell: final success, env steps to 50%%"
    )
    _force(export, "an existing --scores file")
    export.set_defaults(handler=_lazy("reports.export", "export_cli"))

    view = sub.add_parser(
        "view", help="merge a suite's (or one cell's) Rerun recordings and open the viewer"
    )
    view.add_argument("target", help="RUNS/<suite> or one cell's folder")
    view.add_argument(
        "--save",
        default=None,
        metavar="FILE",
        help="write the merged recording to FILE instead of opening it",
    )
    _force(view, "an existing --save file")
    view.add_argument(
        "--web",
        action="store_true",
        help="serve the web viewer on localhost instead of a native window",
    )
    view.add_argument("--port", type=int, default=9090, help="--web: the HTTP port (default 9090)")
    view.add_argument(
        "--live",
        action="store_true",
        help="also stream the suite's running cells into the viewer as they train",
    )
    view.set_defaults(handler=_lazy("reports.view", "view_cli"))


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except HarnessError as err:
        print(f"harness: error: {err}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into `head` and the like
        return 0
    except OSError as err:
        if err.errno == errno.ENOSPC:  # anywhere, a file named or not: one line
            where = f" writing {err.filename}" if err.filename else ""
            print(
                f"harness: error: no space left on device{where}; free space and run the command "
                "again (cells resume from their last checkpoints)",
                file=sys.stderr,
            )
            return 2
        if err.filename is None:
            raise
        # An unwritable or vanished path, met where no check named it first: still one line.
        print(
            f"harness: error: {err.filename}: {err.strerror or err}; "
            "check the path and its permissions",
            file=sys.stderr,
        )
        return 2
    except KeyboardInterrupt:
        print("harness: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
