"""Writing files so that a crash never leaves a truncated one under the final name."""

from __future__ import annotations

import errno
import os
import socket
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from src.common.errors import OutputError

HOST = socket.gethostname().replace(".", "_")  # a writer's host, in its temporary's name

# Disk full, quota, read-only file system, no permission, a file where a folder should be
# or a folder that cannot be made: the user's to fix, not a bug.
_NO_WRITE = {
    errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.ENOTDIR, errno.EEXIST, errno.ENOENT
}


@contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success fsync it and rename it over
    ``path``, on any failure delete it. Temporaries of killed writers on this host are
    cleared; another host's are left alone (on a shared file system they may be live)."""
    tmp = path.with_name(f".{path.name}.{HOST}.{os.getpid()}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        _remove_stale_temporaries(path)
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        _discard(tmp)
        if exc.errno in _NO_WRITE:
            raise OutputError(f"{path}: cannot write ({exc.strerror}); the files already there are untouched") from None
        raise
    except BaseException:
        _discard(tmp)
        raise


def write_text(path: Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def _discard(tmp: Path) -> None:
    try:
        tmp.unlink(missing_ok=True)
    except OSError:  # its folder could not be made (a file in the way): there is nothing to remove
        pass


def _remove_stale_temporaries(path: Path) -> None:
    """This host's temporaries of ``path`` whose writer is no longer running."""
    for tmp in path.parent.glob(f".{path.name}.{HOST}.*.tmp"):
        pid = tmp.name[len(f".{path.name}.{HOST}.") : -len(".tmp")]
        try:
            os.kill(int(pid), 0)
        except (ValueError, ProcessLookupError):
            tmp.unlink(missing_ok=True)
        except PermissionError:
            pass  # alive, owned by someone else
