"""Observation keys a dataset file does not store, recomputed from its MuJoCo `states`.

robomimic files store a fixed set of obs keys beside the flattened MuJoCo state of every step;
a run that asks for others (the `thesis` preset, a key we compute) gets a copy of the file whose
obs are recomputed from those states, as robomimic's own `dataset_states_to_obs` does: `obs[t]`
is the observation at `states[t]`, `next_obs[t]` the one at `states[t + 1]`, and the last step's
`next_obs` comes from replaying its action from its state. Actions, rewards, dones and states
are copied as they are. Unlike robomimic we do not rebuild each demo's own MuJoCo model
(`model_file`): every key the tasks produce is a function of the kinematic state, which does not
depend on what the model changes between episodes (Lift's cube size), so only the replayed last
step could differ. The copy lives in the dataset cache, keyed by the source's size, time and
name, the keys and the robosuite version, and is made once (concurrent cells wait on its lock).
"""

from __future__ import annotations

import hashlib
import json
from importlib.metadata import version
from pathlib import Path

import h5py
import numpy as np

from harness.data.catalogue import cache_dir, file_lock
from harness.data.datasets import (
    COMPLETE_ATTR,
    DIGEST_ATTR,
    MALFORMED_ERRORS,
    Episode,
    malformed_error,
    read_obs_keys,
    write_dataset,
)
from harness.data.robomimic_file import demo_names, env_args_of, open_file, read_array
from harness.env.observations import DERIVED
from harness.env.tasks import RobosuiteTask, TaskConfig, make_task, task_name_for_env
from harness.errors import HarnessError

# Bump when the maths of a computed key (harness/env/observations.py) or of this copy changes: the
# cache must not go on serving copies made the old way.
RECOMPUTE_VERSION = 1
_SOURCE_ATTR = "obs_from_states_of"


def derived_path(source: Path, obs_keys: tuple[str, ...], env_kwargs: dict | None = None) -> Path:
    st = source.stat()
    ident = [
        str(source.resolve()),
        st.st_size,
        st.st_mtime_ns,
        list(obs_keys),
        version("robosuite"),
        RECOMPUTE_VERSION,
    ]
    if env_kwargs:  # a cell's task.env_kwargs (table size, ...) can move what the states observe
        ident.append(env_kwargs)
    digest = hashlib.sha256(json.dumps(ident, sort_keys=True, default=str).encode()).hexdigest()[
        :16
    ]
    return cache_dir() / "obs-from-states" / f"{source.stem}-{digest}.hdf5"


def _must_recompute(source: Path, obs_keys: tuple[str, ...]) -> list[str]:
    """The keys that make a copy necessary: those the file lacks, and those we compute
    (harness/env/observations.py) unless we wrote the file: a public file's key of the same name
    (robomimic's robot0_eef_vel_lin) is another definition than the one the task uses online."""
    stored = read_obs_keys(source)
    try:
        with open_file(source) as f:
            ours = _SOURCE_ATTR in f["data"].attrs if "data" in f else False
    except MALFORMED_ERRORS as err:
        raise malformed_error(source, err) from None
    return [k for k in obs_keys if k not in stored or (k in DERIVED and not ours)]


def needs_recompute(
    source: Path, obs_keys: tuple[str, ...], env_kwargs: dict | None = None
) -> bool:
    """A copy with `obs_keys` is needed and has not been made yet."""
    return (
        bool(_must_recompute(source, obs_keys))
        and not derived_path(source, obs_keys, env_kwargs).exists()
    )


def with_obs_keys(
    source: str | Path, obs_keys: tuple[str, ...], env_kwargs: dict | None = None
) -> Path:
    """`source` itself if it stores every key as the task computes it, else its copy with
    `obs_keys` recomputed from its states."""
    source = Path(source)
    why = _must_recompute(source, obs_keys)
    if not why:
        return source
    out = derived_path(source, obs_keys, env_kwargs)
    if out.exists():
        return out  # written whole by tmp + rename: reading it needs no lock (nor a writable cache)
    with file_lock(out):
        if not out.exists():
            print(
                f"dataset: {source.name}: obs keys {', '.join(why)} "
                "are not stored as the task computes them; "
                f"recomputing every obs from its states into {out}",
                flush=True,
            )
            episodes, env_args, attrs, masks = recompute(source, obs_keys, env_kwargs=env_kwargs)
            write_dataset(
                out, episodes, env_args, {**attrs, _SOURCE_ATTR: str(source.resolve())}, masks
            )
    return out


