# C3 at full size: "standard TD3 could not be pretrained" on lift-mh and can-mg (thesis, Figs.
# 7-1 to 7-3), against BTD3 and UBTD3. Pretraining only (20,000 gradient steps on the
# demonstrations, no env interaction, then 5 test episodes), the thesis' 4 seeds, the thesis'
# observation set, full-size generated datasets (lift-mh 300 demos, can-mg 3900 rollouts of 13
# checkpoints), recordings on.
# The rules, fixed before these runs (harness/value_range.py; docs/protocol.md, "Critic rules"), on the
# logged batch Q of both critics (min/max over every update since the previous log):
# - diverged: |Q| > q_bound, by default 100 x the largest true |Q| (100 on [0, 1]);
# - could not be pretrained: over the last 10% of pretraining (updates 18,001-20,000) some batch Q
#   lies outside [-0.5, 1.5] (the true interval [0, 1] widened by half its width), or the cell
#   diverged while pretraining;
# - unstable online: at some online log interval some batch Q lies outside [-1, 2], or the cell
#   diverged online (not read here: no online phase).
# Cost: generating can-mg (585k env steps) ~75 min and lift-mh ~8 min, once (cached), and the
# thesis' observations recomputed from their states (~8 min and ~1 min); then a cell's wall time,
# measured in the run of 2026-12-17 on this 2-core machine beside another long run: median 4.4 min
# for td3, 5.1 for btd3, 6.4 for ubtd3 (2.2 to 17 min by load), ~2.5 h for the 24 cells on one
# core. Result (docs/results.md, C3): could not be pretrained TD3 4/4 on either dataset, BTD3 and
# UBTD3 0/4.
name: thesis-pretrain
description: C3 at full size - TD3 / BTD3 / UBTD3 pretrained 20k updates on full-size lift-mh and can-mg, 4 seeds, thesis obs.
base:
  task: {horizon: 200, hold_steps: 20, obs_keys: thesis}
  budget: {pretrain_steps: 20000, grad_steps: 20000, env_steps: null}
  eval_episodes: 5
  eval_fresh_starts: true
  log_every: 200
matrix:  # seeds first: every algorithm x dataset gets seed 0 before any gets seed 15
  seed: [0, 15, 22, 96]
  dataset: [lift-mh, can-mg]
  algorithm: [td3, btd3, ubtd3]
budget: {wall_seconds: 7200, memory_mb: 12000}
executor: {kind: local, workers: 2, grace_seconds: 60}
