# How close each generated dataset is to the public robomimic file it stands for, measured the
# way robomimic measured its files (Mandlekar et al., CoRL 2021, Table 1, low-dim BC): behaviour
# cloning with robomimic's BC network (MLP 1024x1024, lr 1e-4, batch 100, robomimic's observation
# set), 50 test rollouts per evaluation, horizon 400 (ph, mg) and 500 (mh), an episode a success
# at its first success step (hold_steps 1), the best evaluation's success, 3 seeds. Departures,
# for cost (one core of these machines does ~50 of these updates a second): 10k gradient steps
# (robomimic: 2,000 epochs x 100 = 200k) and 2 evaluations (at 5k and 10k; robomimic: every 50
# epochs, 40 in all). BC on lift-ph reaches 1.0 at 5k steps here, so the data, not the steps,
# decides these figures (docs/datasets.md). `suites/dataset-fidelity-full.yaml` is the same at
# robomimic's full length. The thesis' protocol (horizon 200, success held 20 steps) beside it on
# the thesis' lift-mh and can-mg: the include rules.
# Cost: ~6-10 min a cell on one core; 24 cells; the full-size datasets first (can-mg ~40 min).
name: dataset-fidelity
description: BC under robomimic's protocol (10k of its 200k steps) on the six generated datasets, 3 seeds, and the thesis' horizon on lift-mh and can-mg.
base:
  algorithm: bc
  learner: {hidden: [1024, 1024], lr: 0.0001}
  task: {horizon: 400, hold_steps: 1, obs_keys: robomimic}
  budget: {pretrain_steps: 10000, grad_steps: 10000, env_steps: null}
  pretrain_eval_every: 5000
  eval_episodes: 50
  eval_fresh_starts: true
  log_every: 500
  record: false
matrix:
  seed: [0, 15, 22]
  dataset: [lift-ph, lift-mg, can-ph, can-mg]
include:
  - {seed: 0, dataset: lift-mh, task.horizon: 500}
  - {seed: 15, dataset: lift-mh, task.horizon: 500}
  - {seed: 22, dataset: lift-mh, task.horizon: 500}
  - {seed: 0, dataset: can-mh, task.horizon: 500}
  - {seed: 15, dataset: can-mh, task.horizon: 500}
  - {seed: 22, dataset: can-mh, task.horizon: 500}
  - {seed: 0, dataset: lift-mh, task.horizon: 200, task.hold_steps: 20}
  - {seed: 15, dataset: lift-mh, task.horizon: 200, task.hold_steps: 20}
  - {seed: 22, dataset: lift-mh, task.horizon: 200, task.hold_steps: 20}
  - {seed: 0, dataset: can-mg, task.horizon: 200, task.hold_steps: 20}
  - {seed: 15, dataset: can-mg, task.horizon: 200, task.hold_steps: 20}
  - {seed: 22, dataset: can-mg, task.horizon: 200, task.hold_steps: 20}
budget: {wall_seconds: 5400, memory_mb: 6000}
executor: {kind: local, workers: 2, grace_seconds: 30}
