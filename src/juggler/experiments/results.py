"""Typed results of the experiments: a hit, a run, run-length statistics.

Every experiment reports through these frozen dataclasses, and every JSON it prints is made
from them (``to_dict``). Run-length statistics are computed in one place,
:func:`run_length_stats`: mean, median, min, max, a 95 % confidence interval of the mean and
how many runs reached the cap (a capped run is a lower bound on what the robot would have
done).

A hit joins what the robot knew and measured (its state estimate, aim and result) with what
ground truth says about it (whether the ball came down on the paddle, where, and how high it
rose). The ground-truth columns are for evaluation only; learners see
:meth:`HitResult.record`, which holds none of them.
"""

from __future__ import annotations

import dataclasses
import math
import re
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from juggler import task
from juggler.learning.records import HitRecord, HitState

Vec3 = tuple[float, float, float]
OptionalVec3 = tuple[float | None, float | None, float | None]

BOOTSTRAP_RESAMPLES = 9999
"""Resamples of the bootstrap confidence interval (scipy's default)."""
BOOTSTRAP_STREAM = 0xB007
"""The bootstrap's generator is the child ``spawn_key=(BOOTSTRAP_STREAM,)`` of the run's seed:
its own stream, apart from the runs' (children 0, 1, 2, ...). Run ``r`` draws only from its
key's children and grandchildren, ``(r, k)`` and deeper, never from ``(r,)`` itself, so even
run 45,063 of a long session (whose key is the bootstrap's) shares no generator with it."""
T_INTERVAL_BELOW = 10
"""Below this many values (runs) a mean's interval is Student's t, from there on the
bootstrap's; a ratio's or a share's, which has no t interval, is given only from this many on.
A bootstrap interval of a few values is about their range, and covers the mean far less often
than it says. Measured with ``python benchmarks/ci_coverage.py --runs 2,3,5,8,10,15,20``
(geometric run lengths of mean 20, 400 samples a size), the share of intervals that held the
mean: BCa 0.52, 0.66, 0.81, 0.84 for 2, 3, 5, 8 runs, Student's t 0.92, 0.87, 0.89, 0.87; at
10, 15 and 20 runs BCa 0.89, 0.90, 0.94 and t 0.90, 0.91, 0.93. Capped at 30 hits
(``--cap 30``), 3 and 5 runs: BCa 0.73, 0.90, t 0.92, 0.94."""


@dataclass(frozen=True)
class HitResult:
    """One hit: the robot's own record beside ground truth.

    Attributes
    ----------
    hit
        1 for the first hit of the dropped ball, 2 for the next, ...
    time_s
        The robot's planned contact time (s since the drop).
    executed
        Whether the swing was run (False: refused or not plannable; ``note`` says why).
    success
        Ground truth: the ball came down on the paddle after this hit.
    state, target, aim, result
        The robot's state estimate, the task target, the aim it used and the result it
        measured (``None`` if it saw too little of the flight), ``(x_m, y_m, apex_z_m)``.
    true_result
        Ground truth of the same: next landing x, y and apex of the flight after the hit
        (``None`` unless the ball came down on the paddle again, ``success``: the apex is
        recorded when the next contact begins, so the run's last flight has none).
    true_contact_xy_m
        Ground truth: where this hit's ball really met the paddle, its centre on the face in
        the paddle's own frame at first touch (m); None if the swing met no ball. The robot
        never sees it: its own idea of the contact point is ``state.contact_xy_m``.
    aimed_at_target
        The learner could not propose yet (``NotFittedError``), so the aim was the target.
    note
        Why a swing was not executed, else empty.
    """

    hit: int
    time_s: float
    executed: bool
    success: bool
    state: HitState
    target: Vec3
    aim: Vec3
    result: Vec3 | None
    true_result: OptionalVec3
    aimed_at_target: bool = False
    note: str = ""
    true_contact_xy_m: tuple[float, float] | None = None

    @property
    def error(self) -> np.ndarray | None:
        """The robot's measured error ``result - target`` (m), or None without a result."""
        if self.result is None:
            return None
        return np.subtract(self.result, self.target)

    def record(self) -> HitRecord | None:
        """The learner's view of this hit: state, target, aim, measured result; None if the
        swing was not executed or its result not measured (nothing to learn from)."""
        if not self.executed or self.result is None:
            return None
        return HitRecord(state=self.state, target=self.target, aim=self.aim, result=self.result)

    def row(self) -> dict[str, Any]:
        """The hit as one flat row (``hits.csv``, ``--json``): robot columns, then truth."""
        s = self.state
        row: dict[str, Any] = {
            "hit": self.hit, "time_s": self.time_s, "executed": self.executed,
            "success": self.success,
            "state_x_m": s.contact_xy_m[0], "state_y_m": s.contact_xy_m[1],
            "state_vx_mps": s.incoming_velocity_mps[0],
            "state_vy_mps": s.incoming_velocity_mps[1],
            "state_vz_mps": s.incoming_velocity_mps[2],
        }
        for axis, value in zip(task.COMPONENTS, self.aim, strict=True):
            row[f"aim_{axis}_m"] = value
        for i, axis in enumerate(task.COMPONENTS):
            row[f"result_{axis}_m"] = None if self.result is None else self.result[i]
            row[f"error_{axis}_m"] = (None if self.result is None
                                      else self.result[i] - self.target[i])
        for axis, value in zip(task.COMPONENTS, self.true_result, strict=True):
            row[f"true_result_{axis}_m"] = value
        contact = self.true_contact_xy_m or (None, None)
        row["true_contact_x_m"], row["true_contact_y_m"] = contact
        return row


