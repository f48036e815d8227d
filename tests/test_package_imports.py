"""Every module of the package imports on its own, first, in a fresh interpreter state.

An import cycle shows only when the modules are imported in a certain order: the test suite
imports ``juggler`` first, so a module that fails when it is the first one imported (a user's
``from juggler.robot.sensitivity import model_jacobian`` in a new session) would go unseen.
"""

from __future__ import annotations

import pkgutil
import signal
import subprocess
import sys

import pytest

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


def test_ctrl_c_while_the_command_line_imports_is_one_line(monkeypatch, capsys) -> None:
    """A Ctrl-C in the first few tenths of a second, while ``juggler.cli`` was still being
    imported, printed an import traceback: it now ends in one line, status 130."""
    import builtins

    from juggler.__main__ import run

    real_import = builtins.__import__

    def interrupted_import(name, *args, **kwargs):
        if name == "juggler.cli":
            raise KeyboardInterrupt
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", interrupted_import)
    with pytest.raises(SystemExit) as exited:
        run()
    assert exited.value.code == 130
    assert capsys.readouterr().err == "juggler: interrupted while starting; nothing was run\n"


CLEAN_UP_INTERRUPTED = """
import atexit, os, signal, sys, time
from juggler.__main__ import run
# An exit handler that is interrupted, as joblib's worker shut-down may be by a late Ctrl-C.
atexit.register(lambda: (os.kill(os.getpid(), signal.SIGINT), time.sleep(5)))
sys.argv = ["juggler", "params", "--help"]
run()
"""


def test_ctrl_c_after_the_command_returned_ends_it_without_a_traceback() -> None:
    """Once the command has returned there is nothing left to keep: a Ctrl-C during the
    interpreter's clean-up ends the process by the signal (it printed a traceback from an
    exit handler)."""
    done = subprocess.run([sys.executable, "-c", CLEAN_UP_INTERRUPTED], capture_output=True,
                          text=True, timeout=120)
    assert done.stdout.startswith("Usage: juggler params")
    assert done.returncode == -signal.SIGINT, done.stderr
    assert "Traceback" not in done.stderr and "KeyboardInterrupt" not in done.stderr


def test_the_juggler_script_is_the_entry_that_guards_ctrl_c() -> None:
    from importlib.metadata import entry_points

    (script,) = [e for e in entry_points(group="console_scripts") if e.name == "juggler"]
    assert script.value == "juggler.__main__:run"
