"""Suites: a YAML matrix of cells, validated strictly before anything runs.

    name: smoke                      # runs/<name>/ (default: the file's stem)
    description: ...
    base: {...}                      # a TrainConfig mapping shared by every cell
    matrix:                          # dotted config keys -> values; cells = the product
      algorithm: [td3, btd3, ubtd3]
      dataset: [lift-mh, can-mg]
      seed: [0, 15, 22, 96]
      ubtd3.k_state: [1.0, 2.0]      # <preset>.<learner key>: only varies that preset's cells
    include: [{algorithm: ubtd3, dataset: lift-mh, seed: 0, learner.k_action: 2.0}]
    exclude: [{algorithm: td3, dataset: can-mg}]   # drops cells matching every given key
    budget: {wall_seconds: 3600, memory_mb: 6000}  # per cell, over base.budget
    executor: {kind: local, workers: 2}

Cells run in the matrix's order, include rules after it; where the matrix's first axis is
`seed` (seeds first: every algorithm gets seed 0 before any gets the next), an include rule's
cell runs with its seed's cells, so a partial run holds whole seeds.

Every error is one line naming the file, the line and the key, with the nearest valid name for
a typo. YAML is loaded with the safe loader: a suite can never run code.
"""

from __future__ import annotations

import fnmatch
import itertools
import re
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any, Literal, get_type_hints

import yaml

from algorithms.registry import LEARNERS, learner_keys
from harness.config import (
    from_mapping,
    nearest,
    parse_yaml_tree,
    printable,
    read_text,
    to_mapping,
)
from harness.errors import HarnessError
from harness.run.executors import STALL_SECONDS
from harness.train.budgets import Budget
from harness.train.cell_config import ResolvedConfig, TrainConfig, resolve

SEED_KEY = "seed"


@dataclass(frozen=True)
class ExecutorConfig:
    """Where cells run."""

    kind: Literal["local", "ray"] = "local"
    """local: subprocesses on this machine; ray: Ray tasks on a cluster."""
    workers: int = 0
    """Local: cells at a time (0 = the number of cores)."""
    address: str = "auto"
    """Ray: cluster address (auto, or HOST:PORT)."""
    cpus_per_cell: float = 1.0
    """Ray: CPUs reserved per cell."""
    grace_seconds: float = 30.0
    """After SIGTERM, how long a cell may take to checkpoint before SIGKILL."""
    lost_node_retries: int = 2
    """Ray: how often a cell whose node was lost is resumed from its checkpoint on another node
    before it is left `interrupted` for a later `harness run`."""
    stall_seconds: float | None = STALL_SECONDS
    """A running cell whose process uses no CPU time and writes no status for this long is hung
    (seen once, after a full disk): it is stopped and left `interrupted` for a later `harness
    run` to resume, instead of holding its worker until its wall budget. null: never."""

    def __post_init__(self) -> None:
        if self.workers < 0:
            raise ValueError(
                f"workers must be >= 1 (or 0 for the number of cores), got {self.workers}"
            )
        if self.lost_node_retries < 0:
            raise ValueError(f"lost_node_retries must be >= 0, got {self.lost_node_retries}")
        if self.stall_seconds is not None and self.stall_seconds <= 0:
            raise ValueError(f"stall_seconds must be > 0 (or null), got {self.stall_seconds}")
        if self.cpus_per_cell <= 0 or self.grace_seconds < 0:
            raise ValueError("cpus_per_cell must be > 0 and grace_seconds >= 0")


@dataclass(frozen=True)
class SuiteFile:
    name: str = ""
    description: str = ""
    base: dict[str, Any] = field(default_factory=dict)
    matrix: dict[str, list[Any]] = field(default_factory=dict)
    include: list[dict[str, Any]] = field(default_factory=list)
    exclude: list[dict[str, Any]] = field(default_factory=list)
    budget: dict[str, Any] = field(default_factory=dict)
    executor: ExecutorConfig = field(default_factory=ExecutorConfig)


