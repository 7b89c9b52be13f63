# C4 as a long run: "on lift-mh only UBTD3 learns (full return after ~2500 trials)", with BTD3
# and standard TD3 failing (thesis, Fig. 7-4 and section 7). The settings of suites/thesis.yaml:
# 20k pretraining updates, then 500k online env steps (>= 2500 episodes of 200 steps), 5 fresh
# test episodes after every 5th training episode, the thesis' observation set, the full-size
# generated lift-mh (300 demos; generator version 4, calibrated against the public file: see
# docs/datasets.md). BTD3 and UBTD3 on the thesis' 4 seeds; standard TD3 on 2 of them both ways:
# pretrained like the others, and not pretrained (`pretrain_steps: 0`: online from the first step,
# the demos still in its replay buffer), as the thesis ran it ("the standard algorithm could not
# be pretrained", Fig. 7-1 caption).
# The critic rules (diverged; could not be pretrained; unstable online) are those of
# suites/thesis-pretrain.yaml and harness/value_range.py, fixed before this run.
# "Learned" (fixed before the run, reports/tables.py LEARNED_*): mean test success over the
# cell's last 10 evaluations (50 test episodes) >= 0.8. Fisher's exact test on learned / not
# learned per pair; with 4 vs 4 seeds its smallest two-sided p is 0.029 (a 4/4 vs 0/4 split;
# 4/4 vs 1/4 gives 0.14), and with TD3's 2 seeds no split reaches p < 0.05 (2/2 vs 0/4: 0.067).
# Cost: planned at ~12 ms per training env step on one core (env ~3.8, update ~5.3, evaluations
# ~3), ~100 min per 500k-step cell, 14 cells ~23 core-hours; in this run, sharing 2 cores with
# other work, the first cell of the version-3 run took 5.8 h (41 ms per env step): budget ~2-4x the plan on a busy host
# (on a Zen 5 host, 2026-12-19, two cells side by side: btd3 6,211 s, ubtd3 7,650 s). Longer than one
# sitting: run it from its own clone with --runs-dir outside any work tree and restart the same
# command to resume exactly. checkpoint_every 50 episodes: a stop costs at most ~2-3 min of work.
# One extra arm, named by its keys (issue 48, item 2: a probe's reading of an open choice only where
# a probe showed it matters): UBTD3 with K_bbm = 1.5 on the state and the action box, seeds 0 and
# 15. The thesis gives no K ("a value higher than one will incorporate a greater area", section
# 5-2); K = 1 stays the main arm. The K probe (suites/probe-k-lift-mh.yaml, seed 0, 100k env steps):
# K = 1.5 succeeds in 34 of 523 training episodes and K = 2 starts too, where K = 1 succeeds in none.
name: thesis-lift-mh
description: C4 - TD3 pretrained and not (2 seeds each) / BTD3 / UBTD3 (4 seeds) / UBTD3 with K = 1.5 (2 seeds) on full-size lift-mh, 20k pretraining + 500k env steps, thesis obs and protocol.
base:
  dataset: lift-mh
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
exclude:  # standard TD3 on two seeds only (it is expected to fail; the budget goes to the contrast)
  - {algorithm: td3, seed: 22}
  - {algorithm: td3, seed: 96}
  - {algorithm: ubtd3, budget.pretrain_steps: 0}
  - {algorithm: btd3, budget.pretrain_steps: 0}
include:  # the extra arm, run with its seed's cells
  - {algorithm: ubtd3, seed: 0, learner.k_state: 1.5, learner.k_action: 1.5}
  - {algorithm: ubtd3, seed: 15, learner.k_state: 1.5, learner.k_action: 1.5}
budget: {wall_seconds: 172800, memory_mb: 12000}
executor: {kind: local, workers: 2, grace_seconds: 60}
