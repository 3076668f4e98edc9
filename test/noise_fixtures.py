"""Synthetic sensor noise with known Allan parameters (test fixtures, not product code).

Convention (IEEE Std 952, two-sided PSD S with sigma^2(tau) = 4 int_0^inf S(f) sin^4(pi f tau)/(pi f tau)^2 df):
white rate noise S = N^2 (per-sample sigma = N sqrt(fs), ADEV = N/sqrt(tau)); flicker S = B^2/(2 pi f)
(ADEV floor 0.664 B); rate random walk S = K^2/(2 pi f)^2 (ADEV = K sqrt(tau/3)).
"""

from __future__ import annotations

import numpy as np


def colored_noise(rng, n: int, fs: float, N: float = 0.0, B: float = 0.0, K: float = 0.0) -> np.ndarray:
    """(n,) samples with white density N, flicker coefficient B and rate random walk K."""
    out = N * np.sqrt(fs) * rng.standard_normal(n)
    if B or K:
        w = rng.standard_normal(n) * np.sqrt(fs)
        W = np.fft.rfft(w)
        f = np.fft.rfftfreq(n, 1.0 / fs)
        S = np.zeros_like(f)
        S[1:] = B**2 / (2 * np.pi * f[1:]) + K**2 / (2 * np.pi * f[1:]) ** 2
        out += np.fft.irfft(W * np.sqrt(S), n)
    return out
