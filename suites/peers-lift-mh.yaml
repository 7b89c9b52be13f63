# The peers on C4's data: does a method of today learn the full-size generated lift-mh that
# UBTD3, BTD3 and TD3 did not within 500k env steps (docs/results.md, C4)? Cal-QL (with and
# without the thesis' [0, 1] target bound), IBRL and RLPD in the CPU variants of
# suites/peers-lift-mg.yaml, on C4's data and protocol (the full-size generated lift-mh, 300
# demos; the thesis' observation set; 20k pretraining updates; 5 fresh test episodes after every
# 5th training episode), for 100k online env steps (C4's one BTD3 seed that learned reached 80%
# at 62.6k), seeds 0 and 15. RLPD pretrains nothing and starts with its 5,000 random steps, as
# in the lift-mg suite. The critic rules and "learned" are docs/protocol.md's.
# Cost, from the lift-mg suite's cells on the 2-core Zen 5 host (80k env steps, two cells side by
# side: calql 4,401-4,563 s, ibrl 7,882 s, rlpd ~9,000 s): ~1.6 h (calql), ~2.7 h (ibrl) and ~3 h
# (rlpd) a cell at 100k, ~18 core-hours for the 8 cells, ~9 h on 2 cores: run it from its own
# clone with --runs-dir outside any work tree; restarting the same command resumes exactly.
name: peers-lift-mh
description: calql (+bound), ibrl, rlpd (CPU variants) on C4's full-size lift-mh and protocol, 20k pretraining + 100k env steps, seeds 0 and 15.
base:
  dataset: lift-mh
  task: {horizon: 200, hold_steps: 20, obs_keys: thesis}
  budget: {pretrain_steps: 20000, env_steps: 100000}
  eval_every: 5
  eval_episodes: 5
  eval_fresh_starts: true
  log_every: 500
  checkpoint_every: 50
matrix:  # seeds first: every algorithm gets seed 0 before any gets seed 15
  seed: [0, 15]
  algorithm: [calql, ibrl]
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
budget: {wall_seconds: 43200, memory_mb: 8000}
executor: {kind: local, workers: 2, grace_seconds: 60}
