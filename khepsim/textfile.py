"""Reading a user's text file: bounded, regular files only, one-line errors.

Every loader of a file a user names (a world, a micromouse maze; rule sets and genomes in
`controllers` may use it too) reads through `read_text`, so that a file of any size or
kind ends quickly in one line naming it and what was expected:

- only regular files are read: a directory, a named pipe (which would block the read
  until someone writes), a device such as ``/dev/zero`` (which never ends) or a socket
  is refused from its ``stat`` before it is opened;
- the size is checked before the file is read, against a cap the caller chooses from
  the largest legitimate file (`khepsim.worldfile.MAX_WORLD_BYTES`), and the read stops
  there even if the file grows meanwhile;
- the text is UTF-8, a leading byte-order mark dropped; another byte is reported with
  its line and column.
"""

from __future__ import annotations

import codecs
import os
import stat

from .atomic import file_kind
from .options import printable


class TextFileError(ValueError):
    """A file that cannot be read as the text expected.

    The message is one line, ``file: expected ..., got ...`` (``file:line:column: ...``
    for a byte that is not UTF-8). Attributes: ``path``, ``expected``, ``got``, and
    ``line``/``column`` (1-based; None except for a byte that is not UTF-8).
    """

    def __init__(self, path: str | os.PathLike, expected: str, got: str,
                 line: int | None = None, column: int | None = None) -> None:
        self.path, self.expected, self.got = os.fspath(path), expected, got
        self.line, self.column = line, column
        where = printable(self.path) + (f":{line}:{column}" if line is not None else "")
        super().__init__(f"{where}: expected {expected}, got {got}")

    def __reduce__(self):  # picklable across worker processes
        return (self.__class__, (self.path, self.expected, self.got, self.line, self.column))


class MissingFileError(TextFileError, FileNotFoundError):
    """No file at that path: also a FileNotFoundError, so that a loader trying several
    kinds of source can tell "not mine" from "mine, and bad"."""


def _human(n: int) -> str:
    """A byte count as people read it, exact bytes after it: "2 MiB (2097152 bytes)"."""
    for unit, size in (("MiB", 2**20), ("KiB", 2**10)):
        if n >= size:
            return f"{n / size:.3g} {unit} ({n} bytes)"
    return f"{n} bytes"


def check_file(path: str | os.PathLike, *, what: str, max_bytes: int) -> None:
    """Raise as `read_text` would for ``path`` that is missing, not a regular file or
    larger than ``max_bytes``, without opening it: a guard for readers that read a file
    whole themselves (a FIFO or /dev/zero would block them, or never end)."""
    try:
        info = os.stat(path)  # never blocks: a FIFO is refused before it is opened
    except FileNotFoundError:
        raise MissingFileError(path, what, "no such file") from None
    except (OSError, ValueError) as exc:  # ValueError: a NUL in the name
        raise TextFileError(path, what, getattr(exc, "strerror", None) or str(exc)) from None
    if not stat.S_ISREG(info.st_mode):
        raise TextFileError(path, what, file_kind(info.st_mode))
    if info.st_size > max_bytes:
        raise TextFileError(path, f"{what} of at most {_human(max_bytes)}",
                            f"{_human(info.st_size)}")


def _open_regular(path: str | os.PathLike, what: str, max_bytes: int) -> int:
    """A read-only descriptor of the regular file ``path`` of at most ``max_bytes``."""
    check_file(path, what=what, max_bytes=max_bytes)
    try:
        # O_NONBLOCK: if the file was swapped for a FIFO since the stat, open does not wait
        flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)
        fd = os.open(path, flags)
    except OSError as exc:
        raise TextFileError(path, what, exc.strerror or str(exc)) from None
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise TextFileError(path, what, "a file replaced while it was opened")
    return fd


def read_bytes(path: str | os.PathLike, *, what: str, max_bytes: int) -> bytes:
    """The bytes of the regular file ``path``, at most ``max_bytes`` of them.

    ``what`` names the file in messages ("a world file"). Raises `MissingFileError`
    (also a FileNotFoundError) if there is no such file and `TextFileError` for anything
    else: not a regular file, larger than ``max_bytes``, unreadable.
    """
    fd = _open_regular(path, what, max_bytes)
    with os.fdopen(fd, "rb") as fh:
        try:
            raw = fh.read(max_bytes + 1)
        except OSError as exc:  # e.g. EISDIR on odd file systems, EIO
            raise TextFileError(path, what, exc.strerror or str(exc)) from None
    if len(raw) > max_bytes:  # it grew after the stat (or /proc-like sizes of 0)
        raise TextFileError(path, f"{what} of at most {_human(max_bytes)}",
                            f"more than {_human(max_bytes)}")
    return raw


def decode_utf8(raw: bytes, path: str | os.PathLike) -> str:
    """``raw`` as UTF-8 text, a leading byte-order mark dropped.

    Raises:
        TextFileError: naming ``path``, the line and the column (in characters) of the
            first byte that is not UTF-8.
    """
    # the BOM is cut off by hand: "utf-8-sig" reports offsets without it, 3 bytes short
    body = raw[len(codecs.BOM_UTF8):] if raw.startswith(codecs.BOM_UTF8) else raw
    try:
        return body.decode("utf-8")
    except UnicodeDecodeError as exc:
        line_start = body.rfind(b"\n", 0, exc.start) + 1
        # everything before the bad byte decoded, so the column counts characters
        column = len(body[line_start:exc.start].decode("utf-8")) + 1
        raise TextFileError(path, "UTF-8 text", f"the byte 0x{body[exc.start]:02x}",
                            body.count(b"\n", 0, exc.start) + 1, column) from None


def read_text(path: str | os.PathLike, *, what: str, max_bytes: int) -> str:
    """The text of the regular file ``path``: UTF-8 (a byte-order mark tolerated), read
    only if it holds at most ``max_bytes`` bytes.

    Args:
        path: the file.
        what: what the file should be, for messages: "a world file".
        max_bytes: the largest file accepted; choose it from the largest legitimate file
            (and say so where the cap is defined).

    Raises:
        MissingFileError: (a FileNotFoundError and a TextFileError) no such file.
        TextFileError: one line naming the file and what was expected: a directory, FIFO,
            device or socket; a file over the cap; an unreadable one; a byte that is not
            UTF-8 (with line and column).
    """
    return decode_utf8(read_bytes(path, what=what, max_bytes=max_bytes), path)

