"""Tasks: what a learner interacts with online, behind Gymnasium's reset/step contract.

`lift` and `can` are robosuite's Lift and PickPlaceCan with the thesis' sparse reward:
reward 1 on a step where the task's success check holds, else 0; `terminated` (the done used
for bootstrapping) is success. As in the thesis, an episode goes on after the first success and
ends once success has held for `hold_steps` consecutive steps (return max = hold_steps), or at
`horizon` (a truncation, never a terminal). `info["episode_over"]` says when to reset; with
`hold_steps=1` it is exactly `terminated or truncated`.

Every task takes actions in [-1, 1] per dimension (robosuite's native range); a Gymnasium task
rescales them to its own Box. Any registered Gymnasium id (`Pendulum-v1`) is a task too.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from harness.env.observations import OBJECT_SENSOR_NEEDS, derived_for, preset_keys
from harness.env.robosuite_import import import_robosuite
from harness.errors import HarnessError
from harness.obs_presets import DEFAULT_OBS_KEYS

ROBOSUITE_TASKS = {"lift": "Lift", "can": "PickPlaceCan"}
ENGINES = ("fast", "robosuite")
# The body whose position is the task's "object" (for trajectories in recordings).
_OBJECT_POS_KEY = {"Lift": "cube_pos", "PickPlaceCan": "Can_pos"}

# The composite controller recorded in the robomimic v1.5 datasets: OSC_POSE arm with delta input
# in the world frame, GRIP gripper. Written out rather than loaded so the default is visible.
OSC_POSE_WORLD = {
    "type": "BASIC",
    "body_parts": {
        "right": {
            "type": "OSC_POSE",
            "input_max": 1,
            "input_min": -1,
            "output_max": [0.05, 0.05, 0.05, 0.5, 0.5, 0.5],
            "output_min": [-0.05, -0.05, -0.05, -0.5, -0.5, -0.5],
            "kp": 150,
            "damping_ratio": 1,
            "impedance_mode": "fixed",
            "kp_limits": [0, 300],
            "damping_ratio_limits": [0, 10],
            "position_limits": None,
            "orientation_limits": None,
            "uncouple_pos_ori": True,
            "input_type": "delta",
            "input_ref_frame": "world",
            "interpolation": None,
            "ramp_ratio": 0.2,
            "gripper": {"type": "GRIP"},
        }
    },
}

# What we always force, whatever a dataset's env_kwargs say: no rendering, we own the horizon.
_FORCED_KWARGS = {
    "has_renderer": False,
    "has_offscreen_renderer": False,
    "use_camera_obs": False,
    "use_object_obs": True,
    "reward_shaping": False,
    "ignore_done": True,
}


@dataclass(frozen=True)
class TaskConfig:
    """Which task to build and how an episode runs."""

    name: str = "lift"
    """`lift`, `can`, or any registered Gymnasium id (e.g. `Pendulum-v1`). With a dataset, the
    robosuite env comes from the dataset's env_args: the default follows it, another name that
    does not match it is refused."""
    obs_keys: tuple[str, ...] | str = DEFAULT_OBS_KEYS
    """Observation keys, concatenated in this order (robomimic names; `object` is robosuite's
    `object-state`), or a preset: `robomimic` (these defaults) or `thesis` (the thesis' set,
    harness/env/observations.py). Ignored for Gymnasium tasks."""
    horizon: int = 200
    """Steps before the episode is cut (a truncation, not a terminal)."""
    hold_steps: int = 20
    """Consecutive success steps that end an episode (the thesis: 20 steps = 1 s)."""
    hard_reset: bool = False
    """robosuite's hard reset rebuilds the model every episode (~130x slower, same states)."""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    """Extra robosuite/Gymnasium kwargs; they win over the defaults and the dataset's."""
    engine: str = "fast"
    """How a robosuite env steps: `fast` (harness/env/fast_step.py: compiled OSC controller, the
    same physics to round-off, ~4x the steps/s) or `robosuite` (its own `env.step`). A config
    is resolved to `robosuite` where the fast step does not cover the env's controller."""

    def __post_init__(self) -> None:
        if self.engine not in ENGINES:
            raise ValueError(f"engine must be one of {', '.join(ENGINES)}, got '{self.engine}'")
        if self.horizon < 1:
            raise ValueError(f"horizon must be >= 1, got {self.horizon}")
        if self.hold_steps < 1:
            raise ValueError(f"hold_steps must be >= 1, got {self.hold_steps}")
        if not self.obs_keys:
            raise ValueError("obs_keys must name at least one key")
        if isinstance(self.obs_keys, str) and self.name in ROBOSUITE_TASKS:
            preset_keys(self.obs_keys, self.name)  # an unknown preset fails here, at load


