"""A run's folder: its name, its lock, what may already be in it, the settings it holds.

A run holds its folder from the moment it is claimed to its end (`claim`): a lock file
``.lock`` inside it is locked with ``flock``, so a second run on the same folder, or a
second ``--resume`` of it, is refused at once instead of silently overwriting the first
one's files. The kernel releases the lock of a process that dies however it dies
(SIGKILL included), so the lock file a killed run leaves never blocks its resume. A
restarted run's ``restart-k`` folders are covered by the lock on the folder above them,
and a run may not start inside the folder of a run in progress.

A new run needs a new or empty folder; a folder that holds anything else (another run,
the files of one, a user's own) is refused with what to do. Only the temporary files of
the run's own files (`RUN_FILES`), left by a killed write, are removed.
"""

from __future__ import annotations

import errno
import json
import os
import re
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, fields
from pathlib import Path

from khepsim.atomic import file_kind, remove_stale_temporaries, temporary_pattern

from . import strict_json
from .checkpoint import FILENAME, RESTARTS_FILE, Checkpoint, check_world_files_record
from .config import ConfigError, RunConfig

try:
    import fcntl
except ImportError:  # not POSIX: runs are not locked
    fcntl = None

#: The lock file inside a run's folder; it stays after the run (removing it would let
#: a run that opened it just before lock a file no later run sees).
LOCK_FILE = ".lock"
#: Every file a run writes into its folder (`khepsim.atomic` temporaries are named
#: after these, and only those are removed as left by a killed write).
RUN_FILES = (FILENAME, RESTARTS_FILE, "logbook.csv", "best.json", "best.rules", "fitness.png",
             "trajectory.png", "pareto.json", "pareto.md", "pareto.png", "hall_of_fame.json",
             "restarts.csv")
#: The folder of restart k of a restarted run (`evolution.restarts`).
RESTART_FOLDER = re.compile(r"restart-\d+")
#: Where a run without an explicit folder goes: a new ``run-YYYYMMDD-HHMMSS`` folder here.
RUNS = Path("runs")

_HELD: dict[Path, int] = {}  # folders this process holds (resolved) -> the lock's fd


def _forget_locks_in_child() -> None:
    """A forked worker closes its copies of the run's lock fds: an flock lasts while any
    process holds the file description, and a worker outliving a SIGKILLed run by its
    half-second watch would keep the run's resume out."""
    for fd in _HELD.values():
        try:
            os.close(fd)
        except OSError:
            pass
    _HELD.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_locks_in_child)


class SettingsChanged(ConfigError):
    """A resumed run was asked to change a setting it was started with."""

    def __init__(self, name: str, saved: object, asked: object) -> None:
        super().__init__(f"resume: a resumed run keeps the settings it was started with; "
                         f"{name} was {saved!r}, got {asked!r} (start a new run with "
                         f"another --out to change it)")
        self.name, self.saved, self.asked = name, saved, asked


def out_path(out: str | os.PathLike | None) -> Path | None:
    """``out`` as a Path (None: a new folder in `RUNS`); an empty name, which would be
    the current folder, or one with a NUL is refused."""
    if out is None:
        return None
    text = os.fspath(out)
    if not text:
        raise ConfigError("out: expected a folder name, got an empty string (it would be "
                          "the current folder)")
    if "\0" in text:
        raise ConfigError(f"out: expected a folder name, got {text!r} (a NUL character)")
    return Path(text)


def _kind(path: Path) -> str:
    """What a path that is no folder is, as the errors name it."""
    return file_kind(path.stat().st_mode)


def _new_folder(out: Path | None) -> Path:
    """Create the folder of a new run: ``out``, or the first free ``RUNS/run-STAMP[-k]``
    (created exclusively, so two runs started in the same second get two folders)."""
    if out is not None:
        if out.exists() and not out.is_dir():
            raise ConfigError(f"out: {out} is {_kind(out)}, expected a folder")
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(f"out: cannot create the folder {out} "
                              f"({exc.strerror or exc})") from None
        return out
    stamp = time.strftime("run-%Y%m%d-%H%M%S")
    for k in range(1, 1000):
        folder = RUNS / (stamp if k == 1 else f"{stamp}-{k}")
        try:
            folder.mkdir(parents=True)
            return folder
        except FileExistsError:
            continue
        except OSError as exc:
            raise ConfigError(f"out: cannot create the folder {folder} "
                              f"({exc.strerror or exc})") from None
    raise ConfigError(f"out: every name {RUNS}/{stamp}-k is taken; give --out")


