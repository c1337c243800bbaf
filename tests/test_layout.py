"""The layout's promises: each name means one thing, each package imports one way."""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

from evolution import ConfigError, RunConfig

ROOT = Path(__file__).resolve().parents[1]
#: Which package may import which: khepsim knows nothing of the others, controllers
#: nothing of evolution.
ALLOWED = {"khepsim": {"khepsim"}, "controllers": {"khepsim", "controllers"},
           "evolution": {"khepsim", "controllers", "evolution"}}


def _imported_packages(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module.split(".")[0])
    return found & set(ALLOWED)


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_imports_go_one_way(package):
    for path in sorted((ROOT / package).rglob("*.py")):
        wrong = _imported_packages(path) - ALLOWED[package]
        assert not wrong, f"{path.relative_to(ROOT)} imports {sorted(wrong)}"


def test_importing_the_command_module_keeps_the_library_call():
    # evolution.run is the command's module; the library call has its own name, so
    # importing the one cannot rebind the other
    code = ("import evolution, evolution.run, types; "
            "assert isinstance(evolution.run, types.ModuleType); "
            "assert callable(evolution.evolve) and evolution.evolve.__module__ == "
            "'evolution.runner'")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_no_public_name_is_exported_twice_with_two_meanings():
    seen: dict[str, object] = {}
    for name in ("khepsim", "controllers", "controllers.analysis", "evolution"):
        module = importlib.import_module(name)
        for attr in module.__all__:
            obj = getattr(module, attr)
            if attr in seen:
                assert seen[attr] is obj, f"{attr} means two things ({name})"
            seen[attr] = obj


@pytest.mark.parametrize("package", ["khepsim", "controllers", "controllers.analysis",
                                     "evolution"])
def test_public_api_is_listed_sorted_and_resolves(package):
    module = importlib.import_module(package)
    names = list(module.__all__)
    assert names == sorted(names, key=lambda n: (not n.isupper(), n)), package
    assert "Public API" in module.__doc__
    for name in names:
        getattr(module, name)


@pytest.mark.parametrize("change", [{"population": 0}, {"steps": -5}, {"aggregate": "max"},
                                    {"worlds": []}])
def test_config_from_a_dict_is_validated(change):
    data = {**RunConfig().to_dict(), **change}
    with pytest.raises(ConfigError):
        RunConfig.from_dict(data)
