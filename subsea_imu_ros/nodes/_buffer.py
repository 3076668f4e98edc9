"""A growing in-memory record of IMU samples for the nodes that need the whole launch."""

from __future__ import annotations

import numpy as np

from ..core.types import ImuSamples

__all__ = ["SampleBuffer"]


class SampleBuffer:
    """Append samples one at a time or in blocks (amortised O(1)); ``samples()`` copies them out.

    ``max_samples`` bounds memory: beyond it the oldest samples are discarded (``discarded``
    counts them) -- a launch summary needs the hang too, so that is reported by the owner.
    """

    def __init__(self, max_samples: int = 2_000_000, frame_id: str = "imu_link") -> None:
        self.max_samples = int(max_samples)
        self.frame_id = frame_id
        self._t = np.zeros(1024, np.int64)
        self._w = np.zeros((1024, 3))
        self._f = np.zeros((1024, 3))
        self._n = 0
        self.discarded = 0

    def __len__(self) -> int:
        return self._n

    def _room(self, k: int) -> None:
        need = self._n + k
        if need > self.max_samples:
            drop = need - self.max_samples
            keep = self._n - drop
            self._t[:keep] = self._t[drop:self._n]
            self._w[:keep] = self._w[drop:self._n]
            self._f[:keep] = self._f[drop:self._n]
            self._n = keep
            self.discarded += drop
            need = self._n + k
        if need > self._t.shape[0]:
            cap = max(need, 2 * self._t.shape[0])
            for name, shape in (("_t", (cap,)), ("_w", (cap, 3)), ("_f", (cap, 3))):
                old = getattr(self, name)
                new = np.zeros(shape, old.dtype)
                new[:self._n] = old[:self._n]
                setattr(self, name, new)

    def append(self, t_ns: int, omega_b, f_b) -> None:
        self._room(1)
        self._t[self._n] = t_ns
        self._w[self._n] = omega_b
        self._f[self._n] = f_b
        self._n += 1

    def extend(self, block: ImuSamples) -> None:
        k = len(block)
        self._room(k)
        self._t[self._n:self._n + k] = block.t_ns
        self._w[self._n:self._n + k] = block.omega_b
        self._f[self._n:self._n + k] = block.f_b
        self._n += k

    @property
    def last_t_ns(self) -> int | None:
        return int(self._t[self._n - 1]) if self._n else None

    def samples(self, start: int = 0, stop: int | None = None) -> ImuSamples:
        stop = self._n if stop is None else min(stop, self._n)
        return ImuSamples(self._t[start:stop].copy(), self._w[start:stop].copy(), self._f[start:stop].copy(),
                          frame_id=self.frame_id)

    def clear(self) -> None:
        self._n = 0
        self.discarded = 0
