# Issue 46 probe: where UBTD3's box comes from. The thesis' text says the demonstration data, its
# inequality ranges over the replay buffer B, and Algorithm 3 computes the box inside the online
# loop; C4 uses the demonstrations' box (`box_from: demos`). Here `box_from: replay`: the box
# of everything in the replay buffer, recomputed at each episode's end (Algorithm 3 recomputes it
# every step), else C4's design cut to 100k env steps, seed 0. During pretraining the buffer holds
# the demonstrations alone, so both are the same box until the first online episode ends. Read
# beside suites/probe-baseline-lift-mh.yaml's ubtd3 cell (`--with`), whose header says what a
# 100k probe can and cannot show.
# Cost: ~25 min on a quiet core, 1 cell.
name: probe-box-replay-lift-mh
description: Issue 46 probe - UBTD3 with its box recomputed over the replay buffer online, C4's design, seed 0, 100k env steps on lift-mh.
base:
  dataset: lift-mh
  task: {horizon: 200, hold_steps: 20, obs_keys: thesis}
  budget: {pretrain_steps: 20000, env_steps: 100000}
  eval_every: 5
  eval_episodes: 5
  eval_fresh_starts: true
  log_every: 200
  checkpoint_every: 50
  learner: {box_from: replay}
  algorithm: ubtd3
matrix:
  seed: [0]
budget: {wall_seconds: 28800, memory_mb: 6000}
executor: {kind: local, workers: 2, grace_seconds: 60}
