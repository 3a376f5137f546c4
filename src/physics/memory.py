"""Allocator settings for the vectorised force kernels: process-wide, so never applied on
import or by a solver itself. A scene opts in with ``data.solver.keep_freed_memory: true``
(the plate and the cloth do: src/scenes/plate.py, cloth.py), and so may a script."""
from __future__ import annotations

import ctypes
import functools


@functools.cache
def keep_freed_memory(asked: bool) -> None:
    """The mesh force kernels allocate numpy temporaries of 0.1-10 MB thousands of times
    per data step; glibc by default returns such blocks to the OS when freed and faults
    them in again at the next allocation, which doubled to quadrupled the run time here
    (the plate's force kernel: 7.7 -> 2.1 ms per call for 24 trajectories). Keep freed
    memory in the heap (up to the thresholds below) instead. Process-wide, set once; a
    no-op where glibc is absent or where not ``asked``."""
    if not asked:
        return
    try:
        libc = ctypes.CDLL("libc.so.6")
    except OSError:
        return
    libc.mallopt(-1, 256 << 20)  # M_TRIM_THRESHOLD: keep up to 256 MB of freed heap top
    libc.mallopt(-3, 64 << 20)  # M_MMAP_THRESHOLD: blocks below 64 MB come from the heap
