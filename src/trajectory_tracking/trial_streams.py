"""Random numbers per Monte Carlo trial: trial ``i``'s draws depend only on ``(seed, stream, i)``.

A chunked Monte Carlo run (:mod:`trajectory_tracking.montecarlo`) simulates trials ``[a, b)``
one chunk at a time, on any worker. For its numbers not to depend on the chunk size (nor on
which worker ran which chunk), every trial's noise comes from a fixed slice of a counter-based
generator (numpy's Philox): trial ``i`` of a stream owns the words ``[i W, (i + 1) W)`` of the
stream keyed by ``(seed, stream)``, ``W`` the words a trial draws. A chunk jumps to its first
trial's word (``Philox.advance``, four words a counter step) and draws its trials in one call,
so the cost is that of one vectorized draw whatever the chunk.

:func:`~trajectory_tracking.simulation.simulate` takes a :class:`TrialStreams` (``streams``)
instead of its single generator; it draws the actuation noise (3.1) and the pose drops from it.
"""

from __future__ import annotations

from typing import Tuple

import numpy as np

from trajectory_tracking.errors import require
from trajectory_tracking.noise import NoiseModel, smooth_unit_noise

WORDS_PER_COUNTER = 4
"""64-bit words a Philox counter step yields (``advance(1)`` skips this many)."""

NOISE_STREAM = 1
"""Stream of the actuation noise (3.1) (one per group: ``NOISE_STREAM + 16 g``)."""

DROP_STREAM = 2
"""Stream of the pose drops (one per group, as above)."""

OFFSET_STREAM = 3
"""Stream of the initial offsets drawn by the Monte Carlo runner."""

GROUP_STRIDE = 16
"""Stream numbers reserved per group."""


class TrialStreams:
    """Per-trial random streams of a seed, for the trials ``first, first + 1, ...`` of a chunk.

    Args:
        seed: the run's seed (an integer ``>= 0``).
        first: global index of the chunk's first trial.
    """

    def __init__(self, seed: int, first: int = 0) -> None:
        require(int(seed) == seed and seed >= 0, "seed", f"must be an integer >= 0, got {seed!r}")
        require(int(first) == first and first >= 0, "first", f"must be an integer >= 0, got {first!r}")
        self.seed = int(seed)
        self.first = int(first)

    def at(self, first: int) -> TrialStreams:
        """The same streams for a chunk starting at trial ``first``."""
        return TrialStreams(self.seed, first)

    def uniform(self, stream: int, n: int, words: int) -> np.ndarray:
        """``(n, words)`` draws in ``[0, 1)``: row ``j`` is trial ``first + j``'s, whatever ``n``."""
        key = np.random.SeedSequence([self.seed, int(stream)]).generate_state(2, np.uint64)
        bits = np.random.Philox(key=key)
        start = self.first * words
        bits.advance(start // WORDS_PER_COUNTER)
        skip = start % WORDS_PER_COUNTER
        x = np.random.Generator(bits).random(n * words + skip)
        return x[skip:].reshape(n, words)

    def unit(self, group: int, nz: NoiseModel, n: int, steps: int, h: float) -> Tuple[np.ndarray, np.ndarray]:
        """Unit noise ``ξ_v, ξ_w ∈ [-1, 1]`` ``(n, steps)`` of group ``group`` (cf. ``NoiseModel.unit``)."""
        if nz.is_zero:
            z = np.zeros((n, steps))
            return z, z.copy()
        stream = NOISE_STREAM + GROUP_STRIDE * int(group)
        if nz.model == "uniform":
            u = self.uniform(stream, n, 2 * steps)
            u *= 2.0  # 2 u − 1, in place
            u -= 1.0
            return u[:, :steps], u[:, steps:]
        xv = np.empty((n, steps))
        xw = np.empty((n, steps))
        for j in range(n):  # the smooth model draws a few numbers a trial: one generator each
            rng = np.random.default_rng([self.seed, stream, self.first + j])
            a, b = smooth_unit_noise(rng, 1, steps, h, nz.n_components, nz.f_min_hz, nz.f_max_hz)
            xv[j], xw[j] = a[0], b[0]
        return xv, xw

    def drops(self, group: int, n: int, steps: int) -> np.ndarray:
        """``(n, steps)`` uniforms deciding group ``group``'s pose drops (a pose is lost below ``p``)."""
        return self.uniform(DROP_STREAM + GROUP_STRIDE * int(group), n, steps)
