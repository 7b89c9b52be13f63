"""Scripted demonstrators that write robomimic-format datasets into the cache (catalogue.py).

The public robomimic files cannot be downloaded here, so `harness demos make` builds their
local counterparts with scripted pick(-and-place) controllers acting through robosuite's
OSC_POSE interface (delta position and yaw in the world frame, gripper -1 open / +1 close),
calibrated against the public files' published figures (docs/datasets.md; `harness demos card`
prints a file beside its public counterpart):

- `ph`: one proficient operator, its pace varying from demo to demo, turning the gripper to the
  cube's yaw; lengths fitted to lift-ph's (mean 48.3, 36-64); every kept demo succeeds.
- `mh`: 6 operators, 2 each of `worse`, `okay`, `better`, slower and less precise down the
  tiers (pace, a softer approach, action smoothing, a slow tremor on the hand, first aims that
  miss and are corrected), fitted to lift-mh's 31,127 samples; every kept demo succeeds; the
  operator is stored per demo and the tiers as robomimic's filter keys.
- `mg`: "policy checkpoints" of increasing skill (action noise and aiming errors shrink with the
  checkpoint index), fixed 150-step rollouts, failures kept, like the public SAC rollouts.

Every file carries robomimic's filter keys (`mask/`: train/valid, 20_percent, 50_percent, and
for mh the tiers). Same name, size and seed give the same data. Failed ph/mh attempts are
discarded and counted (`attempts` attribute).
"""

from __future__ import annotations

import collections
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.data.catalogue import (
    DATASET_NAMES,
    GENERATOR_VERSIONS,
    cache_path,
    dataset_file,
    default_size,
    file_lock,
    generator_version,
    parse_name,
)
from harness.data.datasets import Episode, write_dataset
from harness.data.robomimic_file import demo_sort_key
from harness.env.tasks import TaskConfig, default_env_args, make_task
from harness.errors import HarnessError

# Generator versions (files of every version still read; results name the version they used).
# 2: the fast step (harness/env/fast_step.py), and Can observations that match `states` (each
# observation is recomputed from the state after the step, with a fresh observation cache).
# 3: the fast step's controller inverts by Cholesky instead of LAPACK's inv/SVD (the same torques
# to ~1e-11 relative; trajectories, being chaotic, part after that), so every demo differs.
# 4: calibrated against the public files (docs/datasets.md): ph and mh operators turn the gripper
# to the cube's yaw, ph paces itself to lift-ph's lengths, mh tiers to lift-mh's total with
# state-consistent human traits (pace, smoothing, correlated tremor, hesitation at phase changes,
# corrected misaims; no perception delay, no white noise on the rotation dims), and every file
# carries robomimic's filter keys in `mask/`.
# Since 4 each kind has its own version (harness/data/catalogue.py: GENERATOR_VERSIONS).
MG_CHECKPOINTS = {"lift": 5, "can": 13}
MG_LENGTH = 150
DEMO_HORIZON = 400  # a ph/mh attempt still unfinished here is discarded
CAN_PACE = 1.6  # ph/mh operators' speed on PickPlaceCan, relative to Lift


@dataclass(frozen=True)
class Style:
    """How an operator (or checkpoint) moves: the knobs behind ph, mh and mg."""

    name: str
    speed: float = 1.0  # max |action| on position dims
    pace_jitter: float = 0.0  # per demo, speed x U[1 - j, 1 + j]: one person's pace varies
    gain: float = 8.0  # proportional gain (action units per 5 cm of error)
    turn_gain: float = 0.0  # yaw action per radian of misalignment with the object (0: no turn)
    upright_gain: float = 0.0  # roll/pitch action per unit tilt from vertical (0: never corrects)
    wobble: float = 0.0  # std of the slow tremor on the hand's roll and pitch
    feels_grip: bool = False  # lift or leave once the fingers stop moving (a person's feel), not
    # after a fixed count of steps (a scripted timer, which no observation shows)
    delay: int = 0  # reaction delay: acts on the observation this many steps old
    smoothing: float = 0.0  # action EMA coefficient (0 = none)
    hesitate: tuple[int, int] = (0, 0)  # still steps at each phase change (a look before acting)
    pause_prob: float = 0.0  # chance per step of starting a pause
    pause_len: tuple[int, int] = (0, 0)
    aim_error: float = 0.0  # std (m) of the first aim at the object; corrected when close
    noise: float = 0.0  # std of action noise on the position dims (all six arm dims if white)
    noise_corr: float = 0.0  # AR(1) coefficient of that noise: 0 white (mg), near 1 a slow tremor
    grasp_error: float = 0.0  # std (m) of a lasting grasp offset (mg: a policy's misjudgement)
    tail: tuple[int, int] = (2, 6)  # success steps recorded before a ph/mh demo ends