def _lock_holder(fd: int) -> str:
    try:
        pid = os.pread(fd, 32, 0).decode().strip()
    except (OSError, UnicodeDecodeError):
        return ""
    return f" (process {pid})" if pid.isdigit() else ""


def _holder(lock: Path) -> str | None:
    """Whether another process holds the lock file ``lock``: None if not (or there is
    none), else " (process N)" or "". Nothing is created."""
    if fcntl is None or not lock.is_file():
        return None
    try:
        fd = os.open(lock, os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC)
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)  # a running run holds LOCK_EX
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    except BlockingIOError:
        return _lock_holder(fd)
    finally:
        os.close(fd)


def _running_above(folder: Path) -> None:
    """Refuse a folder inside the folder of a run in progress (another process's)."""
    for parent in folder.parents:
        holder = _holder(parent / LOCK_FILE)
        if holder is not None:
            raise ConfigError(f"out: {folder} is inside {parent}, the folder of a run in "
                              f"progress{holder}; choose a folder outside it")


def _in_use(folder: Path, option: str, holder: str) -> ConfigError:
    hint = "" if option == "resume" else ", or choose another --out"
    return ConfigError(f"{option}: {folder} is in use by another run{holder}; wait for it "
                       f"to end{hint}")


def _covered(folder: Path) -> bool:
    """Whether this process holds a folder above ``folder`` (a restart's folder inside
    its run's), or cannot lock at all (not POSIX)."""
    return fcntl is None or any(p in _HELD for p in folder.resolve().parents)


@contextmanager
def _locked(folder: Path, option: str) -> Iterator[None]:
    """Hold ``folder``'s lock for the block; refuse at once if another run holds it."""
    key = folder.resolve()
    if _covered(key):
        yield
        return
    _running_above(key)
    try:
        fd = os.open(key / LOCK_FILE, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC,
                     0o644)
    except OSError as exc:
        raise ConfigError(f"{option}: cannot lock {folder} ({exc.strerror or exc})") from None
    try:
        if key in _HELD:  # this process, another thread or a nested call of the same folder
            raise BlockingIOError(errno.EWOULDBLOCK, "held")
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = _lock_holder(fd)
        os.close(fd)
        raise _in_use(folder, option, holder) from None
    except OSError as exc:
        os.close(fd)
        raise ConfigError(f"{option}: cannot lock {folder} ({exc.strerror or exc})") from None
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
    _HELD[key] = fd
    try:
        yield
    finally:
        del _HELD[key]
        os.close(fd)  # releases the lock


def _check_empty(folder: Path) -> None:
    """Refuse a new run's folder that holds anything but the lock file and temporary
    files of a killed write (`claim` removes those): what is there is another run's, or a
    user's, and a new run would overwrite or mix with it."""
    temporary = [temporary_pattern(n) for n in RUN_FILES]
    names = sorted(p.name for p in folder.iterdir() if p.name != LOCK_FILE
                   and not any(t.fullmatch(p.name) for t in temporary))
    for marker in (FILENAME, RESTARTS_FILE):
        if marker in names:
            raise ConfigError(f"out: {folder} holds another run ({marker}); resume it with "
                              f"--resume {folder}, or choose another --out")
    restarts = [n for n in names if RESTART_FOLDER.fullmatch(n)]
    if restarts:
        raise ConfigError(f"out: {folder} holds {restarts[0]}, a restart's folder, but no "
                          f"{RESTARTS_FILE} to resume its run by; choose another --out, or "
                          f"move {folder / restarts[0]} away")
    ours = [n for n in names if n in RUN_FILES]
    if ours:
        raise ConfigError(f"out: {folder} holds the files of another run ({ours[0]}) but no "
                          f"checkpoint to resume it from; choose another --out, or move "
                          f"them away")
    if names:
        raise ConfigError(f"out: {folder} is not empty (it holds {names[0]}); a new run "
                          f"writes into a new or empty folder: choose another --out")