def recompute(
    source: Path,
    obs_keys: tuple[str, ...],
    max_demos: int | None = None,
    env_kwargs: dict | None = None,
) -> tuple[list[Episode], dict, dict, dict[str, list[str]]]:
    """Every demo of `source` with its obs recomputed from its states (see the module's note),
    and the file's masks (filter keys); demo names are kept. Prints, per obs key the file also
    stores, the largest difference between stored and recomputed (a file recorded with another
    robosuite shows here)."""
    with open_file(source) as f:
        env_args = env_args_of(source, f)
        attrs = {
            k: v
            for k, v in f["data"].attrs.items()
            if k not in ("env_args", "total", DIGEST_ATTR, COMPLETE_ATTR, _SOURCE_ATTR)
        }
        masks = (
            {
                k: [
                    n.decode() if isinstance(n, bytes) else str(n)
                    for n in read_array(source, f["mask"][k])
                ]
                for k in f["mask"]
            }
            if "mask" in f
            else {}
        )
    config = TaskConfig(
        name=task_name_for_env(env_args["env_name"]),
        obs_keys=obs_keys,
        env_kwargs=dict(env_kwargs or {}),
    )
    task = make_task(config, env_args, str(source))
    assert isinstance(task, RobosuiteTask)  # env_args name a robosuite env
    episodes = []
    worst: dict[str, float] = {}
    try:
        with h5py.File(source, "r") as f:
            names = demo_names(source, f)[:max_demos]
            step = max(1, len(names) // 20)  # progress every 5% ("k/n demos", as `demos make`)
            for done, name in enumerate(names):
                if len(names) >= 100 and done and done % step == 0:
                    print(f"  {done}/{len(names)} demos", flush=True)
                demo = f["data"][name]
                for key in ("states", "actions", "rewards"):
                    if key not in demo:
                        raise HarnessError(
                            f"{source}: data/{name} has no '{key}' to recompute obs keys from; "
                            "choose task.obs_keys the file stores "
                            f"({', '.join(read_obs_keys(source))})"
                        )
                states, actions = demo["states"][()], demo["actions"][()]
                if len(actions) == 0:
                    continue
                if len(states) != len(actions):
                    raise HarnessError(
                        f"{source}: data/{name} has {len(states)} states for {len(actions)} actions"
                    )
                rows = []
                for state in states:
                    task.set_sim_state(state)
                    rows.append(
                        {
                            k: np.array(task.obs_dict[k], dtype=np.float64)
                            for k in task.robosuite_keys
                        }
                    )
                task.set_sim_state(states[-1])
                task.step(actions[-1])  # the last step's next observation: replay its action
                last = {
                    k: np.array(task.obs_dict[k], dtype=np.float64) for k in task.robosuite_keys
                }
                nxt = rows[1:] + [last]
                obs = {
                    k: np.stack([r[rk] for r in rows])
                    for k, rk in zip(task.obs_keys, task.robosuite_keys)
                }
                for k in obs:
                    if (
                        k in demo["obs"]
                        and k not in DERIVED
                        and demo["obs"][k].shape == obs[k].shape
                    ):
                        worst[k] = max(
                            worst.get(k, 0.0), float(np.abs(demo["obs"][k][()] - obs[k]).max())
                        )
                episodes.append(
                    Episode(
                        obs=obs,
                        next_obs={
                            k: np.stack([r[rk] for r in nxt])
                            for k, rk in zip(task.obs_keys, task.robosuite_keys)
                        },
                        actions=actions,
                        rewards=demo["rewards"][()],
                        dones=demo["dones"][()]
                        if "dones" in demo
                        else (demo["rewards"][()] > 0).astype(np.int64),
                        states=states,
                        model_file=demo.attrs.get("model_file", ""),
                        attrs={
                            k: v
                            for k, v in demo.attrs.items()
                            if k not in ("model_file", "num_samples")
                        },
                        name=name,
                    )
                )
    finally:
        task.close()
    if worst:
        print(
            "dataset: stored vs recomputed obs, max |difference|: "
            + ", ".join(f"{k} {v:.3g}" for k, v in sorted(worst.items())),
            flush=True,
        )
    return episodes, env_args, attrs, masks


def recompute_cli(args) -> int:
    """`harness demos obs FILE --keys a,b,c`: make the copy a cell would make (the runner makes
    them before its cells start, in parallel, as it generates datasets)."""
    print(with_obs_keys(Path(args.file), tuple(k for k in args.keys.split(",") if k)))
    return 0
