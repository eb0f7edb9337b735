"""Seeded random streams: one independent ``numpy`` generator per purpose.

Every random quantity in data_synth comes from ``Generator(PCG64(SeedSequence((seed,
stream))))``. The stream number separates purposes (the directions of a random
rig, the jitter, each noise term), so that turning one effect on or off never
changes the draws of another, and the same ``seed`` always gives the same bits.
"""

from __future__ import annotations

import numbers

import numpy as np

#: Stream numbers, one per purpose. Never renumber: recipes depend on them.
STREAMS = {
    "uniform": 1,
    "cosine_weighted": 2,
    "half_vector_dense": 3,
    "jitter": 11,
    "shot": 12,
    "relative": 13,
    "floor": 14,
}


def check_seed(api: str, seed) -> int:
    """The seed as a Python int; ``ValueError`` unless it is an integer ``>= 0``."""
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise ValueError(f"`{api}(seed=...)` must be an integer >= 0, got {seed!r}.")
    return int(seed)


def generator(seed: int, stream: str) -> np.random.Generator:
    """The ``numpy`` generator of ``stream`` (a key of :data:`STREAMS`) for ``seed``."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence((seed, STREAMS[stream]))))
