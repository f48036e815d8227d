"""Cross-entropy search for a linear aim policy in ``juggler/PaddleAim-v0``.

The policy offsets the aim from the target linearly in where the robot expects to meet the
ball (the state the paper's learners condition on, its equation 7):

    action = W f + b,   f = (contact_x_m, contact_y_m) / 0.23 m   (the paddle's half side)

with ``W`` (3 x 2, m) and ``b`` (3, m): nine numbers. The cross-entropy method samples a
population of them from a Gaussian, scores each by its mean return over a few episodes
(common seeds within an iteration, so that candidates are compared on the same drops), and
refits the Gaussian to the best quarter. Before and after, the policy is scored by the mean
number of hits per episode on the same held-out episodes; ``b = W = 0`` (aim = target) is
the robot without learning.

    PYTHONPATH=src python examples/cem_linear_policy.py --iterations 8 --population 10 \
        --episodes 3 --seed 0

Measured with those arguments (the defaults) on lab1989 (world version 2): mean hits 1.00
before, 18.90 after, 6 of the 10 held-out episodes reaching the cap of 25 hits (so a lower
bound), in 54 s on an idle core. Three episodes
per candidate matter: with two, a first iteration can draw drops that every candidate loses
at once, and the tied scores pick arbitrary elites.

Needs the ``gym`` extra (``pip install -e '.[gym]'`` in the checkout).
"""

from __future__ import annotations

import argparse
import math
import time

# juggler first: importing it pins NumPy's kernels before NumPy loads (the README's Python
# API), so the example computes the command line's numbers on any x86-64 CPU.
from juggler.envs import ENV_ID  # isort: skip
from juggler.experiments.results import run_length_stats  # isort: skip

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

PADDLE_HALF_SIDE_M = 0.23
"""Scales the contact point to about [-1, 1] on the paddle, so W's entries are in metres."""
ELITE_FRACTION = 0.25
INITIAL_STD = np.concatenate([np.full(6, 0.1),          # W: 0.1 m per half paddle
                              [0.15, 0.15, 0.1]])       # b: reaches lab1989's ~0.25 m miss
"""Initial search spread (m): wide enough to find lab1989's constant correction (about
(0.22, -0.25, -0.12) m) within two standard deviations."""
MIN_STD = 0.01
"""Floor of the spread (m), below the lab's own 0.07 m landing spread: the search keeps
exploring a little instead of collapsing on a lucky candidate."""


def act(theta: np.ndarray, obs: np.ndarray) -> np.ndarray:
    """The policy's aim offset (m) for an observation: ``W f + b``."""
    weights, bias = theta[:6].reshape(3, 2), theta[6:]
    return weights @ (obs[1:3] / PADDLE_HALF_SIDE_M) + bias


def run(env: gym.Env, theta: np.ndarray, seed: int) -> tuple[float, int]:
    """One episode from reset seed ``seed``: its return and its hits (the referee's count)."""
    obs, _ = env.reset(seed=seed)
    total, hits = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(act(theta, obs))
        total += reward
        hits = info["ground_truth"]["successful_hits"]  # evaluation only: not seen by the policy
        if terminated or truncated:
            return total, hits


def evaluate(env: gym.Env, theta: np.ndarray, seeds: list[int]) -> tuple[float, list[int]]:
    """Mean return and the hits of each episode over ``seeds``."""
    outcomes = [run(env, theta, s) for s in seeds]
    return float(np.mean([r for r, _ in outcomes])), [h for _, h in outcomes]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=8, help="CEM iterations")
    parser.add_argument("--population", type=int, default=10, help="candidates per iteration")
    parser.add_argument("--episodes", type=int, default=3,
                        help="training episodes per candidate (same seeds within an iteration)")
    parser.add_argument("--eval-episodes", type=int, default=10,
                        help="held-out episodes scored before and after")
    parser.add_argument("--seed", type=int, default=0, help="seeds everything below")
    parser.add_argument("--world", default="lab1989", help="world name or file")
    parser.add_argument("--max-hits", type=int, default=25, help="the episode's cap on hits")
    args = parser.parse_args()
    for name, least in (("iterations", 1), ("population", 1), ("episodes", 1),
                        ("eval_episodes", 1), ("max_hits", 2)):  # the environment's least
        if getattr(args, name) < least:
            parser.error(f"--{name.replace('_', '-')} must be >= {least}, got "
                         f"{getattr(args, name)}")

    started = time.perf_counter()
    # One seed in, independent streams out: sampling, training episodes, held-out episodes.
    sample_seq, train_seq, eval_seq = np.random.SeedSequence(args.seed).spawn(3)
    rng = np.random.default_rng(sample_seq)
    train_rng = np.random.default_rng(train_seq)
    eval_seeds = [int(s) for s in eval_seq.generate_state(args.eval_episodes)]
    env = gym.make(ENV_ID, world=args.world, max_hits=args.max_hits)

    mean, std = np.zeros(9), INITIAL_STD.copy()
    n_elite = max(2, math.ceil(ELITE_FRACTION * args.population))
    print(f"world {args.world}, seed {args.seed}, max {args.max_hits} hits per episode")
    print(f"held-out episodes (reset seeds): {eval_seeds}")
    _, before = evaluate(env, mean, eval_seeds)
    print(f"before (aim = target): hits per episode {before}: "
          f"{run_length_stats(before, max_hits=args.max_hits, seed=args.seed).describe()}")

    for iteration in range(1, args.iterations + 1):
        seeds = [int(s) for s in train_rng.integers(2**31, size=args.episodes)]
        candidates = mean + std * rng.standard_normal((args.population, 9))
        scores, hits = zip(*(evaluate(env, c, seeds) for c in candidates), strict=True)
        order = np.argsort(scores)[::-1][:n_elite]
        elites = candidates[order]
        mean, std = elites.mean(axis=0), np.maximum(elites.std(axis=0), MIN_STD)
        elite_hits = np.mean([np.mean(hits[i]) for i in order])
        print(f"iteration {iteration}: best return {scores[order[0]]:.1f}, elite mean hits "
              f"{elite_hits:.2f}, b = {np.round(mean[6:], 3).tolist()} m")

    _, after = evaluate(env, mean, eval_seeds)
    print(f"after: hits per episode {after}: "
          f"{run_length_stats(after, max_hits=args.max_hits, seed=args.seed).describe()}")
    print(f"policy: W = {np.round(mean[:6].reshape(3, 2), 3).tolist()} m, "
          f"b = {np.round(mean[6:], 3).tolist()} m")
    print(f"{time.perf_counter() - started:.0f} s")
    env.close()


if __name__ == "__main__":
    main()
