algorithm: bc
dataset: can-ph
dataset_demos: null
dataset_seed: 0
filter_key: null
seed: 22
task:
  name: can
  obs_keys:
  - object
  - robot0_eef_pos
  - robot0_eef_quat
  - robot0_gripper_qpos
  horizon: 400
  hold_steps: 1
  hard_reset: false
  env_kwargs: {}
  engine: fast
learner:
  hidden:
  - 1024
  - 1024
  lr: 0.0001
  batch_size: 100
  act_noise: 0.1
  gamma: 0.99
  dropout: 0.0
budget:
  pretrain_steps: 30000
  env_steps: null
  grad_steps: 30000
  wall_seconds: 7200.0
  memory_mb: 6000
eval_every: 5
eval_every_steps: null
pretrain_eval_every: 1500
eval_episodes: 50
eval_fresh_starts: true
start_steps: 0
update_after: 0
updates_per_step: 1
update_every: 1
log_every: 500
pretrain_checkpoint_every: 3000
checkpoint_every: 10
replay_capacity: 1000000
q_range:
- 0.0
- 1.0
q_bound: 100.0
device: cpu
threads: 1
record: false
