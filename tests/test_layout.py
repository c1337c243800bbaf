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
            "'evolution.launch'")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_the_evaluate_function_is_no_module_name():
    # evolution.evaluate is a function; its module is evolution.evaluator, so that no
    # import of a submodule can rebind the package's name (issue 24)
    code = ("import importlib.util, evolution, evolution.evaluator, types; "
            "from evolution import evaluate; "
            "assert evaluate is evolution.evaluate and callable(evaluate); "
            "assert not isinstance(evaluate, types.ModuleType); "
            "assert evaluate.__module__ == 'evolution.evaluator'; "
            "assert importlib.util.find_spec('evolution.evaluate') is None")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_no_public_name_is_exported_twice_with_two_meanings():
    seen: dict[str, object] = {}
    for name in ("khepsim", "controllers", "controllers.analysis", "evolution",
                 "evolution.methods"):
        module = importlib.import_module(name)
        for attr in module.__all__:
            obj = getattr(module, attr)
            if attr in seen:
                assert seen[attr] is obj, f"{attr} means two things ({name})"
            seen[attr] = obj


@pytest.mark.parametrize("package", ["khepsim", "controllers", "controllers.analysis",
                                     "evolution", "evolution.methods"])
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


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imported_modules(path: Path, modules: set[str]) -> set[str]:
    """The modules of ``modules`` that ``path`` imports anywhere in it (at the top, inside
    a function, under TYPE_CHECKING), relative or absolute; ``from pkg import name``
    counts as importing ``pkg.name`` when that is a module, else ``pkg``."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package.split(".")[:len(package.split(".")) - node.level + 1] \
                if node.level else []
            base_name = ".".join(base + ([node.module] if node.module else []))
            targets = [f"{base_name}.{a.name}" if f"{base_name}.{a.name}" in modules
                       else base_name for a in node.names]
        else:
            continue
        for target in targets:
            while target and target not in modules:
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


def _import_graph(package: str) -> dict[str, set[str]]:
    """Module -> the modules of ``package`` it imports (imports go one way between the
    packages, `test_imports_go_one_way`: a cycle lies within one package)."""
    paths = sorted((ROOT / package).rglob("*.py"))
    modules = {_module_name(p) for p in paths}
    return {_module_name(p): _imported_modules(p, modules) for p in paths}


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph`` (module -> the modules it imports), or None."""
    done: set[str] = set()
    for root in sorted(graph):
        if root in done:
            continue
        stack, path = [(root, iter(sorted(graph[root])))], [root]
        while stack:
            node, children = stack[-1]
            child = next(children, None)
            if child is None:
                done.add(node)
                stack.pop()
                path.pop()
            elif child in path:
                return path[path.index(child):] + [child]
            elif child not in done:
                stack.append((child, iter(sorted(graph[child]))))
                path.append(child)
    return None


def test_the_cycle_finder_sees_a_deferred_import():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None
    graph = _import_graph("evolution")
    assert "evolution.restarts" in graph["evolution.launch"], "the graph misses imports"
    assert "evolution.runner" in graph["evolution.restarts"]
    # the single run knows neither the restarts nor the choice between them
    assert not {"evolution.restarts", "evolution.launch"} & graph["evolution.runner"]
    assert "evolution.pareto" in graph["evolution.archive"]  # imported inside a function


@pytest.mark.parametrize("package", [
    "evolution",
    "controllers",
    "khepsim",
])
def test_no_module_is_in_an_import_cycle(package):
    """No module imports, even inside a function, a module that imports it back."""
    cycle = _cycle(_import_graph(package))
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


#: Calls that load a file as a module or make a folder importable: a script or a test
#: that needs them is reaching into a script instead of a package.
_PATH_LOADERS = {"spec_from_file_location", "SourceFileLoader", "run_path"}


def _script_misuse(path: Path, scripts: set[str]) -> list[str]:
    """What in ``path`` imports a script by its bare name, names the scripts/ module
    path, loads a file as a module, or edits sys.path (line: what)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        for name in names:
            if name.split(".")[0] in scripts | {"scripts"}:
                found.append(f"{node.lineno}: imports {name}")
        if isinstance(node, ast.Call):
            f = node.func
            called = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
            if called in _PATH_LOADERS:
                found.append(f"{node.lineno}: {called}(...)")
            if (isinstance(f, ast.Attribute) and isinstance(f.value, ast.Attribute)
                    and f.value.attr == "path" and getattr(f.value.value, "id", "") == "sys"):
                found.append(f"{node.lineno}: sys.path.{f.attr}(...)")
    return found


def test_no_script_imports_another_and_no_test_imports_a_script():
    """Scripts call only the packages' public API and tests import only packages: what a
    test or several scripts need lives in a package (a test may still run a script as
    a command)."""
    scripts = sorted((ROOT / "scripts").glob("*.py"))
    names = {p.stem for p in scripts}
    tests = sorted((ROOT / "tests").glob("*.py"))
    wrong = [f"{p.relative_to(ROOT)}:{what}" for p in scripts + tests
             for what in _script_misuse(p, names)]
    assert not wrong, "\n".join(wrong)


def test_the_script_check_finds_a_script_import(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("import sys\nimport section6_measure as ms\nfrom scripts.x import y\n"
                   "sys.path.insert(0, 'scripts')\n"
                   "importlib.util.spec_from_file_location('m', 'scripts/m.py')\n")
    assert _script_misuse(bad, {"section6_measure"}) == [
        "2: imports section6_measure", "3: imports scripts.x", "4: sys.path.insert(...)",
        "5: spec_from_file_location(...)"]


def test_ci_runs_exactly_the_readmes_test_command():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8").strip().splitlines()[-1]
    assert "pytest" in ci and f"    {ci}\n" in readme, (ci, "is not the README's command")
