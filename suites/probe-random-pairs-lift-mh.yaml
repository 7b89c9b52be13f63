# Issue 48 (C2's size): the thesis has BTD3's random-pair Q converge near 4 (max) and -5 (min)
# during pretraining on lift-mh (Fig. 7-3); ours stays in ~[0.6, 2.3]. This suite is C4's seed-0
# pretraining alone (suites/thesis-lift-mh.yaml's base: full-size lift-mh, the thesis' obs, 20k
# updates), BTD3 and UBTD3, so the critics at its end can be measured on more random pairs than the
# diagnostics' 1,000 and under other readings of "the normalized demonstration data" (Algorithm 3):
#
#   .venv/bin/python docs/probes/random_pair_extremes.py runs/probe-random-pairs
#
# runs this suite's cells three ways (z-scores as every cell; min-max, the box to [-1, 1]; none)
# and prints the random-pair Q extremes over 1k to 1M pairs at K = 1, 1.5 and 2. The z-score
# cells equal C4's seed-0 pretraining bit for bit (every pretraining metric row).
name: probe-random-pairs-lift-mh
description: C4's seed-0 pretraining alone (BTD3, UBTD3), for the random-pair Q extremes over more pairs and other normalisations.
base:
  dataset: lift-mh
  task: {horizon: 200, hold_steps: 20, obs_keys: thesis}
  budget: {pretrain_steps: 20000, grad_steps: 20000, env_steps: null}
  eval_every: 5
  eval_episodes: 5
  eval_fresh_starts: true
  log_every: 200
  checkpoint_every: 50
  record: false  # the one change beside the budget: no recording of a pretraining-only cell
matrix:
  algorithm: [btd3, ubtd3]
  seed: [0]
executor: {kind: local, workers: 1}
