# Does the thesis' observation set stop UBTD3's pretrained actor on C4's data? The thesis' set
# (section 6-2, `obs_keys: thesis`) has no gripper state and no end-effector position; robomimic's
# (`obs_keys: robomimic`) has both. On our scripted lift-mh a grasp is the gripper closing while
# the arm stands still, which the thesis' set cannot see. Plain UBTD3 pretrained on exactly C4's
# data and settings (full-size generated lift-mh, batch 100, 20k pretraining updates), then one
# evaluation of 50 fresh test episodes (horizon 200, success held 20 steps): its actor succeeds
# in 0 of 50 on seed 0 with the thesis' set (suites/pretrain-actor-lift-mh.yaml). ~4 min a cell
# (249-265 s beside C4's two cells).
name: pretrain-obs-lift-mh
description: ubtd3 pretrained on C4's lift-mh (20k updates) with the thesis' and robomimic's observation sets, 50 test episodes.
base:
  algorithm: ubtd3
  dataset: lift-mh
  task: {horizon: 200, hold_steps: 20, obs_keys: robomimic}
  budget: {pretrain_steps: 20000, grad_steps: 20000, env_steps: null}
  eval_episodes: 50
  eval_fresh_starts: true
  log_every: 500
matrix:
  seed: [0, 15]
include:
  # the thesis' set on seed 15 (seed 0's is suites/pretrain-actor-lift-mh.yaml's plain cell)
  - {seed: 15, task.obs_keys: thesis}
budget: {wall_seconds: 3600, memory_mb: 6000}
executor: {kind: local, workers: 1, grace_seconds: 30}
