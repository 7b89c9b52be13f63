"""The fast step computes what robosuite's own step computes (harness/env/fast_step.py).

From the same MuJoCo state, controller state and observable clock, one fast env step and one
robosuite `env.step` must give the same qpos, qvel, ctrl and observation dict to round-off: the
OSC maths run in one numba kernel instead of numpy calls, which can differ in the last bit.
A 1e-15 nudge of robosuite's own qvel grows to ~1e-2 over 200 random steps, so trajectories
are compared for their outcomes, and the drift is printed.
"""

import h5py
import numpy as np
import pytest

from harness.data.demos import make_dataset
from harness.env.fast_step import FastStep
from harness.env.tasks import (
    OSC_POSE_WORLD,
    TaskConfig,
    default_env_args,
    fast_step_unsupported,
    make_task,
)

TOL = 1e-9


def _pair(name):
    """robosuite's step and the fast step, the latter sampling robosuite's sensors as robosuite
    does (a task's own fast step samples none: it recomputes its observation after the step)."""
    ref, fast = (
        make_task(TaskConfig(name=name, engine="robosuite")),
        make_task(TaskConfig(name=name, engine="fast")),
    )
    fast._step_env = FastStep(fast.env, observe=True)
    return ref, fast


def _arm(task):
    return task.env.robots[0].composite_controller.part_controllers["right"]


def _sync(src, dst):
    """Give dst the solver warm start, gripper state and observable clock that src has."""
    dst.env.sim.data.qacc_warmstart[:] = src.env.sim.data.qacc_warmstart
    dst.env.robots[0].gripper["right"].current_action = np.array(
        src.env.robots[0].gripper["right"].current_action
    )
    for a, b in zip(src.env._observables.values(), dst.env._observables.values()):
        b._time_since_last_sample, b._sampled, b._current_delay = (
            a._time_since_last_sample,
            a._sampled,
            a._current_delay,
        )


def _nudge_torques(task):
    """robosuite's own step with every arm torque one ulp larger: the size of error that a
    different order of floating-point operations makes."""
    sim, step = task.env.sim, task.env.sim.step

    def nudged_step():
        sim.data.ctrl[:7] = np.nextafter(sim.data.ctrl[:7], np.inf)
        step()

    sim.step = nudged_step


def _start_like_reset(task, state):
    """A demo's first state as a reset leaves it: the nullspace target is the start pose."""
    task.set_sim_state(state)
    _arm(task).update_initial_joints(task.env.sim.data.qpos[_arm(task).qpos_index])
    task.env.robots[0].gripper["right"].current_action = np.zeros(1)


def _differences(a, b, obs_a, obs_b):
    da, db = a.env.sim.data, b.env.sim.data
    out = {
        k: float(np.max(np.abs(getattr(da, k) - getattr(db, k)))) for k in ("qpos", "qvel", "ctrl")
    }
    out["obs"] = max(
        float(np.max(np.abs(np.asarray(obs_a[k]) - np.asarray(obs_b[k])))) for k in obs_a
    )
    assert obs_a.keys() == obs_b.keys()
    return out


@pytest.fixture(scope="module", params=["lift", "can"])
def demo_file(request):
    return request.param, make_dataset(f"{request.param}-ph", 3, 0)


@pytest.mark.parametrize(
    "n_pairs", [150, pytest.param(500, marks=pytest.mark.slow)], ids=["150", "500"]
)
def test_one_step_equals_robosuite_from_demo_states(demo_file, n_pairs):
    """Contact states can be chaotic within one env step: there a one-ulp change of robosuite's
    own arm torques moves the result by up to ~5 in qvel (Can grasps). The fast step must
    match robosuite to 1e-9 on most pairs, and leave that tolerance on hardly more pairs than
    robosuite does when its torques are nudged by one ulp. The default run takes 150 random
    (state, action) pairs per task, `make test-slow` the 500 the README's figures come from."""
    name, path = demo_file
    with h5py.File(path) as f:
        states = np.concatenate([f["data"][d]["states"][()] for d in f["data"]])
        grips = np.concatenate([f["data"][d]["actions"][()][:, 6] for d in f["data"]])
    ref, fast = _pair(name)
    nudged = make_task(TaskConfig(name=name, engine="robosuite"))
    rng = np.random.default_rng(0)
    tasks = (ref, fast, nudged)
    for task in tasks:  # a step from a reset, where robosuite's controller uses cached kinematics
        task.reset(seed=4)
    _nudge_torques(nudged)  # after the reset, which builds a new sim
    pairs = [(None, rng.uniform(-1, 1, 7))]
    for i in rng.integers(0, len(states), n_pairs):
        action = rng.uniform(-1, 1, 7)
        action[6] = grips[i] if rng.random() < 0.5 else action[6]
        pairs.append((states[i], action))
    fast_off, nudge_off, calm = [], [], []
    for state, action in pairs:
        if state is not None:
            history = rng.uniform(-1, 1, 7)  # some history on all three, as mid-episode
            for task in tasks:
                task.step(history)
                task.set_sim_state(state)
            _sync(ref, fast)
            _sync(ref, nudged)
        obs = [task._step_env(action) for task in tasks]
        fast_off.append(max(_differences(ref, fast, obs[0], obs[1]).values()))
        nudge_off.append(max(_differences(ref, nudged, obs[0], obs[2]).values()))
        if fast_off[-1] <= TOL:
            calm.append(fast_off[-1])
    fast_off, nudge_off = np.array(fast_off), np.array(nudge_off)
    n_fast, n_nudge = int((fast_off > TOL).sum()), int((nudge_off > TOL).sum())
    print(
        f"\n{name}: {len(pairs)} (state, action) pairs; |robosuite - fast| <= {TOL:g} on "
        f"{len(pairs) - n_fast} (max there {max(calm):.2g}, median {np.median(fast_off):.2g}); "
        f"robosuite with one-ulp larger torques leaves {TOL:g} on {n_nudge}, fast on {n_fast}"
    )
    assert np.median(fast_off) <= TOL
    assert n_fast <= 1.5 * n_nudge + 5, (n_fast, n_nudge)
    for task in tasks:
        task.close()


