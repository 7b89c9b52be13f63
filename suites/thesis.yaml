# The thesis' matrix (chapters 6-7): standard TD3, BTD3 and UBTD3, pretrained on demonstrations
# and then trained online, on Lift (machine-generated and multi-human) and PickPlaceCan
# (machine-generated), seeds 0, 15, 22, 96, full-size datasets. Episodes of 200 steps end once
# success holds for 20 steps; 5 test episodes after every 5th training episode.
# Budgets: the thesis trained Lift-mg for ~1000 episodes, Lift-mh for ~2500 and Can for longer;
# 500k env steps (2500 episodes of 200 steps) per cell covers all three. Measured cost with the
# fast step (`make bench`, test_thesis_cell_cost_per_env_step, one core): 12-16 ms per training
# env step with the evaluations, ~1.6-2.2 h per cell, ~70 core-hours for the 36 cells (robosuite's
# own step: ~31 ms, ~4.4 h per cell). With the 12 TD3-without-pretraining cells: 48 cells, ~90
# core-hours. Run it on a cluster (`--executor ray`) or with many workers.
# Evaluation cadence, read from the text: eval_every: 5 episodes ("after every 5th trial", and
# 500 evaluation checkpoints for ~2500 lift-mh episodes). The appendix's "(1000 samples)" is the
# other reading, Spinning Up's epoch: eval_every_steps: 1000 with eval_every: null. The two agree
# while episodes run to the horizon and part once a policy succeeds early.
# Observations: the thesis' own set (section 6-2, `obs_keys: thesis`), recomputed from each
# dataset's states once per dataset before its first cell pretrains.
name: thesis
description: TD3 vs BTD3 vs UBTD3 (thesis ch. 7), plus TD3 without pretraining, on lift-mg, lift-mh and can-mg, 4 seeds, full-size generated datasets.
base:
  task: {horizon: 200, hold_steps: 20, obs_keys: thesis}
  budget: {env_steps: 500000}
  eval_every: 5
  eval_episodes: 5
  eval_fresh_starts: true   # the thesis' code is Spinning Up's: its test env draws new start states
  log_every: 200
matrix:
  algorithm: [td3, btd3, ubtd3]
  dataset: [lift-mg, lift-mh, can-mg]
  seed: [0, 15, 22, 96]
  budget.pretrain_steps: [20000, 0]
exclude:  # no pretraining: standard TD3 only, the thesis' TD3 that could not be pretrained
  - {algorithm: btd3, budget.pretrain_steps: 0}
  - {algorithm: ubtd3, budget.pretrain_steps: 0}
budget: {wall_seconds: 172800, memory_mb: 12000}
executor: {kind: local, grace_seconds: 60}
