"""Observation presets, the keys we compute (hand numbers, robosuite's own sensors, finite
differences) and dataset obs recomputed from states."""

import mujoco
import numpy as np
import pytest

from harness.data.datasets import load_demonstrations
from harness.data.demos import make_dataset
from harness.data.obs_from_states import recompute, with_obs_keys
from harness.env.observations import object_in_eef_quat
from harness.env.tasks import TaskConfig, make_task
from harness.errors import HarnessError
from harness.obs_presets import DEFAULT_OBS_KEYS, OBS_PRESETS
from harness.train.cell_config import load_config, resolve

S = np.sqrt(0.5)
ORIGIN = np.zeros(3)


def same_rotation(q1, q2):
    return np.allclose(q1, q2, atol=1e-9) or np.allclose(q1, -q2, atol=1e-9)


@pytest.mark.parametrize(
    ("eef_quat", "obj_quat", "want"),
    [
        ([0, 0, 0, 1], [0, 0, S, S], [0, 0, S, S]),  # gripper at the world frame: the object's own
        ([0, 0, S, S], [0, 0, S, S], [0, 0, 0, 1]),  # aligned: no difference
        # gripper turned +90 deg about z: object at -90
        ([0, 0, S, S], [0, 0, 0, 1], [0, 0, -S, S]),
        ([1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]),  # 180 about x, then 180 about y: 180 about z
    ],
)
def test_object_in_eef_quat_on_hand_computed_rotations(eef_quat, obj_quat, want):
    got = object_in_eef_quat(
        ORIGIN, np.array(eef_quat, float), np.array([0.1, 0.2, 0.3]), np.array(obj_quat, float)
    )
    assert same_rotation(got, np.array(want, float)), got


def _moved(task, steps=15, seed=0):
    task.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        task.step(rng.uniform(-1, 1, task.act_dim))
    return task._last_obs_dict


def test_lift_orientation_difference_is_built_as_robosuite_builds_cans():
    """Our Lift key is PickPlaceCan's own sensor maths: applied to a Can pose it gives
    robosuite's Can_to_robot0_eef_quat."""
    task = make_task(
        TaskConfig(name="can", obs_keys=OBS_PRESETS["thesis"]["can"] + ("robot0_eef_pos",))
    )
    obs = _moved(task)
    ours = object_in_eef_quat(
        obs["robot0_eef_pos"], obs["robot0_eef_quat"], obs["Can_pos"], obs["Can_quat"]
    )
    assert same_rotation(ours, obs["Can_to_robot0_eef_quat"])
    task.close()


@pytest.mark.parametrize("name", ["lift", "can"])
def test_the_thesis_keys_equal_their_values_with_every_observable_on(name):
    """Switching unused observables off must not change a used one (robosuite's sensors read
    each other's cache: with the end effector's pose off, gripper_to_cube_pos reads zeros)."""
    keys = OBS_PRESETS["thesis"][name]
    lean = make_task(TaskConfig(name=name, obs_keys=keys))
    full = make_task(TaskConfig(name=name, obs_keys=("object", "robot0_proprio-state", *keys)))
    a, b = _moved(lean), _moved(full)
    for k in keys:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
        assert np.abs(a[k]).max() > 0, k
    lean.close()
    full.close()


def test_eef_linear_velocity_is_the_time_derivative_of_eef_pos():
    task = make_task(TaskConfig(name="lift", obs_keys=("robot0_eef_pos", "robot0_eef_vel_lin")))
    obs = _moved(task)
    vel, pos = obs["robot0_eef_vel_lin"].copy(), obs["robot0_eef_pos"].copy()
    assert np.linalg.norm(vel) > 0.01  # the arm is moving
    model, data = task.env.sim.model._model, task.env.sim.data._data
    dt = 1e-6
    mujoco.mj_integratePos(model, data.qpos, data.qvel, dt)
    task.observe_state()
    np.testing.assert_allclose(
        (task._last_obs_dict["robot0_eef_pos"] - pos) / dt, vel, rtol=1e-3, atol=1e-5
    )
    task.close()


