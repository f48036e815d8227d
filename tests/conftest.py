"""Shared test setup.

MuJoCo picks its OpenGL backend when it is first imported, so ``MUJOCO_GL`` has to be set
before any test module imports ``mujoco`` (through ``juggler.world``). EGL renders headless;
the renderer tests skip with a reason when no context can be made (``skip_without_gl``).
``setdefault`` keeps a backend chosen by the caller.
"""

from __future__ import annotations

import functools
import os
import statistics

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest  # noqa: E402

from juggler.world.lab import Lab  # noqa: E402
from juggler.world.params import load_world  # noqa: E402

REQUIRE_GL = os.environ.get("JUGGLER_REQUIRE_GL") == "1"
"""``JUGGLER_REQUIRE_GL=1``: a machine that has OpenGL fails the rendering tests that would
otherwise skip without it, so that a broken backend cannot pass as a skip."""


def skip_without_gl(reason: str) -> None:
    """Skip a test that needs OpenGL, saying why; fail instead under ``JUGGLER_REQUIRE_GL=1``."""
    if REQUIRE_GL:
        pytest.fail(f"JUGGLER_REQUIRE_GL=1 but {reason}")
    pytest.skip(reason)


def assert_one_line_error(result, *fragments: str) -> str:
    """A command refused its input as the project promises: exit status 2, no traceback,
    nothing on stdout, one line ``juggler: error: ...`` on stderr naming every fragment;
    return the line. ``result`` is click's ``CliRunner`` result."""
    assert result.exit_code == 2, (result.exit_code, result.output, result.exception)
    assert isinstance(result.exception, SystemExit)  # not an uncaught error
    assert "Traceback" not in result.output
    assert result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, lines
    line = lines[0]
    assert line.startswith("juggler: error: "), line
    for fragment in fragments:
        assert fragment in line, f"{fragment!r} not in {line!r}"
    return line


def assert_run_lengths(summary: dict, hits, max_hits: int) -> None:
    """A summary's run-length statistics are those of ``hits`` (each run's hits) under the
    cap ``max_hits``: the mean, the median, the capped runs, and a 95 % interval that holds
    the mean (none for a single run)."""
    hits = [int(h) for h in hits]
    assert summary["mean_hits"] == pytest.approx(statistics.fmean(hits))
    assert summary["median_hits"] == statistics.median(hits)
    assert summary["capped_runs"] == sum(h >= max_hits for h in hits)
    ci = summary["ci95"]
    if len(hits) < 2:
        assert ci is None
    else:
        assert ci[0] <= summary["mean_hits"] <= ci[1], ci


@pytest.fixture(scope="module")
def lab(request) -> Lab:
    """A lab of the test module's world, its ``WORLD`` ("ideal" if it names none), built once
    per module (every test resets it with its own seed)."""
    return Lab(load_world(getattr(request.module, "WORLD", "ideal")))


@pytest.fixture(scope="module")
def ideal_lab() -> Lab:
    return Lab(load_world("ideal"))


@pytest.fixture(scope="module")
def lab1989_lab() -> Lab:
    return Lab(load_world("lab1989"))


SHORT_STAGES = {"first_hit_max_iterations": 2, "second_hit_single_max_iterations": 2,
                "second_hit_max_iterations": 4}
"""Learning stages given up after 2 (first hit) and 4 (second hit) iterations, where the
protocol's caps are 8 and 20: for tests of what the protocol runs and writes, not of what it
learns. lab1989's seed 1 takes 16 second-hit iterations, 9 s of a short protocol's 14."""


@pytest.fixture
def short_learning_stages(monkeypatch) -> None:
    """``juggler reproduce`` (and any ``ProtocolConfig`` built while the test runs) with
    :data:`SHORT_STAGES`: the stages still run, learn and are reported, in fewer iterations."""
    from juggler.experiments import protocol

    monkeypatch.setattr(protocol, "ProtocolConfig",
                        functools.partial(protocol.ProtocolConfig, **SHORT_STAGES))


OFFSET_LEARNERS = '''
import numpy as np
from juggler.learning.base import Learner


class Offset(Learner):
    """Aims dz above the target, learns nothing."""

    name = "offset"

    def __init__(self, *, dz: float = 0.0):
        self.dz = dz

    def reset(self):
        return self

    @property
    def is_fitted(self):
        return True

    def update(self, record):
        return self

    def propose_aim(self, target, state):
        return np.asarray(target, float) + np.array([0.0, 0.0, self.dz])


class Refuser(Offset):
    """Aims 5 m too high: beyond the arm, so every swing is refused."""

    name = "refuser"

    def __init__(self, *, dz: float = 5.0):
        super().__init__(dz=dz)
'''
"""A user's learner file (``path:Offset``, ``path:Refuser``) for the tests of user learners."""


EXPLORING_LEARNER = '''
import numpy as np
from juggler.learning import Learner


class Exploring(Learner):
    """Constant correction, its aims shaken by draws from its run's generator."""

    def __init__(self, scale=0.01):
        self.scale = scale
        self.reset()

    def reset(self):
        self.delta_ = np.zeros(3)
        return self

    def update(self, record):
        self.delta_ = self.delta_ + 0.5 * (np.subtract(record.result, record.aim) - self.delta_)
        return self

    @property
    def is_fitted(self):
        return True

    def propose_aim(self, target, state):
        return target - self.delta_ + self.rng.normal(0.0, self.scale, 3)
'''
"""A user learner that draws random numbers from its run's generator (``Learner.rng``)."""
