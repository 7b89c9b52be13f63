"""Shared fixtures: robosuite envs are slow to build, so tests share one per module."""

import os

os.environ.setdefault("MUJOCO_GL", "disable")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import pytest  # noqa: E402
import torch  # noqa: E402

torch.set_num_threads(1)


@pytest.fixture(scope="session")
def lift_task():
    from harness.tasks import TaskConfig, make_task

    task = make_task(TaskConfig(name="lift"))
    yield task
    task.close()


@pytest.fixture(scope="session")
def can_task():
    from harness.tasks import TaskConfig, make_task

    task = make_task(TaskConfig(name="can"))
    yield task
    task.close()
