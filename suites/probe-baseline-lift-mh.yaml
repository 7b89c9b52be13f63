# Issue 46's probes, the common arm: C4's design cut to 100k env steps (suites/thesis-lift-mh.yaml:
# 20k pretraining updates, the thesis' observation set and protocol, the full-size generated
# lift-mh of generator version 4), seed 0. Each probe-*.yaml suite changes one open choice of the
# thesis against this arm and is read beside it: `harness report RUNS/probe-k-lift-mh --with
# RUNS/probe-baseline-lift-mh`. Its cells have the config of C4's seed-0 cells but the budget.
# What a 100k probe can show: a choice that makes a learner start early (C4 on version 3: BTD3
# seed 0 at 80% by 62.6k env steps, UBTD3 on no seed before ~470k). What it cannot: that a choice
# does not matter by 500k. One seed: only a large effect reads.
# Cost: ~25 min a cell on a quiet core (~12 ms per env step), 3 cells.
name: probe-baseline-lift-mh
description: Issue 46 probes' common arm - TD3 / BTD3 / UBTD3 as in C4, seed 0, 20k pretraining + 100k env steps on lift-mh.
base:
  dataset: lift-mh
  task: {horizon: 200, hold_steps: 20, obs_keys: thesis}
  budget: {pretrain_steps: 20000, env_steps: 100000}
  eval_every: 5
  eval_episodes: 5
  eval_fresh_starts: true
  log_every: 200
  checkpoint_every: 50
matrix:
  seed: [0]
  algorithm: [ubtd3, btd3, td3]
budget: {wall_seconds: 28800, memory_mb: 6000}
executor: {kind: local, workers: 2, grace_seconds: 60}
