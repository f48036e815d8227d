"""The two halves stay apart. The robot cannot reach the world's ground truth: it imports no
``juggler.world`` module, directly or through what it imports, and its port offers exactly the
RobotPort methods. The world, in turn, imports nothing of the robot, the learners or the
experiments: it is the lab, and would be the same lab for any controller."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import juggler
from juggler.interface import RobotPort
from juggler.world.lab import Lab, LabPort
from juggler.world.params import load_world

PACKAGE_DIR = Path(juggler.__file__).parent
SHARED = ("juggler.interface", "juggler.geometry", "juggler.validation", "juggler.task",
          "juggler.seeding")
"""Modules of neither half: the port's types, the frames and nominal design values, the
argument checks, the task's layout and the seeds' children."""
ROBOT_ALLOWED = (*SHARED, "juggler.learning", "juggler.robot")
"""The juggler modules the robot may import (with their submodules)."""
WORLD_FORBIDDEN = ("juggler.robot", "juggler.learning", "juggler.experiments", "juggler.cli")
"""What the world must never import (with their submodules)."""
DYNAMIC_IMPORTS = {"import_module", "__import__", "find_spec", "spec_from_file_location"}


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE_DIR.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(source: str, module: str, is_package: bool) -> set[str]:
    """Absolute names of every module an import statement of ``source`` may load, plus the
    string arguments of dynamic-import calls (importlib.import_module, __import__)."""
    package = module if is_package else module.rpartition(".")[0]
    names: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base_parts = package.split(".")
                base_parts = base_parts[:len(base_parts) - (node.level - 1)]
                base = ".".join(base_parts + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            names.add(base)
            # ``from juggler import world`` imports the submodule juggler.world
            names.update(f"{base}.{alias.name}" for alias in node.names if alias.name != "*")
        elif isinstance(node, ast.Call):
            func = node.func
            called = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            if called in DYNAMIC_IMPORTS:
                names.update(arg.value for arg in node.args
                             if isinstance(arg, ast.Constant) and isinstance(arg.value, str))
    return names


def _juggler_imports(path: Path) -> set[str]:
    module = _module_name(path)
    names = _imports(path.read_text(encoding="utf-8"), module, path.name == "__init__.py")
    return {n for n in names if n == "juggler" or n.startswith("juggler.")}


def _file_of(module: str) -> Path | None:
    rel = Path(*module.split(".")[1:])
    for candidate in (PACKAGE_DIR / rel / "__init__.py", (PACKAGE_DIR / rel).with_suffix(".py")):
        if candidate.is_file():
            return candidate
    return None  # a name imported from a module, not a module


def _within(name: str, packages: tuple[str, ...]) -> bool:
    return any(name == a or name.startswith(a + ".") for a in packages)


def _is_world(name: str) -> bool:
    return _within(name, ("juggler.world",))


def _allowed(name: str) -> bool:
    # bare "juggler" is the base of ``from juggler import geometry``; its __init__ imports
    # nothing (the transitive test follows it)
    return name == "juggler" or _within(name, ROBOT_ALLOWED)


def _robot_modules() -> list[Path]:
    return sorted((PACKAGE_DIR / "robot").rglob("*.py"))


def test_isolation_robot_package_exists_with_modules() -> None:
    modules = _robot_modules()
    assert (PACKAGE_DIR / "robot" / "__init__.py").is_file()
    assert [p for p in modules if p.name != "__init__.py"], "juggler.robot has no modules"


@pytest.mark.parametrize("path", _robot_modules(), ids=lambda p: p.name)
def test_isolation_robot_module_imports_only_allowed(path: Path) -> None:
    """Each robot module imports juggler only through interface, geometry, learning and the
    robot package itself, never juggler.world (any submodule)."""
    bad = sorted(n for n in _juggler_imports(path) if _is_world(n) or not _allowed(n))
    assert not bad, f"{_module_name(path)} imports {bad}"


def _first_forbidden_reached(start: list[str], forbidden) -> tuple[list[str] | None, set[str]]:
    """Follow imports (and parent packages, which run first) from the ``start`` modules.
    Returns the import chain to the first module for which ``forbidden(name)`` holds (None if
    there is none) and every module seen."""
    parents: dict[str, str] = {}
    todo = list(start)
    seen = set(todo)
    while todo:
        module = todo.pop()
        path = _file_of(module)
        if path is None:
            continue
        candidates = set(_juggler_imports(path))
        parts = module.split(".")
        candidates.update(".".join(parts[:i]) for i in range(1, len(parts)))  # parents run
        for name in sorted(candidates):
            if forbidden(name):
                chain = [name, module]
                while chain[-1] in parents:
                    chain.append(parents[chain[-1]])
                return chain, seen
            if name not in seen:
                seen.add(name)
                parents[name] = module
                todo.append(name)
    return None, seen


def test_isolation_robot_cannot_reach_world_transitively() -> None:
    """Following imports (and parent packages) from every robot module never reaches
    juggler.world: what the robot may import does not hand the world over either."""
    chain, seen = _first_forbidden_reached([_module_name(p) for p in _robot_modules()],
                                           _is_world)
    assert chain is None, "robot reaches the world: " + " <- ".join(chain or [])
    assert "juggler.interface" in seen or "juggler.geometry" in seen  # the walk did walk


def _world_modules() -> list[Path]:
    return sorted((PACKAGE_DIR / "world").rglob("*.py"))


def _is_world_forbidden(name: str) -> bool:
    return _within(name, WORLD_FORBIDDEN)


@pytest.mark.parametrize("path", _world_modules(), ids=lambda p: p.name)
def test_isolation_world_module_imports_no_robot_learning_or_experiments(path: Path) -> None:
    """Each world module imports juggler only through the shared modules and the world
    itself: never the robot, the learners, the experiments or the command line."""
    bad = sorted(n for n in _juggler_imports(path)
                 if _is_world_forbidden(n) or not (n == "juggler" or _is_world(n)
                                                   or _within(n, SHARED)))
    assert not bad, f"{_module_name(path)} imports {bad}"


def test_isolation_world_cannot_reach_robot_transitively() -> None:
    """Following imports from every world module never reaches the robot, the learners or
    the experiments: the shared modules do not bring them in either."""
    chain, seen = _first_forbidden_reached([_module_name(p) for p in _world_modules()],
                                           _is_world_forbidden)
    assert chain is None, "world reaches " + " <- ".join(chain or [])
    assert {"juggler.world.lab", "juggler.world.physics", "juggler.geometry"} <= seen


def test_isolation_import_checker_catches_robot_imports_in_the_world() -> None:
    """The checker on the world's side: each way of importing the other half is seen."""
    sources = [
        "from juggler.robot.vision import centroid_px",
        "import juggler.learning",
        "from juggler import experiments",
        "from ..robot import vision",
        "def f():\n    from juggler.experiments.runner import run_episode",
    ]
    for source in sources:
        names = _imports(source, "juggler.world.camera", is_package=False)
        assert any(_is_world_forbidden(n) for n in names), source
    ok = _imports("from juggler import geometry\nfrom . import params",
                  "juggler.world.camera", is_package=False)
    assert not any(_is_world_forbidden(n) for n in ok)


