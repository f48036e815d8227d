"""Shared test setup.

MuJoCo picks its OpenGL backend when it is first imported, so ``MUJOCO_GL`` has to be set
before any test module imports ``mujoco`` (through ``juggler.world``). EGL renders headless;
the renderer tests skip with a reason when no context can be made. ``setdefault`` keeps a
backend chosen by the caller.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")
