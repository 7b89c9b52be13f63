# Issue 46 probe: standard TD3 as the thesis ran it on lift-mh, not pretrained ("the standard
# algorithm could not be pretrained", Fig. 7-1 caption): `pretrain_steps: 0`, online from the
# first env step with the demonstrations in its replay buffer, Algorithm 3's schedule (an update
# after every env step from the first). C4 pretrains its TD3 arm and stops it where |Q| > 100
# (diverged). Else C4's design cut to 100k env steps, seeds 0 and 15; read beside
# suites/probe-baseline-lift-mh.yaml's td3 cell (`--with`). The same arm runs to 500k env steps
# in suites/thesis-lift-mh.yaml (its td3__pretrain_steps=0 cells).
# Cost: ~25 min a cell on a quiet core, 2 cells.
name: probe-td3-unpretrained-lift-mh
description: Issue 46 probe - standard TD3 not pretrained (as the thesis ran it), seeds 0 and 15, 100k env steps on lift-mh.
base:
  dataset: lift-mh
  task: {horizon: 200, hold_steps: 20, obs_keys: thesis}
  budget: {pretrain_steps: 0, env_steps: 100000}
  eval_every: 5
  eval_episodes: 5
  eval_fresh_starts: true
  log_every: 200
  checkpoint_every: 50
matrix:
  seed: [0, 15]
  algorithm: [td3]
budget: {wall_seconds: 28800, memory_mb: 6000}
executor: {kind: local, workers: 2, grace_seconds: 60}
