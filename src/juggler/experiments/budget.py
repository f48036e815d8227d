"""What limits performance: an error budget per world (``juggler budget``).

The paper ends: "It is not yet clear what limits the current performance of the robot
juggling system." Here each *imperfection* of a world (every parameter on which it departs
from ``ideal``, the robot's models made real, other than its random terms) is measured on its
own, in one of two ways:

- ``alone`` (the default): the world's noise-only twin plus that one imperfection. Its cost is
  measured against the noise floor with nothing else in the way, so the costs of different
  imperfections do not hide behind each other. This answers "what does each one do?".
- ``removed``: the world without that one imperfection (set back to ideal). Its gain is
  measured where the others still act, which is what fixing it alone would buy, but in a
  world of many imperfections removing any one buys little.

For each: the first-hit error at aim = target (mean over ``drops`` first hits, with 95 %
intervals) and the mean run length without learning (with its 95 % interval and capped runs).
Imperfections are ranked by the share of the gap between the world and its noise floor that
each explains: ``(floor - alone) / (floor - world)`` or ``(removed - world) / (floor - world)``.
The shares need not add up to one: imperfections interact.

Some parameters act only together, and are measured as one imperfection: the ball's drag and
Magnus coefficients act only in air, and the air acts on the ball only through them
(``COUPLED``). Alone on the twin, which has no air, a drag coefficient would change nothing.
"""

from __future__ import annotations

import dataclasses
import json
import textwrap
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from juggler import software_versions
from juggler.experiments.outputs import write_together
from juggler.experiments.parallel import Executor, juggling_run
from juggler.experiments.plotting import new_figure
from juggler.experiments.results import (
    RunLengthStats,
    bootstrap_interval,
    interval_text,
    mean_confidence_interval,
    no_resampled_interval_text,
    run_length_stats,
)
from juggler.learning import NoLearner
from juggler.validation import int_parameter, seed_parameter
from juggler.world.params import (
    SECTIONS,
    WorldParameterError,
    WorldParams,
    load_world,
    world_argument,
)
from juggler.world.twins import noise_only_twin, random_terms

FILES = {"json": "budget.json", "table": "budget.md", "chart": "budget.png"}
"""File name of every output, by the name ``write_files`` returns it under."""
MODES = ("alone", "removed")
FIRST_HIT_STREAM, RUNS_STREAM = 0xF1, 0x4B
"""Seed streams of the first-hit drops and the runs: the same drops for every condition."""


NOT_IMPERFECTIONS = ("simulation",)
"""Sections that are numerics, not the lab: the step sizes change no physics (tested)."""

COUPLED: tuple[tuple[str, ...], ...] = (
    ("ball.drag_coefficient", "ball.magnus_coefficient", "air.density_kgpm3",
     "air.viscosity_pas"),
)
"""Parameters that act only together, so each group is one imperfection: MuJoCo's fluid
forces on the ball scale with the air's density and the ball's coefficients (a drag or Magnus
coefficient in a vacuum, or air on a ball without them, does nothing)."""


def imperfections(params: WorldParams) -> tuple[str, ...]:
    """Every ``section.key`` on which ``params`` departs from ``ideal``, random terms and
    numerics aside."""
    ideal, noise = load_world("ideal"), set(random_terms())
    keys = []
    for section, cls in SECTIONS.items():
        if section in NOT_IMPERFECTIONS:
            continue
        for f in dataclasses.fields(cls):
            key = f"{section}.{f.name}"
            if key not in noise and params.value(key) != ideal.value(key):
                keys.append(key)
    return tuple(keys)


def budget_terms(params: WorldParams) -> tuple[tuple[str, ...], ...]:
    """The budget's imperfections: each of :func:`imperfections` alone, but the keys of a
    ``COUPLED`` group together (those of them that depart from ideal, once, where the first
    of them comes)."""
    departing = imperfections(params)
    terms: list[tuple[str, ...]] = []
    for key in departing:
        group = next((g for g in COUPLED if key in g), (key,))
        term = tuple(k for k in group if k in departing)
        if term not in terms:
            terms.append(term)
    return tuple(terms)


