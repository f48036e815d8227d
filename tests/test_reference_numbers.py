"""Same seed, same numbers across machines: short runs give, to the bit, what they gave on the
machine that recorded ``tests/data/reference_numbers.json``.

The numbers depend on the software (MuJoCo, NumPy, SciPy, Python), on the machine code of
NumPy's libraries (the OpenBLAS kernel and NumPy's SIMD level, which ``juggler.numerics``
pins on x86-64 CPUs with AVX2 and FMA) and on the C library's maths (glibc's libm). Where all
of those are the recorded ones, the runs must match the recording exactly, whatever the CPU:
that is the pin's promise, and this test is its check on every machine the suite runs on
(an AVX-512 CPU included). Where any differs the test is skipped, saying what differs: the
numbers may then differ and nothing is promised.

The runs are chosen to be sensitive: on the recording machine each of the OpenBLAS kernels
Sandybridge and Nehalem changes the juggling runs' errors in their last bits (measured).
Re-record (after a change that is meant to change the numbers, with the world's version
bumped, or for new pinned software) with ``python tests/test_reference_numbers.py``.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

import juggler
from juggler import numerics
from juggler.cli import main

REFERENCE = Path(__file__).parent / "data" / "reference_numbers.json"
RUNS = {
    "drop_lab1989": ["drop", "--world", "lab1989", "--drops", "5", "--seed", "0", "--json"],
    "juggle_lab1989_polynomial": ["juggle", "--world", "lab1989", "--learner", "polynomial",
                                  "--learn", "--runs", "5", "--max-hits", "20", "--seed", "0",
                                  "--jobs", "1", "--json"],
    "juggle_workshop_rls": ["juggle", "--world", "workshop", "--learner", "rls", "--learn",
                            "--runs", "3", "--max-hits", "20", "--seed", "0", "--jobs", "1",
                            "--json"],
}
"""The recorded runs: a drop test (MuJoCo's contact alone), online polynomial learning on
lab1989 (vision, estimation, planning, least squares) and online rls on workshop (its dents,
lens distortion, encoders and drift)."""


def environment() -> dict[str, str]:
    """What the numbers depend on besides juggler itself (module docstring)."""
    software = juggler.software_versions()
    libc, libc_version = platform.libc_ver()
    return {"mujoco": software["mujoco"], "numpy": software["numpy"],
            "scipy": software["scipy"], "python": ".".join(platform.python_version_tuple()[:2]),
            "blas_kernel": software["blas_kernel"], "numpy_simd": software["numpy_simd"],
            "libc": f"{libc} {libc_version}".strip(), "machine": platform.machine()}


def run_outputs() -> dict[str, dict]:
    """Each recorded run's ``--json`` output."""
    outputs = {}
    for name, args in RUNS.items():
        result = CliRunner().invoke(main, args)
        assert result.exit_code == 0, (name, result.output, result.exception)
        outputs[name] = json.loads(result.stdout)
    return outputs


def first_difference(expected, got, path: str = "") -> str | None:
    """Where two JSON values first differ (``runs[2].mean_error_m[1]: a != b``), or None."""
    if isinstance(expected, dict) and isinstance(got, dict):
        for key in sorted(expected.keys() | got.keys()):
            if key not in expected or key not in got:
                return f"{path}.{key}: only in {'the recording' if key in expected else 'this run'}"
            found = first_difference(expected[key], got[key], f"{path}.{key}")
            if found:
                return found
        return None
    if isinstance(expected, list) and isinstance(got, list) and len(expected) == len(got):
        for i, (e, g) in enumerate(zip(expected, got, strict=True)):
            found = first_difference(e, g, f"{path}[{i}]")
            if found:
                return found
        return None
    return None if expected == got else f"{path}: recorded {expected!r}, got {got!r}"


def test_first_difference_names_the_place() -> None:
    recorded = {"runs": [{"hits": 1, "e": [0.1, 0.2]}], "mean": 1.0}
    assert first_difference(recorded, json.loads(json.dumps(recorded))) is None
    changed = {"runs": [{"hits": 1, "e": [0.1, 0.20000000000000004]}], "mean": 1.0}
    assert first_difference(recorded, changed) == (
        ".runs[0].e[1]: recorded 0.2, got 0.20000000000000004")
    assert first_difference(recorded, {"runs": []}) == ".mean: only in the recording"


def test_short_runs_give_the_recorded_numbers_to_the_bit() -> None:
    reference = json.loads(REFERENCE.read_text())
    here = environment()
    differs = {k: (v, here.get(k)) for k, v in reference["environment"].items()
               if here.get(k) != v}
    if differs:
        pytest.skip("recorded with other software or machine code, so other numbers are "
                    "allowed: " + "; ".join(f"{k} {v!r} recorded, {h!r} here"
                                            for k, (v, h) in sorted(differs.items())))
    outputs = run_outputs()
    problems = {name: first_difference(reference["outputs"][name], outputs[name])
                for name in RUNS}
    problems = {name: p for name, p in problems.items() if p}
    assert not problems, (
        f"same software and machine code as the recording ({reference['recorded_on']}), "
        f"other numbers: {problems}")


@pytest.mark.skipif(not numerics.can_pin(), reason="this machine is not x86-64 with AVX2 and FMA")
def test_the_recorded_runs_see_another_kernel() -> None:
    """The check can fail: with OpenBLAS's Sandybridge kernel instead of the pinned Haswell
    one (a fresh interpreter, the same everything else), online polynomial learning on
    lab1989 gives other numbers."""
    name = "juggle_lab1989_polynomial"
    env = {**os.environ, "OPENBLAS_CORETYPE": "Sandybridge"}
    done = subprocess.run([sys.executable, "-m", "juggler", *RUNS[name]], env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    pinned = CliRunner().invoke(main, RUNS[name])
    assert pinned.exit_code == 0, pinned.output
    assert first_difference(json.loads(pinned.stdout), json.loads(done.stdout)) is not None


def record() -> None:
    """Write the reference file from this machine's runs."""
    flags = numerics.cpu_flags()
    cpu = next((line.partition(":")[2].strip() for line in
                Path("/proc/cpuinfo").read_text().splitlines() if line.startswith("model name")),
               platform.processor()) if Path("/proc/cpuinfo").exists() else platform.processor()
    cpu += " (" + ", ".join(f"{flag}: {'yes' if flag in flags else 'no'}"
                            for flag in ("avx2", "fma", "avx512f")) + ")"
    REFERENCE.parent.mkdir(exist_ok=True)
    REFERENCE.write_text(json.dumps({"recorded_on": cpu, "environment": environment(),
                                     "outputs": run_outputs()}, indent=1) + "\n")
    print(f"wrote {REFERENCE}", file=sys.stderr)


if __name__ == "__main__":
    record()
