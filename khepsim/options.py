"""What every command line of the project shares: one-line errors and the bounds of
numbers that a user types.

Bad input ends in one line naming the option (or file) and what was expected, with exit
status 2 (`OneLineParser`, `int_option`, `float_option`, `one_line`, `check_output`,
`write_failure`); Ctrl-C ends in the line "interrupted" and exit status 130 (`command`).
Commands only write files, so they draw with Agg whatever ``MPLBACKEND`` says
(`use_file_backend`). `plural` words the counts of summary lines.
"""

from __future__ import annotations

import argparse
import errno
import functools
import math
import os
import stat
import sys
from collections.abc import Callable
from pathlib import Path

from .atomic import file_kind, written_name

MAX_STEPS = 1_000_000  # 28 hours of robot time; a trace costs ~100 bytes per step
MAX_SEED = 2**63 - 1  # numpy takes any non-negative seed; int64 keeps seeds storable


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line, ``prog: error: ...``, exit status 2
    (argparse's own starts with the whole usage block)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {printable(message)} (see --help)\n")


def _quoted(text: str) -> str:
    return repr(text) if len(text) <= 40 else repr(text[:37] + "...")


def int_option(lo: int, hi: int) -> Callable[[str], int]:
    """An argparse ``type`` for an integer in [lo, hi]; anything else is a one-line error."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or not lo <= value <= hi:
            raise argparse.ArgumentTypeError(
                f"expected an integer from {lo} to {hi}, got {_quoted(text)}")
        return value

    return parse


def float_option(lo: float, hi: float, *, lo_open: bool = False,
                 hi_open: bool = False) -> Callable[[str], float]:
    """An argparse ``type`` for a finite number in [lo, hi] (an end excluded if it is
    ``_open``): ``nan`` and ``inf``, which float() accepts, are errors."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        above = value > lo if lo_open else value >= lo
        below = value < hi if hi_open else value <= hi
        if not (math.isfinite(value) and above and below):
            span = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
            raise argparse.ArgumentTypeError(
                f"expected a finite number in {span}, got {_quoted(text)}")
        return value

    return parse


def seed_range(item: str) -> list[int]:
    """"100-109" or "100" as a list of seeds (an argparse type: a bad one is a usage error)."""
    first, _, last = item.partition("-")
    try:
        seeds = list(range(int(first), int(last or first) + 1))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a seed or a range such as 100-109, "
                                         f"got {item!r}") from None
    if not seeds:
        raise argparse.ArgumentTypeError(f"expected a range from low to high, got {item!r}")
    return seeds


def printable(text: str) -> str:
    """``text`` with control and other unprintable characters (a newline, an escape
    sequence, a lone surrogate) shown as '?', so a message stays one clean line."""
    if text.isprintable():
        return text
    return "".join(ch if ch.isprintable() or ch == " " else "?" for ch in text)


def one_line(exc: BaseException) -> str:
    """An exception's message as one line (a RuleSyntaxError adds the source line and a
    caret below it: the first line names file, line and column)."""
    text = str(exc).strip()
    return printable(text.splitlines()[0]) if text else type(exc).__name__


def picture_formats() -> set[str]:
    """File suffixes matplotlib can write a picture in (.png, .pdf, .svg, ...)."""
    from matplotlib.backend_bases import FigureCanvasBase

    return {f".{ext}" for ext in FigureCanvasBase.get_supported_filetypes()}


#: Bytes an atomic write (`khepsim.atomic`) adds to a file name for its temporary file,
#: besides the suffix it repeats: "." + name + "." + 8 random characters + ".tmp".
TEMPORARY_NAME_EXTRA = 14
_NAME_MAX = 255  # bytes in one file name: Linux, macOS and Windows file systems


def _name_max(folder: Path) -> int:
    """The longest file name (bytes) the file system of ``folder`` (or its nearest
    existing parent) takes."""
    for parent in (folder, *folder.parents):
        try:
            if parent.is_dir():
                return int(os.pathconf(parent, "PC_NAME_MAX"))
        except (OSError, ValueError, AttributeError):  # no pathconf (Windows) or no limit
            break
    return _NAME_MAX


def _kind(path: Path) -> str | None:
    """What ``path`` is if it exists and is not a regular file ("a directory", ...)."""
    try:
        mode = path.stat().st_mode
    except OSError:
        return None
    if stat.S_ISREG(mode):
        return None
    return file_kind(mode)


def check_output(option: str, out: str | Path, suffixes: set[str] | None) -> str | None:
    """Why the file ``out`` cannot be written, or None; creates its folder if missing.

    ``suffixes`` are the lower-case extensions accepted, "" for none; None takes any.
    Checked before any work, so that a long run does not end in a failed write: an
    empty name, an existing directory or device, the suffix, a name longer than the file
    system takes (with the `TEMPORARY_NAME_EXTRA` bytes of an atomic write's temporary
    name), the folder (created) and whether a file can be made in it.
    """
    bad = _bad_name(option, out, "a file name")
    if bad:
        return bad
    shown, path = printable(str(out)), Path(out)
    kind = _kind(path)
    if kind is not None:
        return f"{option} {shown}: expected a file to write, got {kind}"
    if suffixes is not None and path.suffix.lower() not in suffixes:
        got = f"{path.suffix!r}" if path.suffix else "no extension"
        listed = ", ".join(sorted(suffixes - {""})) + (" (or none)" if "" in suffixes else "")
        return f"{option} {shown}: expected a file name ending in {listed}; got {got}"
    return _name_problem(option, shown, path) or _folder_problem(option, shown, path.parent)


