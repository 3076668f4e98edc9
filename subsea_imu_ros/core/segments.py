"""Segmentation of a launch recording into hang, release, free fall, impact, penetration and rest.

Input: :class:`ImuSamples` in the body frame of CONVENTIONS.md (+x along the anchor toward the
tip, down while it hangs), so the *axial up specific force* ``a = -f_x / g`` is ~1 while hanging.
All times come from the header stamps.  Rules (each threshold is a keyword argument):

* **release**: ``a`` (moving average over ``smooth_s``) drops below ``release_fraction``
  (default 0.6) -- free fall starts at the buoyancy fraction (~0.1-0.3) and sway changes ``a`` by a
  few percent only.  The candidate must be preceded by at least ``min_hang_s`` of *hang level*
  (``|a_smooth - 1| < hang_tolerance``, default 0.15), otherwise the recording started after the
  release.  The release sample is then refined backwards to the first sample after the last one
  still at hang level (``a >= median_hang - max(0.05, 5 std_hang)``).
* **hang window** (for levelling and the accelerometer bias): the contiguous hang-level stretch
  before the release, minus a guard of ``hang_guard_s`` at its end.
* **impact**: the first sample, at least ``min_fall_s`` after the release, where ``|f_b|`` exceeds
  ``impact_g`` g (default 1.5: during the fall ``|f| <= ~1 g``, impact decelerations are a few g),
  refined back to the onset (last sample with ``|f| <= onset_g`` g, default 1.1).  The
  **impact** phase runs to the end of that first run above ``impact_g``, then **penetration** runs
  until the rest starts.
* **rest**: the first window of the shared rest detector (:mod:`.rest`) that starts after the
  impact spike and lasts ``>= min_rest_s`` (default 2 s); ringing after the impact is rejected by
  its variance tests and hysteresis.
* **window length**: the hang and rest windows are at most ``max_window_s`` (default 60 s) long --
  the last that much of the hang before the release, the first of the rest after the impact.  The
  in-run biases and the levelling treat the sensor biases as constant from the hang to the rest,
  which a MEMS part holds for tens of seconds, not over an hour of waiting on deck (measured: a
  60 min hang gave a 60 deg "inclination" and 3.6 GB of memory before this cap).

A missing phase raises :class:`SegmentationError` with the reason (no release, no hang before the
release, no impact, no rest after the impact).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ConfigError, DataError, SegmentationError
from .frames import NS_PER_S, STANDARD_GRAVITY_MPS2
from .rest import RestThresholds, detect_rest_windows
from .types import ImuSamples

__all__ = ["LaunchSegments", "segment_launch"]


@dataclass(frozen=True)
class LaunchSegments:
    """Phase boundaries as sample indices (ranges are ``(i0, i1)``, ``i1`` exclusive) and times.

    hang : static hang window used for levelling.   release, impact, impact_end, rest_start :
    indices of those instants.   rest : the motionless window after the impact.
    t_ns : (n,) header stamps of the segmented samples (to turn indices into times).
    """

    hang: tuple[int, int]
    release: int
    impact: int
    impact_end: int
    rest: tuple[int, int]
    t_ns: np.ndarray

    @property
    def rest_start(self) -> int:
        return self.rest[0]

    def time_s(self, index: int) -> float:
        """Header-stamp time (float seconds) of a sample index."""
        return float(self.t_ns[index]) / NS_PER_S

    @property
    def release_time(self) -> float:
        return self.time_s(self.release)

    @property
    def impact_time(self) -> float:
        return self.time_s(self.impact)

    @property
    def rest_start_time(self) -> float:
        return self.time_s(self.rest[0])

    def phases(self) -> dict[str, tuple[int, int]]:
        """Every phase as an index range, in time order."""
        return {
            "hang": self.hang,
            "free_fall": (self.release, self.impact),
            "impact": (self.impact, self.impact_end),
            "penetration": (self.impact_end, self.rest[0]),
            "rest": self.rest,
        }

    def to_dict(self) -> dict:
        """Phase start/end times (header-stamp seconds), JSON-safe."""
        out = {}
        for name, (a, b) in self.phases().items():
            out[name] = [self.time_s(a), self.time_s(max(b - 1, a))]
        return out


def _moving_average(x: np.ndarray, k: int) -> np.ndarray:
    if k <= 1:
        return x.copy()
    kernel = np.ones(k) / k
    pad = k // 2
    xp = np.concatenate([np.full(pad, x[0]), x, np.full(k - 1 - pad, x[-1])])
    return np.convolve(xp, kernel, mode="valid")


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Maximal runs of True as (i0, i1)."""
    if mask.size == 0:
        return []
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(), strict=True))


