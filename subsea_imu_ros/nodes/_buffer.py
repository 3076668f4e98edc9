"""The integrator's bounded record of recent IMU samples, addressed by global sample index."""

from __future__ import annotations

import numpy as np

from ..core.types import ImuSamples

__all__ = ["SampleBuffer"]


class SampleBuffer:
    """Append samples one at a time (amortised O(1)); drop the oldest with :meth:`drop_before`.

    Indices are *global*: sample ``i`` is the ``i``-th appended since the start (or
    :meth:`clear`), whatever has been dropped.  ``total`` is the number appended, ``start`` the
    index of the oldest one held, ``len()`` the number held (``total - start``).  The owner
    decides what it still needs; nothing is dropped behind its back.
    """

    def __init__(self, frame_id: str = "imu_link") -> None:
        self.frame_id = frame_id
        self._t = np.zeros(1024, np.int64)
        self._w = np.zeros((1024, 3))
        self._f = np.zeros((1024, 3))
        self._n = 0  # held
        self.start = 0  # global index of _t[0]

    def __len__(self) -> int:
        return self._n

    @property
    def total(self) -> int:
        return self.start + self._n

    @property
    def capacity(self) -> int:
        """Samples the arrays can hold now (they grow to the most ever held, rounded up)."""
        return self._t.shape[0]

    def _room(self, k: int) -> None:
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

    def drop_before(self, index: int) -> None:
        """Forget the samples with global index < ``index`` (the held ones move to the front)."""
        k = min(int(index) - self.start, self._n)
        if k <= 0:
            return
        keep = self._n - k
        self._t[:keep] = self._t[k:self._n]
        self._w[:keep] = self._w[k:self._n]
        self._f[:keep] = self._f[k:self._n]
        self._n = keep
        self.start += k

    def index_at_or_after(self, t_ns: int) -> int:
        """Global index of the first held sample stamped at or after ``t_ns``."""
        return self.start + int(np.searchsorted(self._t[:self._n], t_ns))

    @property
    def last_t_ns(self) -> int | None:
        return int(self._t[self._n - 1]) if self._n else None

    def omega(self, index: np.ndarray) -> np.ndarray:
        """Angular rates at global indices (clipped to the held samples)."""
        return self._w[np.clip(np.asarray(index) - self.start, 0, max(self._n - 1, 0))]

    def samples(self, start: int | None = None, stop: int | None = None) -> ImuSamples:
        """The held samples with global index in [start, stop) (a copy); default: all held."""
        a = 0 if start is None else max(int(start) - self.start, 0)
        b = self._n if stop is None else min(max(int(stop) - self.start, 0), self._n)
        return ImuSamples(self._t[a:b].copy(), self._w[a:b].copy(), self._f[a:b].copy(), frame_id=self.frame_id)

    def clear(self) -> None:
        self._n = 0
        self.start = 0
