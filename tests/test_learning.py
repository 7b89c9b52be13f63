"""End-to-end learning checks (slow): the whole pipeline (generated demos, normalisation, the
learner, evaluation with the hold rule) can learn Lift when the objective allows it."""

import pytest

from harness import store
from harness.train.training import train

pytestmark = pytest.mark.slow


def test_near_pure_behaviour_cloning_lifts_the_cube(tmp_path):
    # TD3+BC with a tiny alpha is behaviour cloning with a whisper of Q: on 200 proficient demos
    # it must hold the cube in most test episodes after pretraining alone (measured: 7 of 10).
    # On 50 demos the outcome hangs on the exact data: demos that differ by <= 0.08 in actions
    # (generated before and after the fast step's controller fix) gave 5 and 1 of 10.
    cfg = tmp_path / "bc.yaml"
    cfg.write_text(
        "algorithm: td3bc\ndataset: lift-ph\ndataset_demos: 200\nlearner: {bc_alpha: 0.01}\n"
        "budget: {pretrain_steps: 6000, grad_steps: 6000, env_steps: null}\n"
        "eval_episodes: 10\nlog_every: 500\nrecord: false\n"
    )
    assert train(tmp_path / "run", str(cfg)) == "done"
    last = store.read_status(tmp_path / "run")["last_eval"]
    assert last["eval_success"] >= 0.4, last