def test_the_thesis_preset_resolves_per_task_into_the_stored_config(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("algorithm: btd3\ndataset: null\ntask: {name: can, obs_keys: thesis}\n")
    cfg = resolve(load_config(path))
    assert cfg.task.obs_keys == OBS_PRESETS["thesis"]["can"]
    lift = make_task(TaskConfig(name="lift", obs_keys="thesis"))
    assert lift.obs_keys == OBS_PRESETS["thesis"]["lift"] and lift.obs_dim == 4 + 3 + 4 + 3 + 4
    lift.close()
    path.write_text("algorithm: btd3\ntask: {obs_keys: thesys}\n")
    with pytest.raises(HarnessError, match="neither a list of keys nor a preset"):
        load_config(path)


def test_dataset_obs_recomputed_from_states_equal_the_stored_and_the_online_ones():
    source = make_dataset("lift-ph", 3, 0)
    assert with_obs_keys(source, DEFAULT_OBS_KEYS) == source  # it stores them: used as it is
    stored = load_demonstrations(source, DEFAULT_OBS_KEYS).transitions
    again = recompute(source, DEFAULT_OBS_KEYS)[0]
    obs = np.concatenate(
        [np.concatenate([e.obs[k] for k in DEFAULT_OBS_KEYS], axis=1) for e in again]
    )
    np.testing.assert_array_equal(obs.astype(np.float32), stored.obs)
    ends = np.cumsum([len(e.actions) for e in again]) - 1
    nxt = np.concatenate(
        [np.concatenate([e.next_obs[k] for k in DEFAULT_OBS_KEYS], axis=1) for e in again]
    ).astype(np.float32)
    inner = np.setdiff1d(np.arange(len(nxt)), ends)
    np.testing.assert_array_equal(nxt[inner], stored.next_obs[inner])
    # The replayed last step (module note: MuJoCo's state alone does not fix it) stays close.
    assert np.abs(nxt[ends] - stored.next_obs[ends]).max() < 0.05

    keys = OBS_PRESETS["thesis"]["lift"]
    derived = with_obs_keys(source, keys)
    assert derived != source and with_obs_keys(source, keys) == derived  # made once
    demos = load_demonstrations(derived, keys)
    np.testing.assert_array_equal(demos.transitions.actions, stored.actions)
    task = make_task(TaskConfig(name="lift", obs_keys=keys), demos.env_args)
    import h5py

    with h5py.File(source) as f:
        states = f["data/demo_1/states"][()]
    first = demos.demo_lengths[0]
    for i in (0, 7, len(states) - 1):  # each row is the online task's observation at that state
        np.testing.assert_array_equal(
            task.set_sim_state(states[i]), demos.transitions.obs[first + i]
        )
    task.close()


def test_a_cell_on_the_thesis_preset_pretrains_on_recomputed_obs_and_runs_online(tmp_path):
    from harness import store
    from harness.train.training import train

    path = tmp_path / "c.yaml"
    path.write_text(
        "algorithm: btd3\ndataset: lift-ph\ndataset_demos: 3\n"
        "task: {obs_keys: thesis, horizon: 30}\n"
        "learner: {hidden: [16, 16]}\nbudget: {pretrain_steps: 20, env_steps: 60}\n"
        "eval_every: 1\neval_episodes: 1\nrecord: false\n"
    )
    assert train(tmp_path / "run", str(path)) == "done"
    stored = load_config(tmp_path / "run" / store.CONFIG)
    assert stored.task.obs_keys == OBS_PRESETS["thesis"]["lift"]  # the run folder holds the list
    metrics = (tmp_path / "run" / store.METRICS).read_text()
    assert ",eval_success," in metrics and ",train_return," in metrics
    assert store.read_status(tmp_path / "run")["grad_step"] == 20 + 60  # pretrained, then online


def test_a_copy_keeps_demo_names_and_masks_and_recomputes_a_public_files_computed_key(tmp_path):
    """A public-style file: gaps in its demo numbering, a train mask, and a stored key of the
    same name as one we compute (robomimic's robot0_eef_vel_lin, here zeros): the copy keeps
    names and masks and replaces the stored key with ours."""
    from harness.data.datasets import write_dataset

    source = make_dataset("lift-ph", 3, 0)
    episodes, env_args, attrs, _ = recompute(source, DEFAULT_OBS_KEYS)
    for ep, name in zip(episodes, ("demo_0", "demo_5", "demo_9")):
        ep.name = name
        ep.obs["robot0_eef_vel_lin"] = np.zeros((len(ep.actions), 3))
        ep.next_obs["robot0_eef_vel_lin"] = np.zeros((len(ep.actions), 3))
    public = write_dataset(
        tmp_path / "public.hdf5", episodes, env_args, {}, {"train": ["demo_0", "demo_9"]}
    )
    keys = ("robot0_eef_quat", "robot0_eef_vel_lin")
    copy = with_obs_keys(public, keys)
    assert copy != public
    demos = load_demonstrations(copy, keys, filter_key="train")
    assert demos.demo_names == ("demo_0", "demo_9")
    assert np.abs(demos.transitions.obs[:, 4:]).max() > 0.01  # ours, not the stored zeros
