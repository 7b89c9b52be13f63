# Peers on the same footing: the thesis' TD3 presets beside SAC, Cal-QL (with and without the
# thesis' [0, 1] target bound), RLPD and IBRL, on the data and protocol of
# suites/online-lift-mg-ordering.yaml (200 machine-generated lift demos, 20k pretraining updates,
# 80k online env steps, 5 fresh test episodes after every 5th training episode, seeds 0 and 15).
# RLPD pretrains nothing (its paper's pretrain_steps 0: demonstrations in the buffer, half of
# every batch) and starts with its 5,000 random steps (start_training), so its cells are listed
# under include.
#
# The CPU variants (the papers' defaults are in algorithms/: rlpd 20 updates per env step over 10
# critics of 256x3, ibrl 2.5 per step over 5 critics and an actor of 1024x3): rlpd with 1 update
# per env step and its actor every update; ibrl with 256x256 networks (actor, critics, BC
# reference). Measured learning cost per online env step relative to td3's, one thread
# (`make bench`, tests/benchmarks/test_peer_update_cost.py::test_learning_cost_per_env_step, a
# loaded machine; ratios): sac 3.0x, rlpd-cpu 13.9x, ibrl-cpu 9.8x; the papers' defaults rlpd
# 161x and ibrl 145x. calql at batch 256 and 10 actions was ~20x td3 per update (#21's
# measurement). At ~5 ms per td3 update and ~7 ms env + evaluation per step on a quiet core,
# a td3 cell is ~17 min and this suite's 16 cells ~25 core-hours: a cluster's job (executor
# ray), or `--workers` on a many-core machine; not a 2-core one. On this 2-core machine it runs
# from its own clone with --workers 1 beside the thesis-scale run (issue #20): every seed-0 cell
# (rlpd's, listed under include, come last) before any seed-15 one.
name: peers-lift-mg
description: td3/btd3/ubtd3, sac, calql (+bound), rlpd, ibrl on lift-mg (200 demos), 20k pretraining + 80k env steps, seeds 0 and 15.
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
  algorithm: [td3, btd3, ubtd3, sac, calql, ibrl]
  calql.target_bounds: [null, [0.0, 1.0]]
  ibrl.hidden: [[256, 256]]
  ibrl.bc_hidden: [[256, 256]]
include:
  - {seed: 0, algorithm: rlpd, budget.pretrain_steps: 0, start_steps: 5000, update_after: 5000,
     learner.updates_per_step: 1, learner.policy_delay: 1}
  - {seed: 15, algorithm: rlpd, budget.pretrain_steps: 0, start_steps: 5000, update_after: 5000,
     learner.updates_per_step: 1, learner.policy_delay: 1}
budget: {wall_seconds: 43200, memory_mb: 6000}  # calql ~3 h a cell alone at its paper settings
executor: {kind: local, workers: 2, grace_seconds: 60}
