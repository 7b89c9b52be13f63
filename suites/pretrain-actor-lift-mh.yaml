# Why no TD3-family actor pretrained on C4's lift-mh succeeds where behaviour cloning on the same
# data reaches test success 0.27 (suites/bc-reference.yaml): is it the actor's objective? The
# TD3 actor climbs the critic alone; TD3+BC (Fujimoto & Gu 2021) adds (pi(s) - a)^2 with
# lambda = alpha / mean|Q| (alpha 2.5, the paper's). td3bc, and UBTD3 with the same term (BTD3
# with it and plain UBTD3 as references, below), on exactly C4's data and settings (full-size generated lift-mh, the thesis' observation set, batch
# 100, 20k pretraining updates), then one evaluation of 50 fresh test episodes (horizon 200,
# success held 20 steps). The C3 cells (suites/thesis-pretrain.yaml) give td3 / btd3 / ubtd3 at
# the same point: 0 in every cell's evaluation. ~7 min of one core a cell, up to 17 beside other jobs.
name: pretrain-actor-lift-mh
description: td3bc and ubtd3 with the TD3+BC actor term, pretrained on C4's lift-mh (20k updates), 50 test episodes, 4 seeds.
base:
  dataset: lift-mh
  task: {horizon: 200, hold_steps: 20, obs_keys: thesis}
  budget: {pretrain_steps: 20000, grad_steps: 20000, env_steps: null}
  eval_episodes: 50
  eval_fresh_starts: true
  log_every: 500
matrix:
  seed: [0, 15, 22, 96]
  algorithm: [td3bc, ubtd3]
  learner.bc_alpha: [2.5]
include:
  # the plain UBTD3 actor at the same point, measured the same way (50 test episodes)
  - {seed: 0, algorithm: ubtd3, learner.bc_alpha: null}
  # BTD3 with the term: the bound alone, without UBTD3's random pairs
  - {seed: 0, algorithm: btd3, learner.bc_alpha: 2.5}
  - {seed: 15, algorithm: btd3, learner.bc_alpha: 2.5}
budget: {wall_seconds: 3600, memory_mb: 6000}
executor: {kind: local, workers: 1, grace_seconds: 30}
