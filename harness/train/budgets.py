"""Budgets: what ends a cell. The planned length (pretraining steps, then env steps or gradient
steps) ends it as `done`; wall time and memory are limits that end it as `budget_exceeded`."""

from __future__ import annotations

from dataclasses import dataclass

PLANNED = ("env_steps", "grad_steps")
LIMITS = ("wall_seconds", "memory_mb")
MAX_MEMORY_MB = 16 * 1024 * 1024  # beyond any machine; setrlimit overflows far above it


@dataclass(frozen=True)
class Budget:
    """Per-cell budget. Whichever bound is hit first stops the cell."""

    pretrain_steps: int = 10_000
    """Gradient steps on the demonstrations before any env interaction."""
    env_steps: int | None = 100_000
    """Online env steps (planned length; `done` when reached). None = no bound."""
    grad_steps: int | None = None
    """Total gradient steps, pretraining included (planned length). None = no bound."""
    wall_seconds: float | None = None
    """Wall-clock limit for the cell (ends it as budget_exceeded)."""
    memory_mb: int | None = None
    """Resident-memory limit for the cell's process, enforced by the runner (RSS watched from
    outside, plus an address-space setrlimit in the child as a backstop)."""

    def __post_init__(self) -> None:
        if self.pretrain_steps < 0:
            raise ValueError("pretrain_steps must be >= 0")
        for name in ("env_steps", "grad_steps", "wall_seconds", "memory_mb"):
            v = getattr(self, name)
            if v is not None and v <= 0:
                raise ValueError(f"{name} must be > 0 (or null for no bound), got {v}")
        if self.memory_mb is not None and self.memory_mb > MAX_MEMORY_MB:
            raise ValueError(f"memory_mb must be <= {MAX_MEMORY_MB} (16 TB), got {self.memory_mb}")
        if self.env_steps is None and self.grad_steps is None and self.wall_seconds is None:
            raise ValueError("a budget needs at least one of env_steps, grad_steps, wall_seconds")

    def planned_stop(self, env_step: int, grad_step: int) -> str | None:
        """The planned bound reached, if any (online phase)."""
        if self.env_steps is not None and env_step >= self.env_steps:
            return "env_steps"
        if self.grad_steps is not None and grad_step >= self.grad_steps:
            return "grad_steps"
        return None