@dataclass(frozen=True)
class ResolvedTaskConfig(TaskConfig):
    """A TaskConfig after resolve_task (or read back from a run folder): `obs_keys` the key list
    itself (a preset's, for a robosuite task) and `engine` the step that really runs, so a task
    builds from it as it is."""

    obs_keys: tuple[str, ...] = DEFAULT_OBS_KEYS
    """The observation keys, in order (a preset resolved to its list)."""


def resolved_obs_keys(config: TaskConfig) -> tuple[str, ...]:
    """The key list `obs_keys` stands for: a robosuite task's preset resolved; a Gymnasium task
    ignores the keys, so a preset name there stands for the defaults."""
    if config.name in ROBOSUITE_TASKS:
        return preset_keys(config.obs_keys, config.name)
    return DEFAULT_OBS_KEYS if isinstance(config.obs_keys, str) else tuple(config.obs_keys)


def as_resolved(config: TaskConfig, **changes: Any) -> ResolvedTaskConfig:
    """`config` (with `changes`) as a ResolvedTaskConfig, its engine taken as it is: for a task
    resolve_task made, or one read back from a run folder, where the engine is the one it ran."""
    fields = {f.name: getattr(config, f.name) for f in dataclasses.fields(TaskConfig)}
    fields.update(changes)
    return ResolvedTaskConfig(**{**fields, "obs_keys": resolved_obs_keys(config)})


def resolve_task(config: TaskConfig, env_args: dict | None = None) -> ResolvedTaskConfig:
    """The task as it will run: its obs keys listed and its step engine decided (resolve_engine)
    for the env `env_args` records (None: robosuite's default env for the task)."""
    if isinstance(config, ResolvedTaskConfig):
        return config
    return as_resolved(resolve_engine(config, env_args))


class Task(Protocol):
    """The contract a training loop relies on."""

    obs_dim: int
    act_dim: int

    def reset(self, seed: int | None = None) -> tuple[np.ndarray, dict]: ...

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]: ...

    def rng_state(self) -> dict: ...

    def set_rng_state(self, state: dict) -> None: ...

    def close(self) -> None: ...


def default_env_args(env_name: str) -> dict:
    """robomimic-style env_args equal to those of the public v1.5 datasets."""
    robosuite = import_robosuite()

    return {
        "env_name": env_name,
        "env_version": robosuite.__version__,
        "type": 1,
        "env_kwargs": {
            "robots": ["Panda"],
            "controller_configs": copy.deepcopy(OSC_POSE_WORLD),
            "control_freq": 20,
            "lite_physics": False,
            **_FORCED_KWARGS,
        },
    }


def robosuite_kwargs(config: TaskConfig, env_args: dict) -> dict:
    """The kwargs a task passes to robosuite.make: the env_args', ours forced, the config's last."""
    kwargs = dict(env_args.get("env_kwargs", {}))
    kwargs.update(_FORCED_KWARGS)
    kwargs.update(config.env_kwargs)
    kwargs["hard_reset"] = config.hard_reset
    kwargs["horizon"] = config.horizon
    return kwargs


# The robosuite arm controller settings the fast step covers (settings it does not read, such
# as kp_limits for a fixed impedance, may be anything).
_OSC_REQUIRED = {
    "type": "OSC_POSE",
    "impedance_mode": "fixed",
    "input_type": "delta",
    "input_ref_frame": "world",
    "interpolation": None,
    "uncouple_pos_ori": True,
    "position_limits": None,
    "orientation_limits": None,
}


