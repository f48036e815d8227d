"""How often can *any* first-hit learner meet the criterion at a given iteration?

The protocol's first-hit stage (``juggler.experiments.protocol.Protocol.first_hit``) ends an
iteration when the mean error of its 5 trials is under one drop-test standard deviation on
every axis, ``|mean_5(result) - target| < sigma``. That test is itself noisy: the 5-trial mean
scatters by about ``sigma / sqrt(5)`` about the aim's true mean result, so even an aim whose
mean result *is* the target fails it now and then, and an aim learned from one 5-trial
iteration carries that iteration's noise too.

For each seed this script measures both on the world itself:

1. the protocol's drop test and its Newton first-hit stage (as ``juggler reproduce
   --first-hit-learner newton`` runs them), giving the learned correction;
2. an *oracle* aim: two more Newton iterations of ``--oracle-trials`` trials each (100), whose
   mean is ~sigma / 10 from the aim's true mean: as near to the best constant aim as practice
   can get;
3. ``--repeats`` fresh 5-trial iterations at the oracle aim, frozen: the share that meets the
   criterion is the ceiling of any learner's pass rate on one iteration;
4. ``--repeats`` replays of the stage's first two iterations with fresh trials: a 5-trial
   iteration at the unlearned aim, one identified Newton step from its mean, a second 5-trial
   iteration. The share whose second iteration passes is the chance that this learner
   "converges in 2 iterations" on the seed;
5. ``--repeats`` replays of the same with a *perfect* step: one that knows the unlearned
   aim's true mean error (its mean over ``--oracle-trials`` trials) and the oracle aim, and
   errs only by the first iteration's own noise, ``Δaim_2 = oracle + J⁻¹ (e_1 - mean e_1)``
   with the stage's identified Jacobian ``J``. No learner that steps from the first
   iteration's 5-trial mean can do better: its pass share is the ceiling of "converges in 2
   iterations" on the seed.

Every trial is a real juggling run of the world (``juggling_run``), seeded from the run's
seed; ground truth is not read. Usage::

    python benchmarks/first_hit_noise_limit.py --seeds 0-9 --repeats 40 --jobs 2
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from juggler.cli import seed_range
from juggler.experiments.parallel import Executor
from juggler.experiments.protocol import (
    TARGET,
    Protocol,
    ProtocolConfig,
    _children,
    _fixed,
    _stage_learner,
)
from juggler.learning.newton import NewtonCorrectionLearner
from juggler.world.params import load_world


def _mean_error(records) -> np.ndarray:
    return np.mean([r.result for r in records], axis=0) - np.asarray(TARGET)


def _iterate(protocol: Protocol, seeds, correction: np.ndarray, trials: int,
             learner: NewtonCorrectionLearner | None = None) -> np.ndarray:
    """One iteration of ``trials`` trials at ``correction``; updates ``learner`` if given.
    Returns the iteration's mean error (m)."""
    records = protocol._iteration_records(  # the protocol's own trials, void ones skipped
        "first hit", 0, trials, seeds, lambda c=correction: _fixed(c), hit=1)
    if learner is not None:
        for record in records:
            learner.update(record)
    return _mean_error(records)


def replay_first_two(protocol: Protocol, seeds) -> tuple[np.ndarray, np.ndarray]:
    """The Newton first-hit stage's first two iterations afresh, on trial seeds ``seeds``:
    the mean errors (m) of iteration 1 (the unlearned aim) and of iteration 2 (one step)."""
    learner = _stage_learner("newton", trials=5)  # the stage's own learner
    first = _iterate(protocol, seeds, learner.correction_.copy(), 5, learner)
    return first, _iterate(protocol, seeds, learner.correction_.copy(), 5)


def replay_perfect_step(protocol: Protocol, seeds, oracle: np.ndarray,
                        unlearned_error: np.ndarray) -> np.ndarray:
    """The first two iterations afresh with a perfect step (see the module, item 5): the mean
    error (m) of iteration 2, whose aim misses the oracle only by iteration 1's noise."""
    learner = _stage_learner("newton", trials=5)
    first = _iterate(protocol, seeds, learner.correction_.copy(), 5, learner)
    perfect = oracle + np.linalg.solve(learner.jacobians_[0], first - unlearned_error)
    return _iterate(protocol, seeds, perfect, 5)


