"""Shared fixtures: robosuite envs are slow to build, so tests share one per module."""

import os

os.environ.setdefault("MUJOCO_GL", "disable")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import pytest  # noqa: E402
import torch  # noqa: E402
import yaml  # noqa: E402

from harness.config import Loader  # noqa: E402

torch.set_num_threads(1)


@pytest.fixture(scope="session", params=["fast", "robosuite"])
def lift_task(request):
    """The task tests run on both step engines: the task layer's semantics are the same."""
    from harness.env.tasks import TaskConfig, make_task

    task = make_task(TaskConfig(name="lift", engine=request.param))
    yield task
    task.close()


@pytest.fixture(scope="session", params=["fast", "robosuite"])
def can_task(request):
    from harness.env.tasks import TaskConfig, make_task

    task = make_task(TaskConfig(name="can", engine=request.param))
    yield task
    task.close()


@pytest.fixture(scope="session", autouse=True)
def dataset_cache(tmp_path_factory):
    """Generated datasets go to a per-session cache, never the user's."""
    path = tmp_path_factory.mktemp("harness-cache")
    os.environ["HARNESS_CACHE"] = str(path)
    return path


TINY = """
algorithm: {algorithm}
dataset: {dataset}
dataset_demos: 3
seed: {seed}
task: {{horizon: 40, hold_steps: 5}}
learner: {learner}
budget: {{pretrain_steps: 200, env_steps: 200}}
eval_every: 2
eval_episodes: 2
log_every: 50
checkpoint_every: 1
pretrain_checkpoint_every: 100
"""


@pytest.fixture
def tiny_config(tmp_path):
    """Write a tiny training config (a few seconds of lift) and return its path."""

    def make(algorithm="ubtd3", dataset="lift-ph", seed=0, extra="", learner="{hidden: [32, 32]}"):
        path = tmp_path / f"{algorithm}-{seed}.yaml"
        text = TINY.format(algorithm=algorithm, dataset=dataset, seed=seed, learner=learner)
        if extra:  # extra's top-level keys replace TINY's (a key given twice is refused)
            data = yaml.load(text, Loader=Loader)
            data.update(yaml.load(extra, Loader=Loader) or {})
            text = yaml.safe_dump(data, sort_keys=False)
        path.write_text(text)
        return path

    return make


@pytest.fixture
def critics_in_units():
    """f(agent) -> agent whose critics and targets output A Q + B, agent.q_affine's (A, B): the
    last layer's weights x A, its bias x A + B; a learner in other reward units then starts from
    the same values as one in the task's."""

    def scale(agent):
        a, b = agent.q_affine
        with torch.no_grad():
            for net in (agent.critic, agent.critic_targ):
                net.weights[-1].mul_(a)
                net.biases[-1].mul_(a).add_(b)
        return agent

    return scale
