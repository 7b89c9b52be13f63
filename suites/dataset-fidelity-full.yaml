# suites/dataset-fidelity.yaml at robomimic's full length: 200k gradient steps (2,000 epochs x
# 100), evaluated every 20k (10 evaluations of 50 rollouts; robomimic: every 5k, 40 in all), the
# best evaluation's success. ~1 h of training a cell on one core of these machines (~17 ms per
# update of the 1024x1024 network), ~25 core-hours for the 24 cells: for a cluster
# (`--executor ray`) or a GPU (`device: cuda` in base).
name: dataset-fidelity-full
description: BC under robomimic's full protocol (200k steps, 10 evaluations) on the six generated datasets, 3 seeds, and the thesis' horizon on lift-mh and can-mg.
base:
  algorithm: bc
  learner: {hidden: [1024, 1024], lr: 0.0001}
  task: {horizon: 400, hold_steps: 1, obs_keys: robomimic}
  budget: {pretrain_steps: 200000, grad_steps: 200000, env_steps: null}
  pretrain_eval_every: 20000
  eval_episodes: 50
  eval_fresh_starts: true
  log_every: 500
  record: false
matrix:
  seed: [0, 15, 22]
  dataset: [lift-ph, lift-mg, can-ph, can-mg]
include:
  - {seed: 0, dataset: lift-mh, task.horizon: 500}
  - {seed: 15, dataset: lift-mh, task.horizon: 500}
  - {seed: 22, dataset: lift-mh, task.horizon: 500}
  - {seed: 0, dataset: can-mh, task.horizon: 500}
  - {seed: 15, dataset: can-mh, task.horizon: 500}
  - {seed: 22, dataset: can-mh, task.horizon: 500}
  - {seed: 0, dataset: lift-mh, task.horizon: 200, task.hold_steps: 20}
  - {seed: 15, dataset: lift-mh, task.horizon: 200, task.hold_steps: 20}
  - {seed: 22, dataset: lift-mh, task.horizon: 200, task.hold_steps: 20}
  - {seed: 0, dataset: can-mg, task.horizon: 200, task.hold_steps: 20}
  - {seed: 15, dataset: can-mg, task.horizon: 200, task.hold_steps: 20}
  - {seed: 22, dataset: can-mg, task.horizon: 200, task.hold_steps: 20}
budget: {wall_seconds: 86400, memory_mb: 6000}
executor: {kind: local, workers: 2, grace_seconds: 30}
