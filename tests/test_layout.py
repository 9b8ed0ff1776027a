"""The map of docs/development.md holds: every import of the installed packages (lazy ones inside functions included)
points down a floor or stays in its package, and no modules import each other in a circle. Read from the source
with ``ast``; nothing is imported."""

from __future__ import annotations

import ast
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FLOORS = {
    "wmr_gym": 0,  # the environment
    "wmr_files": 0,  # the files the commands write, beside the environment
    "wmr_baselines": 1,  # the control laws
    "wmr_train": 2,  # learning
    "wmr_bench": 3,  # the benchmark: engine, episodes, statistics, reports, tuning
    "wmr_cli": 4,  # the wmr command
}
"""Package -> floor (docs/development.md, "The map"). A package imports only packages of lower floors; two packages of
one floor do not import each other."""


def package_folders() -> dict[str, Path]:
    """The installed packages and their folders, from pyproject.toml ([tool.setuptools] packages and package-dir)."""
    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    return {name: ROOT / setuptools.get("package-dir", {}).get(name, name) for name in setuptools["packages"]}


def module_sources(folders: dict[str, Path]) -> dict[str, str]:
    """Dotted module name -> its source, for every .py file of the packages."""
    sources = {}
    for package, folder in folders.items():
        for path in sorted(folder.rglob("*.py")):
            parts = [package, *path.relative_to(folder).with_suffix("").parts]
            if parts[-1] == "__init__":
                parts.pop()
            sources[".".join(parts)] = path.read_text(encoding="utf-8")
    return sources


def imports(sources: dict[str, str]) -> dict[str, set[str]]:
    """Module -> the modules of ``sources`` it imports anywhere in its body (the longest known prefix of each name;
    ``from package import module`` counts as the module)."""
    found: dict[str, set[str]] = {}
    for name, source in sources.items():
        is_package = any(other.startswith(name + ".") for other in sources) or name.count(".") == 0
        targets: set[str] = set()
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parent = name.split(".")[: len(name.split(".")) - node.level + (1 if is_package else 0)]
                    base = ".".join([*parent, base] if base else parent)
                names = [base, *(f"{base}.{alias.name}" for alias in node.names)]
            else:
                continue
            for target in names:
                while target and target not in sources:
                    target = target.rpartition(".")[0]
                if target and target != name and not name.startswith(target + "."):
                    targets.add(target)
        found[name] = targets
    return found


def upward(edges: dict[str, set[str]], floors: dict[str, int]) -> list[str]:
    """Each import of a package by one of its floor or below, as ``a -> b``."""
    package = lambda module: module.partition(".")[0]  # noqa: E731
    return sorted(f"{a} -> {b}" for a, targets in edges.items() for b in targets
                  if package(a) != package(b) and floors[package(b)] >= floors[package(a)])  # fmt: skip


def circles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(module: str) -> None:
        index[module] = low[module] = len(index)
        stack.append(module)
        on_stack.add(module)
        for target in sorted(edges.get(module, ())):
            if target not in index:
                visit(target)
                low[module] = min(low[module], low[target])
            elif target in on_stack:
                low[module] = min(low[module], index[target])
        if low[module] == index[module]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == module:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for module in sorted(edges):
        if module not in index:
            visit(module)
    return found


@pytest.fixture(scope="module")
def edges() -> dict[str, set[str]]:
    return imports(module_sources(package_folders()))


def test_every_installed_package_has_a_floor():
    assert set(package_folders()) == set(FLOORS)


def test_no_import_runs_up_a_floor_or_across_one(edges):
    assert upward(edges, FLOORS) == []


def test_no_modules_import_each_other_in_a_circle(edges):
    assert circles(edges) == []


def test_the_map_reads_the_imports_the_layout_relies_on(edges):
    """The reader sees lazy imports, relative ones and ``from package import module``: the edges the layout is made of."""
    assert "wmr_train.cli" in edges["wmr_cli.wmr"]  # lazy, inside main
    assert "wmr_bench.seeds" in edges["wmr_cli.wmr"]
    assert "wmr_files.provenance" in edges["wmr_cli.front"]  # from wmr_files import provenance
    assert "wmr_gym.fingerprint" in edges["wmr_baselines.tuned"]


def test_a_synthetic_upward_import_and_a_circle_are_caught():
    """The same functions, fed a made-up tree: a law importing the command, lazily, and two modules importing each other."""
    sources = {
        "wmr_gym": "", "wmr_gym.env": "from . import reward\n", "wmr_gym.reward": "from wmr_gym.env import X\n",
        "wmr_baselines": "", "wmr_baselines.fsmc": "def build():\n    from wmr_cli.wmr import main\n",
        "wmr_files": "import wmr_gym.env\n", "wmr_cli": "", "wmr_cli.wmr": "",
    }  # fmt: skip
    edges = imports(sources)
    assert upward(edges, FLOORS) == ["wmr_baselines.fsmc -> wmr_cli.wmr", "wmr_files -> wmr_gym.env"]
    assert circles(edges) == [["wmr_gym.env", "wmr_gym.reward"]]
    assert upward(imports({"wmr_cli.wmr": "import wmr_gym\n", "wmr_gym": ""}), FLOORS) == []  # down is allowed
