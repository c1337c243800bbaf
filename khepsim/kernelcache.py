"""Where numba caches the compiled kernels, and whether that cache is cold.

numba chooses a cache folder for each function when it is decorated
(``numba.njit(cache=True)`` builds a ``numba.core.caching.FunctionCache``): the folder
``NUMBA_CACHE_DIR`` names, else ``__pycache__`` beside the source, else the user-wide
``~/.cache/numba`` (``XDG_CACHE_HOME``), the first in which it can create a file. Where
none is writable (a read-only checkout and home, as in some containers) it raises
RuntimeError at decoration, which is at ``import khepsim``. `cache_allowed` asks numba
the same question first and, when the answer is no, points numba at a private temporary
folder (``NUMBA_CACHE_DIR`` semantics: set in this process and inherited by its workers),
or turns caching off if not even that can be written; either way it says so once on
stderr.

`is_cold` and `load_cached` read a function's cache index (``NAME-LINE.pyXY.nbi``
beside its data files), through numba internals that are guarded: if they change, the
cache counts as warm and nothing is preloaded.
"""

from __future__ import annotations

import inspect
import os
import sys
import tempfile
from pathlib import Path

_decided: dict[str, bool] = {}  # source file -> whether its functions may be cached
_said: set[str] = set()  # notices printed in this process


def say_once(key: str, message: str, log=None) -> None:
    """Print ``message`` on ``log`` (default: sys.stderr) once per process and key."""
    if key in _said:
        return
    _said.add(key)
    print(message, file=log if log is not None else sys.stderr, flush=True)


def _numba_finds_folder(fn) -> bool:
    """Whether numba finds a writable cache folder for ``fn``, as njit(cache=True) will."""
    from numba.core.caching import FunctionCache

    try:
        FunctionCache(fn)  # what Dispatcher.enable_caching builds; it tests writability
    except RuntimeError:  # "cannot cache function ...: no locator available"
        return False
    return True


def _private_temp_folder() -> Path | None:
    """A cache folder only this user can write in the temporary folder, or None.

    Cached code is loaded with pickle, so a folder another user could write to would let
    them run code in this process: a folder of someone else's, or open to others, is not
    reused (a fresh one is made).
    """
    user = os.getuid() if hasattr(os, "getuid") else os.getpid()
    folder = Path(tempfile.gettempdir()) / f"khepsim-numba-cache-{user}"
    try:
        folder.mkdir(mode=0o700, exist_ok=True)
        info = folder.lstat()
        owned = not hasattr(os, "getuid") or info.st_uid == os.getuid()
        if not (owned and folder.is_dir() and not folder.is_symlink()
                and not info.st_mode & 0o022):
            folder = Path(tempfile.mkdtemp(prefix="khepsim-numba-cache-"))
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return None
    return folder


def _use_folder(folder: Path) -> None:
    """Make numba cache every function decorated from now on in ``folder``."""
    from numba.core import config

    os.environ["NUMBA_CACHE_DIR"] = str(folder)  # worker processes inherit it
    config.reload_config()  # numba reads its settings from the environment


def cache_allowed(fn) -> bool:
    """Whether ``fn`` can be compiled with ``cache=True``; decided once per source file.

    Where numba finds no writable cache folder, caches in a private temporary folder
    instead (and says so once on stderr); where that fails too, returns False (compiled
    code then lasts only as long as the process; said once too).
    """
    source = inspect.getfile(fn)
    if source not in _decided:
        _decided[source] = _numba_finds_folder(fn) or _fall_back(fn, source)
    return _decided[source]


def _fall_back(fn, source: str) -> bool:
    """Point numba at a private temporary folder; False if there is none to use."""
    where = Path(source).parent / "__pycache__"
    folder = _private_temp_folder()
    if folder is not None:
        _use_folder(folder)
        if _numba_finds_folder(fn):
            say_once("cache", f"khepsim: cannot write numba's cache of the compiled kernel in "
                     f"{where} or the user's cache folder; caching it in {folder} instead "
                     f"(set NUMBA_CACHE_DIR to choose a folder)")
            return True
    say_once("cache", f"khepsim: no writable folder to cache the compiled kernel in ({where}, "
             f"the user's cache folder, the temporary folder): every process compiles it "
             f"anew (set NUMBA_CACHE_DIR to a writable folder)")
    return False


def _index(dispatcher) -> list | None:
    """The signatures numba's cache holds for ``dispatcher`` and this machine's code
    generator (empty: cold or stale), or None where that cannot be known (no cache,
    or numba's internals changed)."""
    try:
        index = dispatcher._cache._cache_file._load_index()  # {} if missing or stale
        magic = dispatcher.targetctx.codegen().magic_tuple()
    except Exception:  # numba internals: any change means "unknown"
        return None
    return [key[0] for key in index if key[1] == magic]


def is_cold(dispatcher) -> bool:
    """Whether ``dispatcher`` has nothing usable in numba's cache (first run, source
    changed, another numba or CPU): its first call compiles, for seconds."""
    signatures = _index(dispatcher)
    return signatures is not None and not signatures


def load_cached(dispatcher) -> None:
    """Load every signature numba's cache holds for ``dispatcher`` (milliseconds each),
    so that the calling process, and workers forked from it, need not."""
    for signature in _index(dispatcher) or ():
        try:
            dispatcher.compile(signature)
        except Exception:  # a stale entry: the first call compiles it
            pass


def cache_folder(dispatcher) -> str | None:
    """The folder numba caches ``dispatcher`` in, or None if it is not cached."""
    try:
        return str(dispatcher.stats.cache_path)
    except Exception:  # no cache, or numba internals changed
        return None