def fast_step_unsupported(env_kwargs: dict) -> str | None:
    """Why the fast step cannot run these robosuite kwargs exactly (None = it can)."""
    robots = env_kwargs.get("robots", "Panda")
    robots = [robots] if isinstance(robots, str) else list(robots)
    if robots != ["Panda"]:
        return f"robots {robots} (covered: one Panda)"
    cc = env_kwargs.get("controller_configs")
    if not isinstance(cc, dict) or cc.get("type") != "BASIC":
        return "composite controller is not BASIC"
    parts = cc.get("body_parts", {})
    if set(parts) != {"right"}:
        return f"body parts {sorted(parts)} (covered: right arm)"
    arm = parts["right"]
    for key, want in _OSC_REQUIRED.items():
        have = arm.get(
            key,
            None
            if key in ("interpolation", "position_limits", "orientation_limits")
            else "<unset>",
        )
        if have != want:
            return f"arm controller {key}={have!r} (covered: {want!r})"
    if (arm.get("gripper") or {}).get("type") != "GRIP":
        return f"gripper controller {(arm.get('gripper') or {}).get('type')!r} (covered: 'GRIP')"
    return None


def resolve_engine(config: TaskConfig, env_args: dict | None = None) -> TaskConfig:
    """`engine: fast` stays only where the fast step covers the env exactly; otherwise the
    config says `robosuite`, with a one-line notice (in the cell's train.log)."""
    if config.engine != "fast" or config.name not in ROBOSUITE_TASKS:
        return config
    env_args = env_args if env_args is not None else default_env_args(env_name_for(config.name))
    reason = fast_step_unsupported(robosuite_kwargs(config, env_args))
    if reason is None:
        return config
    print(f"task: the fast step does not cover {reason}; using robosuite's own step", flush=True)
    return dataclasses.replace(config, engine="robosuite")


def env_name_for(task_name: str) -> str:
    """robosuite env name for a task name (`lift` -> `Lift`)."""
    return ROBOSUITE_TASKS[task_name]


