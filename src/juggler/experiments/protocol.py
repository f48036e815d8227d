"""The paper's whole protocol (sections 3-4) as one experiment: ``juggler reproduce``.

1. Bounce variability: the drop test (the learning criterion is one standard deviation).
2. First hit: target (0, 0, 1.0), constant correction (equations 4-6), 5 drops averaged per
   iteration, until every error component is below the bounce variability.
3. Second hit: from the first hit's learned aim; single trials until the criterion is met,
   then 3-trial averages until it is met again (averages also after 8 single trials that did
   not meet it: one trial is as noisy as the bounce).
4. Juggling with the learned aims (first-hit aim for hit 1, second-hit aim for the rest).
5. State-based polynomial Δaim(x, y) fitted to those hits (equation 7); juggling with it.
Plus the no-learning baseline. Every number the robot learns from is its own measurement;
ground truth only referees (a run ends at the first miss) and is reported beside.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

import juggler
from juggler.experiments.drop import drop_test
from juggler.experiments.juggle import TARGET, RunResult, run_once
from juggler.learning import (
    ByHitIndex,
    ConstantCorrectionLearner,
    HitRecord,
    Learner,
    NoLearner,
    PolynomialStateLearner,
    mean_error_map,
)
from juggler.robot.config import RobotConfig
from juggler.world.lab import Lab
from juggler.world.params import WorldParams

CONDITIONS = ("none", "constant", "state_based")


@dataclass(frozen=True)
class ProtocolConfig:
    """Sizes of the protocol's steps (the paper's where it gives them)."""

    drops: int = 200
    first_hit_trials: int = 5
    first_hit_max_iterations: int = 8
    second_hit_single_until_met: bool = True
    # Single trials are as noisy as the bounce itself: after this many without meeting the
    # criterion, average ``second_hit_averaged_trials`` trials per iteration anyway.
    second_hit_single_max_iterations: int = 8
    second_hit_averaged_trials: int = 3
    second_hit_max_iterations: int = 20
    juggling_runs: int = 20
    max_hits: int = 100


Progress = Callable[[str, int, int], None]


def _noop(stage: str, done: int, total: int) -> None:
    return None


def _fixed(correction: np.ndarray) -> ConstantCorrectionLearner:
    """A constant-correction learner frozen at a learned correction (never updated)."""
    return ConstantCorrectionLearner(initial_correction=tuple(float(c) for c in correction))


class Protocol:
    """Runs the protocol on one world and seed; every stage draws from its own spawned seed."""

    def __init__(self, params: WorldParams, *, seed: int = 0,
                 config: ProtocolConfig | None = None,
                 progress: Progress | None = None) -> None:
        self.params = params
        self.seed = seed
        self.config = config or ProtocolConfig()
        self.progress = progress or _noop
        self.lab = Lab(params)
        (self._drop_seed, self._first_seed, self._second_seed,
         *self._juggle_seeds) = np.random.SeedSequence(seed).spawn(3 + len(CONDITIONS))
        self.rows: list[dict] = []

    # ------------------------------------------------------------------ stages
    def bounce_variability(self) -> dict:
        cfg = self.config
        result = drop_test(self.params, drops=cfg.drops,
                           seed=int(self._drop_seed.generate_state(1)[0]),
                           progress=lambda n: self.progress("drop test", n, cfg.drops))
        summary = result.summary()
        self.sigma = np.array([*summary["landing_std_m"], summary["apex_std_m"]])
        return {"drops": cfg.drops, "landing_std_m": summary["landing_std_m"],
                "apex_std_m": summary["apex_std_m"]}

    def _trial(self, learner: Learner, seed: np.random.SeedSequence,
               max_hits: int) -> RunResult:
        return run_once(self.lab, learner, seed=seed, max_hits=max_hits)

    def first_hit(self) -> dict:
        """Constant correction of the first hit, ``first_hit_trials`` drops per iteration."""
        cfg = self.config
        k = cfg.first_hit_trials
        learner = ConstantCorrectionLearner(trials_per_iteration=k)
        seeds = iter(self._first_seed.spawn(cfg.first_hit_max_iterations * k * 4))
        iterations = []
        for it in range(cfg.first_hit_max_iterations):
            aim = learner.propose_aim(TARGET, _dummy_state()).tolist()
            results = []
            while len(results) < k:
                run = self._trial(_fixed(learner.correction_), next(seeds), max_hits=1)
                record = run.logs[0].record() if run.logs else None
                if record is None or not run.logs[0].plan.executed:
                    continue  # the robot did not see its own result: a void trial
                results.append(record)
                self._keep_rows("first_hit", it, run)
            error = _learn_iteration(learner, aim, results, iterations)
            self.progress("first hit", it + 1, cfg.first_hit_max_iterations)
            if np.all(np.abs(error) < self.sigma):
                break
        converged = bool(np.all(np.abs(np.asarray(iterations[-1]["error"])) < self.sigma))
        # The learned aim is the one that met the criterion (the last one tried).
        self.first_correction = np.asarray(TARGET) - np.asarray(iterations[-1]["aim"])
        return {"iterations": iterations, "learned_aim": iterations[-1]["aim"],
                "converged": converged}

    def second_hit(self) -> dict:
        """Constant correction of the second hit, from the first hit's learned aim."""
        cfg = self.config
        learner = ConstantCorrectionLearner(
            trials_per_iteration=1,
            initial_correction=tuple(float(c) for c in self.first_correction))
        seeds = iter(self._second_seed.spawn(cfg.second_hit_max_iterations * 3 * 6))
        iterations = []
        met_single = False
        for it in range(cfg.second_hit_max_iterations):
            averaging = met_single or it >= cfg.second_hit_single_max_iterations
            k = cfg.second_hit_averaged_trials if averaging else 1
            learner.set_trials_per_iteration(k)
            aim = learner.propose_aim(TARGET, _dummy_state(2)).tolist()
            results: list[HitRecord] = []
            while len(results) < k:
                policy = ByHitIndex(first=_fixed(self.first_correction),
                                    rest=_fixed(learner.correction_))
                run = self._trial(policy, next(seeds), max_hits=2)
                if len(run.logs) < 2 or not run.logs[1].plan.executed:
                    continue  # the first hit missed: no second hit to learn from
                record = run.logs[1].record()
                if record is None:
                    continue
                results.append(record)
                self._keep_rows("second_hit", it, run)
            error = _learn_iteration(learner, aim, results, iterations)
            self.progress("second hit", it + 1, cfg.second_hit_max_iterations)
            if np.all(np.abs(error) < self.sigma):
                if averaging or not cfg.second_hit_single_until_met:
                    break
                met_single = True
        converged = bool(np.all(np.abs(np.asarray(iterations[-1]["error"])) < self.sigma))
        self.second_correction = np.asarray(TARGET) - np.asarray(iterations[-1]["aim"])
        return {"iterations": iterations, "learned_aim": iterations[-1]["aim"],
                "converged": converged}

    def juggling(self, condition: str, make_policy: Callable[[], Learner]) -> list[RunResult]:
        cfg = self.config
        seeds = self._juggle_seeds[CONDITIONS.index(condition)].spawn(cfg.juggling_runs)
        runs = []
        for i, child in enumerate(seeds):
            run = self._trial(make_policy(), child, max_hits=cfg.max_hits)
            self._keep_rows(condition, i, run)
            runs.append(run)
            self.progress(f"juggling: {condition}", i + 1, cfg.juggling_runs)
        return runs

    # ------------------------------------------------------------------ the whole
    def run(self) -> dict:
        started = time.perf_counter()
        results: dict = {"world": self.params.name, "seed": self.seed,
                         "juggler_version": juggler.__version__}
        results["bounce_variability"] = self.bounce_variability()
        results["first_hit"] = self.first_hit()
        results["second_hit"] = self.second_hit()
        juggling = {}
        none_runs = self.juggling("none", NoLearner)
        juggling["none"] = _stats(none_runs)
        constant_runs = self.juggling(
            "constant", lambda: ByHitIndex(first=_fixed(self.first_correction),
                                           rest=_fixed(self.second_correction)))
        juggling["constant"] = _stats(constant_runs)
        practice = _records(constant_runs, from_hit=2)
        records = _on_paddle_face(practice)
        state_model = PolynomialStateLearner()
        if len(records) >= state_model.min_records:
            state_model.fit(records)
            results["state_model"] = state_model.describe()
            results["state_model"]["rim_hits_excluded"] = len(practice) - len(records)
            state_runs = self.juggling(
                "state_based", lambda: ByHitIndex(first=_fixed(self.first_correction),
                                                  rest=_refit(state_model, records)))
            juggling["state_based"] = _stats(state_runs)
            after = _map(_on_paddle_face(_records(state_runs, from_hit=2)))
        else:
            # Too few practice hits to fit 6 coefficients: the condition cannot be run.
            results["state_model"] = None
            after = {}
        results["juggling"] = juggling
        results["error_maps"] = {"before": _map(records), "after": after,
                                 "edges_m": mean_error_map(records).edges_m.tolist()}
        results["elapsed_s"] = time.perf_counter() - started
        results["checks"] = checks(results, self.sigma)
        return results

    def _keep_rows(self, condition: str, run: int, result: RunResult) -> None:
        for row in result.rows:
            self.rows.append({"condition": condition, "run": run, **row})


