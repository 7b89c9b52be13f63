# A first look at the online phase on Lift: measured 35 minutes on 2 cores with the fast step
# (dataset generation included): TD3, BTD3 and UBTD3 pretrained on lift-ph (proficient, full
# size: 200 demos) and lift-mg (machine-generated, 200 of the public 1500), then 25k online env steps
# each (125+ training episodes, 5 test episodes after every 5th), 2 of the thesis' seeds.
# Far shorter than the thesis' ~1000 episodes on lift-mg: an early-learning probe, not a
# reproduction (that is suites/thesis.yaml).
name: online-lift-probe
description: Early online learning on lift-ph and lift-mg, TD3 vs BTD3 vs UBTD3, 25k env steps, 2 seeds.
base:
  dataset_demos: 200
  task: {horizon: 200, hold_steps: 20}
  budget: {pretrain_steps: 10000, env_steps: 25000}
  eval_every: 5
  eval_episodes: 5
  log_every: 200
  checkpoint_every: 25
matrix:
  algorithm: [td3, btd3, ubtd3]
  dataset: [lift-ph, lift-mg]
  seed: [0, 15]
budget: {wall_seconds: 2400, memory_mb: 6000}
executor: {kind: local, workers: 2, grace_seconds: 60}