PROFICIENT = Style(
    "proficient",
    speed=0.5,
    pace_jitter=0.3,
    gain=8.0,
    turn_gain=3.0,
    upright_gain=3.0,
    wobble=0.02,
    feels_grip=True,
    noise_corr=0.9,
)


def _operator(name: str, speed: float, gain: float, smoothing: float, **kw) -> Style:
    return Style(
        name,
        speed=speed,
        gain=gain,
        turn_gain=2.5,
        upright_gain=2.5,
        wobble=kw["noise"],
        feels_grip=True,
        smoothing=smoothing,
        noise_corr=0.9,
        pace_jitter=0.15,
        **kw,
    )


# Tiers ordered by pace as the public lift-mh's ("lower quality datasets contain demonstrations
# that take more time"); their mean lengths are fitted to its 31,127 samples (docs/datasets.md).
# Slowness is pace and a softer approach (lower gain), both functions of what the operator sees:
# a pause at a phase change (v4's first draft) taught behaviour cloning to stand still there.
OPERATORS = [
    _operator("worse_1", 0.17, 4.0, 0.6, aim_error=0.03, noise=0.04),
    _operator("worse_2", 0.18, 4.0, 0.6, aim_error=0.035, noise=0.04),
    _operator("okay_1", 0.22, 5.0, 0.5, aim_error=0.02, noise=0.04),
    _operator("okay_2", 0.23, 5.0, 0.45, aim_error=0.02, noise=0.04),
    _operator("better_1", 0.29, 6.0, 0.3, aim_error=0.01, noise=0.03),
    _operator("better_2", 0.3, 6.0, 0.3, aim_error=0.01, noise=0.03),
]


def checkpoint_style(index: int, count: int) -> Style:
    """Checkpoint `index` of `count`: skill grows from poor to good, as along a SAC run."""
    skill = (index + 1) / count
    return Style(
        f"checkpoint_{index}",
        speed=0.6 + 0.4 * skill,
        gain=6.0 + 4.0 * skill,
        noise=0.05 + 0.9 * (1.0 - skill) ** 2,
        grasp_error=0.05 * (1.0 - skill),
        aim_error=0.02 * (1.0 - skill),
    )


def _yaw(quat: np.ndarray) -> float:
    """Heading of a body's x axis in the world's xy plane (robosuite quaternions are x, y, z, w)."""
    x, y, z, w = quat
    return float(np.arctan2(2.0 * (x * y + w * z), 1.0 - 2.0 * (y * y + z * z)))


def grasp_yaw_error(object_quat: np.ndarray, eef_quat: np.ndarray, symmetry: float) -> float:
    """The turn (rad, about world z) that brings the gripper to the nearest grasp of an object
    whose shape repeats every `symmetry` radians of yaw (a cube's faces: pi / 2)."""
    err = _yaw(object_quat) - _yaw(eef_quat)
    return float((err + symmetry / 2) % symmetry - symmetry / 2)


def upright_correction(eef_quat: np.ndarray) -> np.ndarray:
    """The (roll, pitch) rotation, about world x and y, that brings a gripper's approach axis
    (its z) back to pointing straight down: z x (0, 0, -1), of length sin(tilt)."""
    x, y, z, w = eef_quat
    axis = np.array([2.0 * (x * z + w * y), 2.0 * (y * z - w * x)])  # z axis' world x, y
    return np.array([-axis[1], axis[0]])


