"""How often the run-length interval (`ci95`) covers the true mean: measured, not assumed.

Run lengths of a juggling robot are close to geometric (each hit fails with about the same
chance), skewed and, at a cap, censored. This draws ``--repeats`` samples of ``n`` geometric
run lengths of mean ``--mean`` (capped at ``--cap`` if given), computes the interval
``juggler.experiments.results.mean_confidence_interval`` gives for each (Student's t below
``T_INTERVAL_BELOW`` values, BCa bootstrap from there on) and, for comparison, both methods
at every ``n`` (below ``T_INTERVAL_BELOW`` the bootstrap called here directly, as juggler
gives none there), and prints the fraction of intervals that contain the true mean (of the capped
lengths, where capped). Nominal: 0.95.

    python benchmarks/ci_coverage.py --runs 2,3,5,10,20 --repeats 400
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

from juggler.experiments.results import (
    BOOTSTRAP_RESAMPLES,
    T_INTERVAL_BELOW,
    mean_confidence_interval,
    student_t_interval,
)


def true_mean(mean: float, cap: int | None) -> float:
    """E[min(G, cap)] of a geometric G on 0, 1, 2, ... with mean ``mean``: with q the chance
    of another hit, E[min(G, c)] = sum_{k=1..c} P(G >= k) = q (1 - q^c) / (1 - q)."""
    q = mean / (1.0 + mean)
    return mean if cap is None else q * (1.0 - q ** cap) / (1.0 - q)


def small_sample_bca(hits: np.ndarray, seed: np.random.SeedSequence) -> tuple[float, float]:
    """The bootstrap's interval of the mean below T_INTERVAL_BELOW values, which juggler's
    ``bootstrap_interval`` refuses to give: ``scipy.stats.bootstrap`` as it calls it (BCa,
    else the percentile interval), for the comparison alone."""
    from scipy.stats import bootstrap

    for method in ("BCa", "percentile"):
        with warnings.catch_warnings(), np.errstate(divide="ignore", invalid="ignore"):
            warnings.simplefilter("ignore")
            interval = bootstrap((hits,), np.mean, confidence_level=0.95,
                                 n_resamples=BOOTSTRAP_RESAMPLES, method=method,
                                 rng=np.random.default_rng(seed)).confidence_interval
        if np.isfinite(interval.low) and np.isfinite(interval.high):
            break
    return float(interval.low), float(interval.high)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", default="2,3,5,10,20", help="sample sizes, comma-separated")
    parser.add_argument("--repeats", type=int, default=400, help="samples per size")
    parser.add_argument("--mean", type=float, default=20.0, help="mean run length (hits)")
    parser.add_argument("--cap", type=int, default=None, help="hit cap (none by default)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    sizes = [int(n) for n in args.runs.split(",")]
    rng = np.random.default_rng(args.seed)
    target = true_mean(args.mean, args.cap)
    q = args.mean / (1.0 + args.mean)
    print(f"geometric run lengths, mean {args.mean:g}"
          + (f", capped at {args.cap} (true mean {target:.3f})" if args.cap else "")
          + f"; {args.repeats} samples per size; Student's t below {T_INTERVAL_BELOW} runs")
    print(f"{'runs':>5} {'ci95 (used)':>12} {'BCa':>6} {'t':>6}")
    for n in sizes:
        covered = {"used": 0, "bca": 0, "t": 0}
        for r in range(args.repeats):
            hits = rng.geometric(1.0 - q, n) - 1  # failures before the first miss
            if args.cap is not None:
                hits = np.minimum(hits, args.cap)
            seed = np.random.SeedSequence(args.seed, spawn_key=(n, r))
            intervals = {"used": mean_confidence_interval(hits, seed=seed),
                         "t": student_t_interval(hits.astype(float), confidence=0.95)}
            intervals["bca"] = (intervals["used"] if n >= T_INTERVAL_BELOW else
                                None if np.all(hits == hits[0]) else
                                small_sample_bca(hits.astype(float), seed))
            if np.all(hits == hits[0]):  # every method: the value itself
                intervals["bca"] = intervals["t"] = (float(hits[0]), float(hits[0]))
            for name, ci in intervals.items():
                covered[name] += ci is not None and ci[0] <= target <= ci[1]
        print(f"{n:>5} {covered['used'] / args.repeats:>12.3f} "
              f"{covered['bca'] / args.repeats:>6.3f} {covered['t'] / args.repeats:>6.3f}")


if __name__ == "__main__":
    main()
