"""Action replay: do a file's stored actions, played from each demo's first stored state on this
install's simulator, reach success again?

Users of robomimic files ask exactly this when simulator versions differ (robomimic's own
`playback_dataset.py` replays actions the same way): a file whose actions no longer succeed here
holds demonstrations of a slightly different robot. It also says whether a file behaves on our
fast step (`engine`). Each demo's model (its MJCF, with its own cube size) is loaded from
`model_file`, the state set from `states[0]`, and the controller's references (nullspace joints,
goal) re-anchored at that state, as the recording started from there.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from harness.data.robomimic_file import demo_names, open_file, read_env_args
from harness.env.tasks import RobosuiteTask, TaskConfig, make_task, task_name_for_env


@dataclass(frozen=True)
class ReplayResult:
    """How many of the replayed demos succeed again, of those whose recording succeeded."""

    replayed: int
    recorded_success: int
    replay_success: int  # replayed demos that succeed, among those whose recording did
    engine: str
    max_state_gap: float  # largest |replayed - stored| over the states of those demos

    @property
    def share(self) -> float:
        recorded = self.recorded_success
        return self.replay_success / recorded if recorded else float("nan")


def start_at(task: RobosuiteTask, model_xml: str, state: np.ndarray) -> None:
    """Put `task` at a recorded demo's start: its model, its first state, controllers anchored."""
    env = task.env
    if model_xml:
        task.reset()
        env.reset_from_xml_string(env.edit_model_xml(model_xml))
        env.sim.reset()
    env.sim.set_state_from_flattened(np.asarray(state))
    env.sim.forward()
    for robot in env.robots:
        for part in robot.composite_controller.part_controllers.values():
            if hasattr(part, "qpos_index"):
                part.update_initial_joints(env.sim.data.qpos[part.qpos_index])
            part.reset_goal()
    task.observe_state()


def replay_actions(path: str | Path, max_demos: int = 20, engine: str = "fast") -> ReplayResult:
    """Replay up to `max_demos` demos spread evenly over the file (all when it has fewer)."""
    path = Path(path)
    env_args = read_env_args(path)
    with open_file(path) as f:
        names = demo_names(path, f)
        pick = np.unique(np.linspace(0, len(names) - 1, min(max_demos, len(names))).astype(int))
        chosen = [names[i] for i in pick]
    task = make_task(
        TaskConfig(
            name=task_name_for_env(env_args["env_name"]),
            horizon=10**9,
            hold_steps=10**9,
            engine=engine,
        ),
        env_args,
    )
    assert isinstance(task, RobosuiteTask)
    recorded = again = 0
    gap = 0.0
    try:
        with h5py.File(path, "r") as f:
            for name in chosen:
                demo = f["data"][name]
                if not (demo["rewards"][()] > 0).any():
                    continue  # a failed recording (mg) says nothing about replay
                recorded += 1
                model = demo.attrs.get("model_file", "")
                model = model.decode() if isinstance(model, bytes) else model
                states = demo["states"][()]
                start_at(task, model, states[0])
                ok = False
                for t, action in enumerate(demo["actions"][()]):
                    if t:
                        gap = max(gap, float(np.abs(task.sim_state() - states[t]).max()))
                    ok = task.step(action)[4]["success"] or ok
                again += ok
    finally:
        task.close()
    return ReplayResult(len(chosen), recorded, again, task.engine, gap)
