# Issue 46 probe: the update schedule. Algorithm 3 updates after every env step from the first
# (C4's `update_every: 1`, `start_steps: 0`, `update_after: 0`); the thesis' TD3 "is based on
# the OpenAI's Spinning Up project" (section 6-3), whose code defaults to 10,000 random-action
# env steps, no update before 1,000, then updates in blocks of 50 every 50 env steps. Here BTD3 and
# UBTD3 on Spinning Up's schedule after C4's 20k pretraining updates, else C4's design cut to 100k
# env steps, seed 0; read beside suites/probe-baseline-lift-mh.yaml (`--with`).
# Cost: ~20 min a cell on a quiet core (blocks are cheaper), 2 cells.
name: probe-schedule-lift-mh
description: Issue 46 probe - BTD3 / UBTD3 on Spinning Up's schedule (10k random steps, updates from 1k in blocks of 50), seed 0, 100k env steps on lift-mh.
base:
  dataset: lift-mh
  task: {horizon: 200, hold_steps: 20, obs_keys: thesis}
  budget: {pretrain_steps: 20000, env_steps: 100000}
  eval_every: 5
  eval_episodes: 5
  eval_fresh_starts: true
  log_every: 200
  checkpoint_every: 50
  start_steps: 10000
  update_after: 1000
  update_every: 50
matrix:
  seed: [0]
  algorithm: [ubtd3, btd3]
budget: {wall_seconds: 28800, memory_mb: 6000}
executor: {kind: local, workers: 2, grace_seconds: 60}