@dataclass(frozen=True)
class Cell:
    id: str
    keys: dict[str, Any]  # the matrix/include values that define it
    config: ResolvedConfig
    learner_set: dict[str, Any] = field(default_factory=dict)
    """The learner keys the suite sets on this cell (base, matrix, include; a preset-scoped key
    only on its preset) to other values than its preset's: the report's label names them beside
    the keys that vary, so a key every cell of an algorithm shares (`rlpd[updates_per_step=1]`)
    does not read as the paper's preset."""


@dataclass(frozen=True)
class Suite:
    name: str
    path: Path
    text: str
    description: str
    cells: tuple[Cell, ...]
    executor: ExecutorConfig
    budget: Budget  # the shared per-cell budget (cells may override pieces)


# ---------------------------------------------------------------------------------------------
# YAML with line numbers.
# ---------------------------------------------------------------------------------------------
def _line_map(node, path=(), out=None, seen=None) -> dict[tuple, int]:
    """(key, path, ...) -> 1-based line, for every mapping key and list item in the document
    (a node reached again through an alias is not walked again)."""
    out = {} if out is None else out
    seen = set() if seen is None else seen
    if id(node) in seen:
        return out
    seen.add(id(node))
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            key = path + (str(k.value),)
            out[key] = k.start_mark.line + 1
            _line_map(v, key, out, seen)
    elif isinstance(node, yaml.SequenceNode):
        for i, v in enumerate(node.value):
            out[path + (i,)] = v.start_mark.line + 1
            _line_map(v, path + (i,), out, seen)
    return out


class _Located:
    def __init__(self, file: Path, lines: dict[tuple, int]):
        self.file, self.lines = file, lines

    def error(self, path: tuple, message: str) -> HarnessError:
        p = tuple(path)
        while p and p not in self.lines:
            p = p[:-1]
        line = f":{self.lines[p]}" if p else ""
        return HarnessError(f"{self.file}{line}: {message}")

    def wrap(self, path: tuple, err: HarnessError) -> HarnessError:
        """Re-anchor a from_mapping error (whose text starts with the dotted key path)."""
        msg = str(err)
        m = re.match(r"([\w.\[\]\-]+): ", msg)
        sub: tuple = ()
        if m:
            sub = tuple(
                int(p) if p.isdigit() else p for p in re.split(r"[.\[\]]+", m.group(1)) if p
            )[1:]
        unknown = re.search(r"unknown key '([^']+)'", msg)
        if unknown:
            sub += (unknown.group(1),)
        return self.error(path + sub, msg)


# ---------------------------------------------------------------------------------------------
# Key paths.
# ---------------------------------------------------------------------------------------------
def _valid_key(key: str) -> str | None:
    """None if `key` is a settable dotted config key, else the reason."""
    parts = key.split(".")
    keys = learner_keys()
    if parts[0] in LEARNERS:  # <algorithm>.<learner key>
        if len(parts) != 2 or parts[1] not in keys[parts[0]]:
            return (
                f"'{key}': {parts[0]}.<key> takes a key of its learner"
                f"{nearest(parts[-1], sorted(keys[parts[0]]))}"
            )
        return None
    cls: Any = TrainConfig
    for i, part in enumerate(parts):
        names = [f.name for f in fields(cls)]
        if part not in names:
            options = names + [f"{p}.<learner key>" for p in LEARNERS] if i == 0 else names
            return (
                f"unknown key '{printable(key)}'{nearest(part, names)}; valid: {', '.join(options)}"
            )
        hint = get_type_hints(cls)[part]
        if part == "learner":
            # learner.<key>: a key of some learner; each cell checks its own strictly
            if i + 1 < len(parts):
                every = sorted(set().union(*keys.values()))
                if len(parts) != i + 2 or parts[i + 1] not in every:
                    return (
                        f"unknown key '{printable(key)}'{nearest(parts[-1], every)}; "
                        f"learner keys: {', '.join(every)}"
                    )
            return None
        if is_dataclass(hint):
            cls = hint
        elif i + 1 < len(parts):
            return f"'{key}': '{part}' has no sub-keys"
    return None