class RobosuiteTask:
    """A robosuite manipulation env with the thesis' sparse reward and episode rules."""

    def __init__(
        self, config: ResolvedTaskConfig, env_args: dict | None = None, source: str | None = None
    ):
        """`source`: the file env_args came from, named in a build error. make_task resolves a
        TaskConfig first."""
        robosuite = import_robosuite()
        from robosuite.utils.errors import robosuiteError as robosuite_error

        if env_args is None:
            env_args = default_env_args(env_name_for(config.name))
        self.env_name = env_args["env_name"]
        self.config = config
        kwargs = robosuite_kwargs(config, env_args)
        # Placement and joint noise in robosuite 1.5.1 draw from the global numpy RNG; the task
        # owns its own stream and swaps it in around each reset (see reset()).
        # Lift's cube size is drawn when the model is built, so building uses that stream too.
        self._rng = np.random.RandomState(0)
        with self._own_global_rng():
            try:
                self.env = robosuite.make(self.env_name, **kwargs)
            except TypeError as err:  # an env keyword this robosuite does not know (a newer file's)
                raise HarnessError(
                    f"robosuite {self.env_name} cannot be built from the dataset's "
                    f"env_args.env_kwargs with task.env_kwargs over them ({err}); "
                    "remove the key with task.env_kwargs or use a matching robosuite"
                ) from None
            except (robosuite_error, ValueError, AssertionError) as err:
                # a value robosuite refuses (control_freq -1, an unknown controller, ...)
                raise HarnessError(
                    f"robosuite {self.env_name} refused its kwargs (the dataset's "
                    "env_args.env_kwargs with task.env_kwargs over them): "
                    f"{err or type(err).__name__}; fix the value in task.env_kwargs"
                ) from None
            except KeyError as err:  # a key robosuite looks up and the kwargs lack (mangled)
                raise _missing_key(err, self.env_name, kwargs, source) from None
        self.env_kwargs = kwargs
        self.obs_keys = config.obs_keys
        self._derived = {k: d for k, d in derived_for(self.env_name).items() if k in self.obs_keys}
        self._robosuite_keys = self._resolve_keys(self.obs_keys)
        self._switch_off_unused_observables()
        self.engine = config.engine
        self._step_env: Callable[[np.ndarray], dict | None]
        if self.engine == "fast":
            from harness.env.fast_step import FastStep

            self._step_env = FastStep(self.env, observe=False)  # observe_state follows
        else:
            self._step_env = lambda action: self.env.step(action)[0]
        obs = self._observe(self.env._get_observations(force_update=True))
        self.obs_dim = int(obs.shape[0])
        self.act_dim = int(self.env.action_spec[0].shape[0])
        self._object_key = _OBJECT_POS_KEY.get(self.env_name)
        self._t = 0
        self._success_steps = 0

    # -- observation layout -------------------------------------------------------------------
    def _resolve_keys(self, keys: tuple[str, ...]) -> tuple[str, ...]:
        available = list(self.env._get_observations(force_update=True)) + list(
            derived_for(self.env_name)
        )
        names = ["object" if k == "object-state" else k for k in available]
        resolved = []
        for key in keys:
            rk = "object-state" if key == "object" else key
            if rk not in available:
                from harness.config import nearest

                raise HarnessError(
                    f"obs key '{key}' is not produced by {self.env_name}{nearest(key, names)}; "
                    f"available: {', '.join(names)}"
                )
            resolved.append(rk)
        return tuple(resolved)

    def _switch_off_unused_observables(self) -> None:
        """Unused observables cost time every step; switching them off leaves the rest identical."""
        observables = self.env._observables
        keep_modalities = {
            k[: -len("-state")] for k in self._robosuite_keys if k.endswith("-state")
        }
        # One object key keeps every object sensor on: they fill each other's cache
        # (Can_to_robot0_eef_quat is written by the Can_to_robot0_eef_pos sensor, from
        # world_pose_in_robot0_gripper), and they read the end effector's pose.
        if any(
            observables[k].modality == "object" for k in self._robosuite_keys if k in observables
        ):
            keep_modalities.add("object")
        needed = set(self._robosuite_keys).union(*(d.needs for d in self._derived.values()))
        if "object" in keep_modalities:
            needed |= set(OBJECT_SENSOR_NEEDS)
        for name, observable in observables.items():
            if name in needed or observable.modality in keep_modalities:
                continue
            self.env.modify_observable(name, "enabled", False)
            self.env.modify_observable(name, "active", False)

    @property
    def obs_dict(self) -> dict:
        """robosuite's observation dict of the last reset or step, by robosuite's key names (the
        scripted demonstrators steer by it)."""
        return self._last_obs_dict

    @property
    def robosuite_keys(self) -> tuple[str, ...]:
        """The observation keys by robosuite's names (`object-state` for `object`), in order."""
        return self._robosuite_keys

    def _observe(self, obs_dict: dict) -> np.ndarray:
        for key, derived in self._derived.items():  # computed after robosuite's own, from them
            obs_dict[key] = derived.compute(self.env, obs_dict)
        self._last_obs_dict = obs_dict
        return np.concatenate(
            [np.asarray(obs_dict[k]).ravel() for k in self._robosuite_keys]
        ).astype(np.float32)

    # -- gymnasium contract -------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> tuple[np.ndarray, dict]:
        if seed is not None:
            self._rng = np.random.RandomState(seed)
        # A seeded reset rebuilds the model once (as a hard reset does), so reset(seed=s) gives the
        # same episode whatever came before and whether or not hard_reset is on; later soft resets
        # only re-place objects and joints.
        rebuild = seed is not None and not self.config.hard_reset
        with self._own_global_rng():
            self.env.hard_reset = self.config.hard_reset or rebuild
            try:
                self.env.reset()
            finally:
                self.env.hard_reset = self.config.hard_reset
        obs = self.observe_state()
        self._t = 0
        self._success_steps = 0
        return obs, self._info(False)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        action = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        self._step_env(action)
        obs = self.observe_state()
        self._t += 1
        success = bool(self.env._check_success())
        self._success_steps = self._success_steps + 1 if success else 0
        held = self._success_steps >= self.config.hold_steps
        truncated = self._t >= self.config.horizon and not held
        info = self._info(success)
        info["episode_over"] = held or truncated
        return obs, float(success), success, truncated, info

    @contextlib.contextmanager
    def _own_global_rng(self):
        """Swap this task's RNG in as numpy's global one (which robosuite 1.5.1 draws from)."""
        saved = np.random.get_state()
        np.random.set_state(self._rng.get_state())
        try:
            yield
        finally:
            self._rng.set_state(np.random.get_state())
            np.random.set_state(saved)

    def _info(self, success: bool) -> dict:
        info = {"success": success, "success_steps": self._success_steps, "episode_over": False}
        d = self._last_obs_dict
        if "robot0_eef_pos" in d:
            info["eef_pos"] = d["robot0_eef_pos"]
        if self._object_key in d:
            info["object_pos"] = d[self._object_key]
        return info

    # -- state, for checkpoints and demonstrations --------------------------------------------
    def rng_state(self) -> dict:
        name, keys, pos, has_gauss, cached = self._rng.get_state()
        return {
            "keys": np.asarray(keys),
            "pos": int(pos),
            "has_gauss": int(has_gauss),
            "cached": float(cached),
        }

    def set_rng_state(self, state: dict) -> None:
        self._rng.set_state(
            (
                "MT19937",
                np.asarray(state["keys"], dtype=np.uint32),
                int(state["pos"]),
                int(state["has_gauss"]),
                float(state["cached"]),
            )
        )

    def sim_state(self) -> np.ndarray:
        """Flattened MuJoCo state, as robomimic stores it in `states`."""
        return np.asarray(self.env.sim.get_state().flatten())

    def set_sim_state(self, state: np.ndarray) -> np.ndarray:
        """Restore a flattened MuJoCo state and return the observation there."""
        self.env.sim.set_state_from_flattened(np.asarray(state))
        return self.observe_state()

    def observe_state(self) -> np.ndarray:
        """The observation as a function of the current MuJoCo state alone: what the task returns
        after reset and step, and what generated files hold beside `states`.

        robosuite's own step returns observations sampled two substeps before its end (4 ms
        stale), and PickPlaceCan's `Can_to_robot0_eef_*` sensors read `Can_pos`/`Can_quat`
        from the observation cache before those are refreshed, so one update builds them from
        the previous call's Can pose. Forward kinematics, then two sensor passes (the second
        sees a fresh cache), give the same function of the state everywhere."""
        self.env.sim.forward()
        self.env._update_observables(force=True)
        return self._observe(self.env._get_observations(force_update=True))

    def model_xml(self) -> str:
        return self.env.sim.model.get_xml()

    def close(self) -> None:
        self.env.close()


