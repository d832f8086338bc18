"""Atomic output: write to a temporary path beside the target, rename on success.

A failed write leaves no partial output and the previous file (if any) untouched; an existing
output is replaced only with ``force=True``, otherwise :class:`OutputExistsError`.
"""

from __future__ import annotations

import os
import shutil
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from rimless.errors import OutputExistsError, RimlessError

__all__ = ["atomic_write", "check_writable"]


def check_writable(path: str | os.PathLike[str], *, force: bool) -> Path:
    """Refuse an existing output unless ``force``; refuse a missing parent directory."""
    target = Path(path)
    if (target.exists() or target.is_symlink()) and not force:
        raise OutputExistsError(f"{target}: exists; pass force=True (--force) to overwrite it")
    if not target.parent.is_dir():
        raise RimlessError(f"{target}: the directory {target.parent} does not exist")
    return target


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    elif path.exists() or path.is_symlink():
        path.unlink(missing_ok=True)


@contextmanager
def atomic_write(path: str | os.PathLike[str], *, force: bool) -> Iterator[Path]:
    """Give a temporary path to write ``path`` to; rename it into place when the block succeeds.

    The temporary path is in the same directory (so the rename is atomic on POSIX for files)
    and does not exist yet: the block may create a file or a directory (a rosbag2 bag) there.
    If the block raises, the temporary output is removed and the target is left as it was.

    Raises:
        OutputExistsError: ``path`` exists and ``force`` is False (checked before and again
            just before the rename).
    """
    target = check_writable(path, force=force)
    tmp = target.with_name(f".{target.name}.tmp-{uuid.uuid4().hex[:12]}")
    try:
        yield tmp
        if not (tmp.exists() or tmp.is_symlink()):
            raise RimlessError(f"{target}: nothing was written")
        if target.exists() or target.is_symlink():
            if not force:
                raise OutputExistsError(f"{target}: appeared while writing; not overwriting")
            if target.is_dir() and not target.is_symlink():
                old = target.with_name(f".{target.name}.old-{uuid.uuid4().hex[:12]}")
                target.rename(old)
                tmp.rename(target)
                _remove(old)
                return
            if tmp.is_dir():
                target.unlink()
        os.replace(tmp, target)
    finally:
        _remove(tmp)
