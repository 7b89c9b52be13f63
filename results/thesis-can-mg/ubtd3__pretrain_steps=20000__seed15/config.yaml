# o2o-harness run config, schema 1
algorithm: ubtd3
dataset: can-mg
dataset_demos: null
dataset_seed: 0
filter_key: null
seed: 15
task:
  name: can
  obs_keys:
  - robot0_eef_quat
  - robot0_eef_vel_lin
  - Can_pos
  - Can_quat
  - Can_to_robot0_eef_pos
  - Can_to_robot0_eef_quat
  horizon: 200
  hold_steps: 20
  hard_reset: false
  env_kwargs: {}
  engine: fast
learner:
  hidden:
  - 256
  - 256
  pi_lr: 0.001
  q_lr: 0.001
  batch_size: 100
  gamma: 0.99
  polyak: 0.995
  act_noise: 0.1
  target_noise: 0.2
  noise_clip: 0.5
  policy_delay: 2
  target_bounds:
  - 0.0
  - 1.0
  random_pairs: true
  n_random: 0
  random_weight: 1.0
  k_state: 1.0
  k_action: 1.0
  box_from: demos
  bc_alpha: null
  diag_pairs: 1000
  n_critics: 2
  layer_norm: false
  actor_dropout: 0.0
  actor_q: q1
  updates_per_step: 1
budget:
  pretrain_steps: 20000
  env_steps: 500000
  grad_steps: null
  wall_seconds: 172800.0
  memory_mb: 12000
eval_every: 5
eval_every_steps: null
pretrain_eval_every: null
eval_episodes: 5
eval_fresh_starts: true
start_steps: 0
update_after: 0
updates_per_step: 1
update_every: 1
log_every: 200
pretrain_checkpoint_every: 5000
checkpoint_every: 50
replay_capacity: 1000000
q_range:
- 0.0
- 1.0
q_bound: 100.0
device: cpu
threads: 1
record: true
