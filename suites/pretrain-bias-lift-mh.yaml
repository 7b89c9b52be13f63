# The evidence behind the learners' "done when": pretraining alone (20,000 gradient steps, no env
# interaction) on the full-size generated lift-mh (300 demos), the thesis' 3 algorithms x 4 seeds.
# ~25 min on 2 cores after the dataset is generated (~8 min, once). `harness report` then shows
# batch and random-pair Q (Figs. 7-1 to 7-3) and the pretraining table (pretrain.csv).
name: pretrain-bias-lift-mh
description: Pretraining-only critic values on the full-size generated lift-mh, thesis seeds.
base:
  dataset: lift-mh
  budget: {pretrain_steps: 20000, grad_steps: 20000, env_steps: null}
  eval_episodes: 5
  log_every: 200
  record: false
matrix:
  algorithm: [td3, btd3, ubtd3]
  seed: [0, 15, 22, 96]
