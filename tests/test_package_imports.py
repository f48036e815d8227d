"""Every module of the package imports on its own, first, in a fresh interpreter state.

An import cycle shows only when the modules are imported in a certain order: the test suite
imports ``juggler`` first, so a module that fails when it is the first one imported (a user's
``from juggler.robot.sensitivity import model_jacobian`` in a new session) would go unseen.
"""

from __future__ import annotations

import pkgutil
import subprocess
import sys

import juggler

# One interpreter for all modules: before each import every juggler module is forgotten, so
# each one is the first; the third-party libraries stay loaded (they are not under test).
PROBE = """
import importlib, sys
failed = []
for name in sys.argv[1:]:
    for loaded in [m for m in sys.modules if m == "juggler" or m.startswith("juggler.")]:
        del sys.modules[loaded]
    try:
        importlib.import_module(name)
    except Exception as error:
        failed.append(f"{name}: {type(error).__name__}: {error}")
print("\\n".join(failed))
"""


def test_every_module_imports_first() -> None:
    names = [info.name for info in pkgutil.walk_packages(juggler.__path__, "juggler.")]
    assert "juggler.robot.sensitivity" in names and len(names) > 50
    probe = subprocess.run([sys.executable, "-c", PROBE, *names], capture_output=True,
                           text=True, check=True, timeout=300)
    assert probe.stdout.strip() == ""


def test_python_dash_m_runs_the_command_line() -> None:
    """``python -m juggler`` is the ``juggler`` command (for an environment without the
    script on its PATH), under the same name in its help."""
    done = subprocess.run([sys.executable, "-m", "juggler", "params", "--help"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("Usage: juggler params")