def grasp_turn(error: float, symmetry: float = np.pi / 2) -> float:
    """How far an operator turns for a misalignment `error`: all of it up to a third of the way
    to the ambiguous diagonal, then less, none at the diagonal itself (where either face is as
    near, and a cube fits the open gripper either way). Continuous in the object's yaw, so an
    imitator can learn it; a turn that jumps from +45 to -45 degrees it cannot."""
    full, none = symmetry / 3, symmetry / 2
    return float(error * np.clip((none - abs(error)) / (none - full), 0.0, 1.0))


class ScriptedPicker:
    """Waypoint controller: approach above (turning to the object's yaw), descend, grasp, lift
    (and for `can`: carry, lower, release, retreat). A failed grasp is noticed and retried, as a
    person would."""

    def __init__(self, task, style: Style, rng: np.random.Generator):
        self.task = task
        self.env = task.env
        self.style = style
        self.rng = rng
        self.is_can = task.env_name == "PickPlaceCan"
        self.history: collections.deque = collections.deque(maxlen=style.delay + 1)
        self.phase = "approach"
        self.phase_t = 0
        self.prev = np.zeros(7)
        self.pause_left = 0
        self.tremor = np.zeros(6)
        self.fingers = 0.0  # the last finger position seen (robot0_gripper_qpos[0])
        # On Can the operator leaves the orientation to the controller: righting the gripper
        # (tuned on Lift) while it carries the can made 3 of 4 can-ph attempts fail.
        self.upright = 0.0 if self.is_can else style.upright_gain
        self.wobble = 0.0 if self.is_can else style.wobble
        # Can's carry is long: a person moves faster there than over Lift's few centimetres
        # (robomimic publishes no can lengths; this keeps can demos well inside its horizon).
        self.speed = style.speed * (CAN_PACE if self.is_can and style.turn_gain else 1.0)
        if style.pace_jitter:
            self.speed *= float(rng.uniform(1.0 - style.pace_jitter, 1.0 + style.pace_jitter))
        self.aim = rng.normal(0.0, style.aim_error, 2) if style.aim_error else np.zeros(2)
        self.grasp_offset = (
            rng.normal(0.0, style.grasp_error, 2) if style.grasp_error else np.zeros(2)
        )
        if self.is_can:
            bin_id = self.env.object_to_id["can"]
            self.goal = np.array(self.env.target_bin_placements[bin_id], dtype=np.float64)

    def _sense(self) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
        d = self.task.obs_dict
        obj_key = "Can_pos" if self.is_can else "cube_pos"
        turn = 0.0
        if not self.is_can:  # the can is round: any yaw grasps it
            turn = grasp_turn(grasp_yaw_error(d["cube_quat"], d["robot0_eef_quat"], np.pi / 2))
        tilt = upright_correction(d["robot0_eef_quat"])
        self.history.append((np.array(d["robot0_eef_pos"]), np.array(d[obj_key]), turn, tilt))
        return self.history[0]  # the oldest = delayed perception

    def _goto(self, eef: np.ndarray, target: np.ndarray) -> np.ndarray:
        return np.clip(self.style.gain * (target - eef) / 0.05, -self.speed, self.speed)

    def _grip_settled(self, steps: int) -> bool:
        """Done closing (or opening): the fingers have stopped, for an operator who feels it;
        `steps` after the command for a scripted policy."""
        if not self.style.feels_grip:
            return self.phase_t >= steps
        fingers = float(np.asarray(self.task.obs_dict["robot0_gripper_qpos"])[0])
        moved, self.fingers = abs(fingers - self.fingers), fingers
        return self.phase_t >= 3 and moved < 5e-4

    def _next_phase(self, name: str) -> None:
        self.phase, self.phase_t = name, 0
        lo, hi = self.style.hesitate
        if hi > 0:
            self.pause_left = max(self.pause_left, int(self.rng.integers(lo, hi + 1)))

    def act(self) -> np.ndarray:
        eef, obj, turn, tilt = self._sense()
        s = self.style
        self.phase_t += 1
        grip = -1.0
        target = eef
        yaw = 0.0
        above = 0.10 if self.is_can else 0.06
        if self.phase == "approach":
            target = obj + np.r_[self.aim + self.grasp_offset, above]
            yaw = turn
            aligned = abs(turn) < 0.1 or not s.turn_gain  # a policy that never turns: no wait
            if np.linalg.norm(target - eef) < 0.015 and aligned:
                if np.linalg.norm(self.aim) > 0:  # the overshoot/misaim is seen and corrected
                    self.aim = np.zeros(2)
                else:
                    self._next_phase("descend")
        elif self.phase == "descend":
            target = obj + np.r_[self.grasp_offset, 0.0 if not self.is_can else 0.01]
            yaw = turn
            if abs(target[2] - eef[2]) < 0.008 or self.phase_t > 60:
                self._next_phase("grasp")
        elif self.phase == "grasp":
            target, grip = eef, 1.0
            if self._grip_settled(10):
                self._next_phase("lift")
        elif self.phase == "lift":
            grip = 1.0
            lift_z = 1.02 if self.is_can else obj[2] + 0.2
            target = np.r_[eef[:2], lift_z]
            if np.linalg.norm(obj - eef) > 0.05:  # dropped or missed: open and try again
                self._next_phase("retry")
            elif self.is_can and eef[2] > 0.98:
                self._next_phase("carry")
        elif self.phase == "carry":
            grip = 1.0
            target = np.r_[self.goal[:2], 1.02]
            if np.linalg.norm(obj - eef) > 0.05:
                self._next_phase("retry")
            elif np.linalg.norm(target[:2] - eef[:2]) < 0.02:
                self._next_phase("lower")
        elif self.phase == "lower":
            grip = 1.0
            target = np.r_[self.goal[:2], 0.92]
            if abs(target[2] - eef[2]) < 0.015 or self.phase_t > 40:
                self._next_phase("release")
        elif self.phase == "release":
            target, grip = eef, -1.0
            if self._grip_settled(8):
                self._next_phase("retreat")
        elif self.phase == "retreat":
            target = np.r_[eef[:2], 1.1]
        elif self.phase == "retry":
            target = np.r_[eef[:2], eef[2] + 0.03]
            if self.phase_t >= 8:
                self.grasp_offset *= 0.5
                self._next_phase("approach")

        pos = self._goto(eef, target)
        rot = np.clip(np.r_[self.upright * tilt, s.turn_gain * yaw], -self.speed, self.speed)
        if self.pause_left > 0:
            self.pause_left -= 1
            pos, rot = np.zeros(3), np.zeros(3)
        elif s.pause_prob and self.rng.random() < s.pause_prob:
            self.pause_left = int(self.rng.integers(s.pause_len[0], s.pause_len[1] + 1))
        action = np.r_[pos, rot, grip]
        if s.smoothing:
            action[:6] = s.smoothing * self.prev[:6] + (1.0 - s.smoothing) * action[:6]
        if s.noise_corr:  # a person's tremor: slow, on the hand's position and its tilt
            rho = s.noise_corr
            std = np.r_[s.noise, s.noise, s.noise, self.wobble, self.wobble]
            self.tremor[:5] = rho * self.tremor[:5] + self.rng.normal(0.0, 1.0, 5) * std * np.sqrt(
                1.0 - rho * rho
            )
            action[:5] += self.tremor[:5]
        elif s.noise:  # a stochastic policy's exploration: white, on every arm dim
            action[:6] += self.rng.normal(0.0, s.noise, 6)
        action = np.clip(action, -1.0, 1.0)
        self.prev = action
        return action