def test_demo_replays_succeed_alike(demo_file):
    name, path = demo_file
    ref, fast = _pair(name)
    with h5py.File(path) as f:
        demos = [(f["data"][d]["states"][()], f["data"][d]["actions"][()]) for d in f["data"]]
    outcomes, drift = [], 0.0
    for states, actions in demos:
        _start_like_reset(ref, states[0])
        _start_like_reset(fast, states[0])
        _sync(ref, fast)
        succeeded = []
        for task in (ref, fast):
            steps = [task.step(a)[4]["success"] for a in actions]
            succeeded.append(any(steps))
        _start_like_reset(ref, states[0])
        _start_like_reset(fast, states[0])
        _sync(ref, fast)
        for a in actions:
            ref.step(a)
            fast.step(a)
            drift = max(drift, float(np.max(np.abs(ref.sim_state() - fast.sim_state()))))
        outcomes.append(tuple(succeeded))
    print(
        f"\n{name}: replayed {len(demos)} demos, success (robosuite, fast) {outcomes}, "
        f"max state drift {drift:.3g}"
    )
    assert all(a == b for a, b in outcomes)
    assert all(a for a, _ in outcomes), "open-loop replay of the generated demos should succeed"
    ref.close()
    fast.close()


def test_episodes_across_soft_resets_match_to_round_off():
    """Every reset builds new controllers (robosuite's `_load_controller`): the fast step must
    follow them, or it steers with the last episode's nullspace target."""
    ref, fast = _pair("lift")
    ref.reset(seed=9)
    fast.reset(seed=9)
    rng = np.random.default_rng(1)
    for episode in range(3):
        if episode:
            np.testing.assert_array_equal(ref.reset()[0], fast.reset()[0])
        for t in range(12):
            a = rng.uniform(-1, 1, 7)
            oa, ob = ref.step(a)[0], fast.step(a)[0]
            np.testing.assert_allclose(oa, ob, atol=1e-6, err_msg=f"episode {episode}, step {t}")
    ref.close()
    fast.close()


@pytest.mark.parametrize("name", ["lift", "can"])
def test_a_task_that_samples_no_sensor_in_the_step_observes_the_same(name):
    """A task's fast step samples no robosuite sensor inside the step (observe=False), since
    observe_state recomputes the observation from the state after it: the observations, rewards
    and states are those of a fast step that samples as robosuite does, bit for bit."""
    plain = make_task(TaskConfig(name=name, engine="fast"))
    sampling = make_task(TaskConfig(name=name, engine="fast"))
    sampling._step_env = FastStep(sampling.env, observe=True)
    rng = np.random.default_rng(3)
    for task in (plain, sampling):
        task.reset(seed=5)
    for episode in range(2):
        if episode:
            np.testing.assert_array_equal(plain.reset()[0], sampling.reset()[0])
        for _ in range(40):
            a = rng.uniform(-1, 1, 7)
            (oa, ra, *_), (ob, rb, *_) = plain.step(a), sampling.step(a)
            np.testing.assert_array_equal(oa, ob)
            np.testing.assert_array_equal(plain.sim_state(), sampling.sim_state())
            assert ra == rb
    plain.close()
    sampling.close()


def test_unsupported_controllers_fall_back_to_robosuite(capsys):
    kwargs = default_env_args("Lift")["env_kwargs"]
    assert fast_step_unsupported(kwargs) is None
    base = OSC_POSE_WORLD["body_parts"]["right"]
    for key, value in [
        ("input_ref_frame", "base"),
        ("interpolation", "linear"),
        ("impedance_mode", "variable"),
        ("type", "OSC_POSITION"),
    ]:
        cc = {**OSC_POSE_WORLD, "body_parts": {"right": {**base, key: value}}}
        assert key in fast_step_unsupported({**kwargs, "controller_configs": cc})
    assert "robots" in fast_step_unsupported({**kwargs, "robots": ["Sawyer"]})
    env_args = default_env_args("Lift")
    env_args["env_kwargs"]["controller_configs"]["body_parts"]["right"]["input_ref_frame"] = "base"
    task = make_task(TaskConfig(name="lift"), env_args)
    assert task.engine == "robosuite" and task.config.engine == "robosuite"
    assert "input_ref_frame='base'" in capsys.readouterr().out
    task.close()


def test_resolved_config_records_the_engine(tmp_path):
    from harness.train.cell_config import TrainConfig, resolve

    cfg = resolve(TrainConfig(dataset="lift-ph"))
    assert cfg.task.engine == "fast"
    slow = resolve(TrainConfig(dataset="lift-ph", task=TaskConfig(engine="robosuite")))
    assert slow.task.engine == "robosuite"
