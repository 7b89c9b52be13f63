"""Task semantics: sparse reward, terminated vs truncated, hold_steps, seeding, obs layout."""

import itertools

import numpy as np
import pytest

from harness.env.tasks import TaskConfig, make_task
from harness.errors import HarnessError


def _scripted_success(task, pattern):
    """Replace the success check with a fixed sequence so episode rules can be tested exactly."""
    seq = itertools.chain(pattern, itertools.repeat(False))
    task.env.reward = lambda action=None: 0.0  # robosuite's own reward would consume the sequence
    task.env._check_success = lambda: next(seq)


def test_obs_layout_matches_robosuite_keys(lift_task, can_task):
    assert (lift_task.obs_dim, lift_task.act_dim) == (19, 7)
    assert (can_task.obs_dim, can_task.act_dim) == (23, 7)
    obs, info = lift_task.reset(seed=1)
    raw = lift_task.env._get_observations(force_update=True)
    np.testing.assert_allclose(obs[:10], raw["object-state"], rtol=1e-6)
    np.testing.assert_allclose(obs[10:13], raw["robot0_eef_pos"], rtol=1e-6)
    np.testing.assert_allclose(obs[13:17], raw["robot0_eef_quat"], rtol=1e-6)
    np.testing.assert_allclose(obs[17:19], raw["robot0_gripper_qpos"], rtol=1e-6)
    assert obs.dtype == np.float32
    np.testing.assert_array_equal(info["eef_pos"], raw["robot0_eef_pos"])


def test_unknown_obs_key_names_available_ones():
    with pytest.raises(HarnessError) as err:
        make_task(TaskConfig(name="lift", obs_keys=("object", "robot0_eef_poz")))
    msg = str(err.value)
    assert (
        "robot0_eef_poz" in msg and "did you mean 'robot0_eef_pos'" in msg and "available:" in msg
    )


def test_same_seed_same_episode(lift_task):
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(15, 7))
    runs = []
    for _ in range(2):
        obs, _ = lift_task.reset(seed=7)
        traj = [obs] + [lift_task.step(a)[0] for a in actions]
        runs.append(np.stack(traj))
    np.testing.assert_array_equal(runs[0], runs[1])
    other, _ = lift_task.reset(seed=8)
    assert not np.array_equal(other, runs[0][0])


def test_unseeded_resets_continue_the_seeded_stream(lift_task):
    lift_task.reset(seed=3)
    first = [lift_task.reset()[0] for _ in range(3)]
    lift_task.reset(seed=3)
    again = [lift_task.reset()[0] for _ in range(3)]
    np.testing.assert_array_equal(np.stack(first), np.stack(again))
    assert not np.array_equal(first[0], first[1])


def test_soft_reset_gives_hard_reset_first_observation(lift_task):
    hard = make_task(TaskConfig(name="lift", hard_reset=True))
    try:
        for seed in (0, 5):
            np.testing.assert_array_equal(hard.reset(seed=seed)[0], lift_task.reset(seed=seed)[0])
    finally:
        hard.close()


def test_global_numpy_rng_untouched_by_reset(lift_task):
    np.random.seed(123)
    expected = np.random.RandomState(123).uniform(size=3)
    lift_task.reset(seed=0)
    lift_task.reset()
    np.testing.assert_array_equal(np.random.uniform(size=3), expected)


def test_pickplacecan_object_obs_not_zero_after_reset(can_task):
    obs, _ = can_task.reset(seed=0)
    assert np.abs(obs[:7]).sum() > 0.1  # Can_to_robot0_eef_pos/quat
    raw = can_task.env._get_observations(force_update=True)
    np.testing.assert_allclose(obs[:14], raw["object-state"], rtol=1e-6)


