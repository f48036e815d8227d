"""juggler pins the machine code of NumPy's libraries before they load (juggler.numerics)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import warnings

import pytest

from juggler import numerics

PROBE = ("import json, os\n"
         "{first}\n"
         "import juggler\n"
         "print(json.dumps({{'env': {{k: os.environ.get(k) for k in {names!r}}}, "
         "'software': juggler.software_versions()}}))\n")


def _fresh(first: str = "", **env: str) -> dict:
    """juggler imported in a new interpreter whose environment has none of the pins (but
    ``env``), after ``first``; what it pinned and what it computes with."""
    clean = {k: v for k, v in os.environ.items() if k not in numerics.PINS}
    done = subprocess.run([sys.executable, "-c", PROBE.format(first=first,
                                                              names=list(numerics.PINS))],
                          capture_output=True, text=True, timeout=120, env={**clean, **env})
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


needs_pinnable = pytest.mark.skipif(not numerics.can_pin(),
                                    reason="this machine is not x86-64 with AVX2 and FMA")


def test_which_machines_are_pinned() -> None:
    assert numerics.can_pin(frozenset({"avx2", "fma", "sse4_2"})) == (
        numerics.platform.machine().lower() in ("x86_64", "amd64"))
    assert not numerics.can_pin(frozenset({"avx", "sse4_2"}))  # no AVX2: left as it is
    assert not numerics.can_pin(frozenset())  # no flags read (not Linux)


@needs_pinnable
def test_importing_juggler_first_pins_the_kernels_and_records_them() -> None:
    seen = _fresh()
    assert seen["env"] == numerics.PINS
    assert seen["software"]["blas_kernel"] == "openblas Haswell"  # NumPy's and SciPy's
    assert seen["software"]["numpy_simd"] == "X86_V3"  # nothing above, AVX-512 or not
    # This test process is pinned too (conftest imports juggler before NumPy), so that its
    # numbers are those of the command line it runs in subprocesses.
    assert {k: os.environ.get(k) for k in numerics.PINS} == numerics.PINS
    import juggler

    assert juggler.software_versions()["blas_kernel"] == "openblas Haswell"


@needs_pinnable
def test_a_kernel_the_user_chose_is_kept_and_recorded() -> None:
    seen = _fresh(OPENBLAS_CORETYPE="Nehalem")
    assert seen["env"]["OPENBLAS_CORETYPE"] == "Nehalem"
    assert seen["software"]["blas_kernel"] == "openblas Nehalem"


def test_numpy_loaded_first_is_not_pinned_but_recorded() -> None:
    seen = _fresh(first="import numpy")
    assert seen["env"] == {name: None for name in numerics.PINS}
    assert seen["software"]["blas_kernel"].startswith("openblas ")


def test_too_late_is_said_only_where_it_matters(monkeypatch) -> None:
    avx512 = frozenset({"avx2", "fma", "avx512f"})
    for name in numerics.PINS:
        monkeypatch.delenv(name, raising=False)
    if numerics.can_pin(avx512):
        with pytest.warns(RuntimeWarning, match="NumPy was imported before juggler on a CPU "
                          "with AVX-512.*import juggler first, or start Python with "
                          "OPENBLAS_CORETYPE='Haswell'"):
            numerics.warn_if_too_late(True, avx512)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        numerics.warn_if_too_late(False, avx512)  # juggler first: pinned
        numerics.warn_if_too_late(True, frozenset({"avx2", "fma"}))  # the pinned code anyway
        for name, value in numerics.PINS.items():
            monkeypatch.setenv(name, value)
        numerics.warn_if_too_late(True, avx512)  # pinned by the user before Python started
