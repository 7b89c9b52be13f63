# Every TD3 preset and bc (a learner that is not a TD3 preset) x three small generated datasets x 1 seed, tiny budgets: the whole suite,
# report included, in a few minutes on 2 cores. `make demo` and CI use it.
name: smoke
description: Smoke test of every TD3 preset and bc on small lift-ph, lift-mh and can-mg datasets, and one cell that learns.
base:
  dataset_demos: 6
  task: {horizon: 80, hold_steps: 10}
  learner: {hidden: [64, 64]}
  budget: {pretrain_steps: 300, env_steps: 240}
  eval_every: 1
  eval_episodes: 2
  log_every: 50
  checkpoint_every: 2
matrix:
  algorithm: [td3, btd3, ubtd3, td3bc, bc]
  dataset: [lift-ph, lift-mh, can-mg]
  seed: [0]
# No learner succeeds on 6 demos at these budgets. So that the first report shows something
# learn: behaviour cloning on 50 generated lift-ph demos, whose 300 pretraining updates alone
# reach test success 1.0 / 0.4 / 0.8 (seeds 0 / 1 / 2, over 10 test episodes; measured on a
# loaded 2-core machine). Its variant reads bc[dataset_demos=50,hidden=[64, 64]] beside
# bc[dataset_demos=6,hidden=[64, 64]] (every label names the small networks of base.learner).
# ~40 s of one core, its dataset ~20 s.
include:
  - {algorithm: bc, dataset: lift-ph, seed: 0, dataset_demos: 50}
budget: {wall_seconds: 240, memory_mb: 3000}
executor: {kind: local, grace_seconds: 20}
