# Issue 46 probe: C4's design on lift-ph, the proficient operator's 200 demos (generated, version
# 4; BC 0.987 on it under robomimic's protocol, Table 1 100.0: docs/datasets.md). If UBTD3 does not
# learn early on data this easy to imitate either, the cause is not lift-mh's mix of operators.
# TD3 / BTD3 / UBTD3, the thesis' observation set and protocol, 20k pretraining updates, 50k env
# steps (250+ episodes), seeds 0 and 15.
# Cost: ~13 min a cell on a quiet core, 6 cells.
name: probe-lift-ph
description: Issue 46 probe - C4's design on lift-ph, TD3 / BTD3 / UBTD3, seeds 0 and 15, 20k pretraining + 50k env steps.
base:
  dataset: lift-ph
  task: {horizon: 200, hold_steps: 20, obs_keys: thesis}
  budget: {pretrain_steps: 20000, env_steps: 50000}
  eval_every: 5
  eval_episodes: 5
  eval_fresh_starts: true
  log_every: 200
  checkpoint_every: 50
matrix:
  seed: [0, 15]
  algorithm: [ubtd3, btd3, td3]
budget: {wall_seconds: 28800, memory_mb: 6000}
executor: {kind: local, workers: 2, grace_seconds: 60}
