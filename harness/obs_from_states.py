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

from harness.datasets import (
    COMPLETE_ATTR,
    DIGEST_ATTR,
    Episode,
    _open,
    demo_sort_key,
    read_obs_keys,
    write_dataset,
)
from harness.demos import _file_lock, cache_dir
from harness.errors import HarnessError
from harness.tasks import RobosuiteTask, TaskConfig, make_task, task_name_for_env


def derived_path(source: Path, obs_keys: tuple[str, ...]) -> Path:
    st = source.stat()
    ident = json.dumps([str(source.resolve()), st.st_size, st.st_mtime_ns, list(obs_keys), version("robosuite")])
    return cache_dir() / "obs-from-states" / f"{source.stem}-{hashlib.sha256(ident.encode()).hexdigest()[:16]}.hdf5"


def needs_recompute(source: Path, obs_keys: tuple[str, ...]) -> bool:
    """The file lacks one of `obs_keys` and no copy with them has been made yet."""
    return not all(k in read_obs_keys(source) for k in obs_keys) and not derived_path(source, obs_keys).exists()


def with_obs_keys(source: str | Path, obs_keys: tuple[str, ...]) -> Path:
    """`source` itself if it stores every key, else its copy with `obs_keys` from its states."""
    source = Path(source)
    stored = read_obs_keys(source)
    if all(k in stored for k in obs_keys):
        return source
    out = derived_path(source, obs_keys)
    with _file_lock(out):
        if not out.exists():
            missing = [k for k in obs_keys if k not in stored]
            print(f"dataset: {source.name} lacks obs keys {', '.join(missing)}; recomputing every obs from its states into {out}", flush=True)
            episodes, env_args, attrs = recompute(source, obs_keys)
            write_dataset(out, episodes, env_args, {**attrs, "obs_from_states_of": str(source.resolve())})
    return out


def recompute(source: Path, obs_keys: tuple[str, ...], max_demos: int | None = None) -> tuple[list[Episode], dict, dict]:
    """Every demo of `source` with its obs recomputed from its states (see the module's note)."""
    with _open(source) as f:
        if "data" not in f or "env_args" not in f["data"].attrs:
            raise HarnessError(f"{source}: no data.env_args (not a robomimic dataset)")
        env_args = json.loads(f["data"].attrs["env_args"])
        attrs = {k: v for k, v in f["data"].attrs.items() if k not in ("env_args", "total", DIGEST_ATTR, COMPLETE_ATTR)}
    task = make_task(TaskConfig(name=task_name_for_env(env_args["env_name"]), obs_keys=obs_keys), env_args)
    assert isinstance(task, RobosuiteTask)  # env_args name a robosuite env
    episodes = []
    try:
        with h5py.File(source, "r") as f:
            names = sorted((n for n in f["data"] if n.startswith("demo_")), key=demo_sort_key)[:max_demos]
            for name in names:
                demo = f["data"][name]
                if "states" not in demo:
                    raise HarnessError(f"{source}: data/{name} has no 'states' to recompute obs keys from; choose task.obs_keys the file stores ({', '.join(read_obs_keys(source))})")
                states, actions = demo["states"][()], demo["actions"][()]
                if len(actions) == 0:
                    continue
                rows = []
                for state in states:
                    task.set_sim_state(state)
                    rows.append({k: np.array(task._last_obs_dict[k], dtype=np.float64) for k in task._robosuite_keys})
                task.set_sim_state(states[-1])
                task.step(actions[-1])  # the last step's next observation: replay its action
                last = {k: np.array(task._last_obs_dict[k], dtype=np.float64) for k in task._robosuite_keys}
                nxt = rows[1:] + [last]
                episodes.append(Episode(
                    obs={k: np.stack([r[rk] for r in rows]) for k, rk in zip(task.obs_keys, task._robosuite_keys)},
                    next_obs={k: np.stack([r[rk] for r in nxt]) for k, rk in zip(task.obs_keys, task._robosuite_keys)},
                    actions=actions,
                    rewards=demo["rewards"][()],
                    dones=demo["dones"][()] if "dones" in demo else (demo["rewards"][()] > 0).astype(np.int64),
                    states=states,
                    model_file=demo.attrs.get("model_file", ""),
                    attrs={k: v for k, v in demo.attrs.items() if k not in ("model_file", "num_samples")},
                ))
    finally:
        task.close()
    return episodes, env_args, attrs


def recompute_cli(args) -> int:
    """`harness demos obs FILE --keys a,b,c`: make the copy a cell would make (the runner makes
    them before its cells start, in parallel, as it generates datasets)."""
    print(with_obs_keys(Path(args.file), tuple(k for k in args.keys.split(",") if k)))
    return 0