@dataclass(frozen=True)
class UnseenErrors:
    """What the robot cannot see of its own hits, from ground truth (evaluation only).

    A learner drives the robot's *measured* result toward the target. Where the robot's
    cameras or arm are miscalibrated, the measured result differs from the true one by a bias
    the robot has no way to observe, and the ball meets the real paddle off its centre.

    - ``measurement_bias_m``: mean of ``result - true_result`` over the hits with both,
      ``(x, y, apex z)`` (m); zero for a perfectly calibrated robot, up to the noise;
    - ``contact_mean_xy_m``: mean of ``true_contact_xy_m`` over the hits that met the ball
      (m); where, on average, the ball really met the paddle;
    - ``contact_rms_m``: root mean square of its distance from the paddle's centre (m).

    Kept as sums, so that the errors of several runs or evaluations add up (``+``).
    """

    measured_hits: int = 0
    bias_sum_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    contacts: int = 0
    contact_sum_m: tuple[float, float] = (0.0, 0.0)
    contact_square_sum_m2: float = 0.0

    @classmethod
    def of(cls, rows: Iterable[HitResult]) -> UnseenErrors:
        """The unseen errors of ``rows`` (hits of one or more runs)."""
        bias, contact = [], []
        for row in rows:
            if row.true_contact_xy_m is not None:
                contact.append(row.true_contact_xy_m)
            if row.result is not None and None not in row.true_result:
                bias.append(np.subtract(row.result, row.true_result))
        bias_sum = np.sum(bias, axis=0) if bias else np.zeros(3)
        xy = np.array(contact, dtype=float).reshape(-1, 2)
        return cls(measured_hits=len(bias), bias_sum_m=tuple(float(v) for v in bias_sum),
                   contacts=len(xy), contact_sum_m=tuple(float(v) for v in xy.sum(axis=0)),
                   contact_square_sum_m2=float(np.sum(xy * xy)))

    def __add__(self, other: UnseenErrors) -> UnseenErrors:
        return UnseenErrors(
            measured_hits=self.measured_hits + other.measured_hits,
            bias_sum_m=tuple(float(a + b) for a, b in zip(self.bias_sum_m, other.bias_sum_m,
                                                          strict=True)),
            contacts=self.contacts + other.contacts,
            contact_sum_m=tuple(float(a + b) for a, b in zip(
                self.contact_sum_m, other.contact_sum_m, strict=True)),
            contact_square_sum_m2=self.contact_square_sum_m2 + other.contact_square_sum_m2)

    @property
    def measurement_bias_m(self) -> Vec3 | None:
        if not self.measured_hits:
            return None
        return tuple(v / self.measured_hits for v in self.bias_sum_m)

    @property
    def contact_mean_xy_m(self) -> tuple[float, float] | None:
        if not self.contacts:
            return None
        return tuple(v / self.contacts for v in self.contact_sum_m)

    @property
    def contact_rms_m(self) -> float | None:
        if not self.contacts:
            return None
        return float(np.sqrt(self.contact_square_sum_m2 / self.contacts))

    def to_dict(self) -> dict[str, Any]:
        bias, mean = self.measurement_bias_m, self.contact_mean_xy_m
        return {"measured_hits": self.measured_hits,
                "measurement_bias_m": None if bias is None else list(bias),
                "contacts": self.contacts,
                "contact_mean_xy_m": None if mean is None else list(mean),
                "contact_rms_m": self.contact_rms_m}