def _learn_iteration(learner: ConstantCorrectionLearner, aim: list[float],
                     results: list[HitRecord], iterations: list[dict]) -> np.ndarray:
    """Update the learner from one iteration's trials; log the iteration; return its error."""
    for record in results:
        learner.update(record)
    mean = np.mean([r.result for r in results], axis=0)
    error = mean - np.asarray(TARGET)
    iterations.append({"aim": aim, "result": mean.tolist(), "error": error.tolist(),
                       "trials": len(results)})
    return error


def _dummy_state(hit_index: int = 1):
    from juggler.learning import HitState

    return HitState(hit_index=hit_index, contact_xy_m=(0.0, 0.0),
                    incoming_velocity_mps=(0.0, 0.0, -5.0))


def _refit(model: PolynomialStateLearner, records: list[HitRecord]) -> PolynomialStateLearner:
    """A fresh copy of the fitted state model for one run (fixed during the run)."""
    return PolynomialStateLearner(min_records=model.min_records).fit(records)


def _records(runs: list[RunResult], *, from_hit: int) -> list[HitRecord]:
    """The robot's records of executed hits from ``from_hit`` on."""
    out = []
    for run in runs:
        for log in run.logs:
            if log.plan.hit_index >= from_hit and log.plan.executed:
                record = log.record()
                if record is not None:
                    out.append(record)
    return out


