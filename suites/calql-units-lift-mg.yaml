# Cal-QL in the task's reward units against the authors' (issue #21, the SAC family's
# reward_units, algorithms/sac.py): calql[target_bounds=[0, 1]], the peers suite's CPU variant
# (batch 100, 4 actions per source), pretrained on its data (200 generated lift-mg demos), seed 0.
# reward_units [1, 0] is how every calql cell ran before 065633d; [10, -5] (10 r - 5, the authors'
# AntMaze units) is the default since. Pretraining only, 5,000 updates: ~30 min for both cells on 2 busy cores.
# `harness report` then shows batch and random-pair Q in the task's units for both.
name: calql-units-lift-mg
description: calql[target_bounds=[0, 1]] pretrained in the task's and in the authors' reward units.
base:
  algorithm: calql
  dataset: lift-mg
  dataset_demos: 200
  task: {horizon: 200, hold_steps: 20}
  budget: {pretrain_steps: 5000, grad_steps: 5000, env_steps: null}
  log_every: 500
  record: false
  seed: 0
matrix:
  calql.target_bounds: [[0.0, 1.0]]
  calql.batch_size: [100]
  calql.n_actions: [4]
  calql.reward_units: [[1.0, 0.0], [10.0, -5.0]]
