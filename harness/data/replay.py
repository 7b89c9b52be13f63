"""A preallocated replay buffer. Demonstrations sit in a fixed prefix that is never overwritten
(the thesis loads them into the buffer for good); online transitions fill a ring after them."""

from __future__ import annotations

import numpy as np
import torch

from algorithms.agent import Batch, Box


class ReplayBuffer:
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
        self.fixed = 0  # rows [0, fixed) are demonstrations, never overwritten
        self.size = 0
        self.ptr = 0
        self.rng = np.random.default_rng([seed, 4])
        self.device = torch.device(device)
        self.obs_min = np.full(obs_dim, np.inf, np.float32)
        self.obs_max = np.full(obs_dim, -np.inf, np.float32)
        self.act_min = np.full(act_dim, np.inf, np.float32)
        self.act_max = np.full(act_dim, -np.inf, np.float32)

    def load_demonstrations(self, obs, act, rew, next_obs, done) -> None:
        n = len(obs)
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

    def sample(self, n: int) -> Batch:
        idx = self.rng.integers(0, self.size, n)
        t = lambda x: torch.from_numpy(x[idx]).to(self.device, non_blocking=True)  # noqa: E731
        return Batch(t(self.obs), t(self.act), t(self.rew), t(self.next_obs), t(self.done))

    def state_dict(self) -> dict:
        """Online rows only: the demonstration prefix is reloaded from its dataset on resume."""
        s = slice(self.fixed, self.size)
        return {
            "fixed": self.fixed,
            "size": self.size,
            "ptr": self.ptr,
            **{
                k: torch.from_numpy(getattr(self, k)[s].copy())
                for k in ("obs", "act", "rew", "next_obs", "done")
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
        for k in ("obs", "act", "rew", "next_obs", "done"):
            getattr(self, k)[s] = state[k].numpy()
        for k in ("obs_min", "obs_max", "act_min", "act_max"):
            getattr(self, k)[:] = state[k].numpy()
        self.rng.bit_generator.state = state["rng"]