def _on_paddle_face(records: list[HitRecord]) -> list[HitRecord]:
    """The records whose predicted contact has the whole ball on the paddle's face (rim hits
    are not practice: see :meth:`HitState.on_paddle_face`)."""
    cfg = RobotConfig()
    return [r for r in records
            if r.state.on_paddle_face(cfg.paddle_half_size_m, cfg.ball_radius_m)]


def _map(records: list[HitRecord]) -> dict:
    """The paper's Figure 5: mean error per paddle cell, [ix][iy], None where empty."""
    if not records:
        return {}
    m = mean_error_map(records)

    def cells(values: np.ndarray) -> list:
        return [[None if np.isnan(v) else float(v) for v in row] for row in values]

    return {"x": cells(m.mean[..., 0]), "y": cells(m.mean[..., 1]), "z": cells(m.mean[..., 2]),
            "count": m.count.astype(int).tolist()}


def _stats(runs: list[RunResult]) -> dict:
    hits = [r.hits for r in runs]
    return {"hits": hits, "mean": float(np.mean(hits)), "min": int(np.min(hits)),
            "max": int(np.max(hits))}


def checks(results: dict, sigma: np.ndarray) -> list[dict]:
    """The issue's targets on this run, each with its measured figure and verdict."""
    out = []

    def add(name: str, target: str, measured: str, passed: bool) -> None:
        out.append({"name": name, "target": target, "measured": measured,
                    "passed": bool(passed)})

    first = results["first_hit"]
    n_first = len(first["iterations"])
    add("first hit converges", "<= 6 iterations", f"{n_first} iterations "
        f"({'converged' if first['converged'] else 'not converged'})",
        first["converged"] and n_first <= 6)
    e0 = np.asarray(first["iterations"][0]["error"])
    learned = np.asarray(first["learned_aim"]) - np.asarray(TARGET)
    add("learned first-hit aim opposes the initial error", "sign(aim - target) = -sign(error)",
        f"error {np.round(e0, 3).tolist()}, aim - target {np.round(learned, 3).tolist()}",
        bool(np.all(np.sign(learned) == -np.sign(e0))))
    e_second = np.asarray(results["second_hit"]["iterations"][0]["error"])
    add("first-hit aim does not transfer to the second hit", "first second-hit error > sigma",
        f"{np.round(e_second, 3).tolist()} vs sigma {np.round(sigma, 3).tolist()}",
        bool(np.any(np.abs(e_second) > sigma)))
    j = results["juggling"]
    none, const = j["none"]["mean"], j["constant"]["mean"]
    # Not run (too few practice hits to fit): counts as no hits, so the checks fail.
    state = j["state_based"]["mean"] if "state_based" in j else 0.0
    add("ordering of mean hits", "none < constant < state-based",
        f"{none:.2f} < {const:.2f} < {state:.2f}", none < const < state)
    add("constant at least 2x none", ">= 2x", f"{const / max(none, 1e-9):.2f}x",
        const >= 2 * none)
    add("state-based at least 2x constant", ">= 2x", f"{state / max(const, 1e-9):.2f}x",
        state >= 2 * const)
    add("state-based mean hits", ">= 15", f"{state:.2f}", state >= 15)
    return out
