# suites/dataset-fidelity.yaml's mh cells and can-ph with robomimic's way of choosing its figure:
# robomimic reports the best of 40 evaluations (one every 50 epochs over 200k updates), where
# dataset-fidelity takes the best of 2. BC's test success on these files swings by up to 0.4 from
# one evaluation to the next (lift-mh seed 15: 0.92 at 5k updates, 0.52 at 10k), so the best of
# 2 understates what the best of 40 reports on the same data. Here: 30k updates with an
# evaluation every 1.5k (20 in all, 50 rollouts each), robomimic's horizons (mh 500, ph 400),
# 3 seeds, seed 0 of every dataset first. More updates too: at 10k, can-mh's BC is still rising
# (seed 0: 0.14 at 5k, 0.70 at 10k).
# Cost: ~15 (lift) to ~25 (can) min a cell on one core; 9 cells.
name: dataset-fidelity-evals
description: BC on the generated lift-mh, can-mh and can-ph, best of 20 evaluations over 30k updates (robomimic takes the best of 40 over 200k), 3 seeds.
base:
  algorithm: bc
  learner: {hidden: [1024, 1024], lr: 0.0001}
  task: {horizon: 500, hold_steps: 1, obs_keys: robomimic}
  budget: {pretrain_steps: 30000, grad_steps: 30000, env_steps: null}
  pretrain_eval_every: 1500
  pretrain_checkpoint_every: 3000
  eval_episodes: 50
  eval_fresh_starts: true
  log_every: 500
  record: false
matrix:  # seeds first: every dataset's seed 0 before any seed 15
  seed: [0, 15, 22]
  dataset: [lift-mh, can-mh]
include:
  - {seed: 0, dataset: can-ph, task.horizon: 400}
  - {seed: 15, dataset: can-ph, task.horizon: 400}
  - {seed: 22, dataset: can-ph, task.horizon: 400}
budget: {wall_seconds: 7200, memory_mb: 6000}
executor: {kind: local, workers: 2, grace_seconds: 30}
