# What the long runs' demonstrations hold: behaviour cloning on exactly the data of C4
# (suites/thesis-lift-mh.yaml: the full-size generated lift-mh, the thesis' observation set) and
# of the peers (suites/peers-lift-mg.yaml: 200 generated lift-mg demos, robomimic's set), 20k
# updates at the thesis' batch of 100, then one evaluation of 50 fresh test episodes (horizon
# 200, success held 20 steps). A learner that cannot reach this from the same demos is not
# limited by the data. BC needs no critic, so no Q rule is read. ~2-3 min of one core a cell.
name: bc-reference
description: BC on C4's lift-mh (thesis obs) and the peers' 200 lift-mg demos, 20k updates, 50 test episodes, 4 seeds.
base:
  algorithm: bc
  dataset: lift-mh
  task: {horizon: 200, hold_steps: 20, obs_keys: thesis}
  budget: {pretrain_steps: 20000, grad_steps: 20000, env_steps: null}
  eval_episodes: 50
  eval_fresh_starts: true
  log_every: 500
matrix:
  seed: [0, 15, 22, 96]
include:
  - {seed: 0, dataset: lift-mg, dataset_demos: 200, task.obs_keys: robomimic}
  - {seed: 15, dataset: lift-mg, dataset_demos: 200, task.obs_keys: robomimic}
  - {seed: 22, dataset: lift-mg, dataset_demos: 200, task.obs_keys: robomimic}
  - {seed: 96, dataset: lift-mg, dataset_demos: 200, task.obs_keys: robomimic}
budget: {wall_seconds: 3600, memory_mb: 6000}
executor: {kind: local, workers: 1, grace_seconds: 30}