def _set(mapping: dict, key: str, value: Any, algorithm: str | None) -> None:
    parts = key.split(".")
    if parts[0] in LEARNERS:
        if algorithm != parts[0]:
            return  # a preset-scoped key leaves other algorithms' cells alone
        parts = ["learner", parts[1]]
    d = mapping
    for p in parts[:-1]:
        d = d.setdefault(p, {})
        if not isinstance(d, dict):
            raise HarnessError(f"'{key}': '{p}' is not a mapping in base")
    d[parts[-1]] = value


def _cell_id(keys: dict[str, Any], varying: list[str], algorithm: str) -> str:
    """The cell's folder name from its varying keys; a preset-scoped key (ubtd3.k_state) names
    only that preset's cells, the others never having taken it."""
    parts = []
    for k in varying:
        if k not in keys or (k.split(".")[0] in LEARNERS and k.split(".")[0] != algorithm):
            continue
        v = keys[k]
        if k == "algorithm":
            parts.append(str(v))
        elif k == "dataset":
            parts.append(Path(str(v)).stem if v is not None else "online")
        elif k == SEED_KEY:
            parts.append(f"seed{v}")
        else:
            parts.append(f"{k.split('.')[-1]}={v}")
    text = re.sub(r"[^A-Za-z0-9_.=+\-]", "-", "__".join(parts))
    # never '.', '..' or hidden
    return re.sub(r"^\.+", lambda m: "-" * len(m.group()), text) or "cell"


# ---------------------------------------------------------------------------------------------
# Loading.
# ---------------------------------------------------------------------------------------------
def load_suite(path: str | Path) -> Suite:
    """Read, check and expand a suite file: its cells, each with its resolved config. Every
    error is one line naming the file, the line and the fix."""
    path = Path(path)
    text = read_text(path, what="suite file")
    data, node = parse_yaml_tree(text, path)
    loc = _Located(path, _line_map(node) if node is not None else {})
    if not isinstance(data, dict):
        raise loc.error(
            (), "a suite is a mapping with keys name, base, matrix, ... (see suites/smoke.yaml)"
        )
    try:
        sf = from_mapping(SuiteFile, data, where="suite")
    except HarnessError as err:
        raise loc.wrap((), err) from None
    name = _check_name(sf.name or path.stem, loc)
    _check_keys(sf, loc)
    shared_budget = _shared_budget(sf, loc)
    combos = _combos(sf, loc)
    varying = _varying_keys(sf, combos)
    cells: list[Cell] = []
    seen: dict[str, int] = {}
    resolved_seen: dict[str, str] = {}
    first_include = len(combos) - len(sf.include)
    for i, combo in enumerate(combos):
        where_path = ("include", i - first_include) if i >= first_include else ("matrix",)
        resolved, learner_set = _cell_config(sf, combo, where_path, loc)
        fingerprint = repr(to_mapping(resolved))
        if fingerprint in resolved_seen:
            if i >= first_include:
                raise loc.error(
                    where_path,
                    f"duplicate cells: {_describe(combo)} "
                    f"is the same run as {resolved_seen[fingerprint]}",
                )
            continue  # e.g. ubtd3.k_state values on a td3 cell: one run, not several
        resolved_seen[fingerprint] = _describe(combo)
        cid = _cell_id(combo, varying, resolved.algorithm)
        if cid in seen:
            cid = f"{cid}__{seen[cid]}"
        seen[cid] = seen.get(cid, 0) + 1
        cells.append(Cell(cid, combo, resolved, learner_set))
    cells = _seeds_first(cells, sf.matrix)
    return Suite(name, path, text, sf.description, tuple(cells), sf.executor, shared_budget)


