"""What every command line of the project shares: one-line errors and the bounds of
numbers that a user types.

Bad input ends in one line naming the option (or file) and what was expected, with exit
status 2 (`OneLineParser`, `int_option`, `float_option`, `one_line`, `check_output`).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path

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


def check_output(option: str, out: str | Path, suffixes: set[str]) -> str | None:
    """Why the file ``out`` cannot be written, or None; creates its folder if missing.

    ``suffixes`` are the lower-case extensions accepted, "" for none.
    """
    path = Path(out)
    try:
        if not str(out):
            return f"{option}: expected a file name, got an empty string"
        if path.is_dir():
            return f"{option} {out}: expected a file to write, got a directory"
        if path.suffix.lower() not in suffixes:
            got = f"{path.suffix!r}" if path.suffix else "no extension"
            listed = ", ".join(sorted(suffixes - {""})) + (" (or none)" if "" in suffixes else "")
            return f"{option} {out}: expected a file name ending in {listed}; got {got}"
        path.parent.mkdir(parents=True, exist_ok=True)
    except (OSError, ValueError) as exc:  # ValueError: a NUL in the name
        reason = getattr(exc, "strerror", None) or str(exc)
        return f"{option} {out}: cannot create the folder {path.parent}: {reason}"
    return None
