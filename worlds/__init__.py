"""The shipped world files (JSON, millimetres; format in docs/worlds.md).

``training`` (the paper's Fig. 11 kind), ``training_hard`` (a harder one: longer,
fewer gates, dead-end spurs; scripts/make_training_hard.py), ``new1`` and ``new2``
(unseen layouts of the same difficulty, Fig. 26), and small test worlds ``arena``,
``corridor``, ``corner`` and their 90 mm versions ``corridor_narrow`` and
``corner_narrow`` (both walls in the side sensors' range).
Load one with ``khepsim.worldfile.load_world(worlds.path("training"))``.

``worlds/micromouse/`` holds micromouse maze text files (not world files; source and
licence in its README.md), listed by `micromouse_mazes` and imported with
``khepsim.micromouse.from_micromouse``.
"""

from __future__ import annotations

import os
from pathlib import Path

FOLDER = Path(__file__).resolve().parent
#: The shipped micromouse maze text files (worlds/micromouse/README.md).
MICROMOUSE_FOLDER = FOLDER / "micromouse"


def micromouse_mazes() -> list[Path]:
    """The shipped micromouse maze files (``*.txt``), sorted by name."""
    return sorted(MICROMOUSE_FOLDER.glob("*.txt"))


def names() -> list[str]:
    """Names of the shipped worlds, sorted."""
    return sorted(p.stem for p in FOLDER.glob("*.json"))


def path(name: str) -> Path:
    """Path of the shipped world ``name`` (for example ``"training"``; ``.json`` optional).

    Raises:
        FileNotFoundError: if there is no such world; the message lists the available names.
    """
    stem = name[:-5] if name.endswith(".json") else name
    p = FOLDER / f"{stem}.json"
    if "/" in stem or "\\" in stem or not p.is_file():
        raise FileNotFoundError(f"no shipped world {name!r} in {FOLDER}; available: "
                                f"{', '.join(names())}")
    return p


def resolve(spec: str | os.PathLike) -> Path:
    """A world file to read for ``spec``: the file itself if it exists, else the shipped
    world it names ("training", or "worlds/training.json" from any working folder).

    Anything else comes back unchanged, for the loader to report as missing.
    """
    p = Path(spec)
    if p.is_file():
        return p
    named = len(p.parts) == 1 or (len(p.parts) == 2 and p.parts[0] == "worlds")
    if named and p.suffix in ("", ".json"):
        try:
            return path(p.name)
        except FileNotFoundError:
            pass
    return p
