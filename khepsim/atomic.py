"""Atomic file writes: a temporary file in the same folder, then a rename.

A reader, or a run killed in the middle of a write, never sees half a file: the
target holds either its old content or the new one.

What a write may replace: a regular file, or a name that does not exist yet. Anything
else (a directory, a device such as /dev/null, a FIFO, a socket) is refused with
`NotRegularFileError`, because a rename would silently put a regular file in its place.
A symbolic link is followed, as a shell's ``>`` or an editor follows it: the regular file
it leads to is replaced atomically (its temporary file beside it) and the link stays a
link; a link that leads nowhere is refused.
"""

from __future__ import annotations

import errno
import os
import re
import stat
import tempfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

# The characters and length of mkstemp's random part (tempfile._RandomNameSequence).
_RANDOM = "[a-z0-9_]{8}"


class NotRegularFileError(OSError):
    """A write was asked to replace something that is not a regular file (a directory,
    a device, a FIFO, a socket, a symbolic link that leads nowhere); nothing was written."""


def file_kind(mode: int) -> str:
    """A file's kind from its ``st_mode``, as every message of the project names it
    ("a directory", "a named pipe (FIFO)", "a character device", ...)."""
    for test, kind in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a named pipe (FIFO)"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket"), (stat.S_ISREG, "a regular file")):
        if test(mode):
            return kind
    return "not a regular file"


def writable_target(path: str | os.PathLike) -> Path:
    """The file a write to ``path`` replaces: ``path`` itself (a regular file or a new
    name), or the regular file a symbolic link ``path`` leads to.

    Raises:
        NotRegularFileError: ``path`` is (or leads to) anything else; the message names it.
    """
    path = Path(path)
    try:
        mode = os.stat(path).st_mode  # follows links
    except FileNotFoundError:
        if path.is_symlink():
            raise NotRegularFileError(
                errno.ENOENT, f"a symbolic link to {os.readlink(path)}, which does not "
                f"exist (not written)", os.fspath(path)) from None
        return path
    if not stat.S_ISREG(mode):
        code = errno.EISDIR if stat.S_ISDIR(mode) else errno.EINVAL
        raise NotRegularFileError(code, f"{file_kind(mode)}, not a regular file (not replaced)",
                                  os.fspath(path))
    return Path(os.path.realpath(path)) if path.is_symlink() else path


@contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary path beside ``path`` that replaces it when the block ends without error.

    The temporary name ends in ``path``'s suffix, so writers that infer the format from
    it (matplotlib, Pillow) still work. The new file keeps the old one's mode, else 0644
    (mkstemp would leave it private). On error the temporary file is removed, and an
    OSError (a full disk, a folder that cannot be written) names ``path``, not the
    temporary file.

    Raises:
        NotRegularFileError: ``path`` is not a regular file, a new name or a link to a
            regular file (see the module docstring); checked before anything is written.
    """
    path = Path(path)
    target = writable_target(path)
    folder = target.parent if str(target.parent) else Path(".")
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{target.name}.",
                                   suffix=f".tmp{target.suffix}")
        os.close(fd)
        yield Path(tmp)
        mode = target.stat().st_mode & 0o777 if target.exists() else 0o644
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except NotRegularFileError:
        raise
    except OSError as exc:
        if exc.filename == os.fspath(path):
            raise
        # e.g. ENOSPC from a write has no file name, mkstemp's names the temporary file
        raise type(exc)(exc.errno, exc.strerror or str(exc), os.fspath(path)) from exc
    finally:
        if tmp is not None and os.path.lexists(tmp):
            os.unlink(tmp)


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8, ``\\n`` line ends) to ``path`` atomically and durably."""
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    return Path(path)


def temporary_pattern(name: str) -> re.Pattern:
    """What `atomic_path`'s temporary files for the target ``name`` are called: "." +
    name + "." + mkstemp's 8 random characters + ".tmp" + the target's suffix."""
    suffix = Path(name).suffix
    return re.compile(re.escape(f".{name}.") + _RANDOM + re.escape(f".tmp{suffix}"))


# Any of atomic_path's temporary files, its target's name as the group "name".
_ANY_TEMPORARY = re.compile(r"\.(?P<name>.+)\." + _RANDOM + r"\.tmp(\.[^.]*)?")


def written_name(filename: str | os.PathLike) -> Path:
    """The file an atomic write's temporary file stands for (``filename`` itself if it is
    not one): an OSError from a writer names the temporary file, the user named the
    target."""
    path = Path(filename)
    match = _ANY_TEMPORARY.fullmatch(path.name)
    return path.with_name(match["name"]) if match else path


def remove_stale_temporaries(folder: str | os.PathLike, names: Iterable[str]) -> list[Path]:
    """Delete the temporary files that a write to ``folder/NAME``, killed mid-way, left
    behind, for each NAME of ``names`` (the files the caller writes there).

    Only those exact names are touched: a user's own ``.notes.tmp`` stays, and so does
    anything that is not a regular file. Call it only when no write to the folder is in
    flight (a run resuming). Returns the paths removed.
    """
    patterns = [temporary_pattern(n) for n in names]
    removed = []
    for p in sorted(Path(folder).iterdir()):
        if any(pat.fullmatch(p.name) for pat in patterns) and stat.S_ISREG(p.lstat().st_mode):
            p.unlink()
            removed.append(p)
    return removed
