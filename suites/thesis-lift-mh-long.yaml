# C4's UBTD3 seed 96 run on past the thesis' budget: in suites/thesis-lift-mh.yaml it succeeds in
# 1 training episode of its first 2,350 (at 142k env steps), then in 18 of its last 161 (from
# 470k on) and in 0.2-0.4 of the test episodes of 8 of its last 15 evaluations (final 0.4, last
# 10 0.22: not learned by the rule) when its 500k env steps end. Does it go on to learn? The same
# cell with 1M env steps, everything else C4's (20k pretraining, 5 fresh test episodes after every
# 5th training episode, the thesis' observation set, full-size generated lift-mh). The budget
# decides only where a cell stops, so its first 500k env steps should be C4's cell again, figure
# for figure: run it from C4's clone (`ec1569e`, with this file copied into its suites/) to compare.
# ~4 h on one core of the 2026-12-19 host (Zen 5: 13.8-15.2 ms per env step in C4's UBTD3 cells).
name: thesis-lift-mh-long
description: C4's UBTD3 seed 96 with 1M env steps (C4's 500k, then 500k more), C4's settings otherwise.
base:
  algorithm: ubtd3
  dataset: lift-mh
  task: {horizon: 200, hold_steps: 20, obs_keys: thesis}
  budget: {pretrain_steps: 20000, env_steps: 1000000}
  eval_every: 5
  eval_episodes: 5
  eval_fresh_starts: true
  log_every: 200
  checkpoint_every: 50
matrix:
  seed: [96]
budget: {wall_seconds: 172800, memory_mb: 12000}
executor: {kind: local, workers: 1, grace_seconds: 60}
