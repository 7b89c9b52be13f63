# Issue 46 probe: pretraining length. At C4's 20k updates BTD3's random-pair Q max is 1.3-1.5,
# where the thesis shows it converging near 4 (min near -5) on lift-mh (Fig. 7-3, section 7-2),
# and TD3's critic is still rising at update 20,000. Here pretraining alone runs to 100k updates
# (the thesis gives no number: Algorithm 3's "given number of gradient steps"), on seeds 0 and
# 15, with the pretrained actor tested every 10k updates (20 fresh test episodes, horizon 200,
# success held 20 steps) and the critics' batch and random-pair extremes logged as everywhere.
# Read: do the random-pair extremes approach the thesis' ~4 / -5 with more updates, and does the
# pretrained actor succeed (C4's UBTD3 actor at 20k: 0 of 50 on version 3)?
# Cost: ~10-15 min a cell on one core, 6 cells.
name: probe-pretrain-length-lift-mh
description: Issue 46 probe - pretraining alone to 100k updates on lift-mh, TD3 / BTD3 / UBTD3, seeds 0 and 15, actor tested every 10k.
base:
  dataset: lift-mh
  task: {horizon: 200, hold_steps: 20, obs_keys: thesis}
  budget: {pretrain_steps: 100000, grad_steps: 100000, env_steps: null}
  pretrain_eval_every: 10000
  pretrain_checkpoint_every: 10000
  eval_episodes: 20
  eval_fresh_starts: true
  log_every: 500
  record: false
matrix:
  seed: [0, 15]
  algorithm: [ubtd3, btd3, td3]
budget: {wall_seconds: 14400, memory_mb: 6000}
executor: {kind: local, workers: 2, grace_seconds: 30}