def _with_values(world: WorldParams, source: WorldParams, keys: tuple[str, ...],
                 name: str) -> WorldParams:
    for key in keys:
        world = world.with_value(key, source.value(key), name=name)
    return world


GAP_TOLERANCE = 1e-9
"""Hits per run under which the world and its noise floor count as equally long: no gap."""


@dataclass(frozen=True)
class Condition:
    """One world of the budget and what was measured in it."""

    label: str
    key: str | None
    first_hit_error_m: tuple[float, float, float] | None
    first_hit_ci95_m: tuple[tuple[float, float] | None, ...] | None
    first_hits_measured: int
    runs: RunLengthStats | None
    share_of_gap: float | None
    note: str = ""
    share_ci95: tuple[float, float] | None = None
    """95 % paired bootstrap interval of ``share_of_gap`` (:func:`share_interval`); None
    without a share, for fewer than ``results.T_INTERVAL_BELOW`` runs, or where resampled gaps
    come too near 0 to bound it."""

    def to_dict(self) -> dict[str, Any]:
        return {"label": self.label, "key": self.key,
                "first_hit_error_m": None if self.first_hit_error_m is None
                else list(self.first_hit_error_m),
                "first_hit_ci95_m": None if self.first_hit_ci95_m is None
                else [None if c is None else list(c) for c in self.first_hit_ci95_m],
                "first_hits_measured": self.first_hits_measured,
                "runs": None if self.runs is None else self.runs.to_dict(),
                "share_of_gap": self.share_of_gap,
                "share_ci95": None if self.share_ci95 is None else list(self.share_ci95),
                "note": self.note}


@dataclass(frozen=True)
class Budget:
    world: str
    world_version: int
    world_hash: str
    mode: str
    seed: int
    world_condition: Condition
    floor: Condition
    conditions: tuple[Condition, ...]
    twin_hash: str = ""
    """The parameter hash of the noise-only twin that ran: the twin is made by code
    (``juggler.world.twins``), which can change while the world keeps its version."""
    software: dict[str, str] = field(default_factory=software_versions)
    """The versions the numbers were made with."""

    def to_dict(self) -> dict[str, Any]:
        return {"world": self.world, "world_version": self.world_version,
                "world_hash": self.world_hash, "mode": self.mode, "seed": self.seed,
                "software": dict(self.software),
                "world_condition": self.world_condition.to_dict(),
                "twin_hash": self.twin_hash,
                "noise_floor": self.floor.to_dict(),
                "imperfections": [c.to_dict() for c in self.conditions]}