def _bad_name(option: str, name: str | Path, expected: str) -> str | None:
    """An empty name (which would be the current folder) or one with a NUL (which no
    file system takes), as the one line naming ``option``; else None."""
    text = str(name)
    if not text:
        return f"{option}: expected {expected}, got an empty string"
    if "\0" in text:
        return f"{option} {printable(text)}: expected {expected}, got one with a NUL character"
    return None


def _name_problem(option: str, shown: str, path: Path) -> str | None:
    """A file name too long for its file system (with an atomic write's temporary name)."""
    limit = _name_max(path.parent) - TEMPORARY_NAME_EXTRA - len(os.fsencode(path.suffix))
    size = len(os.fsencode(path.name))
    if size <= limit:
        return None
    return (f"{option} {shown}: expected a file name of at most {limit} bytes (the file "
            f"system's limit, less the temporary name of an atomic write), got {size} bytes")


def _folder_problem(option: str, shown: str, folder: Path) -> str | None:
    """Why no file can be made in ``folder`` (created if missing), or None."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except (OSError, ValueError) as exc:
        reason = getattr(exc, "strerror", None) or str(exc)
        return f"{option} {shown}: cannot create the folder {printable(str(folder))}: {reason}"
    if not os.access(folder, os.W_OK | os.X_OK):  # a read-only folder or file system
        return (f"{option} {shown}: cannot write in the folder {printable(str(folder))}: "
                f"permission denied or a read-only file system")
    return None


def check_folder(option: str, folder: str | Path) -> str | None:
    """Why files cannot be written into ``folder``, or None; creates it if missing."""
    bad = _bad_name(option, folder, "a folder name")
    if bad:
        return bad
    shown = printable(str(folder))
    try:
        kind = file_kind(Path(folder).stat().st_mode)
    except OSError:  # missing (made below), or a name the system refuses (said below)
        kind = "a directory"
    if kind != "a directory":
        return f"{option} {shown}: expected a folder, got {kind}"
    return _folder_problem(option, shown, Path(folder))


_REASONS = {errno.ENOSPC: "no space left on the device",
            errno.ENAMETOOLONG: "the file name is longer than the file system takes",
            errno.EROFS: "the file system is read-only",
            errno.EACCES: "permission denied", errno.EPERM: "permission denied"}


def write_failure(option: str, out: str | os.PathLike, exc: OSError,
                  file: str | os.PathLike | None = None) -> str:
    """The one line for an OSError raised while writing the output ``out`` of ``option``:
    a full disk (ENOSPC), a name too long, a read-only folder. ``file``: the file being
    written when ``out`` is a folder (else the one the error names, if another)."""
    if file is None and getattr(exc, "filename", None):
        file = written_name(exc.filename)
    reason = _REASONS.get(exc.errno) or exc.strerror or one_line(exc)
    target = f"cannot write {printable(str(file))}" if file is not None and \
        Path(file) != Path(out) else "cannot write it"
    return f"{option} {printable(str(out))}: {target}: {reason}"


# ---------------------------------------------------------------- the commands' frame
def command(main: Callable[..., int]) -> Callable[..., int]:
    """A command's ``main`` with Ctrl-C as the one line "interrupted" on stderr and exit
    status 130 (128 + SIGINT, what a shell reports for it) instead of a traceback."""

    @functools.wraps(main)
    def run(*args, **kwargs) -> int:
        try:
            return main(*args, **kwargs)
        except KeyboardInterrupt:
            print("interrupted", file=sys.stderr)
            return 130

    return run


def exit_status(run: Callable[[], int], *errors: type[BaseException]) -> int:
    """``run()``'s exit status, or 2 with the error's one line on stderr for any of
    ``errors`` (the commands' "bad input" exceptions, whose messages name the option)."""
    try:
        return run()
    except errors as exc:
        print(f"error: {printable(str(exc))}", file=sys.stderr)
        return 2


def use_file_backend() -> None:
    """Draw with matplotlib's Agg backend, which writes files and needs no display.

    The commands only write files, so ``MPLBACKEND`` must not matter to them: matplotlib
    reads it when first imported and raises for a backend it does not know. Call this
    before anything imports matplotlib (or it switches the backend in place).
    """
    if "matplotlib" in sys.modules:
        import matplotlib

        matplotlib.use("Agg")
    else:
        os.environ["MPLBACKEND"] = "agg"


def plural(n: int, word: str, many: str | None = None) -> str:
    """``n`` and ``word``, the word in the plural unless n is 1, for summary lines:
    plural(1, "checkpoint") is "1 checkpoint", plural(3, "collision step") is "3 collision
    steps"; ``many`` for irregular plurals (plural(2, "body", "bodies"))."""
    return f"{n} {word if n == 1 else (many or word + 's')}"
