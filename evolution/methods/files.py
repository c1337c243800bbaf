"""Files of trained controllers: JSON objects whose field "controller" names the kind.

``{"controller": "mlp", ...}`` (`mlp.MLPController`: CMA-ES's and PPO's) and
``{"controller": "neat", ...}`` (`neat_net.NEATController`). `load_method_controller` is
registered as a ``khepsim.controllers`` loader, so every command that takes a controller
takes these files.
"""

from __future__ import annotations

import importlib
import json
from pathlib import Path

#: Each kind's class (module, name); its ``from_json(data)`` reads the file's object.
KINDS = {"mlp": (".mlp", "MLPController"), "neat": (".neat_net", "NEATController")}


def load_method_controller(spec: str | Path):
    """The controller of a trained-controller file.

    Raises:
        FileNotFoundError: ``spec`` is no such file, or not one of these (another loader's).
        ValueError: it is one of these and is bad; the message names the file and field.
    """
    path = Path(spec)
    if path.suffix != ".json" or not path.is_file():
        raise FileNotFoundError(f"{spec}: not a trained-controller file")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        raise FileNotFoundError(f"{spec}: not a trained-controller file") from None
    if not isinstance(data, dict) or "controller" not in data:
        raise FileNotFoundError(f"{spec}: not a trained-controller file")
    kind = data["controller"]
    if kind not in KINDS:
        raise ValueError(f"{spec}: $.controller: expected one of {sorted(KINDS)}, got {kind!r}")
    module, name = KINDS[kind]
    cls = getattr(importlib.import_module(module, __package__), name)
    try:
        return cls.from_json(data)
    except ValueError as exc:
        raise ValueError(f"{spec}: {exc}") from None