def error_budget(params: WorldParams | str, *, mode: str = "alone", drops: int = 10, runs: int = 10,
                 max_hits: int = 100, seed: int = 0, executor: Executor | None = None,
                 progress: Callable[[int, int], None] | None = None) -> Budget:
    """The error budget of ``params`` (see the module docstring); ``progress(done, total)``."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    params = world_argument(params)
    drops = int_parameter("drops", drops, minimum=1)
    runs = int_parameter("runs", runs, minimum=1)
    max_hits = int_parameter("max_hits", max_hits, minimum=1)
    seed = seed_parameter("seed", seed)
    twin = noise_only_twin(params)
    worlds: list[tuple[str, str | None, WorldParams | None, str]] = [
        (params.name, None, params, ""), (twin.name, None, twin, "")]
    for keys in budget_terms(params):
        key = " + ".join(keys)
        try:
            if mode == "alone":
                world = _with_values(twin, params, keys, name=f"twin + {key}")
            else:
                world = _with_values(params, load_world("ideal"), keys,
                                     name=f"{params.name} - {key}")
            worlds.append((world.name, key, world, ""))
        except WorldParameterError as exc:  # a value valid only beside another parameter's
            worlds.append((key, key, None, f"not measurable {mode}: {exc}"))
    root = np.random.SeedSequence(seed)
    first_seeds = [np.random.SeedSequence(root.entropy, spawn_key=(FIRST_HIT_STREAM, i))
                   for i in range(drops)]
    run_seeds = [np.random.SeedSequence(root.entropy, spawn_key=(RUNS_STREAM, i))
                 for i in range(runs)]
    tasks, owners = [], []
    for index, (_, _, world, _) in enumerate(worlds):
        if world is None:
            continue
        tasks += [(world, NoLearner(), s, 1) for s in first_seeds]
        tasks += [(world, NoLearner(), s, max_hits) for s in run_seeds]
        owners += [(index, "first")] * drops + [(index, "run")] * runs
    if progress is not None:
        progress(0, len(tasks))  # the total from the start: a log's first line has its count
    results = (executor or Executor()).map(
        juggling_run, tasks,
        None if progress is None else lambda n: progress(n, len(tasks)))
    measured: dict[int, dict[str, list]] = {}
    for (index, kind), result in zip(owners, results, strict=True):
        measured.setdefault(index, {"first": [], "run": []})[kind].append(result)
    conditions = []
    for index, (label, key, world, note) in enumerate(worlds):
        if world is None:
            conditions.append(Condition(label, key, None, None, 0, None, None, note))
            continue
        errors = [r.rows[0].error for r in measured[index]["first"]
                  if r.rows and r.rows[0].executed and r.rows[0].error is not None]
        stats = run_length_stats([r.hits for r in measured[index]["run"]], max_hits=max_hits,
                                 seed=seed)
        mean = tuple(float(v) for v in np.mean(errors, axis=0)) if errors else None
        ci = (tuple(mean_confidence_interval(np.array(errors)[:, k], seed=seed)
                    for k in range(3)) if len(errors) >= 2 else None)
        conditions.append(Condition(label, key, mean, ci, len(errors), stats, None, note))
    whole, floor, parts = conditions[0], conditions[1], conditions[2:]
    gap = floor.runs.mean - whole.runs.mean
    ranked = []
    for c in parts:
        share = None
        interval = None
        if c.runs is not None and abs(gap) > GAP_TOLERANCE:
            share = ((floor.runs.mean - c.runs.mean) if mode == "alone"
                     else (c.runs.mean - whole.runs.mean)) / gap
            interval = share_interval(floor.runs.hits, whole.runs.hits, c.runs.hits,
                                      mode=mode, seed=seed)
        ranked.append(dataclasses.replace(c, share_of_gap=share, share_ci95=interval))
    ranked.sort(key=lambda c: -np.inf if c.share_of_gap is None else c.share_of_gap,
                reverse=True)
    return Budget(world=params.name, world_version=params.version,
                  world_hash=params.parameter_hash(), mode=mode, seed=seed,
                  world_condition=whole, floor=floor, conditions=tuple(ranked),
                  twin_hash=twin.parameter_hash())


# ---------------------------------------------------------------------- files
def write_files(budget: Budget, out: Path) -> dict[str, Path]:
    """budget.json, budget.md (the ranked table) and budget.png (the bar chart), replacing
    an earlier budget's together."""
    return write_together(out, lambda folder: _write_files(budget, folder))


def _write_files(budget: Budget, out: Path) -> dict[str, Path]:
    paths = {key: out / name for key, name in FILES.items()}
    paths["json"].write_text(json.dumps(budget.to_dict(), indent=2) + "\n")
    paths["table"].write_text(markdown_table(budget))
    _plot(budget, paths["chart"])
    return paths


def _runs_text(stats: RunLengthStats | None) -> str:
    if stats is None:
        return "-"
    ci = interval_text(stats.ci95, stats.runs, digits=1)
    return (f"{stats.mean:.1f}{ci}, {stats.capped_runs} of {stats.runs} capped at "
            f"{stats.max_hits}")


def _error_text(error: tuple[float, float, float] | None) -> str:
    return "-" if error is None else "(" + ", ".join(f"{e:+.3f}" for e in error) + ")"


TABLE_COLUMNS = ("condition", "share of the gap",
                 "first-hit error x, y, z (m), as the robot measured it",
                 "hits per run (95 % CI)")
"""The budget table's columns, in budget.md and on the terminal."""


