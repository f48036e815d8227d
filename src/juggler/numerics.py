"""The machine code juggler's floating-point numbers come from, pinned to what x86-64-v3 runs.

Same seed, same numbers needs more than the same versions. Two of the libraries choose
their machine code at run time from the CPU, and each choice rounds differently:

- OpenBLAS (NumPy's and SciPy's, built with ``DYNAMIC_ARCH``) takes a kernel per CPU family:
  ``Haswell`` on AVX2 machines, ``SkylakeX`` or ``Cooperlake`` with AVX-512, and so on. The
  learners' least squares and every small matrix product go through it.
- NumPy's own loops are compiled for several levels and take the highest the CPU has:
  ``X86_V3`` (AVX2, FMA), ``X86_V4`` (AVX-512) and later ones.

Juggling is chaotic: a last-bit difference in one fit moves the next aim, and the runs
diverge. Measured on this project's machine (``OPENBLAS_CORETYPE=...``, the sweet-spot test
of ``tests/test_learning_sweet_spot.py``): the learner's fitted centre on the ideal world
was (-18.2, +3.8) mm with the Haswell kernel, (-20.1, +2.1) with Sandybridge's, (-18.2, +1.8)
with Nehalem's and (-20.8, +1.7) with Prescott's, from the same code, seed and versions.

So :func:`pin`, run when juggler is first imported and before it imports NumPy, fixes both at
the level every x86-64 CPU with AVX2 and FMA has (Intel Haswell, AMD Zen and later):
OpenBLAS's ``Haswell`` kernel and NumPy's loops up to ``X86_V3``. A CPU with AVX-512 then runs
the code one without it runs (so designed; no AVX-512 machine has checked it yet). A variable
the user has set is kept, and :func:`in_use` records what is in force beside every output's
numbers (``juggler.software_versions``).

Where it cannot pin: a CPU without AVX2 and FMA (left to the libraries; its numbers may
differ), another architecture (ARM: left as it is), another operating system than Linux (the
CPU's flags are read from ``/proc/cpuinfo``; left as it is), and a process that imported
NumPy before juggler (the libraries have chosen by then: :func:`warn_if_too_late` says so
where it matters, on a CPU with AVX-512). Dask workers import NumPy before juggler; the
cluster's check compares :func:`in_use` with the client's (``juggler.experiments.parallel``).
"""

from __future__ import annotations

import functools
import os
import platform
import sys
import warnings
from pathlib import Path

OPENBLAS_CORE = "Haswell"
"""OpenBLAS's kernel: its AVX2 and FMA one, the one it takes itself on such CPUs."""
NUMPY_DISABLED = "X86_V4 AVX512_ICL AVX512_SPR"
"""NumPy's dispatch levels above X86_V3 (NumPy >= 2.4's names), switched off."""
PINS = {"OPENBLAS_CORETYPE": OPENBLAS_CORE, "NPY_DISABLE_CPU_FEATURES": NUMPY_DISABLED}
"""The environment :func:`pin` sets: the libraries read it once, as they load."""


@functools.cache
def cpu_flags() -> frozenset[str]:
    """The CPU's feature flags as Linux lists them (``/proc/cpuinfo``); empty elsewhere."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return frozenset()
    for line in text.splitlines():
        if line.startswith("flags"):
            return frozenset(line.partition(":")[2].split())
    return frozenset()


def _numpy_names_known() -> bool:
    """Whether the installed NumPy names its levels as NUMPY_DISABLED does (>= 2.4): an
    older one prints a complaint at import for names it does not know."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        major, minor = (int(part) for part in version("numpy").split(".")[:2])
    except (PackageNotFoundError, ValueError):
        return False
    return (major, minor) >= (2, 4)


def can_pin(flags: frozenset[str] | None = None) -> bool:
    """Whether this machine runs the pinned code: x86-64 with AVX2 and FMA."""
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return False
    return {"avx2", "fma"} <= (cpu_flags() if flags is None else flags)


def pins() -> dict[str, str]:
    """The part of :data:`PINS` that this NumPy understands (its level names are >= 2.4's)."""
    return dict(PINS) if _numpy_names_known() else {"OPENBLAS_CORETYPE": OPENBLAS_CORE}


def pin() -> None:
    """Set :func:`pins` in the environment (where not set already), if this machine runs the
    pinned code and NumPy is not loaded yet (else :func:`warn_if_too_late`). Child processes
    (joblib's workers, a ``juggler`` started from Python, a Dask worker started by this
    process) inherit it."""
    if "numpy" in sys.modules:
        warn_if_too_late(True)
    elif can_pin():
        for name, value in pins().items():
            os.environ.setdefault(name, value)


def warn_if_too_late(numpy_loaded_before: bool, flags: frozenset[str] | None = None) -> None:
    """Warn when NumPy was loaded before juggler on a CPU where that matters: one with
    AVX-512, whose libraries then compute otherwise than the pinned code."""
    flags = cpu_flags() if flags is None else flags
    if not numpy_loaded_before or "avx512f" not in flags or not can_pin(flags):
        return
    wanted = pins()
    if all(os.environ.get(name) for name in wanted):
        return  # pinned before this Python started (by the user, or by a parent juggler)
    settings = " ".join(f"{name}='{value}'" for name, value in wanted.items())
    warnings.warn(
        "NumPy was imported before juggler on a CPU with AVX-512: its OpenBLAS and NumPy "
        "kernels are not juggler's pinned ones, so the numbers may differ from other "
        "machines' (juggler.software_versions() records which); import juggler first, or "
        f"start Python with {settings}", RuntimeWarning, stacklevel=4)


@functools.cache
def in_use() -> dict[str, str]:
    """The code in force: ``blas_kernel``, each BLAS library's kernel (threadpoolctl; SciPy's
    is loaded first, so that the answer does not depend on what ran before), and
    ``numpy_simd``, NumPy's dispatch levels in use (``baseline`` for none). Fixed once the
    libraries have loaded, so asked once (a Dask worker asks at every task)."""
    import numpy
    import scipy.linalg  # noqa: F401  (loads SciPy's own OpenBLAS)
    from threadpoolctl import threadpool_info

    kernels = sorted({f"{info['internal_api']} {info.get('architecture', '?')}"
                      for info in threadpool_info() if info["user_api"] == "blas"})
    try:
        from numpy._core import _multiarray_umath as umath
    except ImportError:  # NumPy 1.x
        umath = numpy.core._multiarray_umath
    features = umath.__cpu_features__
    levels = [name for name in umath.__cpu_dispatch__ if features.get(name)]
    return {"blas_kernel": ", ".join(kernels) or "none",
            "numpy_simd": " ".join(levels) or "baseline"}
