"""Strict loading of frozen dataclass configs from plain mappings (parsed YAML).

Unknown keys, wrong types and bad values are a `HarnessError` naming the key path and, for a
typo, the nearest valid key. Every config in the project goes through `from_mapping`, so the
rules are the same everywhere (robomimic's lesson: a config that silently ignores a misspelt key
runs the wrong experiment).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
import types
import typing
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, Literal, TypeVar, Union, get_args, get_origin, get_type_hints

import yaml

from harness.errors import HarnessError

T = TypeVar("T")


def nearest(name: str, options: typing.Iterable[str]) -> str:
    """' (did you mean X?)' for a likely typo, else ''."""
    match = difflib.get_close_matches(str(name), list(options), n=1, cutoff=0.6)
    return f" (did you mean '{match[0]}'?)" if match else ""


def _type_name(tp: Any) -> str:
    if get_origin(tp) is Literal:
        return " | ".join(repr(a) for a in get_args(tp))
    return getattr(tp, "__name__", str(tp).replace("typing.", ""))


def _coerce(value: Any, tp: Any, where: str) -> Any:
    """Check `value` against the annotation `tp`; return it in the dataclass' own types."""
    origin = get_origin(tp)
    if tp is Any:
        return value
    if origin in (Union, types.UnionType):
        return _coerce_union(value, tp, where)
    if origin is Literal:
        if value in get_args(tp):
            return value
        options = [str(a) for a in get_args(tp)]
        raise HarnessError(
            f"{where}: {value!r} is not one of {', '.join(options)}{nearest(value, options)}"
        )
    if origin in (tuple, list):
        if not isinstance(value, (list, tuple)):
            raise HarnessError(f"{where}: expected a list, got {value!r}")
        args = get_args(tp)
        item_tp = args[0] if args else Any
        items = [_coerce(v, item_tp, f"{where}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin in (dict, Mapping) or tp is dict:
        if not isinstance(value, Mapping):
            raise HarnessError(f"{where}: expected a mapping, got {value!r}")
        args = get_args(tp)
        vt = args[1] if args else Any
        return {str(k): _coerce(v, vt, f"{where}.{printable(k)}") for k, v in value.items()}
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        return from_mapping(tp, value, where=where)
    if tp in _SCALARS:
        return _SCALARS[tp](value, where)
    raise TypeError(f"config.py cannot check annotation {tp!r} at {where}")  # programming error


def _coerce_union(value: Any, tp: Any, where: str) -> Any:
    """The first member of the union `value` fits; the one member's error where there is one."""
    args = get_args(tp)
    if value is None and type(None) in args:
        return None
    errors = []
    for arg in args:
        if arg is type(None):
            continue
        try:
            return _coerce(value, arg, where)
        except HarnessError as err:
            errors.append(str(err))
    raise HarnessError(
        errors[0] if len(errors) == 1 else f"{where}: {value!r} is not {_type_name(tp)}"
    )


def _coerce_bool(value: Any, where: str) -> bool:
    if isinstance(value, bool):
        return value
    raise HarnessError(f"{where}: expected true or false, got {value!r}")


def _coerce_int(value: Any, where: str) -> int:
    if isinstance(value, int) and not isinstance(value, bool):
        return value
    if isinstance(value, float) and math.isfinite(value) and value.is_integer():
        return int(value)
    raise HarnessError(f"{where}: expected a whole number, got {value!r}")


def _coerce_float(value: Any, where: str) -> float:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        # .nan would switch a bound off silently (nan > x is False); a 400-digit int too
        if not math.isfinite(float(value) if abs(value) < 1e308 else math.inf):
            raise HarnessError(
                f"{where}: expected a finite number, got {value!r} "
                "(use null where the key allows no bound)"
            )
        return float(value)
    raise HarnessError(f"{where}: expected a number, got {value!r}")


def _coerce_str(value: Any, where: str) -> str:
    if isinstance(value, str):
        return value
    raise HarnessError(f"{where}: expected text, got {value!r}")


_SCALARS: dict[Any, Callable[[Any, str], Any]] = {
    bool: _coerce_bool,
    int: _coerce_int,
    float: _coerce_float,
    str: _coerce_str,
}


def printable(key: Any) -> str:
    """A key as one line of text: control characters escaped (an error stays one line)."""
    return str(key).encode("unicode_escape").decode("ascii")


def from_mapping(cls: type[T], data: Any, *, where: str = "config") -> T:
    """Build dataclass `cls` from `data`, rejecting unknown keys and wrong types."""
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise HarnessError(f"{where}: expected a mapping of keys to values, got {data!r}")
    fields = {f.name: f for f in dataclasses.fields(typing.cast(Any, cls)) if f.init}
    hints = get_type_hints(cls)
    unknown = [k for k in data if k not in fields]
    if unknown:
        key = unknown[0]
        raise HarnessError(
            f"{where}: unknown key '{printable(key)}'{nearest(key, fields)}; "
            f"valid keys: {', '.join(fields)}"
        )
    kwargs = {}
    for name, value in data.items():
        kwargs[name] = _coerce(value, hints[name], f"{where}.{name}")
    missing = [
        n
        for n, f in fields.items()
        if n not in kwargs
        and f.default is dataclasses.MISSING
        and f.default_factory is dataclasses.MISSING
    ]
    if missing:
        raise HarnessError(f"{where}: missing required key '{missing[0]}'")
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as err:  # __post_init__ checks raise ValueError with the reason
        raise HarnessError(f"{where}: {err}") from None


def to_mapping(obj: Any) -> Any:
    """Plain YAML-able data from a (nested) dataclass: tuples become lists."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_mapping(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_mapping(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_mapping(v) for k, v in obj.items()}
    return obj


def read_text(path: str | Path, what: str = "file") -> str:
    """A text file's contents, or a one-line error naming it."""
    path = Path(path)
    try:
        return path.read_text()
    except FileNotFoundError:
        raise HarnessError(f"{path}: no such {what}") from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as err:
        raise HarnessError(f"{path}: cannot read ({err.__class__.__name__})") from None


MAX_YAML_NODES = 100_000  # a config is a few hundred; an alias bomb is billions


def _expanded_size(node: yaml.Node, memo: dict[int, int]) -> int:
    """Nodes in the document with every alias expanded (memoised: shared nodes are counted
    per use without being walked again, so a bomb is measured in microseconds)."""
    if id(node) in memo:
        return memo[id(node)]
    memo[id(node)] = 1  # a recursive alias counts once
    if isinstance(node, yaml.MappingNode):
        size = 1 + sum(_expanded_size(k, memo) + _expanded_size(v, memo) for k, v in node.value)
    elif isinstance(node, yaml.SequenceNode):
        size = 1 + sum(_expanded_size(v, memo) for v in node.value)
    else:
        size = 1
    memo[id(node)] = size
    return size


class Loader(yaml.SafeLoader):
    """PyYAML's safe loader (YAML 1.1) with YAML 1.2's floats: `3e-4` and `1e4` are numbers, where
    YAML 1.1 reads them as text and a learning rate so written would be refused."""


Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def _duplicate_key(node: yaml.Node, seen: set[int]) -> yaml.Node | None:
    """The first key given twice in one mapping (YAML keeps the last silently), or None."""
    if id(node) in seen:
        return None
    seen.add(id(node))
    children: list = []
    if isinstance(node, yaml.MappingNode):
        keys: set[str] = set()
        for k, _ in node.value:
            if isinstance(k, yaml.ScalarNode) and k.value != "<<":
                if k.value in keys:
                    return k
                keys.add(k.value)
        children = [n for pair in node.value for n in pair]
    elif isinstance(node, yaml.SequenceNode):
        children = node.value
    for child in children:
        found = _duplicate_key(child, seen)
        if found is not None:
            return found
    return None


def parse_yaml(text: str, path: str | Path) -> Any:
    """Parse YAML safely (no tags, no code, no alias bombs, no key given twice); an error is one
    line with its line number."""
    return parse_yaml_tree(text, path)[0]


def parse_yaml_tree(text: str, path: str | Path) -> tuple[Any, yaml.Node | None]:
    """parse_yaml's data and the node tree it was built from (whose marks give each value's
    line: a suite's errors name it)."""
    loader = Loader(text)
    try:
        node = loader.get_single_node()  # parsed once: checked as a tree, then built from it
        if node is not None and _expanded_size(node, {}) > MAX_YAML_NODES:
            raise HarnessError(
                f"{path}: more than {MAX_YAML_NODES:,} values once its aliases (*name) are "
                "expanded; write the values out"
            )
        twice = _duplicate_key(node, set()) if node is not None else None
        if twice is not None:
            raise HarnessError(
                f"{path}:{twice.start_mark.line + 1}: key {twice.value!r} is given twice in one "
                "mapping; keep one"
            )
        return (loader.construct_document(node) if node is not None else None), node
    except RecursionError:
        raise HarnessError(f"{path}: nested too deeply to read; flatten it") from None
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        line = f":{mark.line + 1}" if mark is not None else ""
        problem = getattr(err, "problem", None) or "parse error"
        raise HarnessError(f"{path}{line}: not valid YAML ({problem})") from None
    finally:
        loader.dispose()


def read_yaml(path: str | Path) -> Any:
    """Read and parse a YAML file, with a one-line error for any problem."""
    return parse_yaml(read_text(path), path)


def write_yaml(path: str | Path, data: Any, header: str = "") -> None:
    """Write YAML atomically (a reader never sees half a config), after `header` (comments)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(header + yaml.safe_dump(to_mapping(data), sort_keys=False))
    tmp.replace(path)
