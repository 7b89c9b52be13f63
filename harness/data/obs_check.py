"""`harness demos check`: do a file's observations match its own `states`?

A learner pretrains on the file's `obs` and then meets the task's observations online, which
are recomputed from the MuJoCo state after every step (`RobosuiteTask.observe_state`). If the
file's observations are some other function of the state (a stale observation cache, a
different robosuite version), pretraining and online see different features. This check sets
every stored state, recomputes each obs key the env produces, and reports the largest
difference per key (obs against `states[i]`, next_obs against `states[i + 1]`).
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from harness.data.datasets import read_obs_keys
from harness.data.robomimic_file import demo_names, read_env_args
from harness.env.observations import derived_for
from harness.env.tasks import RobosuiteTask, TaskConfig, make_task, task_name_for_env
from harness.errors import HarnessError


def check_observations(
    path: str | Path, max_demos: int | None = None
) -> tuple[dict[str, np.ndarray], list[str], int]:
    """(max |stored - recomputed| per obs key and dim, keys the env does not produce, samples)."""
    path = Path(path)
    env_args = read_env_args(path)
    stored_keys = read_obs_keys(path)
    # Every observable the env has, switched on or not, and the modality concatenations of them.
    probe = make_task(TaskConfig(name=task_name_for_env(env_args["env_name"])), env_args)
    assert isinstance(probe, RobosuiteTask)  # env_args name a robosuite env
    observables = probe.env._observables
    produced = set(observables) | {
        "object" if o.modality == "object" else f"{o.modality}-state" for o in observables.values()
    }
    produced |= set(derived_for(env_args["env_name"]))  # keys harness/env/observations.py computes
    probe.close()
    keys = tuple(k for k in stored_keys if k in produced)
    missing = [k for k in stored_keys if k not in produced]
    if not keys:
        raise HarnessError(
            f"{path}: none of the file's obs keys ({', '.join(stored_keys)}) "
            f"is produced by {env_args['env_name']}"
        )
    task = make_task(
        TaskConfig(name=task_name_for_env(env_args["env_name"]), obs_keys=keys), env_args
    )
    assert isinstance(task, RobosuiteTask)
    worst: dict[str, np.ndarray] = {}
    samples = 0
    try:
        with h5py.File(path, "r") as f:
            names = demo_names(path, f)[:max_demos]
            for name in names:
                demo = f["data"][name]
                states = demo["states"][()]
                for group, offset in (("obs", 0), ("next_obs", 1)):
                    if group not in demo:
                        continue
                    stored = {k: demo[group][k][()] for k in keys if k in demo[group]}
                    for i in range(len(states) - offset):
                        task.set_sim_state(states[i + offset])
                        now = task.obs_dict
                        for k in stored:
                            rk = "object-state" if k == "object" else k
                            diff = np.abs(
                                np.asarray(now[rk], np.float64).ravel() - stored[k][i].ravel()
                            )
                            worst[k] = np.maximum(worst.get(k, diff), diff)
                    samples += len(states) - offset
    finally:
        task.close()
    return worst, missing, samples


def check_cli(args) -> int:
    from harness.data.demos import resolve_dataset

    path = resolve_dataset(args.file, generate=False)
    worst, missing, samples = check_observations(path, args.demos)
    print(f"{path}: {samples} observations recomputed from their states")
    for key, diff in worst.items():
        bad = np.flatnonzero(diff > args.tolerance)
        verdict = "ok" if not len(bad) else f"MISMATCH in dims {', '.join(map(str, bad))}"
        print(f"  {key:<24} max |stored - recomputed| {diff.max():.3g}  {verdict}")
    for key in missing:
        print(f"  {key:<24} not produced by this robosuite version (not checked)")
    return 0 if all(d.max() <= args.tolerance for d in worst.values()) else 1
