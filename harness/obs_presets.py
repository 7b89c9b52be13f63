"""The observation presets a config's `task.obs_keys` may name, per task (what each holds and
why: harness/env/observations.py). Top-level so that reports can name a resolved set by its
preset without importing the environment layer."""

# Robomimic's low-dim observation set (`object` is robosuite's `object-state`).
DEFAULT_OBS_KEYS = ("object", "robot0_eef_pos", "robot0_eef_quat", "robot0_gripper_qpos")

OBS_PRESETS: dict[str, dict[str, tuple[str, ...]]] = {
    "robomimic": {"lift": DEFAULT_OBS_KEYS, "can": DEFAULT_OBS_KEYS},
    "thesis": {
        "lift": (
            "robot0_eef_quat",
            "cube_pos",
            "cube_quat",
            "gripper_to_cube_pos",
            "cube_to_robot0_eef_quat",
        ),
        "can": (
            "robot0_eef_quat",
            "robot0_eef_vel_lin",
            "Can_pos",
            "Can_quat",
            "Can_to_robot0_eef_pos",
            "Can_to_robot0_eef_quat",
        ),
    },
}
