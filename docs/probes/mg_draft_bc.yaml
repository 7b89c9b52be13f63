# BC on an mg draft (docs/probes/mg_drafts.py): suites/dataset-fidelity.yaml's lift-mg cell, seed 0,
# on the draft's file (edit `dataset` for another draft).
algorithm: bc
dataset: /tmp/mg-a.hdf5
seed: 0
task: {name: lift, horizon: 400, hold_steps: 1, obs_keys: robomimic}
learner: {hidden: [1024, 1024], lr: 0.0001}
budget: {pretrain_steps: 10000, grad_steps: 10000, env_steps: null}
pretrain_eval_every: 5000
eval_episodes: 50
eval_fresh_starts: true
log_every: 500
record: false
