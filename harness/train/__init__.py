"""A cell trains: its config, the training loop, the evaluation rollout and its maths, metrics,
checkpoints, budgets and recordings (`harness train`).

May import: harness.env, harness.data and the top-level modules. Never harness.run."""
