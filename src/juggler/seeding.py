"""Seeds: every random draw of a run comes from a generator spawned from the run's seed.

``numpy.random.SeedSequence.spawn`` counts the children it has made *in the object*, so a
seed object handed to two runs in one process gives the second other children than a copy of
it gives in a worker process: the numbers would depend on ``--jobs``. :func:`spawned` makes
the same children as a first ``spawn`` without touching the object, so a seed means the same
draws wherever and however often it is used.
"""

from __future__ import annotations

import numpy as np

from juggler.validation import seed_parameter

SeedLike = int | np.random.SeedSequence


def spawned(seed: SeedLike, n: int) -> list[np.random.SeedSequence]:
    """The ``n`` children ``SeedSequence(seed).spawn(n)`` gives on a fresh sequence (for a
    SeedSequence, those of its first ``spawn``), leaving ``seed`` unchanged."""
    # Checked: SeedSequence(None) would draw fresh entropy, other numbers on every call.
    root = seed_parameter("seed", seed)
    if not isinstance(root, np.random.SeedSequence):
        root = np.random.SeedSequence(root)
    return [np.random.SeedSequence(root.entropy, spawn_key=(*root.spawn_key, i),
                                   pool_size=root.pool_size)
            for i in range(n)]
