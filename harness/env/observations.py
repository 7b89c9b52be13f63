"""Observation sets: the named presets and the keys we compute where robosuite 1.5.1 has none.

A config's `task.obs_keys` is a list of keys or a preset name, resolved per task when the config
is resolved (the run folder's config.yaml always holds the list):
- `robomimic`: robomimic's low-dim set, what most papers on these tasks use (the default).
- `thesis`: the thesis' set (its section 6-2): end-effector orientation, end-effector linear
  velocity (Can only), object position and orientation, object position relative to the end
  effector, and the object-to-end-effector orientation difference. No end-effector position, no
  gripper opening.

robosuite 1.5.1 has no observable for two of the thesis' signals; they are computed here from the
MuJoCo state, exactly as robosuite computes its own neighbours:
- `robot0_eef_vel_lin`: the world-frame linear velocity of the end-effector site (the site whose
  position is `robot0_eef_pos`), from MuJoCo's `mj_objectVelocity`. The public robomimic v1.5
  files store a key of this name; ours is defined here, not read from them.
- `cube_to_robot0_eef_quat` (Lift): the cube's orientation in the end-effector frame, built as
  PickPlaceCan builds its `Can_to_robot0_eef_quat` (robosuite's transform utilities, same
  quaternion convention, xyzw).
A dataset file without a key of the chosen set gets it recomputed from its stored MuJoCo
`states` (harness/data/obs_from_states.py).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from harness.obs_presets import OBS_PRESETS

# robosuite's object sensors read these from the observation cache (gripper_to_cube_pos,
# Can_to_robot0_eef_pos): they stay switched on whenever an object key is used.
OBJECT_SENSOR_NEEDS = ("robot0_eef_pos", "robot0_eef_quat")


def preset_keys(obs_keys: tuple[str, ...] | str, task_name: str) -> tuple[str, ...]:
    """The key list a config's `obs_keys` stands for on `task_name` (a list stays as it is)."""
    if not isinstance(obs_keys, str):
        return tuple(obs_keys)
    if obs_keys not in OBS_PRESETS:
        raise ValueError(
            f"obs_keys '{obs_keys}' is neither a list of keys nor a preset "
            f"({', '.join(OBS_PRESETS)})"
        )
    by_task = OBS_PRESETS[obs_keys]
    if task_name not in by_task:
        raise ValueError(
            f"obs_keys preset '{obs_keys}' covers the tasks {', '.join(by_task)}, "
            f"not '{task_name}'; list the keys instead"
        )
    return by_task[task_name]


def object_in_eef_quat(
    eef_pos: np.ndarray, eef_quat: np.ndarray, obj_pos: np.ndarray, obj_quat: np.ndarray
) -> np.ndarray:
    """The object's orientation in the end-effector frame (xyzw), as robosuite's PickPlace
    sensors compute it: the object's pose taken into the inverse of the gripper's pose."""
    from robosuite.utils import transform_utils as T

    world_in_gripper = T.pose_inv(T.pose2mat((eef_pos, eef_quat)))
    return T.mat2pose(T.pose_in_A_to_pose_in_B(T.pose2mat((obj_pos, obj_quat)), world_in_gripper))[
        1
    ]


def eef_linear_velocity(env: Any) -> np.ndarray:
    """World-frame linear velocity of the end-effector site, from the current MuJoCo state
    (kinematics must be current: the task calls `sim.forward()` before observing)."""
    import mujoco

    model, data = env.sim.model._model, env.sim.data._data
    site = env.robots[0].eef_site_id["right"]
    vel = np.zeros(6)
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, site, vel, 0)
    return vel[3:].copy()  # [angular, linear]


@dataclass(frozen=True)
class Derived:
    """An observation key computed here: in which env, from which robosuite observables."""

    env: str | None  # the robosuite env it exists for (None: every env)
    needs: tuple[str, ...]  # observables it reads, kept switched on
    compute: Callable[[Any, Mapping[str, np.ndarray]], np.ndarray]


DERIVED: dict[str, Derived] = {
    "robot0_eef_vel_lin": Derived(None, (), lambda env, obs: eef_linear_velocity(env)),
    "cube_to_robot0_eef_quat": Derived(
        "Lift",
        ("robot0_eef_pos", "robot0_eef_quat", "cube_pos", "cube_quat"),
        lambda env, obs: object_in_eef_quat(
            obs["robot0_eef_pos"], obs["robot0_eef_quat"], obs["cube_pos"], obs["cube_quat"]
        ),
    ),
}


def derived_for(env_name: str) -> dict[str, Derived]:
    return {k: d for k, d in DERIVED.items() if d.env in (None, env_name)}
