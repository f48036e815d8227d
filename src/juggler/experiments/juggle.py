"""Juggling runs: the robot juggles in the lab until the first miss; ground truth referees.

A run starts with the solenoid drop and ends at the first miss (the ball does not come down
on the paddle again) or after ``max_hits`` successful hits. ``hits`` counts successful hits:
hit k succeeds when the ball lands on the paddle after it (ground truth: the (k+1)-th
ball-paddle contact happens).

Each hit's row joins the robot's own record (state estimate, aim, measured result, error)
with ground truth for evaluation (true landing and apex of the flight after the hit).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from juggler.learning import Learner
from juggler.robot.config import RobotConfig
from juggler.robot.controller import HitLog, JugglingController
from juggler.world.lab import Lab
from juggler.world.params import WorldParams

TARGET = (0.0, 0.0, 1.0)
"""The paper's task goal: land at the paddle centre after rising to 1.0 m."""
RUN_TIMEOUT_PER_HIT_S = 3.0


@dataclass
class RunResult:
    """One juggling run: the count of successful hits and every hit's row."""

    hits: int
    logs: list[HitLog]
    rows: list[dict] = field(default_factory=list)


def run_once(lab: Lab, learner: Learner, *, seed: np.random.SeedSequence, max_hits: int,
             config: RobotConfig | None = None, online_learning: bool = False,
             target: tuple[float, float, float] = TARGET) -> RunResult:
    """One run in ``lab`` with ``learner`` choosing the aims."""
    config = config or RobotConfig()
    lab.reset(seed, arm_positions_rad=config.ready_pose_rad)
    truth = lab.truth
    controller = JugglingController(lab.port, learner, config=config, target=target,
                                    online_learning=online_learning)

    def stop() -> bool:
        # The referee: the ball is lost, or hit max_hits has come down on the paddle.
        return truth.ball_lost or len(truth.impacts) > max_hits

    logs = controller.run(max_hits=max_hits + 1, stop=stop,
                          timeout_s=RUN_TIMEOUT_PER_HIT_S * (max_hits + 2))
    impacts = truth.impacts
    hits = min(max(len(impacts) - 1, 0), max_hits)
    rows = []
    for k, log in enumerate(logs):
        plan = log.plan
        true_next = impacts[k + 1].position_m[:2] if k + 1 < len(impacts) else None
        true_apex = impacts[k].apex_after_m if k < len(impacts) else None
        row = {
            "hit": plan.hit_index,
            "time_s": plan.time_s,
            "executed": plan.executed,
            "success": k < hits,
            "state_x_m": plan.state.contact_xy_m[0],
            "state_y_m": plan.state.contact_xy_m[1],
            "state_vx_mps": plan.state.incoming_velocity_mps[0],
            "state_vy_mps": plan.state.incoming_velocity_mps[1],
            "state_vz_mps": plan.state.incoming_velocity_mps[2],
            "aim_x_m": plan.aim[0], "aim_y_m": plan.aim[1], "aim_z_m": plan.aim[2],
        }
        for axis, i in (("x", 0), ("y", 1), ("z", 2)):
            row[f"result_{axis}_m"] = None if log.result is None else float(log.result[i])
            row[f"error_{axis}_m"] = (None if log.result is None
                                      else float(log.result[i] - plan.target[i]))
        row["true_result_x_m"] = None if true_next is None else float(true_next[0])
        row["true_result_y_m"] = None if true_next is None else float(true_next[1])
        row["true_result_z_m"] = None if true_apex is None else float(true_apex)
        rows.append(row)
    return RunResult(hits=hits, logs=logs, rows=rows)


def juggle(params: WorldParams, make_learner: Callable[[], Learner], *, runs: int,
           max_hits: int, seed: int = 0, config: RobotConfig | None = None,
           online_learning: bool = False,
           progress: Callable[[int], None] | None = None) -> list[RunResult]:
    """``runs`` juggling runs, each with a fresh learner and a seed spawned from ``seed``."""
    if runs < 1:
        raise ValueError(f"runs must be >= 1, got {runs}")
    if max_hits < 1:
        raise ValueError(f"max_hits must be >= 1, got {max_hits}")
    lab = Lab(params)
    results = []
    for i, child in enumerate(np.random.SeedSequence(seed).spawn(runs)):
        results.append(run_once(lab, make_learner(), seed=child, max_hits=max_hits,
                                config=config, online_learning=online_learning))
        if progress is not None:
            progress(i + 1)
    return results


def summarize(world: str, seed: int, results: list[RunResult]) -> dict:
    """The JSON summary of ``juggler juggle``."""
    hits = [r.hits for r in results]
    errors = np.array([[row[f"error_{a}_m"] for a in "xyz"] for r in results for row in r.rows
                       if row["error_x_m"] is not None and row["success"]], dtype=float)
    landing_rms = (float(np.sqrt(np.mean(errors[:, :2] ** 2))) if len(errors) else None)
    return {
        "world": world,
        "seed": seed,
        "runs": [{"hits": r.hits,
                  "mean_error_m": (np.nanmean([[row[f"error_{a}_m"] for a in "xyz"]
                                               for row in r.rows if row["error_x_m"] is not None],
                                              axis=0).tolist()
                                   if any(row["error_x_m"] is not None for row in r.rows)
                                   else None)}
                 for r in results],
        "mean_hits": float(np.mean(hits)),
        "min_hits": int(np.min(hits)),
        "max_hits": int(np.max(hits)),
        "landing_error_rms_m": landing_rms,
    }
