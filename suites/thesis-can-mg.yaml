# C5 as a long run: "on PickPlaceCan standard TD3 fails; BTD3 and UBTD3 learn, UBTD3 reaching
# ~85% of the maximum return with less variance" (thesis, Fig. 7-4 (2) and section 7). C4's design
# (suites/thesis-lift-mh.yaml) on the full-size generated can-mg (3,900 rollouts of the scripted
# demonstrators, generated once before the first cell pretrains): 20k pretraining updates, then
# 500k online env steps (>= 2500 episodes of 200 steps), 5 fresh test episodes after every 5th
# training episode, the thesis' observation set. BTD3 and UBTD3 on the thesis' 4 seeds, TD3 on 2
# of them both ways, pretrained and not (`pretrain_steps: 0`, as the thesis ran it; C3 showed it
# cannot be pretrained on can-mg on 4 of 4 seeds; the budget goes to the contrast). The critic
# rules (diverged; could not be pretrained; unstable online) and "learned" (mean test success over
# the cell's last 10 evaluations >= 0.8) are docs/protocol.md's "Critic rules",
# fixed before the thesis-scale runs; Fisher's exact test on learned per pair has the power C4's
# has (4 vs 4 seeds: p < 0.05 only at 4/4 vs 0/4, 0.029).
# Cost: C4's cells took 1.7-2.1 h each on the 2-core Zen 5 host, side by side; a can env step
# costs more than a lift one (more bodies), so budget ~2-3 h per cell, 12 cells ~24-36
# core-hours: longer than a sitting. Run it from its own clone with --runs-dir outside any work
# tree and restart the same command to resume exactly (checkpoint_every 50 episodes).
name: thesis-can-mg
description: C5 - TD3 pretrained and not (2 seeds each) / BTD3 / UBTD3 (4 seeds) on full-size can-mg, 20k pretraining + 500k env steps, thesis obs and protocol.
base:
  dataset: can-mg
  task: {horizon: 200, hold_steps: 20, obs_keys: thesis}
  budget: {pretrain_steps: 20000, env_steps: 500000}
  eval_every: 5
  eval_episodes: 5
  eval_fresh_starts: true
  log_every: 200
  checkpoint_every: 50
matrix:  # seeds first: every algorithm gets seed 0 before any gets seed 15
  seed: [0, 15, 22, 96]
  algorithm: [ubtd3, btd3, td3]
  budget.pretrain_steps: [20000, 0]  # 0: standard TD3 as the thesis ran it, not pretrained
exclude:  # standard TD3 on two seeds only (it is expected to fail)
  - {algorithm: td3, seed: 22}
  - {algorithm: td3, seed: 96}
  - {algorithm: ubtd3, budget.pretrain_steps: 0}
  - {algorithm: btd3, budget.pretrain_steps: 0}
budget: {wall_seconds: 172800, memory_mb: 12000}
executor: {kind: local, workers: 2, grace_seconds: 60}