class GymTask:
    """A Gymnasium env behind the same contract; actions in [-1, 1] rescaled to its Box."""

    def __init__(self, config: TaskConfig):
        import gymnasium as gym

        try:
            self.env = gym.make(config.name, max_episode_steps=config.horizon, **config.env_kwargs)
        except gym.error.Error as err:
            raise HarnessError(
                f"task '{config.name}': not lift, can, or a registered Gymnasium id ({err})"
            ) from None
        except (TypeError, ValueError, AssertionError) as err:  # a keyword or value it refuses
            raise HarnessError(
                f"task '{config.name}': Gymnasium refused task.env_kwargs ({err}); "
                "fix or remove them"
            ) from None
        space = self.env.action_space
        if not isinstance(space, gym.spaces.Box):
            raise HarnessError(
                f"task '{config.name}': only continuous (Box) action spaces are supported"
            )
        self.config = config
        self._low, self._high = space.low.astype(np.float64), space.high.astype(np.float64)
        self.obs_dim = int(np.prod(self.env.observation_space.shape or ()))
        self.act_dim = int(np.prod(space.shape))
        self._rng = np.random.default_rng(0)

    def reset(self, seed: int | None = None) -> tuple[np.ndarray, dict]:
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        obs, _ = self.env.reset(seed=int(self._rng.integers(2**31)))
        return np.asarray(obs, dtype=np.float32).ravel(), {
            "success": False,
            "success_steps": 0,
            "episode_over": False,
        }

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        a = self._low + (a + 1.0) * 0.5 * (self._high - self._low)
        obs, reward, terminated, truncated, _ = self.env.step(
            a.reshape(self.env.action_space.shape)
        )
        info = {"success": False, "success_steps": 0, "episode_over": bool(terminated or truncated)}
        return (
            np.asarray(obs, dtype=np.float32).ravel(),
            float(reward),
            bool(terminated),
            bool(truncated),
            info,
        )

    def rng_state(self) -> dict:
        return {"bit_generator": self._rng.bit_generator.state}

    def set_rng_state(self, state: dict) -> None:
        self._rng.bit_generator.state = state["bit_generator"]

    def close(self) -> None:
        self.env.close()