def test_sparse_reward_terminal_on_success_and_hold_steps():
    task = make_task(TaskConfig(name="lift", hold_steps=3, horizon=50))
    try:
        task.reset(seed=0)
        _scripted_success(task, [False, True, True, False, True, True, True])
        steps = [task.step(np.zeros(7)) for _ in range(7)]
        rewards = [s[1] for s in steps]
        terminated = [s[2] for s in steps]
        assert rewards == [0.0, 1.0, 1.0, 0.0, 1.0, 1.0, 1.0]
        assert terminated == [False, True, True, False, True, True, True]
        assert [s[4]["success_steps"] for s in steps] == [0, 1, 2, 0, 1, 2, 3]
        assert [s[4]["episode_over"] for s in steps] == [False] * 6 + [True]
        assert not any(s[3] for s in steps)  # ending on success is never a truncation
    finally:
        task.close()


def test_horizon_is_a_truncation_not_a_terminal():
    task = make_task(TaskConfig(name="lift", horizon=4, hold_steps=2))
    try:
        task.reset(seed=0)
        _scripted_success(task, [False, False, False, True])
        steps = [task.step(np.zeros(7)) for _ in range(4)]
        assert [s[3] for s in steps] == [False, False, False, True]
        assert [s[4]["episode_over"] for s in steps] == [False, False, False, True]
        assert steps[-1][2] is True and steps[-1][1] == 1.0  # the last step did succeed
    finally:
        task.close()


def test_gymnasium_id_is_a_task_with_rescaled_actions():
    task = make_task(TaskConfig(name="Pendulum-v1", horizon=5))
    obs, _ = task.reset(seed=0)
    assert obs.shape == (3,) and task.act_dim == 1
    assert task._low[0] == -2.0 and task._high[0] == 2.0
    overs = [task.step(np.array([1.0]))[4]["episode_over"] for _ in range(5)]
    assert overs == [False] * 4 + [True]
    a, _ = task.reset(seed=4)
    b, _ = task.reset(seed=4)
    np.testing.assert_array_equal(a, b)


def test_unknown_task_is_one_clear_error():
    with pytest.raises(HarnessError, match="not lift, can, or a registered Gymnasium id"):
        make_task(TaskConfig(name="Lfit"))


def test_bad_task_config_values_rejected():
    from harness.config import from_mapping

    with pytest.raises(HarnessError, match="horizon must be >= 1"):
        from_mapping(TaskConfig, {"horizon": 0}, where="task")
    with pytest.raises(HarnessError, match="unknown key 'hold_step'.*did you mean 'hold_steps'"):
        from_mapping(TaskConfig, {"hold_step": 3}, where="task")


def test_episode_after_a_soft_reset_does_not_depend_on_history(lift_task):
    """A resumed cell rebuilds its task and soft-resets from a restored RNG: the episode must be
    the one a straight run gets (robosuite builds new controllers at every reset)."""
    actions = np.random.default_rng(0).uniform(-1, 1, (10, 7))
    lift_task.reset(seed=5)
    for a in actions:
        lift_task.step(a)
    rng = lift_task.rng_state()
    straight = [lift_task.reset()[0]] + [lift_task.step(a)[0] for a in actions]
    lift_task.reset(seed=5)
    lift_task.set_rng_state(rng)
    resumed = [lift_task.reset()[0]] + [lift_task.step(a)[0] for a in actions]
    np.testing.assert_array_equal(np.stack(straight), np.stack(resumed))


def test_a_resolved_task_builds_as_it_is(monkeypatch):
    """resolve_task lists a preset's keys and decides the engine once; a task built from the
    result (a cell's: ResolvedConfig.task) reads them as they are, resolving nothing again."""
    import harness.env.tasks as tasks

    resolved = tasks.resolve_task(TaskConfig(name="lift", obs_keys="thesis"))
    assert isinstance(resolved, tasks.ResolvedTaskConfig) and resolved.engine == "fast"
    assert resolved.obs_keys[:2] == ("robot0_eef_quat", "cube_pos")  # the preset's list
    assert tasks.resolve_task(resolved) is resolved
    monkeypatch.setattr(tasks, "resolve_engine", lambda *a: pytest.fail("resolved again"))
    monkeypatch.setattr(tasks, "preset_keys", lambda *a: pytest.fail("resolved again"))
    task = tasks.make_task(resolved)
    try:
        assert task.obs_keys == resolved.obs_keys
    finally:
        task.close()