def segment_launch(
    imu: ImuSamples,
    *,
    gravity_mps2: float = STANDARD_GRAVITY_MPS2,
    release_fraction: float = 0.6,
    hang_tolerance: float = 0.15,
    min_hang_s: float = 0.5,
    hang_guard_s: float = 0.2,
    min_fall_s: float = 0.5,
    impact_g: float = 1.5,
    onset_g: float = 1.1,
    min_rest_s: float = 2.0,
    max_window_s: float = 60.0,
    smooth_s: float = 0.05,
    rest_thresholds: RestThresholds | None = None,
) -> LaunchSegments:
    """Find the launch phases in a recording (see the module docstring for the rules)."""
    n = len(imu)
    if not max_window_s >= max(min_rest_s, min_hang_s):
        raise ConfigError(f"max_window_s ({max_window_s}) must be at least min_rest_s and min_hang_s")
    if n < 10:
        raise DataError(f"too few samples to segment a launch: {n}")
    if not (np.all(np.isfinite(imu.omega_b)) and np.all(np.isfinite(imu.f_b))):
        raise DataError("IMU samples contain NaN or Inf")
    t = imu.t_ns
    if np.any(np.diff(t) <= 0):
        raise DataError("IMU time stamps do not strictly increase")
    g = float(gravity_mps2)
    rate = imu.sample_rate_hz()
    a = -imu.f_b[:, 0] / g
    a_s = _moving_average(a, max(1, int(round(smooth_s * rate))))
    fnorm_g = np.linalg.norm(imu.f_b, axis=1) / g
    min_hang_ns = min_hang_s * NS_PER_S

    # -- release -------------------------------------------------------------------------------
    at_hang = np.abs(a_s - 1.0) < hang_tolerance
    th = rest_thresholds if rest_thresholds is not None else RestThresholds.estimate(
        imu, gravity_mps2=g, min_duration_s=min_rest_s)
    if th.max_interval_ns is not None:  # a gap ends a hang stretch, as it ends a rest window
        at_hang[np.flatnonzero(np.diff(t) > th.max_interval_ns) + 1] = False
    below = a_s < release_fraction
    cands = np.flatnonzero(below & ~np.concatenate([[False], below[:-1]]))  # starts of drops
    if cands.size == 0:
        raise SegmentationError(
            f"no release found: the axial specific force never drops below {release_fraction:g} g "
            "(is body +x along the anchor, pointing down while it hangs?)"
        )
    release_cand = None
    hang_run = None
    for c in cands:
        runs = [r for r in _runs(at_hang[:c]) if r[1] >= c - max(2, int(0.2 * rate))]
        if runs:
            r0, r1 = runs[-1]
            if t[r1 - 1] - t[r0] >= min_hang_ns:
                release_cand, hang_run = int(c), (r0, r1)
                break
    if release_cand is None:
        if not 0.5 < float(np.median(a)) < 1.5:  # x does not point down for most of the record
            raise SegmentationError(
                "no hang found: the axial specific force is far from 1 g for most of the record (-f_x/g = "
                f"{float(np.median(a)):.2f} median), so body +x does not point down -- not a launch recording, "
                "or its axes are not the anchor's (+x along the anchor, toward the tip)"
            )
        raise SegmentationError(
            "no hang before the release: the recording seems to start after the release "
            f"(no {min_hang_s:g} s at ~1 g axial before the drop at t={t[cands[0]] / NS_PER_S:.3f} s)"
        )
    h0, h1 = hang_run
    level = float(np.median(a[h0:h1]))
    tol = max(0.05, 5.0 * float(np.std(a[h0:h1])))
    still = np.flatnonzero(a[h0:release_cand] >= level - tol)
    release = h0 + int(still[-1]) + 1 if still.size else release_cand
    release = min(release, release_cand)
    guard_end = int(np.searchsorted(t, t[release] - int(hang_guard_s * NS_PER_S), side="right"))
    hang = (h0, max(h0 + 1, min(guard_end, release)))
    if t[hang[1] - 1] - t[hang[0]] > max_window_s * NS_PER_S:  # the last max_window_s of the hang
        hang = (int(np.searchsorted(t, t[hang[1] - 1] - int(max_window_s * NS_PER_S), side="left")), hang[1])
    if t[hang[1] - 1] - t[hang[0]] < 0.5 * min_hang_ns:
        raise SegmentationError("hang window before the release is too short for levelling")

    # -- impact --------------------------------------------------------------------------------
    s0 = int(np.searchsorted(t, t[release] + int(min_fall_s * NS_PER_S), side="left"))
    over = np.flatnonzero(fnorm_g[s0:] > impact_g)
    if over.size == 0:
        raise SegmentationError(
            f"no impact found: |specific force| never exceeds {impact_g:g} g after the release at "
            f"t={t[release] / NS_PER_S:.3f} s (recording ended during the fall?)"
        )
    spike = s0 + int(over[0])
    quiet = np.flatnonzero(fnorm_g[release:spike] <= onset_g)
    impact = release + int(quiet[-1]) + 1 if quiet.size else spike
    end_run = np.flatnonzero(fnorm_g[spike:] <= impact_g)
    impact_end = spike + int(end_run[0]) if end_run.size else n

    # -- rest ----------------------------------------------------------------------------------
    wins = detect_rest_windows(imu, thresholds=th)
    rest = next(
        (w for w in wins if w[0] >= impact_end and (t[w[1] - 1] - t[w[0]]) >= min_rest_s * NS_PER_S),
        None,
    )
    if rest is None:
        raise SegmentationError(
            f"no rest after the impact: no motionless window of >= {min_rest_s:g} s after "
            f"t={t[min(impact_end, n - 1)] / NS_PER_S:.3f} s (recording ended before the anchor came to rest?)"
        )
    r0, r1 = int(rest[0]), int(rest[1])
    r1 = min(r1, int(np.searchsorted(t, t[r0] + int(max_window_s * NS_PER_S), side="right")))
    return LaunchSegments(hang=hang, release=int(release), impact=int(impact),
                          impact_end=int(impact_end), rest=(r0, r1), t_ns=t)
