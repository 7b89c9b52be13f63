# Issue 46 probe: the Lift observation set without `cube_to_robot0_eef_quat`. The key is not in
# the thesis' datasets (robomimic's Lift `object` is 10-d, no relative orientation), and it
# flips sign often: robosuite's `mat2quat` keeps w >= 0, and with the gripper pointing down w is
# near 0, so a small tilt negates all four dims. On the generated lift-mh (version 4) it flips
# between 1,568 of 32,276 consecutive demo steps (4.9%, in 298 of 300 demos; median |w| 0.011),
# where robot0_eef_quat and cube_quat never do (`docs/probes/quat_sign_flips.py lift-mh`).
# Here BTD3 and UBTD3 on the thesis' set less that key (18 dims -> 14), else C4's
# design cut to 100k env steps, seed 0; read beside suites/probe-baseline-lift-mh.yaml
# (`--with`), whose header says what a 100k probe can and cannot show.
# Cost: ~25 min a cell on a quiet core, 2 cells.
name: probe-obs-lift-mh
description: Issue 46 probe - BTD3 / UBTD3 on the thesis' Lift set less cube_to_robot0_eef_quat, C4's design, seed 0, 100k env steps on lift-mh.
base:
  dataset: lift-mh
  budget: {pretrain_steps: 20000, env_steps: 100000}
  eval_every: 5
  eval_episodes: 5
  eval_fresh_starts: true
  log_every: 200
  checkpoint_every: 50
  task: {horizon: 200, hold_steps: 20, obs_keys: [robot0_eef_quat, cube_pos, cube_quat, gripper_to_cube_pos]}
matrix:
  seed: [0]
  algorithm: [ubtd3, btd3]
budget: {wall_seconds: 28800, memory_mb: 6000}
executor: {kind: local, workers: 2, grace_seconds: 60}
