"""Handing freed heap memory back to the system while a cell trains.

glibc's malloc keeps what a process frees for later reuse, and PyTorch on CPU frees and makes
tensors of many sizes in every update, so a cell's resident memory creeps up with no more live
tensors: the peers suite's Cal-QL cell (lift-mg, batch 100, 4 actions per source) passed its
6,000 MB budget at 95k updates and ended `budget_exceeded` with 76k of 80k env steps done.
(The ~4 KB per update a TD3 or SAC cell also gained, 3 GB at 500k env steps, was not glibc but
live memory: an autograd node chained onto the target networks at every polyak step, fixed in
algorithms/critics.py polyak_update.) `malloc_trim(0)` returns the free pages, inside the heap as
well as at its top; the loop calls it at every log step (milliseconds when there is much to
return, ~0.05 ms when there is not). Elsewhere than glibc it does nothing.
"""

from __future__ import annotations

import ctypes
import sys
from collections.abc import Callable


def _find_malloc_trim() -> Callable[[int], int] | None:
    if not sys.platform.startswith("linux"):
        return None
    try:
        return ctypes.CDLL("libc.so.6").malloc_trim
    except (OSError, AttributeError):  # not glibc (musl, say)
        return None


_MALLOC_TRIM = _find_malloc_trim()


def release_freed_memory() -> bool:
    """Give freed heap pages back to the system (glibc's malloc_trim(0)); False where there is
    no glibc, and nothing was done."""
    if _MALLOC_TRIM is None:
        return False
    _MALLOC_TRIM(0)
    return True
