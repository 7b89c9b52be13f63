"""How many gradient steps the online loop runs at each env step: updates_per_step u spread as
floor(n u) over the first n env steps, run in blocks of update_every after update_after. Pure
functions of the step index, so a resume continues the same schedule."""

from __future__ import annotations

import math


def updates_by(env_step: int, per_step: float) -> int:
    """Gradient steps the schedule owes by the end of online env step n: floor(n u)."""
    eps = 1e-9  # n u a hair below an integer in floating point still counts it
    return math.floor(env_step * per_step + eps)


def due_updates(env_step: int, per_step: float) -> int:
    """Gradient steps due at online env step n (1-based): floor(n u) - floor((n - 1) u), so the
    first n steps get floor(n u) in all: u for an integer u; 2, 3, 2, 3, ... for 2.5."""
    return updates_by(env_step, per_step) - updates_by(env_step - 1, per_step)


def block_updates(env_step: int, per_step: float, every: int, after: int) -> int:
    """Gradient steps due at env step n, the end of a block of `every` steps: those
    due_updates gives the block's steps past `after`, so a block schedule runs as many updates
    by its end as the per-step one."""
    first = min(max(env_step - every, after), env_step)  # none due up to update_after
    return updates_by(env_step, per_step) - updates_by(first, per_step)
