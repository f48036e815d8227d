"""The drop test: the paper's bounce variability, measured from ground truth.

The solenoid drops the ball from ``height_m`` onto the still, level paddle; the ball bounces
once and comes down again. Per drop we record where it lands next (x, y, at its second touch),
how high it rose in between (apex of the ball centre) and the coefficient of restitution of the
first bounce, ``e = -v_out,z / v_in,z``. The paper measured sigma_x = sigma_y = 0.07 m and
sigma_z = 0.01 m for a 1.5 m drop.

This is the experimenter's measurement, not the robot's: the paper sets its learning
criterion from it ("variability levels were set at one standard deviation") without saying
how it was measured, and here it is taken from ground truth, the paddle levelled at the
world's true zero (as an experimenter levels it by hand). The robot's learners never see it;
only the protocol's stopping rule does. Measured by the robot's own vision and ballistic fit
instead, it would be wider by their noise, and learning would stop sooner.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from juggler.experiments.parallel import Executor, lab_for
from juggler.validation import int_parameter, seed_parameter
from juggler.world.params import WorldParams, world_argument

MAX_FLIGHT_S = 5.0
"""Give up on a drop whose ball has not come down twice by then."""


@dataclass(frozen=True)
class DropResult:
    """Every drop that bounced twice on the paddle; ``lost_drops`` counts those whose bounce
    left it (on a curved or lively paddle, say), which the statistics leave out.

    ``landing_m`` (n, 2) next landing x, y; ``apex_m`` (n,); ``restitution`` (n,), with n =
    ``drops - lost_drops``.
    """

    world: str
    seed: int
    drops: int
    height_m: float
    landing_m: np.ndarray
    apex_m: np.ndarray
    restitution: np.ndarray
    lost_drops: int = 0
    world_version: int = 1
    world_hash: str = ""

    def summary(self) -> dict:
        """The JSON-ready summary printed by ``juggler drop --json`` (statistics over the
        drops that came down on the paddle; None where there are none, and the standard
        deviations None from fewer than two)."""
        n = len(self.apex_m)

        def std(values: np.ndarray) -> float | list[float] | None:
            if n < 2:  # the sample standard deviation of one value is undefined, not 0
                return None
            out = values.std(axis=0, ddof=1)
            return out.tolist() if values.ndim == 2 else float(out)

        def mean(values: np.ndarray) -> float | list[float] | None:
            if n == 0:
                return None
            out = values.mean(axis=0)
            return out.tolist() if values.ndim == 2 else float(out)

        return {
            "world": self.world,
            "world_version": self.world_version,
            "world_hash": self.world_hash,
            "seed": self.seed,
            "drops": self.drops,
            "lost_drops": self.lost_drops,
            "height_m": self.height_m,
            "landing_mean_m": mean(self.landing_m),
            "landing_std_m": std(self.landing_m),
            "apex_mean_m": mean(self.apex_m),
            "apex_std_m": std(self.apex_m),
            "restitution_mean": mean(self.restitution),
            "restitution_std": std(self.restitution),
        }


DROPS_PER_TASK = 10
"""Drops per task handed to a worker (each drop takes ~0.05 s; fewer would be overhead)."""


def drop_test(params: WorldParams | str, *, drops: int, height_m: float | None = None,
              seed: int = 0, progress: Callable[[int], None] | None = None,
              executor: Executor | None = None) -> DropResult:
    """Drop the ball ``drops`` times onto the still, level paddle; one seed per drop is
    spawned from ``seed`` (so the drops can go to ``executor``'s workers, same numbers)."""
    params = world_argument(params)
    drops = int_parameter("drops", drops, minimum=1)
    seed = seed_parameter("seed", seed)
    if height_m is not None:
        params = dataclasses.replace(
            params, release=dataclasses.replace(params.release, height_m=height_m))
    children = np.random.SeedSequence(seed).spawn(drops)
    tasks = [(params, first, children[first:first + DROPS_PER_TASK])
             for first in range(0, drops, DROPS_PER_TASK)]
    chunks = (executor or Executor()).map(
        _drops, tasks,
        None if progress is None else lambda n: progress(min(n * DROPS_PER_TASK, drops)))
    landing, apex, restitution, kept = (np.concatenate(parts)
                                        for parts in zip(*chunks, strict=True))
    return DropResult(world=params.name, seed=seed, drops=drops, height_m=params.release.height_m,
                      landing_m=landing[kept], apex_m=apex[kept], restitution=restitution[kept],
                      lost_drops=int(np.sum(~kept)), world_version=params.version,
                      world_hash=params.parameter_hash())


def _drops(params: WorldParams, first: int, seeds: list[np.random.SeedSequence]
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Drops ``first``, ``first + 1``, ...: next landing (n, 2), apex (n,), restitution (n,)
    and whether the drop came down on the paddle twice (n,) (else its values are NaN)."""
    lab = lab_for(params)
    # The operator levels the paddle: encoder angles that cancel the zero offsets.
    level = tuple(-lab.zero_offset_rad)
    n = len(seeds)
    landing, apex, restitution = np.full((n, 2), np.nan), np.full(n, np.nan), np.full(n, np.nan)
    kept = np.zeros(n, dtype=bool)
    chunk = round(0.05 / lab.control_period_s)
    max_ticks = round(MAX_FLIGHT_S / lab.control_period_s)
    for i, child in enumerate(seeds):
        lab.reset(child, arm_positions_rad=level)
        impacts = lab.truth.impacts
        while len(impacts) < 2 and lab.tick < max_ticks and not lab.truth.ball_lost:
            lab.run_ticks(chunk, cameras=False)
        if len(impacts) < 2:
            continue  # the bounce left the paddle (or never came down): a lost drop
        kept[i] = True
        landing[i] = impacts[1].position_m[:2]
        apex[i] = impacts[0].apex_after_m
        restitution[i] = -impacts[0].outgoing_velocity_mps[2] / impacts[0].incoming_velocity_mps[2]
    return landing, apex, restitution, kept
