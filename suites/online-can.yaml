# The thesis' PickPlaceCan claim (standard TD3 fails; UBTD3 reaches ~85% of the maximum return):
# TD3, BTD3 and UBTD3 pretrained on the full-size generated can-mg (20k updates), TD3 also without
# pretraining, then 500k online env steps each (2500 episodes of 200 steps), the thesis' 4 seeds:
# 16 cells. Cluster-sized: measured with the fast step on this 2-core machine, a training env
# step with one update and the evaluations costs 12-16 ms (`make bench`,
# test_thesis_cell_cost_per_env_step), so ~1.7-2.2 h per cell and ~30-36 core-hours for the
# suite: `harness run suites/online-can.yaml --executor ray` or many workers.
name: online-can
description: TD3 / BTD3 / UBTD3 (+ TD3 without pretraining) on can-mg (full size), 20k pretraining + 500k env steps, 4 seeds.
base:
  task: {horizon: 200, hold_steps: 20}
  budget: {env_steps: 500000}
  eval_every: 5
  eval_episodes: 5
  eval_fresh_starts: true
  log_every: 500
  checkpoint_every: 50
matrix:
  seed: [0, 15, 22, 96]
  dataset: [can-mg]
  algorithm: [td3, btd3, ubtd3]
  budget.pretrain_steps: [20000, 0]
exclude:
  - {algorithm: btd3, budget.pretrain_steps: 0}
  - {algorithm: ubtd3, budget.pretrain_steps: 0}
budget: {wall_seconds: 36000, memory_mb: 12000}
executor: {kind: local, workers: 2, grace_seconds: 60}