def rollout(
    task, style: Style, rng: np.random.Generator, max_steps: int, fixed_length: bool
) -> tuple[Episode, bool]:
    """One episode from the current reset state: (episode, succeeded)."""
    keys = task.robosuite_keys
    names = task.obs_keys
    picker = ScriptedPicker(task, style, rng)
    obs_rows, next_rows, actions, rewards, states = [], [], [], [], []
    tail = int(rng.integers(style.tail[0], style.tail[1] + 1))
    success_steps = 0
    ever = False
    current = [np.array(task.obs_dict[k], dtype=np.float64) for k in keys]
    for _ in range(max_steps):
        states.append(task.sim_state())
        a = picker.act()
        _, reward, _, _, info = task.step(a)  # its observation is a function of the state
        nxt = [np.array(task.obs_dict[k], dtype=np.float64) for k in keys]
        obs_rows.append(current)
        next_rows.append(nxt)
        actions.append(a)
        rewards.append(reward)
        current = nxt
        success_steps = info["success_steps"]
        ever = ever or info["success"]
        if not fixed_length and success_steps >= tail:
            break
    rewards_arr = np.asarray(rewards)
    ep = Episode(
        obs={n: np.stack([r[i] for r in obs_rows]) for i, n in enumerate(names)},
        next_obs={n: np.stack([r[i] for r in next_rows]) for i, n in enumerate(names)},
        actions=np.stack(actions),
        rewards=rewards_arr,
        dones=(rewards_arr > 0).astype(np.int64),
        states=np.stack(states),
        model_file=task.model_xml(),
        attrs={"operator": style.name},
    )
    return ep, (success_steps >= tail) if not fixed_length else ever


