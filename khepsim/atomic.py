"""Atomic file writes: a temporary file in the same folder, then a rename.

A reader, or a run killed in the middle of a write, never sees half a file: the
target holds either its old content or the new one.
"""

from __future__ import annotations

import os
import re
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary path beside ``path`` that replaces it when the block ends without error.

    The temporary name ends in ``path``'s suffix, so writers that infer the format from
    it (matplotlib, Pillow) still work. The new file keeps the old one's mode, else 0644
    (mkstemp would leave it private). On error the temporary file is removed.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=f".tmp{path.suffix}")
    os.close(fd)
    try:
        yield Path(tmp)
        mode = path.stat().st_mode & 0o777 if path.exists() else 0o644
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8, ``\\n`` line ends) to ``path`` atomically and durably."""
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    return Path(path)


# What atomic_path's temporary files are called: "." + name + "." + mkstemp's 8
# random characters + ".tmp" + the target's suffix.
_TEMPORARY = re.compile(r"^\..+\.[A-Za-z0-9_]{8}\.tmp(\.[^.]*)?$")


def remove_stale_temporaries(folder: str | os.PathLike) -> list[Path]:
    """Delete the temporary files that a write killed mid-way left in ``folder``.

    Call it only when no write to the folder is in flight (a run resuming). Returns the
    paths removed.
    """
    removed = []
    for p in Path(folder).iterdir():
        if p.is_file() and _TEMPORARY.match(p.name):
            p.unlink()
            removed.append(p)
    return removed
