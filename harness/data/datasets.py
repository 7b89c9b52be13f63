"""Demonstration datasets in robomimic's low-dim HDF5 format: read, validate, write.

The layout (robomimic v1.5, also what `harness demos make` writes):
    data                 attrs: total (samples), env_args (JSON)
    data/demo_N          attrs: num_samples, model_file (MJCF XML); optional operator
        obs/<key>, next_obs/<key>  (T, dim)
        actions (T, 7), rewards (T,), dones (T,), states (T, D)
    mask/<filter>        byte strings naming demos (e.g. train / valid)

Every problem with a file is one `HarnessError` line naming the file and what is wrong; the
reader never writes. `done` is recomputed as `reward > 0` (terminal on success) because the
public files disagree on what their `dones` mean.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from algorithms.agent import Box
from harness.data.robomimic_file import (
    demo_names,
    demo_sort_key,
    env_args_of,
    filter_keys,
    open_file,
    read_array,
)
from harness.errors import HarnessError
from harness.output_guard import Output

GENERATOR_ATTR = "harness_generator"  # on the `data` group of every file our generator wrote
COMPLETE_ATTR = "harness_complete"  # written last by our writer: a file without it is half-written
DIGEST_ATTR = "harness_sha256"  # our writer's digest of everything else in the file
_REQUIRED = ("actions", "rewards", "dones")


@dataclass(frozen=True)
class Transitions:
    """Flat (s, a, r, s', done) arrays over all demos, float32, in demo order."""

    obs: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    next_obs: np.ndarray
    dones: np.ndarray

    def __len__(self) -> int:
        return int(self.obs.shape[0])


@dataclass(frozen=True)
class Demonstrations:
    """What a learner needs from a dataset: transitions, statistics, where it was recorded."""

    path: str
    env_args: dict
    obs_keys: tuple[str, ...]
    transitions: Transitions
    demo_names: tuple[str, ...]
    demo_lengths: np.ndarray
    demo_success: np.ndarray
    operators: tuple[str, ...] | None = None
    filter_keys: tuple[str, ...] = ()  # the file's mask/ keys, whichever one selected the demos
    attrs: dict = field(default_factory=dict)

    @property
    def obs_mean(self) -> np.ndarray:
        return self.transitions.obs.mean(axis=0, dtype=np.float64).astype(np.float32)

    @property
    def obs_std(self) -> np.ndarray:
        """Std per dimension; constant dimensions get 1 so normalising never divides by ~0."""
        std = self.transitions.obs.std(axis=0, dtype=np.float64)
        return np.where(std < 1e-6, 1.0, std).astype(np.float32)

    @property
    def box(self) -> Box:
        t = self.transitions
        both = np.concatenate([t.obs, t.next_obs])
        return Box(both.min(0), both.max(0), t.actions.min(0), t.actions.max(0))


def content_digest(path: Path, f: h5py.File) -> str:
    """sha256 over every group and dataset name, attribute and value in the file (in sorted
    order), less the digest and completion flag: any flipped byte that h5py reads back
    differently, in data, names or env settings, changes it."""
    h = hashlib.sha256()

    def walk(node, name: str) -> None:
        for k in sorted(node.attrs):
            if k not in (DIGEST_ATTR, COMPLETE_ATTR):
                h.update(f"{name}@{k}={node.attrs[k]!r}\n".encode())
        if isinstance(node, h5py.Dataset):
            arr = read_array(path, node)
            h.update(f"{name}:{arr.dtype.str}:{arr.shape}\n".encode())
            h.update(
                repr(arr.tolist()).encode()
                if arr.dtype.kind == "O"
                else np.ascontiguousarray(arr).tobytes()
            )
            return
        for k in sorted(node):
            walk(node[k], f"{name}/{k}")

    walk(f, "")
    return h.hexdigest()


def _check_finite(path: Path, name: str, arr: np.ndarray) -> None:
    if arr.dtype.kind == "f" and not np.isfinite(arr).all():
        bad = int((~np.isfinite(arr)).sum())
        raise HarnessError(
            f"{path}: {name} holds {bad} NaN/inf values; the dataset is unusable as is"
        )


# What h5py raises on a file whose structure a flipped byte broke (a bad B-tree, a heap offset
# out of range, a name that no longer decodes): each becomes one line naming the file.
MALFORMED_ERRORS = (
    OSError,
    RuntimeError,
    KeyError,
    ValueError,
    TypeError,
    IndexError,
    UnicodeDecodeError,
)


def load_demonstrations(
    path: str | Path,
    obs_keys: tuple[str, ...],
    filter_key: str | None = None,
) -> Demonstrations:
    """Read and validate a robomimic low-dim file; every dataset is read in full."""
    path = Path(path)
    try:
        return _load(path, tuple(obs_keys), filter_key)
    except HarnessError:
        raise
    except MALFORMED_ERRORS as err:
        raise malformed_error(path, err) from None


def malformed_error(path: Path, err: Exception) -> HarnessError:
    return HarnessError(
        f"{path}: corrupted or not a robomimic file ({err.__class__.__name__}: {str(err)[:200]}); "
        "if we generated it, delete it and generate it again"
    )


def _load(path: Path, obs_keys: tuple[str, ...], filter_key: str | None) -> Demonstrations:
    """The file's checks, then each demo's, then the transitions; every check is one line."""
    with open_file(path) as f:
        env_args = _check_file(path, f)
        data = f["data"]
        cols: dict[str, list[np.ndarray]] = {
            "obs": [],
            "next_obs": [],
            "actions": [],
            "rewards": [],
        }
        lengths, operators, kept = [], [], []
        for name in demo_names(path, f, filter_key):
            demo = data[name]
            _check_layout(path, name, demo, obs_keys)
            _read_everything(path, demo, obs_keys)
            arrays = _demo_arrays(path, name, demo, obs_keys)
            if arrays is None:  # an empty demo
                continue
            for col, arr in zip(("obs", "next_obs", "actions", "rewards"), arrays):
                cols[col].append(arr)
            lengths.append(arrays[2].shape[0])
            kept.append(name)
            operators.append(str(demo.attrs.get("operator", "")))
        if not lengths:
            raise HarnessError(f"{path}: every demonstration is empty (0 samples)")
        rewards = np.concatenate(cols["rewards"])
        transitions = Transitions(
            obs=np.concatenate(cols["obs"]),
            actions=np.concatenate(cols["actions"]),
            rewards=rewards,
            next_obs=np.concatenate(cols["next_obs"]),
            dones=(rewards > 0).astype(np.float32),  # terminal on success, whatever the file says
        )
        lengths_arr = np.asarray(lengths)
        ends = np.cumsum(lengths_arr)
        success = np.array([rewards[e - ln : e].max() > 0 for e, ln in zip(ends, lengths_arr)])
        attrs = {
            k: (v.decode() if isinstance(v, bytes) else v)
            for k, v in data.attrs.items()
            if k != "env_args"
        }
        return Demonstrations(
            path=str(path),
            env_args=env_args,
            obs_keys=tuple(obs_keys),
            transitions=transitions,
            demo_names=tuple(kept),
            demo_lengths=lengths_arr,
            demo_success=success,
            operators=tuple(operators) if any(operators) else None,
            filter_keys=tuple(filter_keys(f)),
            attrs=attrs,
        )


def _check_file(path: Path, f: h5py.File) -> dict:
    """The file as a whole: a robomimic `data` group, complete, matching its digest, with
    env_args as robomimic writes them; returns env_args."""
    if "data" not in f:
        raise HarnessError(f"{path}: missing group 'data' (not a robomimic dataset)")
    data = f["data"]
    if GENERATOR_ATTR in data.attrs and not data.attrs.get(COMPLETE_ATTR, False):
        raise HarnessError(
            f"{path}: incomplete (its writer was stopped); delete it and generate it again"
        )
    if DIGEST_ATTR in data.attrs and content_digest(path, f) != data.attrs[DIGEST_ATTR]:
        raise HarnessError(
            f"{path}: corrupted (its content no longer matches the digest it was written with); "
            "delete it and generate it again"
        )
    return env_args_of(path, f)


def _check_layout(path: Path, name: str, demo: h5py.Group, obs_keys: tuple[str, ...]) -> None:
    """The arrays and groups a demo must have, and the obs keys asked for in both obs groups."""
    for key in (*_REQUIRED, "obs", "next_obs"):
        if key not in demo:
            raise HarnessError(f"{path}: data/{name} is missing '{key}'")
        if isinstance(demo[key], h5py.Group) != (key in ("obs", "next_obs")):
            kind = "a group of per-key arrays" if key in ("obs", "next_obs") else "an array"
            raise HarnessError(f"{path}: data/{name}/{key} must be {kind}")
    for group in ("obs", "next_obs"):
        missing = [k for k in obs_keys if k not in demo[group]]
        if missing:
            raise HarnessError(
                f"{path}: obs key '{missing[0]}' not in data/{name}/{group}; "
                f"available: {', '.join(demo[group])} (set task.obs_keys to match)"
            )


def _read_everything(path: Path, demo: h5py.Group, obs_keys: tuple[str, ...]) -> None:
    """Every dataset is read, so a flipped byte anywhere is caught (checksums where present);
    what the learner reads must be finite."""
    for key in demo:
        item = demo[key]
        if isinstance(item, h5py.Group):
            for sub in item:
                arr = read_array(path, item[sub])
                if sub in obs_keys:
                    _check_finite(path, item[sub].name, arr)
        else:
            arr = read_array(path, item)
            if key in _REQUIRED:
                _check_finite(path, item.name, arr)


def _demo_arrays(path: Path, name: str, demo: h5py.Group, obs_keys: tuple[str, ...]):
    """(obs, next_obs, actions, rewards) as float32 after the value checks; None for an
    empty demo."""
    actions = demo["actions"][()]
    if actions.ndim != 2 or actions.dtype.kind not in "fiu":
        raise HarnessError(
            f"{path}: data/{name}/actions must be a (T, action_dim) array of numbers, "
            f"got {actions.dtype} of shape {actions.shape}"
        )
    if demo["rewards"].dtype.kind not in "fiub":
        raise HarnessError(
            f"{path}: data/{name}/rewards must be numbers, got {demo['rewards'].dtype}"
        )
    rewards = demo["rewards"][()].astype(np.float32).reshape(-1)
    n = actions.shape[0]
    if n == 0:
        return None
    if rewards.shape[0] != n:
        raise HarnessError(f"{path}: data/{name} has {n} actions but {rewards.shape[0]} rewards")
    if rewards.min() < 0 or rewards.max() > 1:
        raise HarnessError(
            f"{path}: data/{name}/rewards lie outside [0, 1] (the sparse task reward is 0 or 1)"
        )
    for group in ("obs", "next_obs"):
        for k in obs_keys:
            item = demo[group][k]
            if item.dtype.kind not in "fiub" or item.ndim < 1 or item.shape[0] != n:
                raise HarnessError(
                    f"{path}: data/{name}/{group}/{k} must be {n} rows of numbers "
                    "(one per action), "
                    f"got {item.dtype} of shape {item.shape}"
                )
    if np.abs(actions).max() > 1.0 + 1e-6:
        raise HarnessError(
            f"{path}: data/{name}/actions has values outside [-1, 1] "
            f"(max |a| = {np.abs(actions).max():.3g}); "
            "the harness expects normalised OSC actions"
        )
    obs = np.concatenate([demo["obs"][k][()].reshape(n, -1) for k in obs_keys], axis=1)
    nobs = np.concatenate([demo["next_obs"][k][()].reshape(n, -1) for k in obs_keys], axis=1)
    out = obs.astype(np.float32), nobs.astype(np.float32), actions.astype(np.float32), rewards
    for group, arr in zip(
        ("obs", "next_obs"), out[:2]
    ):  # finite in float64 is not finite in float32
        if not np.isfinite(arr).all():
            row, col = np.argwhere(~np.isfinite(arr))[0]
            key, offset = _column_key(demo[group], obs_keys, int(col))
            raise HarnessError(
                f"{path}: data/{name}/{group}/{key} row {row} (dim {offset}) is beyond float32's "
                "range (inf after the cast the learner reads); the file is damaged"
            )
    return out


def _column_key(group: h5py.Group, obs_keys: tuple[str, ...], col: int) -> tuple[str, int]:
    """Which obs key (and which of its dims) column `col` of the concatenated obs comes from."""
    for k in obs_keys:
        width = int(np.prod(group[k].shape[1:]))
        if col < width:
            return k, col
        col -= width
    return obs_keys[-1], col


def read_obs_keys(path: str | Path) -> list[str]:
    """The obs keys of a file's first demo (for `demos info` and error messages)."""
    path = Path(path)
    try:
        with open_file(path) as f:
            names = sorted(
                (k for k in f.get("data", {}) if k.startswith("demo_")), key=demo_sort_key
            )
            if not names or "obs" not in f["data"][names[0]]:
                return []
            return list(f["data"][names[0]]["obs"])
    except HarnessError:
        raise
    except MALFORMED_ERRORS as err:
        raise malformed_error(path, err) from None


@dataclass
class Episode:
    """One demonstration as the writer takes it."""

    obs: dict[str, np.ndarray]
    next_obs: dict[str, np.ndarray]
    actions: np.ndarray
    rewards: np.ndarray
    dones: np.ndarray
    states: np.ndarray
    model_file: str
    attrs: dict = field(default_factory=dict)
    name: str | None = None  # its group name in the file (default demo_<index>)


def write_dataset(
    path: str | Path,
    episodes: list[Episode],
    env_args: dict,
    attrs: dict | None = None,
    masks: dict[str, list[str]] | None = None,
) -> Path:
    """Write a robomimic-format file atomically: `<name>.tmp`, checksums, completion flag last,
    fsync, rename. A killed writer leaves only a `.tmp` that no reader picks up."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    opts = {"fletcher32": True, "compression": "lzf", "shuffle": True}
    with h5py.File(tmp, "w") as f:
        data = f.create_group("data")
        data.attrs["env_args"] = json.dumps(env_args)
        for k, v in (attrs or {}).items():
            data.attrs[k] = v
        total = 0
        for i, ep in enumerate(episodes):
            g = data.create_group(ep.name or f"demo_{i}")
            n = int(ep.actions.shape[0])
            g.attrs["num_samples"] = n
            g.attrs["model_file"] = ep.model_file
            for k, v in ep.attrs.items():
                g.attrs[k] = v
            for group, obs in (("obs", ep.obs), ("next_obs", ep.next_obs)):
                og = g.create_group(group)
                for k, v in obs.items():
                    og.create_dataset(k, data=np.asarray(v), **opts)
            g.create_dataset("actions", data=np.asarray(ep.actions, dtype=np.float64), **opts)
            g.create_dataset("rewards", data=np.asarray(ep.rewards, dtype=np.float64), **opts)
            g.create_dataset("dones", data=np.asarray(ep.dones, dtype=np.int64), **opts)
            g.create_dataset("states", data=np.asarray(ep.states, dtype=np.float64), **opts)
            total += n
        data.attrs["total"] = total
        for key, names in (
            masks or {}
        ).items():  # robomimic filter keys: mask/<key> lists demo names
            f.create_dataset(f"mask/{key}", data=np.array([n.encode() for n in names], dtype="S"))
    with h5py.File(tmp, "r+") as f:
        f["data"].attrs[DIGEST_ATTR] = content_digest(tmp, f)
        f["data"].attrs[COMPLETE_ATTR] = True
        f.flush()
    with open(tmp, "rb+") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    return path


def made_by_generator(path: Path) -> bool:
    """A file `harness demos make` wrote (its `data` group names our generator), whole or cut."""
    try:
        with h5py.File(path, "r") as f:
            return "data" in f and GENERATOR_ATTR in f["data"].attrs
    except MALFORMED_ERRORS:
        return False


DATASET_OUTPUT = Output(
    "--out",
    "harness demos make",
    made_by_generator,
    f"an HDF5 file with data.attrs {GENERATOR_ATTR}",
)


def summarize(demos: Demonstrations) -> dict:
    """The figures `harness demos info` prints."""
    t = demos.transitions
    box = demos.box
    summary = {
        "file": demos.path,
        "env": demos.env_args.get("env_name"),
        "env_version": demos.env_args.get("env_version"),
        "demos": len(demos.demo_lengths),
        "samples": len(t),
        "success_rate": float(demos.demo_success.mean()),
        "mean_length": float(demos.demo_lengths.mean()),
        "obs_keys": list(demos.obs_keys),
        "obs_dim": int(t.obs.shape[1]),
        "act_dim": int(t.actions.shape[1]),
        "obs_box_width": [float(x) for x in box.obs_max - box.obs_min],
        "act_min": [float(x) for x in box.act_min],
        "act_max": [float(x) for x in box.act_max],
    }
    if demos.operators:
        ops, counts = np.unique(np.asarray(demos.operators), return_counts=True)
        summary["operators"] = {str(o): int(c) for o, c in zip(ops, counts)}
    return summary


def source_digest(path: str | Path) -> str:
    """Our generator's content digest where the file has one (it names the data, not the bytes),
    else the sha256 of the file's bytes (a public robomimic file)."""
    path = Path(path)
    try:
        with open_file(path) as f:
            digest = f["data"].attrs.get(DIGEST_ATTR) if "data" in f else None
    except MALFORMED_ERRORS as err:
        raise malformed_error(path, err) from None
    if digest is not None:
        return f"content:{digest.decode() if isinstance(digest, bytes) else digest}"
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return f"file:{h.hexdigest()}"


def arrays_digest(demos: Demonstrations) -> str:
    """sha256 of what a learner reads: the transitions' arrays and the demos' lengths, in order.
    Equal where two files hold the same data, whatever else they hold: the content digest also
    covers the generation's speed and the install's asset paths, which differ between machines,
    so only this one says that a dataset regenerated on another machine is the same data."""
    h = hashlib.sha256()
    t = demos.transitions
    for name, arr in (
        ("obs", t.obs),
        ("actions", t.actions),
        ("rewards", t.rewards),
        ("next_obs", t.next_obs),
        ("dones", t.dones),
        ("demo_lengths", demos.demo_lengths),
    ):
        h.update(f"{name}:{arr.dtype.str}:{arr.shape}\n".encode())
        h.update(np.ascontiguousarray(arr).tobytes())
    return h.hexdigest()


def dataset_facts(demos: Demonstrations, source: str | Path) -> dict:
    """What a report says of the data a cell learnt from (the run folder's dataset.json): the
    dataset card's figures (harness/dataset_card.py), the content digest and the arrays'."""
    s = summarize(demos)
    lengths = demos.demo_lengths
    attrs = demos.attrs
    return {
        "file": str(source),
        **{k: s[k] for k in ("env", "demos", "samples", "success_rate", "mean_length")},
        "length_sd": float(lengths.std()),
        "length_min": int(lengths.min()),
        "length_max": int(lengths.max()),
        "tiers": source_tiers(demos, Path(source)),
        "filter_keys": list(demos.filter_keys),
        "generator": attrs.get("harness_generator"),
        "generator_version": (
            int(attrs["harness_generator_version"])
            if "harness_generator_version" in attrs
            else None
        ),
        "sha256": source_digest(source),
        "arrays_sha256": arrays_digest(demos),
    }


MH_TIERS = ("better", "okay", "worse")


def source_tiers(demos: Demonstrations, path: Path) -> dict[str, dict] | None:
    """Per source of the demos (an mh file's operator tier, by its `better`/`okay`/`worse`
    masks as the public files mark them, else by each demo's `operator` attribute): demos, mean
    length, success rate. None where every demo has one source (ph)."""
    groups: dict[str, list[int]] = {}
    if all(k in demos.filter_keys for k in MH_TIERS):
        index = {n: i for i, n in enumerate(demos.demo_names)}
        with open_file(path) as f:
            for tier in MH_TIERS:
                names = [
                    n.decode() if isinstance(n, bytes) else str(n)
                    for n in read_array(path, f[f"mask/{tier}"])
                ]
                groups[tier] = [index[n] for n in names if n in index]  # of the demos loaded
    elif demos.operators:
        for i, op in enumerate(demos.operators):
            groups.setdefault(op, []).append(i)
    if len(groups) < 2:
        return None
    out = {}
    for name, idx in groups.items():
        sel = np.asarray(idx, dtype=int)
        out[name] = {
            "demos": int(sel.size),
            "mean_length": float(demos.demo_lengths[sel].mean()) if sel.size else float("nan"),
            "success_rate": float(demos.demo_success[sel].mean()) if sel.size else float("nan"),
        }
    return out