def share_interval(floor_hits: Sequence[int], world_hits: Sequence[int],
                   part_hits: Sequence[int], *, mode: str,
                   seed: int | np.random.SeedSequence) -> tuple[float, float] | None:
    """95 % bootstrap interval of a share of the gap, the runs resampled *paired* (run ``k``
    of every condition starts from the same seed):

        alone:   (mean floor - mean part) / (mean floor - mean world)
        removed: (mean part - mean world) / (mean floor - mean world)

    None for fewer than two runs, or where the gap itself is not told from 0 (its own paired
    interval holds 0): the ratio's interval is then unbounded, and a finite one from the
    resamples would be meaningless (a floor and a world drawn alike gave (-9.6, 9.0))."""
    samples = tuple(np.asarray(h, dtype=float) for h in (floor_hits, world_hits, part_hits))
    if len(samples[0]) < 2:
        return None

    def gap(f: np.ndarray, w: np.ndarray, axis: int = -1) -> np.ndarray:
        return np.mean(f, axis=axis) - np.mean(w, axis=axis)

    gap_interval = bootstrap_interval(samples[:2], gap, seed=seed, confidence=0.95,
                                      paired=True, vectorized=True)
    if gap_interval is None or gap_interval[0] <= 0.0 <= gap_interval[1]:
        return None

    def share(f: np.ndarray, w: np.ndarray, p: np.ndarray, axis: int = -1) -> np.ndarray:
        f, w, p = (np.mean(x, axis=axis) for x in (f, w, p))
        with np.errstate(divide="ignore", invalid="ignore"):
            return ((f - p) if mode == "alone" else (p - w)) / (f - w)

    return bootstrap_interval(samples, share, seed=seed, confidence=0.95, paired=True,
                              vectorized=True)


def table_title(budget: Budget) -> str:
    return (f"Error budget of {budget.world} (v{budget.world_version}), mode {budget.mode}, "
            f"seed {budget.seed}")


def table_rows(budget: Budget) -> list[list[str]]:
    """The world, its noise floor, then the imperfections ranked by their share."""
    rows = []
    for c in (budget.world_condition, budget.floor, *budget.conditions):
        missing = no_resampled_interval_text(c.share_ci95, 0 if c.runs is None else c.runs.runs)
        share = "" if c.share_of_gap is None else f"{100 * c.share_of_gap:.0f} %" + (
            missing if missing is not None
            else f" ({100 * c.share_ci95[0]:.0f} to {100 * c.share_ci95[1]:.0f})")
        rows.append([c.label, share, _error_text(c.first_hit_error_m),
                     f"{_runs_text(c.runs)}{' ' + c.note if c.note else ''}"])
    return rows


def no_gap_text(budget: Budget) -> str | None:
    """Why no imperfection has a share, if none has: the world's runs were as long as its
    noise floor's (all at a low cap, say), so there is no gap to share."""
    whole, floor = budget.world_condition, budget.floor
    if (any(c.share_of_gap is not None for c in budget.conditions) or whole.runs is None
            or floor.runs is None or abs(floor.runs.mean - whole.runs.mean) > GAP_TOLERANCE):
        return None
    return (f"No shares: the world's runs were as long as its noise floor's "
            f"({whole.runs.mean:.1f} and {floor.runs.mean:.1f} hits a run, "
            f"{whole.runs.capped_runs} and {floor.runs.capped_runs} of {whole.runs.runs} at the "
            f"cap of {whole.runs.max_hits}), so there is no gap to share; a higher --max-hits "
            f"may open one.")


def better_than_floor_text(budget: Budget) -> str | None:
    """A warning where the world's runs were longer than its noise floor's: the twin misses
    something that makes the world easier (docs/DESIGN.md, section 8), and the shares divide
    a negative gap, so an imperfection that costs hits gets a negative share (None otherwise)."""
    whole, floor = budget.world_condition, budget.floor
    if whole.runs is None or floor.runs is None or (
            floor.runs.mean - whole.runs.mean) >= -GAP_TOLERANCE:
        return None
    return (f"The world's runs were longer than its noise floor's ({whole.runs.mean:.1f} "
            f"against {floor.runs.mean:.1f} hits a run): its twin misses something that makes "
            "the world easier, and the gap the shares divide is negative, so here an "
            "imperfection that costs hits has a negative share; look at the twin before "
            "reading the ranking.")