def _missing_key(err: KeyError, env_name: str, kwargs: dict, source: str | None) -> HarnessError:
    """One line for a KeyError inside robosuite.make: the file, the key, and the settings line
    (controller_differences) that names where it went missing."""
    from harness.env.controller_differences import controller_differences

    key = str(err.args[0]) if err.args else "?"
    lines = controller_differences({"env_name": env_name, "env_kwargs": kwargs})
    near = [ln for ln in lines if f".{key}:" in ln or f" {key}," in ln or f" {key})" in ln]
    where = f"{source}: " if source else ""
    hint = f" ({near[0]})" if near else ""
    return HarnessError(
        f"{where}robosuite {env_name} cannot be built from its env_args: it looks up key "
        f"'{key}', which env_kwargs lacks{hint}; fix the file's env_args or set the key with "
        "task.env_kwargs"
    )


def make_task(
    config: TaskConfig, env_args: dict | None = None, source: str | None = None
) -> RobosuiteTask | GymTask:
    """Build a task; with a dataset's `env_args` (from the file `source`), the robosuite env is
    the one it was recorded in. A TaskConfig not yet resolved is resolved here (resolve_task);
    a ResolvedTaskConfig (a cell's) builds as it is."""
    if env_args is not None:
        expected = ROBOSUITE_TASKS.get(config.name)
        if expected is not None and env_args.get("env_name") != expected:
            raise HarnessError(
                f"task '{config.name}' is {expected}, but the dataset was recorded in "
                f"{env_args.get('env_name')}: set task.name to match the dataset"
            )
        return RobosuiteTask(resolve_task(config, env_args), env_args, source)
    if config.name in ROBOSUITE_TASKS:
        return RobosuiteTask(resolve_task(config))
    return GymTask(config)


def reward_range(config: TaskConfig) -> tuple[float, float, bool] | None:
    """(r_min, r_max, every positive reward terminal) for the task, or None where unknown: the
    robosuite tasks' 0/1 success reward is terminal on success; a Gymnasium env tells a finite
    `reward_range` if it has one (Gymnasium 1.x dropped the attribute; most envs have none).
    (0, 1, True) is a promise the learners' reward units rely on (Q' = A Q + B, sac.py's
    value_units): the reward is 0 or 1, every success ends the episode and every other end is a
    time limit. A task added here must keep it or return something else."""
    if config.name in ROBOSUITE_TASKS:
        return 0.0, 1.0, True
    env = GymTask(config).env
    try:
        r = getattr(env.unwrapped, "reward_range", None)
    finally:
        env.close()
    if r is None or not all(np.isfinite(np.asarray(r, dtype=np.float64))):
        return None
    return float(r[0]), float(r[1]), False


def task_name_for_env(env_name: str) -> str:
    """Inverse of env_name_for, for datasets that name their robosuite env."""
    for task, env in ROBOSUITE_TASKS.items():
        if env == env_name:
            return task
    raise HarnessError(
        f"robosuite env '{env_name}' has no task here; "
        f"supported: {', '.join(ROBOSUITE_TASKS.values())}"
    )
