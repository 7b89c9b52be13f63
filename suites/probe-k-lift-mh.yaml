# Issue 46 probe: K_bbm,s and K_bbm,a, the scale of UBTD3's random-pair box about its centre. The
# thesis gives no value ("setting it to a value higher than one will incorporate a greater area",
# section 5-2); C4 uses 1 (the box that just covers the demonstrations). Here K = 1.5, 2 and 3 on
# both (k_state = k_action), else C4's design cut to 100k env steps, seed 0; K = 1 is
# suites/probe-baseline-lift-mh.yaml's ubtd3 cell. Read with `harness report RUNS/probe-k-lift-mh
# --with RUNS/probe-baseline-lift-mh`: random-pair Q after pretraining (rand_q1_*, measured on the
# K = 1 box in every cell), batch Q, and test success against env steps. What it can and cannot
# show: suites/probe-baseline-lift-mh.yaml's header.
# Cost: ~25 min a cell on a quiet core, 3 cells.
name: probe-k-lift-mh
description: Issue 46 probe - UBTD3 with K_bbm = 1.5 / 2 / 3 (state and action), C4's design, seed 0, 100k env steps on lift-mh.
base:
  dataset: lift-mh
  task: {horizon: 200, hold_steps: 20, obs_keys: thesis}
  budget: {pretrain_steps: 20000, env_steps: 100000}
  eval_every: 5
  eval_episodes: 5
  eval_fresh_starts: true
  log_every: 200
  checkpoint_every: 50
  algorithm: ubtd3
  seed: 0
include:  # one K on both the state and the action box
  - {learner.k_state: 1.5, learner.k_action: 1.5}
  - {learner.k_state: 2.0, learner.k_action: 2.0}
  - {learner.k_state: 3.0, learner.k_action: 3.0}
budget: {wall_seconds: 28800, memory_mb: 6000}
executor: {kind: local, workers: 2, grace_seconds: 60}
