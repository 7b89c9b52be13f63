# BTD3 on lift-mg with the thesis' own observation set (section 6-2, `obs_keys: thesis`: no
# end-effector position, no gripper opening; the cube's pose, its position and orientation in
# the gripper frame, the gripper's orientation) instead of robomimic's: the same cells as
# BTD3's in suites/online-lift-mg-ordering.yaml otherwise (20k pretraining, 80k env steps,
# seeds 0 and 15), so the two read side by side. The dataset's obs are recomputed from its
# states once before the cells start (200 demos: under 15 s).
# Measured here: 36 min with --workers 1 (CI runs beside it), 1,062-1,111 s per cell.
name: online-lift-mg-thesis-obs
description: BTD3 on lift-mg (200 demos) with the thesis' observation set, 20k pretraining + 80k online env steps, seeds 0 and 15.
base:
  algorithm: btd3
  dataset: lift-mg
  dataset_demos: 200
  task: {horizon: 200, hold_steps: 20, obs_keys: thesis}
  budget: {pretrain_steps: 20000, env_steps: 80000}
  eval_every: 5
  eval_episodes: 5
  eval_fresh_starts: true
  log_every: 500
  checkpoint_every: 50
matrix:
  seed: [0, 15]
budget: {wall_seconds: 5400, memory_mb: 6000}
executor: {kind: local, workers: 2, grace_seconds: 60}
