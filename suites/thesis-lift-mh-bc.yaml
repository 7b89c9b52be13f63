# C4's question with the one change suites/pretrain-actor-lift-mh.yaml points to: UBTD3 with
# TD3+BC's actor term (alpha 2.5: actor loss -lambda Q + (pi(s) - a)^2, lambda = alpha / mean|Q|,
# kept online). Pretrained on C4's data its actor reaches test success 0.84 / 0.08 / 0.68 / 0.30
# (seeds 0 / 15 / 22 / 96, 50 episodes each) where plain UBTD3's is 0 and BC's 0.27 on average:
# does it then learn lift-mh online, where C4's UBTD3 seeds never succeed? Everything else is
# suites/thesis-lift-mh.yaml's (20k pretraining, 500k env steps, 5 fresh test episodes after
# every 5th training episode, the thesis' observation set, full-size generated lift-mh) and its
# rules ("learned": last 10 evaluations' mean >= 0.8). Not part of the thesis: a variant with its
# own report, compared with C4's cells seed by seed (same data, settings and seeds). 3-6 h a cell
# on one core.
name: thesis-lift-mh-bc
description: UBTD3 with TD3+BC's actor term (alpha 2.5) on full-size lift-mh, C4's settings, 4 seeds.
base:
  algorithm: ubtd3
  learner: {bc_alpha: 2.5}
  dataset: lift-mh
  task: {horizon: 200, hold_steps: 20, obs_keys: thesis}
  budget: {pretrain_steps: 20000, env_steps: 500000}
  eval_every: 5
  eval_episodes: 5
  eval_fresh_starts: true
  log_every: 200
  checkpoint_every: 50
matrix:
  seed: [0, 15, 22, 96]
budget: {wall_seconds: 172800, memory_mb: 12000}
executor: {kind: local, workers: 2, grace_seconds: 60}