def test_isolation_import_checker_catches_world_imports() -> None:
    """The checker itself: each way of importing the world is seen."""
    sources = [
        "import juggler.world.ground_truth",
        "import juggler.world.lab as lab",
        "from juggler.world.lab import Lab",
        "from juggler.world import ground_truth",
        "from juggler import world",
        "from .. import world",
        "from ..world.camera import TrueCamera",
        "import importlib\nimportlib.import_module('juggler.world.lab')",
        "def f():\n    from juggler.world.params import load_world",
    ]
    for source in sources:
        names = _imports(source, "juggler.robot.controller", is_package=False)
        assert any(_is_world(n) for n in names), source
    ok = _imports("from juggler import geometry\nfrom ..learning import HitRecord\n"
                  "from . import trajectory", "juggler.robot.controller", is_package=False)
    assert not any(_is_world(n) for n in ok)
    assert {"juggler.geometry", "juggler.learning", "juggler.robot.trajectory"} <= ok


def _public(names) -> set[str]:
    return {n for n in names if not n.startswith("_")}


def test_isolation_lab_port_exposes_only_robot_port() -> None:
    """LabPort's public attributes are exactly RobotPort's: frames, encoders, servo
    references and time; nothing of the lab behind it."""
    protocol = _public(vars(RobotPort))
    assert protocol == {"control_period_s", "tick", "read_encoders", "schedule", "advance",
                        "advance_until_frame"}
    assert _public(dir(LabPort)) == protocol
    port = Lab(load_world("ideal")).port
    assert _public(dir(port)) == protocol
    assert not hasattr(port, "__dict__")  # __slots__: nothing else can be hung on it
