# The thesis' Lift comparison at a size that fits 2 cores: TD3, BTD3 and UBTD3 pretrained on
# 200 demos of lift-mg (machine-generated) and lift-ph (proficient), plus standard TD3 that goes
# online without pretraining (the demos are in its buffer, no gradient step before the env):
# 4 algorithms x 2 datasets x the thesis' 4 seeds = 32 cells, 10k pretraining steps and 20k
# online env steps each (>= 100 training episodes, 5 fresh test episodes after every 5th).
# Sized from the probe's measured cost. Measured in full here (2 cores, with test runs beside it
# for most of the time): 102 minutes; a pretrained cell 292-525 s (median 395 s), one without
# pretraining 238-448 s (median 301 s); the training env step 4.1 ms of it.
# 20k env steps is short of where BTD3 first learns lift-mg here (44k-61k env steps, suites/
# online-lift-mg-long.yaml) and of the thesis' ~1000 episodes: it shows how far each variant
# gets early, not the final ordering (suites/thesis.yaml).
name: online-lift
description: TD3 / BTD3 / UBTD3 (+ TD3 without pretraining) on lift-mg and lift-ph, 200 demos, 10k pretraining + 20k env steps, 4 seeds.
base:
  dataset_demos: 200
  task: {horizon: 200, hold_steps: 20}
  budget: {env_steps: 20000}
  eval_every: 5
  eval_episodes: 5
  eval_fresh_starts: true
  log_every: 200
  checkpoint_every: 25
matrix:  # seeds first: the suite fills in seed by seed, every variant in each
  seed: [0, 15, 22, 96]
  dataset: [lift-mg, lift-ph]
  algorithm: [td3, btd3, ubtd3]
  budget.pretrain_steps: [10000, 0]
exclude:  # pretrain_steps 0 only for standard TD3: the thesis' TD3 that could not be pretrained
  - {algorithm: btd3, budget.pretrain_steps: 0}
  - {algorithm: ubtd3, budget.pretrain_steps: 0}
budget: {wall_seconds: 1500, memory_mb: 6000}
executor: {kind: local, workers: 2, grace_seconds: 60}
