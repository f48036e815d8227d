"""juggler: the juggling robot of Aboaf, Drucker & Atkeson (1989) in MuJoCo.

Layout (the halves of the design, see docs/DESIGN.md):

- ``juggler.world``       the simulated lab: MuJoCo model, cameras, world files, ground truth
- ``juggler.robot``       the controller: the paper's seven models and the juggling loop
- ``juggler.learning``    task-level learners that refine the aim from the robot's own records
- ``juggler.experiments`` the paper's protocol, the drop test, benchmarks, the report
- ``juggler.cli``         the ``juggler`` command
"""

import os as _os

from juggler import numerics as _numerics

# Before anything imports NumPy: its libraries choose their machine code as they load.
_numerics.pin()


def choose_headless_gl() -> None:
    """Without a screen (no ``DISPLAY`` or ``WAYLAND_DISPLAY``), name EGL as MuJoCo's OpenGL
    backend unless ``MUJOCO_GL`` is set: MuJoCo picks it when first imported, and juggler
    imports it (the world does). Called as juggler loads, so the command line and the Python
    API (``env.render()``, videos) render headless alike. It only names the backend: nothing
    needs OpenGL unless it renders."""
    if not (_os.environ.get("DISPLAY") or _os.environ.get("WAYLAND_DISPLAY")):
        _os.environ.setdefault("MUJOCO_GL", "egl")


choose_headless_gl()

__version__ = "0.1.0"


def software_versions() -> dict[str, str]:
    """The versions an output's numbers depend on, recorded beside them: juggler; MuJoCo (the
    physics, to the bit); NumPy and SciPy (the learners' sums, the bootstrap intervals);
    Python; and the machine code NumPy's libraries run (``blas_kernel``, ``numpy_simd``:
    :mod:`juggler.numerics`). Same seed, same numbers holds where all of them agree."""
    import platform

    import mujoco
    import numpy
    import scipy

    return {"juggler": __version__, "mujoco": mujoco.__version__, "numpy": numpy.__version__,
            "scipy": scipy.__version__, "python": platform.python_version(),
            **_numerics.in_use()}