def counted(n: int, noun: str) -> str:
    """``1 run``, ``2 runs``: a count and its noun, plural but for one (nouns taking an s)."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


DASH = "–"
"""A value that is not there (not given, not run, not finite), in tables and texts."""


def num(value: float | None, digits: int = 3) -> str:
    """``value`` with ``digits`` decimals, ``DASH`` for None or a non-finite value."""
    if value is None or not math.isfinite(value):
        return DASH
    text = f"{value:.{digits}f}"
    # "-0.000" reads as a sign that is not there.
    if text.startswith("-") and float(text) == 0.0:
        text = text[1:]
    return text


def vec(values: Sequence[float], digits: int = 3) -> str:
    """A task vector as ``(x, y, z)`` with ``digits`` decimals."""
    return "(" + ", ".join(num(v, digits) for v in values) + ")"


def millimetres(vector: Sequence[float] | None) -> str:
    """``(+1.2, -3.4) mm`` for a vector in metres; ``-`` for None."""
    # + 0.0: a component that rounds to zero reads +0.0, not -0.0.
    return "-" if vector is None else "(" + ", ".join(f"{round(1000 * v, 1) + 0.0:+.1f}"
                                                      for v in vector) + ") mm"


MEASURED_NUMBER = r"[-+]?\d+\.\d+(e[-+]?\d+)?|[-+]?\d+e[-+]?\d+"
"""A decimal number in a refusal note: what was measured (whole numbers are joints, limits)."""


@dataclass(frozen=True)
class Faults:
    """What went wrong in a run (or in many, added up).

    ``nan``, ``instability`` and ``contact_full`` count MuJoCo's warnings (a state that is not
    finite; bad accelerations, after which MuJoCo resets the state; a full contact or
    constraint buffer); ``tunnelling`` the times the ball went through the paddle;
    ``torque_saturation`` the swing ticks (1 ms) on which a motor was at its torque limit;
    ``refused_hits`` the hits the robot did not swing at (a plan beyond the joints' limits,
    too late to swing, an aim the models have no answer for), counted by cause in
    ``refused_causes`` (the robot's note with its measured numbers masked as ``#``; joint
    numbers and limits stay); ``unplanned_runs`` the runs in which the robot planned no hit at
    all (it never saw enough of the dropped ball to come to a first hit: too few frames of
    the fall for its fit, or the ball out of the cameras' view).
    """

    nan: int = 0
    instability: int = 0
    contact_full: int = 0
    tunnelling: int = 0
    torque_saturation: int = 0
    refused_hits: int = 0
    refused_causes: tuple[tuple[str, int], ...] = ()
    unplanned_runs: int = 0

    @classmethod
    def of(cls, *, refused: Iterable[str] = (), **counts: int) -> Faults:
        causes: dict[str, int] = {}
        for note in refused:
            cause = re.sub(MEASURED_NUMBER, "#", note) or "unknown"
            causes[cause] = causes.get(cause, 0) + 1
        return cls(refused_hits=sum(causes.values()),
                   refused_causes=tuple(sorted(causes.items())), **counts)

    def __add__(self, other: Faults) -> Faults:
        causes = dict(self.refused_causes)
        for cause, n in other.refused_causes:
            causes[cause] = causes.get(cause, 0) + n
        return Faults(nan=self.nan + other.nan, instability=self.instability + other.instability,
                      contact_full=self.contact_full + other.contact_full,
                      tunnelling=self.tunnelling + other.tunnelling,
                      torque_saturation=self.torque_saturation + other.torque_saturation,
                      refused_hits=self.refused_hits + other.refused_hits,
                      refused_causes=tuple(sorted(causes.items())),
                      unplanned_runs=self.unplanned_runs + other.unplanned_runs)

    def to_dict(self) -> dict[str, Any]:
        return {"nan": self.nan, "instability": self.instability,
                "contact_full": self.contact_full, "tunnelling": self.tunnelling,
                "torque_saturation": self.torque_saturation,
                "refused_hits": self.refused_hits,
                "refused_causes": dict(self.refused_causes),
                "unplanned_runs": self.unplanned_runs}


@dataclass(frozen=True)
class RunResult:
    """One juggling run, from the solenoid drop to the first miss or the cap.

    ``hits`` counts successful hits (ground truth: hit k succeeds when the ball comes down on
    the paddle after it); ``rows`` has every hit the robot planned, in order.
    """

    hits: int
    max_hits: int
    rows: tuple[HitResult, ...]
    faults: Faults = Faults()

    @property
    def capped(self) -> bool:
        """Whether the run was stopped by the cap rather than by a miss."""
        return self.hits >= self.max_hits

    def records(self, *, from_hit: int = 1) -> list[HitRecord]:
        """The learner's records of this run's executed, measured hits from ``from_hit`` on."""
        out = []
        for row in self.rows:
            if row.hit >= from_hit and (record := row.record()) is not None:
                out.append(record)
        return out


@dataclass(frozen=True)
class RunLengthStats:
    """Hits per run over several runs, with the uncertainty of the mean.

    ``ci95`` is a 95 % confidence interval of the mean (:func:`mean_confidence_interval`:
    Student's t below T_INTERVAL_BELOW runs, else the BCa bootstrap's; cut to [0, the cap]),
    None for a single run; ``capped_runs`` counts runs that reached ``max_hits`` (the cap): their
    true lengths are longer, so with capped runs the mean is a lower bound.
    """

    hits: tuple[int, ...]
    max_hits: int
    mean: float
    median: float
    min: int
    max: int
    ci95: tuple[float, float] | None
    capped_runs: int
    sessions: int | None = None
    """For runs pooled over practice sessions (``pooled_run_length_stats``): how many."""
    ci95_sessions: tuple[float, float] | None = None
    """For runs pooled over sessions: the 95 % interval of the mean with the session as the
    unit (:func:`session_mean_interval`); None for one session."""

    @property
    def runs(self) -> int:
        return len(self.hits)

    def to_dict(self) -> dict[str, Any]:
        """``hits``, ``mean``, ``min``, ``max`` (as before), then ``median``, ``ci95``,
        ``capped_runs`` and the cap ``max_hits_per_run``; pooled over sessions, also
        ``sessions`` and ``ci95_sessions``."""
        out = {"hits": list(self.hits), "mean": self.mean, "min": self.min, "max": self.max,
               "median": self.median,
               "ci95": None if self.ci95 is None else list(self.ci95),
               "capped_runs": self.capped_runs, "max_hits_per_run": self.max_hits}
        if self.sessions is not None:
            out["sessions"] = self.sessions
            out["ci95_sessions"] = (None if self.ci95_sessions is None
                                    else list(self.ci95_sessions))
        return out

    @property
    def between_sessions_ci95(self) -> tuple[float, float] | None:
        """The interval to judge a learner by: over sessions where there are several (their
        runs share a practised learner), else over runs."""
        return self.ci95_sessions if self.sessions and self.sessions > 1 else self.ci95

    def error_bar(self) -> tuple[float, float]:
        """How far ``between_sessions_ci95`` reaches below and above the mean, for a figure's
        bars (0, 0 where there is no interval)."""
        ci = self.between_sessions_ci95
        return (0.0, 0.0) if ci is None else (self.mean - ci[0], ci[1] - self.mean)

    @property
    def median_text(self) -> str:
        """The median for people, ``18`` or, where at least half the runs reached the cap (it
        is then at or next to the cap, and the uncapped runs' would be longer),
        ``100 (a lower bound)``."""
        bound = " (a lower bound)" if 2 * self.capped_runs >= self.runs else ""
        return f"{self.median:g}{bound}"

    def describe(self) -> str:
        """One line for people: mean with its interval, median, range and capped runs."""
        ci = interval_text(self.ci95, self.runs, prefix="95 % CI ")
        capped = (f"; {self.capped_runs} of {counted(self.runs, 'run')} reached the cap of "
                  f"{self.max_hits}, so the mean is a lower bound" if self.capped_runs else "")
        return (f"mean {self.mean:.2f}{ci}, median {self.median_text}, min {self.min}, "
                f"max {self.max}, {counted(self.runs, 'run')}{capped}")


def interval_text(ci: Sequence[float] | None, runs: int, *, prefix: str = "",
                  digits: int = 2) -> str:
    """A mean's interval for people, `` (95 % CI 1.45-4.30)`` (with ``prefix`` "95 % CI "),
    or, where there is none, why: `` (no CI: one run)``, `` (no CI: the bootstrap
    failed)``, or `` (no CI: every run the same length)``: the bootstrap's interval of equal
    runs (every one at the cap, say) has no width, which would read as certainty. So no mean
    over ``runs`` runs is printed bare."""
    if ci is None:
        return " (no CI: one run)" if runs == 1 else " (no CI: the bootstrap failed)"
    if ci[0] == ci[1] and runs > 1:
        return " (no CI: every run the same length)"
    return f" ({prefix}{ci[0]:.{digits}f}-{ci[1]:.{digits}f})"


def no_resampled_interval_text(ci: Sequence[float] | None, runs: int) -> str | None:
    """Why a ratio's or a share's bootstrap interval over ``runs`` runs (the fewest of its
    samples) is not printed, for people: `` (no CI: fewer than 10 runs)``, `` (no CI: resampled
    means reach 0)`` (the denominator's or the gap's, leaving it unbounded) or `` (no CI: the
    same in every resample)``; None where there is an interval to print."""
    if ci is None:
        return (f" (no CI: fewer than {T_INTERVAL_BELOW} runs)" if runs < T_INTERVAL_BELOW
                else " (no CI: resampled means reach 0)")
    if ci[0] == ci[1]:
        return " (no CI: the same in every resample)"
    return None


def session_interval_text(stats: RunLengthStats, *, digits: int = 2) -> str:
    """The interval over seeds (``ci95_sessions``) for people, ``1.45-4.30``, or why there
    is none: ``no CI: one seed``, ``no CI: every seed the same mean`` (every session at the
    cap, say: an interval of no width would read as certainty)."""
    ci = stats.ci95_sessions
    if ci is None:
        return "no CI: one seed"
    if ci[0] == ci[1]:
        return "no CI: every seed the same mean"
    return f"{ci[0]:.{digits}f}-{ci[1]:.{digits}f}"


def run_length_stats(hits: Iterable[int], *, max_hits: int,
                     seed: int | np.random.SeedSequence) -> RunLengthStats:
    """Statistics of run lengths; the bootstrap draws from a child of ``seed``.

    Parameters
    ----------
    hits
        Successful hits of each run (at least one run).
    max_hits
        The cap the runs had: a run with ``hits >= max_hits`` is counted as capped.
    seed
        The experiment's seed; the bootstrap resamples with the generator of its child
        ``BOOTSTRAP_STREAM``, so the same seed and runs give the same interval.
    """
    values = np.array(list(hits), dtype=int)
    if values.size == 0:
        raise ValueError("run_length_stats needs at least one run, got none")
    ci95 = mean_confidence_interval(values, seed=seed)
    if ci95 is not None:  # Student's t can reach past what a run can be: 0 hits, the cap
        ci95 = max(ci95[0], 0.0), min(ci95[1], float(max_hits))
    return RunLengthStats(hits=tuple(int(h) for h in values), max_hits=int(max_hits),
                          mean=float(values.mean()), median=float(np.median(values)),
                          min=int(values.min()), max=int(values.max()),
                          ci95=ci95,
                          capped_runs=int(np.sum(values >= max_hits)))


def pooled_run_length_stats(sessions: Sequence[Sequence[int]], *, max_hits: int,
                            seed: int | np.random.SeedSequence) -> RunLengthStats:
    """:func:`run_length_stats` of every session's runs pooled, with ``sessions`` and
    ``ci95_sessions`` (:func:`session_mean_interval`) beside the runs' ``ci95``."""
    stats = run_length_stats([h for runs in sessions for h in runs], max_hits=max_hits,
                             seed=seed)
    return dataclasses.replace(stats, sessions=len(sessions),
                               ci95_sessions=session_mean_interval(sessions,
                                                                   max_hits=max_hits))


def session_mean_interval(sessions: Sequence[Sequence[float]], *,
                          max_hits: float = np.inf,
                          confidence: float = 0.95) -> tuple[float, float] | None:
    """Confidence interval of the pooled mean run length with the session as the unit.

    The runs of one practice session share its practised learner, and learners practised on
    other seeds differ (rls on lab1989 after 105 practice hits, seeds 0-9, cap 2000, measured:
    session means from 199 to 966 hits), so the runs are not independent draws of a learner's
    quality: the runs' ``ci95`` is the interval for *these* practised learners. This one is
    for the learner. With k sessions of n_s runs and means m_s, the pooled mean
    m = sum(n_s m_s) / sum(n_s) has the cluster-robust standard error

        se^2 = sum(w_s^2 (m_s - m)^2) / (k (k - 1)),   w_s = n_s / mean(n),

    and the interval is m +- t_{k-1} se (Student's t with k - 1 degrees of freedom: a
    bootstrap of a handful of session means covers too little), cut to [0, ``max_hits``]:
    no run is shorter than 0 or longer than its cap. None for fewer than two sessions.
    """
    from scipy.stats import t

    means = np.array([np.mean(runs) for runs in sessions], dtype=float)
    sizes = np.array([len(runs) for runs in sessions], dtype=float)
    k = means.size
    if k < 2:
        return None
    pooled = float(np.sum(sizes * means) / np.sum(sizes))
    weights = sizes / sizes.mean()
    se = float(np.sqrt(np.sum(weights ** 2 * (means - pooled) ** 2) / (k * (k - 1))))
    half = float(t.ppf(0.5 + confidence / 2, k - 1)) * se
    return max(pooled - half, 0.0), min(pooled + half, float(max_hits))


def _ratio_of_means(x: np.ndarray, y: np.ndarray, axis: int = -1) -> np.ndarray:
    """``mean(x) / mean(y)`` along ``axis`` (inf or nan where a resample of ``y`` has no
    hits: the bootstrap then falls back or gives no interval)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.mean(x, axis=axis) / np.mean(y, axis=axis)


def ratio_confidence_interval(numerator: Sequence[float], denominator: Sequence[float], *,
                              seed: int | np.random.SeedSequence,
                              confidence: float = 0.95) -> tuple[float, float] | None:
    """Bootstrap confidence interval of ``mean(numerator) / mean(denominator)``, the two
    samples resampled independently (BCa, else percentile; ``scipy.stats.bootstrap``); its
    generator is the child ``BOOTSTRAP_STREAM`` of ``seed``, as for the means.

    None for fewer than two values in either sample, or when resamples of the denominator
    average 0 often enough to leave the interval unbounded.
    """
    top, bottom = np.asarray(numerator, dtype=float), np.asarray(denominator, dtype=float)
    if top.size < 2 or bottom.size < 2 or not np.any(bottom):
        return None

    return bootstrap_interval((top, bottom), _ratio_of_means, seed=seed, confidence=confidence,
                               paired=False, vectorized=True)


def paired_ratio_interval(numerator: Sequence[float], denominator: Sequence[float], *,
                          seed: int | np.random.SeedSequence,
                          confidence: float = 0.95) -> tuple[float, float] | None:
    """Bootstrap interval of ``mean(numerator) / mean(denominator)`` for runs that pair up
    (run ``k`` of each from the same seed, as a learner's and the noise floor's evaluation
    runs): resampled together (BCa, else percentile), from the child ``BOOTSTRAP_STREAM`` of
    ``seed``. None for unequal lengths, fewer than two runs, or a denominator of no hits."""
    top, bottom = np.asarray(numerator, dtype=float), np.asarray(denominator, dtype=float)
    if top.size != bottom.size or top.size < 2 or not np.any(bottom):
        return None

    return bootstrap_interval((top, bottom), _ratio_of_means, seed=seed, confidence=confidence,
                              paired=True, vectorized=True)


def student_t_interval(data: np.ndarray, *, confidence: float) -> tuple[float, float]:
    """``mean +- t_{n-1} s / sqrt(n)``, Student's t interval of the mean of ``data`` (n >= 2;
    s the sample standard deviation)."""
    from scipy.stats import t

    mean = float(np.mean(data))
    half = float(t.ppf(0.5 + confidence / 2, data.size - 1)
                 * np.std(data, ddof=1) / np.sqrt(data.size))
    return mean - half, mean + half


def mean_confidence_interval(values: Sequence[float], *, seed: int | np.random.SeedSequence,
                             confidence: float = 0.95) -> tuple[float, float] | None:
    """Confidence interval of the mean; None for fewer than two values.

    Student's t (:func:`student_t_interval`) for fewer than T_INTERVAL_BELOW values, else the
    bootstrap's (BCa; :func:`bootstrap_interval`), which needs no normal mean but covers too
    little on a few values. When every value is the same the interval is that value (the
    bootstrap has nothing to resample); BCa can also fail on small samples with ties, then
    the percentile interval is used.
    """
    data = np.asarray(values, dtype=float)
    if data.size < 2:
        return None
    if np.all(data == data[0]):
        return float(data[0]), float(data[0])
    if data.size < T_INTERVAL_BELOW:
        return student_t_interval(data, confidence=confidence)
    return bootstrap_interval((data,), np.mean, seed=seed, confidence=confidence)


def bootstrap_interval(samples: tuple[np.ndarray, ...], statistic: Any, *,
                        seed: int | np.random.SeedSequence, confidence: float,
                        **options: Any) -> tuple[float, float] | None:
    """``scipy.stats.bootstrap``'s interval of ``statistic`` over ``samples``: BCa, else the
    percentile interval where BCa gives no finite one, else None (and None for a sample of
    fewer than T_INTERVAL_BELOW values); drawn from the child ``BOOTSTRAP_STREAM`` of
    ``seed``. ``options`` go to ``bootstrap`` as they are."""
    from scipy.stats import bootstrap

    if min(len(sample) for sample in samples) < T_INTERVAL_BELOW:
        return None  # an interval that would cover far less than it says
    seq = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    stream = np.random.SeedSequence(seq.entropy, spawn_key=(*seq.spawn_key, BOOTSTRAP_STREAM))
    for method in ("BCa", "percentile"):
        with warnings.catch_warnings(), np.errstate(divide="ignore", invalid="ignore"):
            warnings.simplefilter("ignore")  # BCa's degenerate-sample warning: we fall back
            interval = bootstrap(samples, statistic, confidence_level=confidence,
                                 n_resamples=BOOTSTRAP_RESAMPLES, method=method,
                                 rng=np.random.default_rng(stream), **options
                                 ).confidence_interval
        low, high = float(interval.low), float(interval.high)
        if np.isfinite(low) and np.isfinite(high):
            return low, high
    return None