@contextmanager
def claim(out: Path | None, resume: bool) -> Iterator[Path]:
    """Hold the run's folder for the block and make it ready; yields the folder.

    New run: create ``out`` (None: a new folder in `RUNS`), refuse it unless it is
    empty, lock it (and check again, now that no other run can write there). Resume:
    ``out`` must be a folder; lock it. Either way, remove the temporary files a killed
    write of the run's files left (saying so on stderr). A folder in use by another run
    is refused before anything is created in it, and so is a user's non-empty folder.
    """
    if resume:
        if not out.exists():
            raise ConfigError(f"resume: no checkpoint in {out} ({out / FILENAME} is missing)")
        if not out.is_dir():
            raise ConfigError(f"resume: {out} is {_kind(out)}, expected a run's folder")
        folder = out
    else:
        planned = out if out is not None else RUNS / "run"
        if not _covered(planned):  # nothing is made inside the folder of a run in progress
            _running_above(planned.resolve())
        folder = _new_folder(out)
    option = "resume" if resume else "out"
    holder = _holder(folder / LOCK_FILE)
    if holder is not None:
        raise _in_use(folder, option, holder)
    if not resume:
        _check_empty(folder)  # before the lock file is made in a folder of someone else's
    with _locked(folder, option):
        for path in remove_stale_temporaries(folder, RUN_FILES):
            print(f"removed {path}, left by a killed write", file=sys.stderr)
        if not resume:
            _check_empty(folder)
        yield folder


# ------------------------------------------------------------- the settings it holds
@dataclass(frozen=True)
class RestartsFile:
    """``OUT/restarts.json`` of a restarted run: its settings, and the content hashes of
    its world files (`worldset.world_files`; None in files written before they were)."""

    config: RunConfig
    world_files: dict | None = None

    def save_text(self) -> str:
        return json.dumps({"config": self.config.to_dict(), "world_files": self.world_files},
                          indent=2)


def read_restarts_file(folder: Path) -> RestartsFile:
    """Read and check ``folder/restarts.json``; ConfigError names the file and field."""
    path = Path(folder) / RESTARTS_FILE
    what = "expected the JSON a restarted run writes"
    if not path.is_file():  # a FIFO would block the read forever
        raise ConfigError(f"{path}: {what}, got something that is not a file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: {what} ({exc})") from None
    data = strict_json.parse_run_file(text, path, what)
    if not isinstance(data, dict) or "config" not in data:
        raise ConfigError(f"{path}: expected an object with 'config'")
    unknown = sorted(set(data) - {"config", "world_files"})
    if unknown:
        raise ConfigError(f"{path}: unknown field {unknown[0]!r}")
    try:
        check_world_files_record(data.get("world_files"))
        return RestartsFile(RunConfig.from_dict(data["config"]), data.get("world_files"))
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def saved_config(folder: Path) -> RunConfig:
    """The settings of the run in ``folder``: a restarted run's, or a plain run's checkpoint."""
    if not (Path(folder) / RESTARTS_FILE).exists():
        return Checkpoint.load(Path(folder)).config
    return read_restarts_file(folder).config


def resumed_config(saved: RunConfig, asked: RunConfig | None, generation: int) -> RunConfig:
    """The settings a resumed run continues with: its own, or an explicit extension to at
    least ``generation`` generations.

    Raises:
        SettingsChanged: ``asked`` differs from ``saved`` in anything but generations.
    """
    if asked is None:
        return saved
    changed = [f.name for f in fields(RunConfig) if f.name != "generations"
               and getattr(asked, f.name) != getattr(saved, f.name)]
    if changed:
        name = changed[0]
        raise SettingsChanged(name, getattr(saved, name), getattr(asked, name))
    if asked.generations < generation:
        raise ConfigError(f"generations: the run already has {generation} generations; "
                          f"expected at least that, got {asked.generations}")
    return asked
