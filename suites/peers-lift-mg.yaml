# Peers on the same footing: the thesis' TD3 presets beside SAC, Cal-QL (with and without the
# thesis' [0, 1] target bound), RLPD and IBRL, on the data and protocol of
# suites/online-lift-mg-ordering.yaml (200 machine-generated lift demos, 20k pretraining updates,
# 80k online env steps, 5 fresh test episodes after every 5th training episode, seeds 0 and 15).
# RLPD pretrains nothing (its paper's pretrain_steps 0: demonstrations in the buffer, half of
# every batch) and starts with its 5,000 random steps (start_training), so its cells are listed
# under include.
#
# The CPU variants (the papers' defaults are in algorithms/: rlpd 20 updates per env step over 10
# critics of 256x3, ibrl 2.5 per step over 5 critics and an actor of 1024x3, calql batch 256 with
# 10 actions per source in its CQL term): rlpd with 1 update per env step and its actor every
# update; ibrl with 256x256 networks (actor, critics, BC reference); calql at td3's batch of 100
# with 4 actions per source (12 scored per state, not 30). Measured on a quiet core, one thread
# (`make bench`, tests/benchmarks/test_peer_update_cost.py, 2026-12-17 22:20), ms per update:
# td3 4.48 at batch 100; calql-cpu 29.4 (6.6x td3); calql at its defaults (batch 256) 174 (39x);
# per online env step: td3 4.96, sac 13.5, rlpd-cpu 85, ibrl-cpu 71 (the papers' defaults: rlpd
# 1,059, ibrl 1,071). With ~7 ms env + evaluation per env step: td3 cells ~18 min, sac ~35,
# calql-cpu ~60, rlpd-cpu and ibrl-cpu ~2 h; ~7.3 core-hours a seed, ~15 for the suite (calql at
# its defaults would add ~4 h a cell). On this 2-core machine it runs from its own clone with
# --workers 1 beside the thesis-scale run (issue #20); seeds first, so every seed-0 cell (rlpd's,
# listed under include, too) runs before any seed-15 one.
name: peers-lift-mg
description: td3/btd3/ubtd3, sac, calql (+bound), rlpd, ibrl (CPU variants) on lift-mg (200 demos), 20k pretraining + 80k env steps, seeds 0 and 15.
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
  calql.batch_size: [100]
  calql.n_actions: [4]
  ibrl.hidden: [[256, 256]]
  ibrl.bc_hidden: [[256, 256]]
include:
  - {seed: 0, algorithm: rlpd, budget.pretrain_steps: 0, start_steps: 5000, update_after: 5000,
     learner.updates_per_step: 1, learner.policy_delay: 1}
  - {seed: 15, algorithm: rlpd, budget.pretrain_steps: 0, start_steps: 5000, update_after: 5000,
     learner.updates_per_step: 1, learner.policy_delay: 1}
budget: {wall_seconds: 43200, memory_mb: 6000}
executor: {kind: local, workers: 2, grace_seconds: 60}
