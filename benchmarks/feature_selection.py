"""How often ``features="auto"`` takes in a state variable the data do not depend on.

Synthetic hits: contact point (x, y) uniform over ±0.15 m, incoming velocity noise around
(0, 0, -4.4) m/s, aims jittered by 2 cm around the target, and a needed correction
``result - aim = c + B (x, y) + noise`` (1 cm): it depends on x and y alone. For each learner
and number of hits, ``--sets`` independent sets are fitted and the sets whose
``selected_features_`` hold an incoming velocity (vx, vy or vz) are counted, and those that
hold both x and y (the variables the correction does depend on).

    python benchmarks/feature_selection.py --learners lwr,rls,gp --hits 12,30,60 --sets 10
"""

from __future__ import annotations

import argparse

import numpy as np

from juggler.learning import make_learner
from juggler.learning.records import HitRecord, HitState

OFFSET_M = np.array([0.02, -0.015, 0.05])
SLOPES = np.array([[0.3, -0.1], [0.05, 0.2], [-0.2, 0.4]])
"""Per component of the needed correction, its slope in x and in y (m per m)."""
VELOCITIES = ("vx", "vy", "vz")


def records(n: int, seed: int, noise_m: float = 0.01) -> list[HitRecord]:
    """``n`` synthetic hits whose needed correction depends on the contact point alone."""
    rng = np.random.default_rng(seed)
    target = np.array([0.0, 0.0, 1.0])
    out = []
    for _ in range(n):
        xy = rng.uniform(-0.15, 0.15, 2)
        velocity = (rng.normal(0, 0.1), rng.normal(0, 0.1), -4.4 + rng.normal(0, 0.1))
        aim = target + rng.normal(0, 0.02, 3)
        result = aim + OFFSET_M + SLOPES @ xy + rng.normal(0, noise_m, 3)
        out.append(HitRecord(HitState(2, tuple(xy), velocity), tuple(target), tuple(aim),
                             tuple(result)))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--learners", default="lwr,rls,gp")
    parser.add_argument("--hits", default="12,30,60")
    parser.add_argument("--sets", type=int, default=10)
    args = parser.parse_args()
    for name in args.learners.split(","):
        for n in (int(h) for h in args.hits.split(",")):
            chosen = [make_learner(name, features="auto").fit(records(n, 1000 + k))
                      .selected_features_ for k in range(args.sets)]
            spurious = sum(any(v in features for v in VELOCITIES) for features in chosen)
            both = sum({"x", "y"} <= set(features) for features in chosen)
            print(f"{name} {n} hits: an incoming velocity taken in {spurious} of "
                  f"{args.sets} sets, x and y both in {both}; {chosen}", flush=True)


if __name__ == "__main__":
    main()
