"""Allocator settings for the vectorised force kernels."""
from __future__ import annotations

import ctypes
import functools


@functools.cache
def keep_freed_memory() -> None:
    """The mesh force kernels allocate numpy temporaries of 0.1-10 MB thousands of times
    per data step; glibc by default returns such blocks to the OS when freed and faults
    them in again at the next allocation, which doubled to quadrupled the run time here.
    Keep freed memory in the heap (up to the thresholds below) instead. Process-wide,
    set once; a no-op where glibc is absent."""
    try:
        libc = ctypes.CDLL("libc.so.6")
    except OSError:
        return
    libc.mallopt(-1, 256 << 20)  # M_TRIM_THRESHOLD: keep up to 256 MB of freed heap top
    libc.mallopt(-3, 64 << 20)  # M_MMAP_THRESHOLD: blocks below 64 MB come from the heap
