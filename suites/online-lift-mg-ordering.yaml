# The thesis' lift-mg ordering claim ("all three learn; BTD3 fastest; UBTD3 slower and with more
# variance"), at the length where BTD3 first learns lift-mg here (44k-61k env steps in
# suites/online-lift-mg-long.yaml): TD3, BTD3 and UBTD3 pretrained 20k steps on 200
# machine-generated lift demos, then 80k online env steps (>= 400 training episodes), 5 fresh
# test episodes after every 5th, seeds 0 and 15 (two of the thesis' four: 2 cores).
# Measured here (2 cores, test runs beside it for most of the time): 76 minutes for the 6 cells;
# a cell 1,133-1,753 s (median ~1,470 s), 400-574 training episodes; per online env step
# 3.3-4.7 ms in the env and the rest in the learner (100k updates, 6.3-10.8 ms each).
name: online-lift-mg-ordering
description: TD3 / BTD3 / UBTD3 on lift-mg (200 demos), 20k pretraining + 80k online env steps, seeds 0 and 15.
base:
  dataset_demos: 200
  dataset: lift-mg
  task: {horizon: 200, hold_steps: 20}
  budget: {pretrain_steps: 20000, env_steps: 80000}
  eval_every: 5
  eval_episodes: 5
  eval_fresh_starts: true
  log_every: 500
  checkpoint_every: 50
matrix:  # seeds first: every algorithm gets seed 0 before any gets seed 15
  seed: [0, 15]
  algorithm: [td3, btd3, ubtd3]
budget: {wall_seconds: 5400, memory_mb: 6000}
executor: {kind: local, workers: 2, grace_seconds: 60}