def censored_floor_text(budget: Budget) -> str | None:
    """A warning where most of the noise floor's runs reached the cap: the gap the shares
    divide is then mostly the cap's, not the world's (None otherwise)."""
    runs = budget.floor.runs
    if runs is None or 2 * runs.capped_runs <= runs.runs:
        return None
    return (f"Most of the noise floor's runs ({runs.capped_runs} of {runs.runs}) reached the "
            f"cap of {runs.max_hits}: the gap the shares divide is mostly the cap's; a "
            "higher --max-hits (the floor command's default is 2000) leaves fewer capped.")


def footnote(budget: Budget) -> str:
    """What the share and the first-hit error mean, for this mode."""
    if budget.mode == "removed":
        share = ("Share of the gap: of the run length the world loses to its noise floor, how "
                 "much removing this imperfection alone gives back (interactions make the "
                 "shares not add up; a negative share: without it the runs were shorter, for "
                 "it partly made up for the others).")
    else:
        share = ("Share of the gap: of the run length the world loses to its noise floor, how "
                 "much this imperfection explains (interactions make the shares not add up, "
                 "and one can pass 100 %: alone, an imperfection may cost more than the whole "
                 "world, whose other imperfections partly make up for it).")
    none = no_gap_text(budget)
    censored = censored_floor_text(budget)
    better = better_than_floor_text(budget)
    return ((none + " " if none else "") + (censored + " " if censored else "")
            + (better + " " if better else "") + share
            + " Means of runs that reached the cap are "
            "lower bounds; a share built on them is not a bound either way (the cap moves the gap "
            "and the part together). A share's interval (95 %, the runs resampled paired: every "
            "condition's run k starts from one seed) is wide where the gap is small, and none "
            "where the gap's own interval holds 0: there the share is noise. The first-hit "
            "error is the robot's own measurement, result − target from its cameras: an "
            "imperfection of the cameras "
            "alone changes it without changing the hit.")


def markdown_table(budget: Budget) -> str:
    lines = [f"# {table_title(budget)}", "", "| " + " | ".join(TABLE_COLUMNS) + " |",
             "|---|--:|---|---|"]
    lines += ["| " + " | ".join(row) + " |" for row in table_rows(budget)]
    lines += ["", footnote(budget)]
    return "\n".join(lines) + "\n"


def _plot(budget: Budget, path: Path) -> None:
    parts = [c for c in budget.conditions if c.share_of_gap is not None]
    lines = sum(c.key.count(" + ") + 1 for c in parts)
    fig = new_figure(figsize=(7.0, 0.35 * max(lines, 3) + 1.2))
    ax = fig.add_subplot()
    y = np.arange(len(parts))[::-1]
    shares = np.array([100 * c.share_of_gap for c in parts])
    # Each share's 95 % interval as a bar (none where the table says "no CI").
    bounds = np.array([(100 * c.share_ci95[0], 100 * c.share_ci95[1]) if c.share_ci95
                       else (s, s) for c, s in zip(parts, shares, strict=True)]).reshape(-1, 2)
    low, high = bounds[:, 0], bounds[:, 1]
    ax.barh(y, shares, xerr=np.vstack([shares - low, high - shares]), capsize=3,
            error_kw={"elinewidth": 1})
    if parts:
        ax.axvline(100.0, color="0.4", linewidth=0.8, linestyle="--")
        ax.text(100.0, 0.005, " the whole gap", transform=ax.get_xaxis_transform(),
                va="bottom", fontsize="x-small", color="0.3")
    # A grouped key ("ball.drag_coefficient + ... + air.viscosity_pas") on lines of its own,
    # so that it does not squeeze the chart.
    ax.set_yticks(y, [c.key.replace(" + ", " +\n") for c in parts], fontsize="small")
    ax.set_xlabel("share of the gap to the noise floor (%; bars: 95 % interval)")
    ax.set_title(f"What limits {budget.world} (mode {budget.mode})")
    if not parts:  # an empty frame would look like a chart of nothing
        ax.text(0.5, 0.5, textwrap.fill(no_gap_text(budget) or "no shares", 60),
                ha="center", va="center", transform=ax.transAxes, fontsize="small")
        ax.set_yticks([])
        ax.set_xticks([])
    fig.savefig(path, dpi=120)
