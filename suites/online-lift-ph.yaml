# A short online probe: td3, btd3 and ubtd3 pretrained on the full-size generated lift-ph, then
# 30,000 env steps online (150 episodes of at most 200 steps), seed 0. About 15 min on 2 cores.
# It asks whether online training moves test success within a budget far below the thesis'.
name: online-lift-ph
description: Short online probe on lift-ph (full size), one seed.
base:
  dataset: lift-ph
  budget: {pretrain_steps: 5000, env_steps: 30000}
  log_every: 200
matrix:
  algorithm: [td3, btd3, ubtd3]
  seed: [0]
budget: {wall_seconds: 3600, memory_mb: 6000}
