"""What makes two cells seeds of one run: a cell's identity is its resolved config less its seed.

Reports average over seeds and nothing else. Two cells whose resolved configs differ anywhere
but `seed` are different variants, and every table row, figure line and aggregate keeps them
apart. Every aggregate groups by (algorithm, variant, dataset) labels, built so that two cells
share them only when their identities are equal:

- dataset: a generated dataset's name (lift-mg); a file's stem where that stem names one file in
  the suite, else the task and as much of the path as tells the files apart (every public
  robomimic file is called low_dim_v15.hdf5: two different files never share a label);
- variant: within one algorithm x dataset, the config keys that differ between its cells
  (`pretrain_steps=0`, `k_state=2.0`) and the learner keys the suite set on them (the
  manifest's `learner_set`: `rlpd[updates_per_step=1]`, `ubtd3[bc_alpha=2.5]`, which would
  otherwise read as the paper's preset), empty where there is one variant at its preset's
  defaults, with `#2`, `#3` added where two different values would print alike. An observation
  set reads as its preset's name (`obs_keys=thesis`), or the nearest preset and what it drops or
  adds (`obs_keys=thesis-cube_to_robot0_eef_quat`), not as a list of keys.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import PurePath
from typing import Any

from harness.obs_presets import OBS_PRESETS

SEED = "seed"
OBS_KEYS = "task.obs_keys"


def flatten(mapping: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """{'budget': {'env_steps': 5}} -> {'budget.env_steps': 5}."""
    out: dict[str, Any] = {}
    for key, value in mapping.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, name + "."))
        else:
            out[name] = value
    return out


def value_text(value: Any) -> str:
    """A value as a suite writes it: lists in brackets (`target_bounds=[0.0, 1.0]`, not a
    product-like 0.0x1.0)."""
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(value_text(v) for v in value) + "]"
    return str(value)


def obs_keys_text(keys: Any, task: Any) -> str:
    """A resolved observation set as a preset's name, else the nearest preset for its task with
    the keys it drops (-key) and adds (+key) where that is shorter than the list itself."""
    if not isinstance(keys, (list, tuple)):
        return value_text(keys)
    keys, best = list(keys), None
    for name, by_task in OBS_PRESETS.items():
        preset = list(by_task.get(str(task), ()))
        if not preset:
            continue
        text = name + "".join(f"-{k}" for k in preset if k not in keys)
        text += "".join(f"+{k}" for k in keys if k not in preset)
        if [k for k in keys if k in preset] != [k for k in preset if k in keys]:
            continue  # the shared keys in another order: a different observation vector
        if best is None or len(text) < len(best):
            best = text
    listed = value_text(keys)
    return best if best is not None and len(best) < len(listed) else listed


def _short_names(keys: list[str]) -> dict[str, str]:
    """Last dotted part of each key, the full key where two would read the same."""
    last = [k.split(".")[-1] for k in keys]
    return {k: (s if last.count(s) == 1 else k) for k, s in zip(keys, last)}


def dataset_labels(configs: dict[str, dict]) -> dict[str, str]:
    """cell -> dataset label, unique per distinct dataset (name or file path) in the suite."""
    specs = {cell: cfg.get("dataset") for cell, cfg in configs.items()}
    tasks: dict[str, str] = {}
    for cell, spec in specs.items():
        if spec is not None and _is_file(str(spec)):
            tasks.setdefault(
                str(spec), str((configs[cell].get("task") or {}).get("name") or "file")
            )
    names = {str(s) for s in specs.values() if s is not None and not _is_file(str(s))}

    def label(path: str, depth: int) -> str:
        parts = PurePath(path).parts
        return (
            tasks[path]
            + ":"
            + "/".join([*parts[max(0, len(parts) - 1 - depth) : -1], PurePath(path).stem])
        )

    file_label = {}
    for f in tasks:
        deepest = len(PurePath(f).parts) - 1
        depth = next(
            (
                d
                for d in range(deepest + 1)
                if all(label(g, d) != label(f, d) for g in tasks if g != f)
            ),
            deepest,
        )
        file_label[f] = label(f, depth)
        if file_label[f] in names:
            file_label[f] += "#" + hashlib.sha1(f.encode()).hexdigest()[:6]
    return {
        cell: "online" if spec is None else file_label.get(str(spec), str(spec))
        for cell, spec in specs.items()
    }


def _is_file(spec: str) -> bool:
    return "/" in spec or spec.endswith((".hdf5", ".h5"))


def identity(config: dict) -> str:
    """The grouping key: the whole resolved config, less its seed."""
    flat = flatten(config)
    flat.pop(SEED, None)
    return json.dumps(flat, sort_keys=True, default=str)


def shared_learner_keys(learner_set: dict[str, dict]) -> dict[str, Any]:
    """The learner keys the suite set on every cell, to one value (`learner_set`: cell ->
    {key: value}): a report says them once, in its header, and no label repeats them."""
    sets = list(learner_set.values())
    if not sets:
        return {}

    def same(key: str) -> bool:
        texts = {json.dumps(s[key], default=str) if key in s else None for s in sets}
        return len(texts) == 1 and None not in texts

    return {k: v for k, v in sets[0].items() if same(k)}


def variant_labels(
    configs: dict[str, dict],
    datasets: dict[str, str],
    learner_set: dict[str, dict] | None = None,
) -> dict[str, str]:
    """cell -> the keys that set its variant apart within its algorithm x dataset, and the
    learner keys its suite set (`learner_set`: cell -> {key: value}) but on every cell alike
    (`shared_learner_keys`) ('' if none)."""
    learner_set = learner_set or {}
    shared = shared_learner_keys({c: learner_set.get(c) or {} for c in configs})
    flats = {cell: flatten(cfg) for cell, cfg in configs.items()}
    groups: dict[tuple[str, str], list[str]] = {}
    for cell, cfg in configs.items():
        groups.setdefault((str(cfg.get("algorithm")), datasets[cell]), []).append(cell)
    out: dict[str, str] = {}
    for cells in groups.values():
        keys = sorted({k for c in cells for k in flats[c]})
        set_here = {
            f"learner.{k}" for c in cells for k in learner_set.get(c) or {} if k not in shared
        }
        shown = [
            k
            for k in keys
            if k not in (SEED, "dataset")
            and (
                k in set_here or len({json.dumps(flats[c].get(k), default=str) for c in cells}) > 1
            )
        ]
        short = _short_names(shown)
        labelled: dict[str, list[str]] = {}  # label -> the identities that read as it
        for c in cells:
            out[c] = ",".join(f"{short[k]}={_text(k, flats[c])}" for k in shown)
            seen, ident = labelled.setdefault(out[c], []), identity(configs[c])
            if ident not in seen:
                seen.append(ident)
            if seen.index(ident):  # two values with one text (None and 'None'): keep them apart
                out[c] += f"#{seen.index(ident) + 1}"
    return out


def _text(key: str, flat: dict[str, Any]) -> str:
    if key == OBS_KEYS:
        return obs_keys_text(flat.get(key), flat.get("task.name"))
    return value_text(flat.get(key))


def series_label(algorithm: str, variant: str) -> str:
    """How a variant reads in legends and tables: `td3`, `td3[pretrain_steps=0]`."""
    return f"{algorithm}[{variant}]" if variant else algorithm
