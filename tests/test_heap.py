"""harness/train/heap.py: freed heap pages go back to the system."""

from __future__ import annotations

import subprocess
import sys

import pytest

from harness.train.heap import release_freed_memory

PROBE = """
from harness.train.heap import release_freed_memory
def rss_mb():
    return int(open("/proc/self/statm").read().split()[1]) * 4096 / 2**20
chunks = [bytearray(64 * 1024) for _ in range(4000)]  # 250 MB in heap-sized pieces
del chunks[::2]  # every other one freed: holes the heap's top cannot shrink past
freed = rss_mb()
assert release_freed_memory()
print(freed, rss_mb())
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's malloc_trim: Linux")
def test_freed_heap_pages_go_back_to_the_system():
    """In a fresh process: 125 MB freed in 64 KB holes stays resident until the call."""
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, check=True)
    freed, after = map(float, out.stdout.split())
    assert freed - after > 40, (freed, after)


def test_release_is_harmless_to_call_at_any_time():
    assert release_freed_memory() in (True, False)
    assert release_freed_memory() == release_freed_memory()