def generate(
    name: str,
    demos: int | None,
    seed: int,
    progress=None,
    partial: Path | None = None,
    save_every_s: float = 60.0,
) -> tuple[list[Episode], dict, dict]:
    """Episodes, env_args and file attributes for a generated dataset.

    With `partial` (a folder), the demos made so far and the generator's state are saved there
    every `save_every_s` seconds, and a later call with the same folder continues from them: a
    full-size can-mg (3,900 demos, over an hour) survives a kill, and gives the same episodes
    as one uninterrupted call (tests/test_datasets.py)."""
    task_name, kind = parse_name(name)
    version = generator_version(name)
    n = default_size(name) if demos is None else demos
    if n < 1:
        raise HarnessError(f"--demos must be at least 1, got {n}")
    env_args = default_env_args("Lift" if task_name == "lift" else "PickPlaceCan")
    task = make_task(TaskConfig(name=task_name, horizon=10_000, hold_steps=10_000), env_args)
    rng = np.random.default_rng([version, seed])
    task.reset(seed=int(rng.integers(2**31)))
    episodes: list[Episode] = []
    attempts = steps = 0
    elapsed_before = 0.0
    if partial is not None:
        saved = load_partial(partial)
        if saved is not None:
            episodes, state = saved
            rng.bit_generator.state = state["rng"]
            task.set_rng_state(state["task_rng"])
            attempts, steps, elapsed_before = state["attempts"], state["steps"], state["elapsed"]
    t0 = last_save = time.perf_counter()
    saved_upto = len(episodes)
    try:
        for i in range(len(episodes), n):
            if kind == "ph":
                style = PROFICIENT
            elif kind == "mh":
                style = OPERATORS[i * len(OPERATORS) // n]
            else:
                count = MG_CHECKPOINTS[task_name]
                style = checkpoint_style(i * count // n, count)
            while True:
                attempts += 1
                if attempts > 20 * n + 20:
                    raise HarnessError(
                        f"{name}: the {style.name} demonstrator keeps failing "
                        f"({len(episodes)} of {n} after {attempts} attempts)"
                    )
                if episodes or attempts > 1:
                    task.reset()
                ep, ok = rollout(
                    task,
                    style,
                    rng,
                    MG_LENGTH if kind == "mg" else DEMO_HORIZON,
                    fixed_length=kind == "mg",
                )
                steps += len(ep.actions)
                if ok or kind == "mg":
                    episodes.append(ep)
                    break
            now = time.perf_counter()
            if partial is not None and i + 1 < n and now - last_save >= save_every_s:
                state = {
                    "rng": rng.bit_generator.state,
                    "task_rng": task.rng_state(),
                    "attempts": attempts,
                    "steps": steps,
                    "elapsed": elapsed_before + now - t0,
                }
                save_partial(partial, episodes[saved_upto:], len(episodes), state)
                saved_upto, last_save = len(episodes), now
            if progress is not None:
                progress(i + 1, n, steps, elapsed_before + now - t0)
    finally:
        task.close()
    attrs = {
        "harness_generator": name,
        "harness_generator_version": version,
        "harness_seed": seed,
        "attempts": attempts,
        "steps_per_second": steps / max(elapsed_before + time.perf_counter() - t0, 1e-9),
    }
    return episodes, env_args, attrs


VALID_SHARE = 0.1  # robomimic's split_train_val_from_hdf5 default
TIERS = ("worse", "okay", "better")


def filter_masks(kind: str, operators: list[str], seed: int) -> dict[str, list[str]]:
    """robomimic's filter keys for a generated file of `kind`, as the public files carry them:
    `train`/`valid` (90/10), `20_percent` and `50_percent` (each with `_train`/`_valid`), and for
    mh the operator tiers (`better`, `okay`, `worse`), their pairs (`worse_okay`, ...) and each
    operator (`better_operator_1`, ...). Their own RNG stream: the demos do not move with them."""
    rng = np.random.default_rng([GENERATOR_VERSIONS[kind], seed, 1])
    names = [f"demo_{i}" for i in range(len(operators))]

    def split(key: str, subset: list[str]) -> dict[str, list[str]]:
        order = [subset[i] for i in rng.permutation(len(subset))]
        n_valid = int(round(VALID_SHARE * len(subset))) if len(subset) > 1 else 0
        valid = set(order[:n_valid])
        return {
            f"{key}_train" if key else "train": [n for n in subset if n not in valid],
            f"{key}_valid" if key else "valid": [n for n in subset if n in valid],
        }

    masks = split("", names)
    for share in (20, 50):
        count = max(1, int(round(share / 100 * len(names))))
        subset = sorted(rng.choice(names, count, replace=False).tolist(), key=demo_sort_key)
        masks[f"{share}_percent"] = subset
        masks.update(split(f"{share}_percent", subset))
    if kind == "mh":
        for tier in TIERS:
            ops = sorted({o for o in operators if o.startswith(tier + "_")})
            masks[tier] = [n for n, o in zip(names, operators) if o in ops]
            for k, op in enumerate(ops, 1):
                masks[f"{tier}_operator_{k}"] = [n for n, o in zip(names, operators) if o == op]
        for a, b in (("worse", "okay"), ("worse", "better"), ("okay", "better")):
            both = set(masks[a]) | set(masks[b])
            masks[f"{a}_{b}"] = [n for n in names if n in both]
    return {k: v for k, v in masks.items() if v}


def _episode_to_dict(ep: Episode) -> dict:
    return {
        "obs": ep.obs,
        "next_obs": ep.next_obs,
        "actions": ep.actions,
        "rewards": ep.rewards,
        "dones": ep.dones,
        "states": ep.states,
        "model_file": ep.model_file,
        "attrs": ep.attrs,
    }


def _episode_from_dict(d: dict) -> Episode:
    arrays = {k: d[k].numpy() for k in ("actions", "rewards", "dones", "states")}
    return Episode(
        obs={k: v.numpy() for k, v in d["obs"].items()},
        next_obs={k: v.numpy() for k, v in d["next_obs"].items()},
        model_file=d["model_file"],
        attrs=dict(d["attrs"]),
        **arrays,
    )


def save_partial(folder: Path, new: list[Episode], total: int, state: dict) -> None:
    """One more chunk of a generation in progress: the demos since the last chunk and the state
    after them. Chunks are written whole (checkpoint format: atomic, digest-checked), so a kill
    loses at most the demos since the last one."""
    from harness.checkpoint import save_checkpoint

    folder.mkdir(parents=True, exist_ok=True)
    chunk = {"episodes": [_episode_to_dict(e) for e in new], "total": total, "state": state}
    save_checkpoint(folder / f"chunk-{total:06d}.pt", chunk)


def load_partial(folder: Path) -> tuple[list[Episode], dict] | None:
    """The demos and generator state saved in `folder`, or None when it holds none."""
    from harness.checkpoint import load_checkpoint

    files = sorted(folder.glob("chunk-*.pt")) if folder.is_dir() else []
    episodes: list[Episode] = []
    state = None
    for f in files:
        chunk = load_checkpoint(f)
        episodes += [_episode_from_dict(d) for d in chunk["episodes"]]
        if chunk["total"] != len(episodes):
            raise HarnessError(
                f"{f}: holds demos up to {chunk['total']} but the chunks before it end at "
                f"{len(episodes) - len(chunk['episodes'])}; delete {folder} to generate afresh"
            )
        state = chunk["state"]
    return None if state is None else (episodes, state)


def partial_dir(path: Path) -> Path:
    """Where a generation into `path` keeps its progress until the file is written."""
    return path.with_name(path.name + ".partial")


def make_dataset(
    name: str, demos: int | None = None, seed: int = 0, out: str | Path | None = None, progress=None
) -> Path:
    """Generate `name` into `out` (default the cache) once; concurrent callers wait and reuse it."""
    path = Path(out) if out is not None else cache_path(name, demos, seed)
    parse_name(name)
    if out is None and path.exists():
        return (
            path  # written whole by tmp + rename: reading it needs no lock (nor a writable cache)
        )
    with file_lock(path):
        if path.exists() and out is None:
            return path
        partial = partial_dir(path)
        episodes, env_args, attrs = generate(name, demos, seed, progress, partial)
        operators = [str(e.attrs["operator"]) for e in episodes]
        masks = filter_masks(parse_name(name)[1], operators, seed)
        write_dataset(path, episodes, env_args, attrs, masks)
        shutil.rmtree(partial, ignore_errors=True)
        return path


def resolve_dataset(
    spec: str, demos: int | None = None, seed: int = 0, generate: bool = True
) -> Path:
    """A dataset named in a config: a generated name (made on first use) or a robomimic file."""
    if spec in DATASET_NAMES:
        path = cache_path(spec, demos, seed)
        if generate:
            return make_dataset(spec, demos, seed)
        if not path.exists():
            raise HarnessError(
                f"dataset '{spec}' has not been generated yet: run `harness demos make {spec}`"
            )
        return path
    path = dataset_file(spec)
    if path.suffix not in (".hdf5", ".h5") and not path.exists():
        parse_name(spec)  # a mistyped generated name gets the nearest-name hint
    return path


def dataset_env_args(spec: str) -> dict:
    """The env_args a dataset was recorded with, without generating or reading its data."""
    if spec in DATASET_NAMES:
        return default_env_args("Lift" if spec.startswith("lift") else "PickPlaceCan")
    from harness.data.robomimic_file import read_env_args

    path = resolve_dataset(spec, generate=False)
    if not path.is_file():
        raise HarnessError(f"dataset '{spec}': no such file")
    return read_env_args(path)


def dataset_env_name(spec: str) -> str:
    """The robosuite env a dataset was recorded in, without generating or reading its data."""
    return dataset_env_args(spec)["env_name"]


def make_dataset_cli(args) -> int:
    import sys

    def progress(done, total, steps, elapsed):
        if done == total or done % max(1, total // 20) == 0:
            print(
                f"  {done}/{total} demos, {steps} steps, {steps / max(elapsed, 1e-9):.0f} steps/s",
                file=sys.stderr,
                flush=True,
            )

    if args.out is not None:  # the cache is ours; a named file is checked before any work
        from harness.data.datasets import DATASET_OUTPUT
        from harness.output_guard import check_output

        check_output(args.out, DATASET_OUTPUT, args.force)
    path = make_dataset(args.name, args.demos, args.seed, args.out, progress)
    print(path)
    return 0


def dataset_info_cli(args) -> int:
    from harness.data.datasets import load_demonstrations, read_obs_keys, summarize
    from harness.env.tasks import DEFAULT_OBS_KEYS

    path = resolve_dataset(args.file, generate=False)
    keys = [k for k in DEFAULT_OBS_KEYS if k in read_obs_keys(path)] or read_obs_keys(path)
    s = summarize(load_demonstrations(path, tuple(keys), args.filter_key))
    print(f"file          {s['file']}")
    print(f"env           {s['env']} (robosuite {s['env_version']})")
    print(
        f"demos         {s['demos']}   samples {s['samples']}   mean length {s['mean_length']:.1f}"
    )
    print(f"success rate  {s['success_rate']:.1%}")
    print(
        f"obs keys      {', '.join(s['obs_keys'])} ({s['obs_dim']} dims; "
        f"file has: {', '.join(read_obs_keys(path))})"
    )
    if "operators" in s:
        print("operators     " + ", ".join(f"{k}: {v}" for k, v in s["operators"].items()))
    w = np.asarray(s["obs_box_width"])
    print(
        f"obs box       width per dim: min {w.min():.3g}, median {np.median(w):.3g}, "
        f"max {w.max():.3g}"
    )
    print(
        "action box    "
        + "  ".join(f"[{lo:+.2f},{hi:+.2f}]" for lo, hi in zip(s["act_min"], s["act_max"]))
    )
    return 0
