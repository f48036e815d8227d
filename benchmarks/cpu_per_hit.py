"""CPU time per hit of one long juggling run, the least of a few repeats, for comparing two
versions of juggler on the same machine.

The run is the bench's long run (``juggler.experiments.bench``): the paper's state-based
polynomial practised online for 160 hits (untimed), then one run capped at 200 hits from the
same spawned seed, learning online. Each repeat juggles that same run again from a copy of the
practised learner, so every repeat does the same work to the bit, and its CPU time is the
thread's own (``time.thread_time``: time the machine gave to other processes is not
counted). The least repeat is the run's cost with the least interference; the others show the
spread. A virtual machine's speed also drifts over minutes (up to 1.7x on one 2-core VM), so
compare two versions by running the script under each in turn, several times, on an
otherwise idle machine, and compare their least figures::

    python benchmarks/cpu_per_hit.py --world lab1989 --repeats 3
"""

from __future__ import annotations

import argparse
import copy
import time

from juggler.experiments.bench import PRACTICE_HITS, _practised
from juggler.experiments.runner import run_episode
from juggler.world.lab import Lab
from juggler.world.params import load_world

MAX_HITS = 200
"""Cap of the timed run, as the bench's long runs."""


def cpu_per_hit(world: str, *, repeats: int, seed: int = 0) -> tuple[int, list[float]]:
    """``(hits of the run, CPU ms a hit of each repeat)``."""
    lab = Lab(load_world(world))
    learner, _, _, run_seq = _practised(lab, PRACTICE_HITS, seed)
    child = run_seq.spawn(1)[0]
    costs, hits = [], 0
    for _ in range(repeats):
        fresh = copy.deepcopy(learner)
        t0 = time.thread_time()
        result = run_episode(lab, fresh, seed=child, max_hits=MAX_HITS, online_learning=True)
        costs.append(time.thread_time() - t0)
        hits = result.hits
    return hits, [1e3 * c / max(hits, 1) for c in costs]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--world", default="lab1989", help="built-in world or world file")
    parser.add_argument("--repeats", type=int, default=3, help="times the run is juggled")
    parser.add_argument("--seed", type=int, default=0, help="seed of practice and run")
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error("--repeats must be at least 1")
    hits, costs = cpu_per_hit(args.world, repeats=args.repeats, seed=args.seed)
    print(f"{args.world}: {hits} hits; CPU ms a hit, least of {args.repeats}: {min(costs):.1f} "
          f"(all: {', '.join(f'{c:.1f}' for c in costs)})")


if __name__ == "__main__":
    main()