def select_cells(suite: Suite, patterns: str | None) -> list[Cell]:
    """The suite's cells whose folder name matches one of the comma-separated shell patterns
    (all of them for None), in the suite's order: a share of the matrix to run first (the
    cells not measured yet), the rest by a later run. A pattern matching no cell is an error,
    not a silent empty run."""
    if patterns is None:
        return list(suite.cells)
    wanted = [p.strip() for p in patterns.split(",") if p.strip()]
    if not wanted:
        raise HarnessError("--cells: no pattern given (e.g. --cells 'ibrl__*,*__seed15')")
    matched = {p: {c.id for c in suite.cells if fnmatch.fnmatchcase(c.id, p)} for p in wanted}
    for pattern, hits in matched.items():
        if not hits:
            ids = [c.id for c in suite.cells]
            shown = ", ".join(ids[:6]) + (f", ... ({len(ids)} cells)" if len(ids) > 6 else "")
            raise HarnessError(
                f"--cells: '{printable(pattern)}' matches no cell of {suite.path} (cells: {shown})"
            )
    chosen = set().union(*matched.values())
    return [c for c in suite.cells if c.id in chosen]


def _seeds_first(cells: list[Cell], matrix: dict[str, list]) -> list[Cell]:
    """Where the matrix's first axis is the seed, every cell (include rules' too) in the order of
    its seed on that axis, stably; seeds not on it last. Otherwise the order as it stands."""
    if next(iter(matrix), None) != SEED_KEY:
        return cells
    order = {repr(v): i for i, v in enumerate(matrix[SEED_KEY])}
    return sorted(cells, key=lambda c: order.get(repr(c.keys.get(SEED_KEY)), len(order)))


def _check_name(name: str, loc: _Located) -> str:
    if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.\-]*", name):
        raise loc.error(
            ("name",),
            f"name '{name}' must start with a letter or digit, then letters, digits, "
            "'.', '_' or '-' (it names a folder under --runs-dir)",
        )
    return name


def _check_keys(sf: SuiteFile, loc: _Located) -> None:
    """Every matrix, include and exclude key is a config key, and no matrix axis is empty."""
    for key, values in sf.matrix.items():
        reason = _valid_key(key)
        if reason:
            raise loc.error(("matrix", key), f"matrix: {reason}")
        if not values:
            raise loc.error(("matrix", key), f"matrix.{key} is empty: give at least one value")
        for i, value in enumerate(values):
            if value in values[:i]:  # the same cell twice: one run, not two
                raise loc.error(
                    ("matrix", key, i),
                    f"matrix.{key}: {printable(repr(value))} is given twice "
                    f"(items {values.index(value) + 1} and {i + 1}); give each value once",
                )
    for section in ("include", "exclude"):
        for i, rule in enumerate(getattr(sf, section)):
            for key in rule:
                reason = _valid_key(key)
                if reason:
                    raise loc.error((section, i, key), f"{section}[{i}]: {reason}")


def _shared_budget(sf: SuiteFile, loc: _Located) -> Budget:
    """The budget every cell shares: base.budget under the suite's own budget."""
    try:
        budget_map = (
            {**to_mapping(Budget()), **sf.base.get("budget", {}), **sf.budget}
            if isinstance(sf.base.get("budget", {}), dict)
            else None
        )
        return from_mapping(Budget, budget_map, where="suite.budget")
    except HarnessError as err:
        raise loc.wrap((), err) from None
    except TypeError:
        raise loc.error(("base", "budget"), "base.budget must be a mapping") from None


def _combos(sf: SuiteFile, loc: _Located) -> list[dict]:
    """The matrix's product less the exclude rules, then the include rules."""
    matrix_keys = list(sf.matrix)
    combos = (
        [dict(zip(matrix_keys, vals)) for vals in itertools.product(*sf.matrix.values())]
        if matrix_keys
        else ([] if sf.include else [{}])
    )
    for i, rule in enumerate(sf.exclude):
        _check_exclude(rule, ("exclude", i), sf.matrix, loc)
    combos = [
        c
        for c in combos
        if not any(all(c.get(k) == v for k, v in rule.items()) for rule in sf.exclude)
    ]
    combos += [dict(rule) for rule in sf.include]
    if not combos or (not matrix_keys and not sf.include):
        raise loc.error(
            ("matrix",) if matrix_keys else (),
            "the suite has no cells: give a matrix (or include rules) that some cell survives",
        )
    return combos


