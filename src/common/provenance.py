"""Where a result came from: code version, machine and library versions."""

from __future__ import annotations

import os
import platform
import subprocess
from datetime import datetime, timezone
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def git_commit() -> str:
    """The checked-out commit, with ``+dirty`` when tracked code or configs have changes
    (regenerated files under results/ do not count)."""
    try:
        head = subprocess.run(
            ["git", "rev-parse", "--short=12", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no", "--", ".", ":!results"],
            cwd=ROOT,
            capture_output=True,
            text=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+dirty" if dirty else "")


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}"


PRELOADED_ALLOCATORS = ("jemalloc", "tcmalloc", "mimalloc")


def mapped_files() -> set[str]:
    """Paths of the files mapped into this process (its shared libraries among them), from
    /proc/self/maps; empty where there is none."""
    try:
        lines = Path("/proc/self/maps").read_text().splitlines()
    except OSError:
        return set()
    return {fields[5] for fields in map(str.split, lines) if len(fields) > 5 and fields[5].startswith("/")}


def allocator() -> str:
    """The malloc serving this process: a preloaded one among its mapped libraries (timings
    differ by up to 3 x between allocators, docs/performance.md), else the C library's."""
    names = [Path(path).name for path in mapped_files()]
    return next((a for a in PRELOADED_ALLOCATORS if any(n.startswith(f"lib{a}") for n in names)), "system")


def now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")
