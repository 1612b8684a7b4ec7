"""Writing files atomically, with the user's permissions, and cleaning up after crashes.

Contract: :func:`atomic_path` yields a temporary path in the target's folder; when the
block succeeds the file is flushed to disk, given the permissions a plain ``open`` would
give it (``0666`` less the umask) and renamed over the target in one step, so readers see
the old file or the new one, never half of one, and an existing symlink at the target is
replaced, not written through. :func:`remove_stale_temporaries` deletes what an
interrupted run left. Physics-free.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

__all__ = ["TEMPORARY_SUFFIX", "atomic_path", "remove_stale_temporaries", "write_bytes_atomic", "write_text_atomic"]

#: Suffix of the temporary files of :func:`atomic_path` (hidden: ``.<name>.<random>.ringfold.tmp``),
#: distinct enough that cleaning them never touches a user's own files.
TEMPORARY_SUFFIX = ".ringfold.tmp"


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path next to ``path``; renamed over ``path`` when the block succeeds.

    Write the file at the yielded path (any writer: ``open``, xarray, ...). On success it
    is flushed to disk and atomically replaces ``path``; on any exception (including
    ``KeyboardInterrupt``) the temporary file is removed and ``path`` is untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=TEMPORARY_SUFFIX)
    os.close(fd)
    try:
        yield Path(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_path`)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def remove_stale_temporaries(folder: str | Path) -> int:
    """Delete the temporary files an interrupted :func:`atomic_path` left in ``folder``.

    Call it while holding the folder's lock (no other writer is then running); returns
    how many files were removed.
    """
    folder = Path(folder)
    removed = 0
    if folder.is_dir():
        for tmp in folder.glob(f".*{TEMPORARY_SUFFIX}"):
            tmp.unlink(missing_ok=True)
            removed += 1
    return removed


def write_bytes_atomic(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_path`)."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


_UMASK: list[int] = []


def _umask() -> int:
    """The process's umask (read once: reading it means setting it for an instant)."""
    if not _UMASK:
        mask = os.umask(0)
        os.umask(mask)
        _UMASK.append(mask)
    return _UMASK[0]