def measure(seed: int, *, oracle_trials: int, repeats: int, jobs: int | None,
            drops: int = 200) -> dict:
    params = load_world("lab1989")
    protocol = Protocol(params, seed=seed,
                        config=ProtocolConfig(first_hit_learner="newton", drops=drops),
                        executor=Executor(jobs=jobs))
    protocol.bounce_variability()
    sigma = np.asarray(protocol.sigma)
    stage = protocol.first_hit()
    # A stream of trial seeds of this script's own, apart from the protocol's stages.
    seeds = _children(np.random.SeedSequence([seed, 2026, 12, 16]))

    oracle = _stage_learner("newton", trials=oracle_trials,
                            initial=tuple(protocol.first_correction))
    for _ in range(2):
        _iterate(protocol, seeds, oracle.correction_.copy(), oracle_trials, oracle)
    best = oracle.correction_.copy()
    check = _iterate(protocol, seeds, best, oracle_trials)  # the oracle aim's own mean error

    at_best = [_iterate(protocol, seeds, best, 5) for _ in range(repeats)]
    # The protocol's stage afresh: the unlearned aim, then one Newton step.
    one_step = [replay_first_two(protocol, seeds)[1] for _ in range(repeats)]
    # And with a perfect step from the unlearned aim's 5-trial mean.
    unlearned = _iterate(protocol, seeds, _stage_learner("newton", trials=5).correction_.copy(),
                         oracle_trials)
    perfect = [replay_perfect_step(protocol, seeds, best, unlearned) for _ in range(repeats)]

    def passes(errors) -> int:
        return int(sum(bool(np.all(np.abs(e) < sigma)) for e in errors))

    return {
        "seed": seed,
        "sigma_m": sigma.tolist(),
        "newton_iterations": len(stage.iterations),
        "oracle_mean_error_m": check.tolist(),
        "at_oracle_passes": passes(at_best),
        "one_step_passes": passes(one_step),
        "perfect_step_passes": passes(perfect),
        "repeats": repeats,
        "at_oracle_rms_m": np.sqrt(np.mean(np.square(at_best), axis=0)).tolist(),
        "one_step_rms_m": np.sqrt(np.mean(np.square(one_step), axis=0)).tolist(),
        "perfect_step_rms_m": np.sqrt(np.mean(np.square(perfect), axis=0)).tolist(),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=seed_range, default="0-9")
    ap.add_argument("--repeats", type=int, default=40)
    ap.add_argument("--oracle-trials", type=int, default=100)
    ap.add_argument("--jobs", type=int, default=None)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = []
    for seed in args.seeds:
        t0 = time.perf_counter()
        row = measure(seed, oracle_trials=args.oracle_trials, repeats=args.repeats,
                      jobs=args.jobs)
        rows.append(row)
        if not args.json:
            print(f"seed {seed}: newton {row['newton_iterations']} iterations; at the oracle "
                  f"aim {row['at_oracle_passes']}/{args.repeats} iterations pass; after one "
                  f"step {row['one_step_passes']}/{args.repeats}, after a perfect step "
                  f"{row['perfect_step_passes']}/{args.repeats}  "
                  f"({time.perf_counter() - t0:.0f} s)", flush=True)
    n = args.repeats * len(rows)
    p_best = sum(r["at_oracle_passes"] for r in rows) / n
    p_step = sum(r["one_step_passes"] for r in rows) / n
    p_perfect = sum(r["perfect_step_passes"] for r in rows) / n
    summary = {
        "seeds": [r["seed"] for r in rows],
        "at_oracle_pass_rate": p_best,
        "one_step_pass_rate": p_step,
        "perfect_step_pass_rate": p_perfect,
        # Chance that all seeds pass at iteration 2 with such a step (independent seeds).
        "all_seeds_pass_at_2": p_step ** len(rows),
        "all_seeds_pass_at_2_perfect_step": p_perfect ** len(rows),
        "all_seeds_pass_at_1_from_oracle": p_best ** len(rows),
        # 95 % Wilson intervals of the two rates.
        "at_oracle_ci95": _wilson(p_best, n),
        "one_step_ci95": _wilson(p_step, n),
        "perfect_step_ci95": _wilson(p_perfect, n),
        "rows": rows,
    }
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        print(f"pass rate at the oracle aim {p_best:.3f} {summary['at_oracle_ci95']}; after one "
              f"Newton step {p_step:.3f} {summary['one_step_ci95']}, after a perfect step "
              f"{p_perfect:.3f} {summary['perfect_step_ci95']}; all {len(rows)} seeds "
              f"converging in 2 iterations: {summary['all_seeds_pass_at_2']:.3f} (with a "
              f"perfect step {summary['all_seeds_pass_at_2_perfect_step']:.3f})")


def _wilson(p: float, n: int, z: float = 1.96) -> list[float]:
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return [round(centre - half, 4), round(centre + half, 4)]


if __name__ == "__main__":
    main()