def _check_exclude(rule: dict, where: tuple, matrix: dict, loc: _Located) -> None:
    """An exclude rule drops matrix cells by their matrix keys: one that names a key or value
    no matrix cell has drops nothing, a typo (seed 51 for 15) that would run what it meant to
    leave out. (Include rules add cells: a value no matrix cell has is what they are for.)"""
    for key, value in rule.items():
        if key not in matrix:
            raise loc.error(
                (*where, key),
                f"{where[0]}[{where[1]}]: {key} is not a matrix key, so the rule drops no cell; "
                f"give it by the matrix's keys ({', '.join(matrix) or 'none'})",
            )
        if value not in matrix[key]:
            shown = ", ".join(printable(repr(v)) for v in matrix[key])
            raise loc.error(
                (*where, key),
                f"{where[0]}[{where[1]}]: no cell has {key} {printable(repr(value))}, so the "
                f"rule drops none; give one of matrix.{key}: {shown}",
            )


def _varying_keys(sf: SuiteFile, combos: list[dict]) -> list[str]:
    """The keys whose values differ between cells (they name the cells), the seed last."""
    keys = list(sf.matrix) + [k for r in sf.include for k in r]
    varying = [k for k in dict.fromkeys(keys) if len({repr(c.get(k)) for c in combos}) > 1]
    if not varying:  # one cell: name it by all its keys rather than nothing
        varying = list(dict.fromkeys(k for c in combos for k in c))
    return [k for k in varying if k != SEED_KEY] + ([SEED_KEY] if SEED_KEY in varying else [])


def _cell_config(
    sf: SuiteFile, combo: dict, where_path: tuple, loc: _Located
) -> tuple[ResolvedConfig, dict[str, Any]]:
    """base, the suite budget and the combo's keys, checked and resolved; and the learner keys
    they set away from the preset's defaults."""
    mapping = _deep_copy(sf.base)
    mapping.setdefault("budget", {})
    if not isinstance(mapping["budget"], dict):
        raise loc.error(("base", "budget"), "base.budget must be a mapping")
    mapping["budget"].update(sf.budget)
    algorithm = combo.get("algorithm", mapping.get("algorithm", TrainConfig.algorithm))
    try:
        for key, value in combo.items():
            _set(mapping, key, value, algorithm)
        cfg = from_mapping(TrainConfig, mapping, where="cell")
        learner = to_mapping(cfg.learner_config(where="cell"))
    except HarnessError as err:
        keyed = [k for k in combo if k.split(".")[0] in str(err)]
        anchor = where_path + ((keyed[0],) if keyed and where_path[0] == "matrix" else ())
        raise loc.error(
            anchor,
            f"cell {_describe(combo)}: {str(err).removeprefix('cell.').removeprefix('cell: ')}",
        ) from None
    _check_dataset(cfg, loc, where_path)
    spec = LEARNERS[cfg.algorithm]
    preset = to_mapping(spec.config(**spec.preset))
    learner_set = {k: learner[k] for k in cfg.learner if learner[k] != preset[k]}
    try:
        return resolve(cfg), learner_set
    except HarnessError as err:
        raise loc.error(where_path, f"cell {_describe(combo)}: {err}") from None


def _describe(combo: dict) -> str:
    return "{" + ", ".join(f"{k}: {v}" for k, v in combo.items()) + "}"


def _deep_copy(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _deep_copy(v) for k, v in d.items()}
    if isinstance(d, list):
        return [_deep_copy(v) for v in d]
    return d


def _check_dataset(cfg: TrainConfig, loc: _Located, where: tuple) -> None:
    from harness.data.catalogue import DATASET_NAMES, dataset_file

    spec = cfg.dataset
    if spec is None or spec in DATASET_NAMES:
        return
    try:
        p = dataset_file(spec)
    except HarnessError as err:
        raise loc.error(where, str(err)) from None
    if not p.is_file():
        hint = nearest(spec, DATASET_NAMES)
        raise loc.error(
            where,
            f"dataset '{spec}' is neither a generated dataset ({', '.join(DATASET_NAMES)}) "
            f"nor an existing file{hint}",
        )
