"""The process's allocator policy: freed memory stays in the heap for the next use.

glibc serves blocks above a size threshold (128 kB at first, rising to at most 32 MB)
by ``mmap`` and unmaps them when freed, and trims the heap's free top back to the
system; every later block of that size is then faulted in again, a page at a time,
by the kernel. The mesh solvers allocate numpy temporaries of 0.1-10 MB thousands of
times per data step (3-4 x slower with the default: 7.7 -> 2.1 ms per force call for
24 trajectories), and training on a mesh of 10^4 nodes allocates and frees gigabytes
of activations per iteration (Baseline I: 28 -> 10 s per iteration, page faults
19 -> 4 million). With ``mmap`` off and trimming off, freed blocks are reused in
place; the process keeps its peak footprint until it exits, which is the footprint
of its next step anyway.
"""

from __future__ import annotations

import ctypes
import functools

M_TRIM_THRESHOLD, M_MMAP_MAX = -1, -4  # mallopt parameters, from glibc's malloc.h
NEVER = -1  # M_TRIM_THRESHOLD: never return the heap's free top to the system


@functools.cache
def keep_freed_memory() -> None:
    """Set the policy, once per process; a no-op where glibc is absent."""
    try:
        libc = ctypes.CDLL("libc.so.6")
    except OSError:
        return
    libc.mallopt(M_MMAP_MAX, 0)  # every block from the heap, whatever its size
    libc.mallopt(M_TRIM_THRESHOLD, NEVER)
