# The thesis' Figures 7-1 to 7-3 from pretraining alone (no env interaction): Q on replay
# batches and on random box pairs while TD3, BTD3 and UBTD3 learn from the four datasets.
# Sized for ~15 minutes on 2 cores: 2,000 gradient steps per cell on 100-demo datasets (the
# datasets are generated once and cached; generating them is extra the first time).
# Full-size evidence: `dataset_demos: null` and `pretrain_steps: 20000` (see the issue note).
name: pretrain-bias
description: Pretraining-only critic values (thesis Figs. 7-1 to 7-3) on lift-ph, lift-mh, lift-mg and can-mg.
base:
  dataset_demos: 100
  budget: {pretrain_steps: 2000, grad_steps: 2000, env_steps: null}
  eval_episodes: 2
  log_every: 100
  record: true
matrix:
  algorithm: [td3, btd3, ubtd3]
  dataset: [lift-ph, lift-mh, lift-mg, can-mg]
  seed: [0, 15]
budget: {wall_seconds: 1800, memory_mb: 6000}
