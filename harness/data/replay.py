"""A preallocated replay buffer. Demonstrations sit in a fixed prefix that is never overwritten
(the thesis loads them into the buffer for good); online transitions fill a ring after them.

Batches are uniform over every row by default; a learner's demo_fraction draws a fixed share
from the prefix and the rest from the ring (algorithms/agent.py). Each row also holds an
`mc_return` (its discounted Monte-Carlo return, for a learner that needs_mc_return): computed
per demonstration as they load, 0 on add, overwritten for an episode's rows at its end
(write_episode_mc_returns).
"""

from __future__ import annotations

import numpy as np
import torch

from algorithms.agent import Batch, Box
from algorithms.returns import discounted_returns, episode_ends


class ReplayBuffer:
    @staticmethod
    def nbytes(obs_dim: int, act_dim: int, capacity: int) -> int:
        """What the arrays below take once filled: obs, next_obs, act and three scalars a row."""
        return capacity * (2 * obs_dim + act_dim + 3) * np.dtype(np.float32).itemsize

    def __init__(
        self, obs_dim: int, act_dim: int, capacity: int, seed: int = 0, device: str = "cpu"
    ):
        self.capacity = int(capacity)
        # np.zeros is lazily committed by the OS: an unused capacity costs no memory.
        self.obs = np.zeros((self.capacity, obs_dim), np.float32)
        self.next_obs = np.zeros((self.capacity, obs_dim), np.float32)
        self.act = np.zeros((self.capacity, act_dim), np.float32)
        self.rew = np.zeros(self.capacity, np.float32)
        self.done = np.zeros(self.capacity, np.float32)
        self.mc_return = np.zeros(self.capacity, np.float32)
        self.fixed = 0  # rows [0, fixed) are demonstrations, never overwritten
        self.size = 0
        self.ptr = 0
        self.rng = np.random.default_rng([seed, 4])
        self.device = torch.device(device)
        self.obs_min = np.full(obs_dim, np.inf, np.float32)
        self.obs_max = np.full(obs_dim, -np.inf, np.float32)
        self.act_min = np.full(act_dim, np.inf, np.float32)
        self.act_max = np.full(act_dim, -np.inf, np.float32)

    def load_demonstrations(
        self, obs, act, rew, next_obs, done, demo_lengths=None, gamma: float | None = None
    ) -> None:
        """The fixed prefix. With the demos' lengths and gamma (a learner that needs_mc_return),
        each row's mc_return (demo_mc_returns); else zeros."""
        n = len(obs)
        mc_return = None if gamma is None else demo_mc_returns(rew, done, demo_lengths, gamma)
        if n >= self.capacity:
            raise ValueError(
                f"replay capacity {self.capacity} must exceed the {n} demonstration samples"
            )
        for arr, src in (
            (self.obs, obs),
            (self.act, act),
            (self.rew, rew),
            (self.next_obs, next_obs),
            (self.done, done),
            (self.mc_return, np.zeros(n) if mc_return is None else mc_return),
        ):
            arr[:n] = src
        self.fixed = self.size = self.ptr = n
        self._grow_box(np.concatenate([obs, next_obs]), act)

    def _grow_box(self, obs, act) -> None:
        np.minimum(self.obs_min, obs.min(0), out=self.obs_min)
        np.maximum(self.obs_max, obs.max(0), out=self.obs_max)
        np.minimum(self.act_min, act.min(0), out=self.act_min)
        np.maximum(self.act_max, act.max(0), out=self.act_max)

    def add(self, obs, act, rew: float, next_obs, done: float) -> None:
        i = self.ptr
        self.obs[i], self.act[i], self.rew[i], self.next_obs[i], self.done[i] = (
            obs,
            act,
            rew,
            next_obs,
            done,
        )
        self.mc_return[i] = 0.0  # until its episode ends (write_episode_mc_returns)
        np.minimum(self.obs_min, next_obs, out=self.obs_min)
        np.maximum(self.obs_max, next_obs, out=self.obs_max)
        np.minimum(self.act_min, act, out=self.act_min)
        np.maximum(self.act_max, act, out=self.act_max)
        self.ptr = i + 1 if i + 1 < self.capacity else self.fixed
        self.size = min(self.size + 1, self.capacity)

    def box(self) -> Box:
        """Bounding box of everything the buffer has seen (UBTD3's `box_from: replay`)."""
        return Box(
            self.obs_min.copy(), self.obs_max.copy(), self.act_min.copy(), self.act_max.copy()
        )

    def last_rows(self, k: int) -> np.ndarray:
        """Indices of the last k online rows added, oldest first (through the ring's wrap)."""
        online = self.size - self.fixed
        if not 0 <= k <= online:
            raise ValueError(f"asked for the last {k} rows, the buffer has {online} online rows")
        ring = self.capacity - self.fixed
        return self.fixed + (self.ptr - self.fixed - k + np.arange(k)) % ring

    def write_episode_mc_returns(self, ep_len: int, gamma: float) -> None:
        """Overwrite the mc_return of the episode just ended (its ep_len rows, written 0 on add)
        with their discounted returns, from the rewards and dones the buffer holds.

        A truncated episode's tail counts 0 (nothing is bootstrapped past its last row), as the
        Cal-QL authors' code does: JaxCQL/sampler.py runs calc_return_to_go (replay_buffer.py,
        prev_return 0 but on kitchen) over each collected trajectory. Unlike there, where a
        trajectory enters the buffer only once it is over, the rows of the episode still running
        are sampled with mc_return 0 until it ends (a lower bound with the 0/1 reward). In the
        task's units: a learner with other reward units maps it itself (calql: A G + B)."""
        idx = self.last_rows(min(ep_len, self.size - self.fixed))
        self.set_last_mc_return(discounted_returns(self.rew[idx], self.done[idx], gamma))

    def set_last_mc_return(self, values) -> None:
        """Overwrite the mc_return of the last len(values) online rows (an episode's, at its
        end), oldest first; an episode longer than the ring keeps only what it still holds."""
        values = np.asarray(values, np.float32)
        k = min(len(values), self.size - self.fixed)
        self.mc_return[self.last_rows(k)] = values[len(values) - k :]

    def _indices(self, n: int, demo_fraction: float | None) -> np.ndarray:
        if demo_fraction is None:  # the draws of every run before demo_fraction existed
            return self.rng.integers(0, self.size, n)
        if not 0.0 <= demo_fraction <= 1.0:
            raise ValueError(f"demo_fraction must be in [0, 1], got {demo_fraction}")
        if self.size == 0:
            raise ValueError("cannot sample from an empty buffer")
        online = self.size - self.fixed
        k = n if online == 0 else (0 if self.fixed == 0 else round(demo_fraction * n))
        parts = [self.rng.integers(0, self.fixed, k)] if k else []
        if n - k:
            parts.append(self.rng.integers(self.fixed, self.size, n - k))
        return np.concatenate(parts) if parts else np.zeros(0, np.int64)

    def sample(
        self, n: int, demo_fraction: float | None = None, with_mc_return: bool = False
    ) -> Batch:
        """n rows: uniform over the buffer (demo_fraction None), or exactly round(f * n) from the
        demonstrations (demo_fraction f) and the rest from online rows, demonstrations first (all
        from the demonstrations while there is no online row, all online without
        demonstrations). `with_mc_return` fills Batch.mc_return; neither touches the RNG's
        draws of a uniform batch."""
        idx = self._indices(n, demo_fraction)
        t = lambda x: torch.from_numpy(x[idx]).to(self.device, non_blocking=True)  # noqa: E731
        mc = t(self.mc_return) if with_mc_return else None
        return Batch(t(self.obs), t(self.act), t(self.rew), t(self.next_obs), t(self.done), mc)

    def state_dict(self) -> dict:
        """Online rows only: the demonstration prefix is reloaded from its dataset on resume."""
        s = slice(self.fixed, self.size)
        return {
            "fixed": self.fixed,
            "size": self.size,
            "ptr": self.ptr,
            **{
                k: torch.from_numpy(getattr(self, k)[s].copy())
                for k in ("obs", "act", "rew", "next_obs", "done", "mc_return")
            },
            **{
                k: torch.from_numpy(getattr(self, k).copy())
                for k in ("obs_min", "obs_max", "act_min", "act_max")
            },
            "rng": self.rng.bit_generator.state,
        }

    def load_state_dict(self, state: dict) -> None:
        if int(state["fixed"]) != self.fixed:
            raise ValueError(
                f"checkpoint has {state['fixed']} demonstration rows, "
                f"the dataset gives {self.fixed}"
            )
        self.size, self.ptr = int(state["size"]), int(state["ptr"])
        s = slice(self.fixed, self.size)
        for k in ("obs", "act", "rew", "next_obs", "done", "mc_return"):
            getattr(self, k)[s] = state[k].numpy()
        for k in ("obs_min", "obs_max", "act_min", "act_max"):
            getattr(self, k)[:] = state[k].numpy()
        self.rng.bit_generator.state = state["rng"]


def demo_mc_returns(rewards, dones, demo_lengths, gamma: float) -> np.ndarray:
    """Each demonstration row's discounted Monte-Carlo return, per demo (terminal on success:
    the dones the buffer holds), nothing counted past a demo's last row."""
    ends = episode_ends(demo_lengths)
    return discounted_returns(rewards, dones, gamma, episode_ends=ends).astype(np.float32)
