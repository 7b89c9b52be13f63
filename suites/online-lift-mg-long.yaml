# Does the thesis' fastest variant start to learn lift-mg online at our size? BTD3 pretrained on
# 200 machine-generated lift demos (the probe suite's dataset, cached), then 150k env steps
# (>= 750 training episodes; the thesis: all three learn lift-mg by ~1000 episodes), 2 seeds.
# Measured: 2,710 s per cell, ~45 minutes on 2 cores (one cell per core, other jobs running).
name: online-lift-mg-long
description: BTD3 on lift-mg (200 demos), 20k pretraining + 150k online env steps, 2 seeds.
base:
  dataset_demos: 200
  task: {horizon: 200, hold_steps: 20}
  budget: {pretrain_steps: 20000, env_steps: 150000}
  eval_every: 5
  eval_episodes: 5
  log_every: 500
  checkpoint_every: 50
matrix:
  algorithm: [btd3]
  dataset: [lift-mg]
  seed: [0, 15]
budget: {wall_seconds: 3600, memory_mb: 6000}
executor: {kind: local, workers: 2, grace_seconds: 60}
