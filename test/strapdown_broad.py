"""Gyro-only strapdown attitude on the BROAD motion-capture trials (shared by the real-data test
and benchmarks/bench_strapdown.py).  The protocol, exactly:

* stamps: ``t_i = round(i * 1e9 / fs)`` ns (the HDF5 files carry none; fs = 2000/7 Hz, 3.5 ms);
* ``i_m`` = first sample flagged ``movement``; the first rest is ``[0, i_m)``;
* gyro bias = mean gyro over the first rest (Earth rate included -- it is then absorbed);
* initial attitude at ``i_m``: levelling from the mean accelerometer over ``[i_m - 3 s, i_m)``
  (:func:`strapdown.align`) with the heading of body +y taken from the mean motion-capture
  attitude over the same window -- so the accelerometer fixes the inclination offset between
  the two frames and no heading offset is left to estimate (``init="mocap"`` instead starts from
  the mean motion-capture attitude itself);
* integration from ``i_m`` with :func:`strapdown.integrate` (rate samples, coning on);
* time alignment: the IMU-to-mocap lag (whole samples) is the shift that minimises the RMS
  difference between the gyro and the mocap rate (central differences) over the moving samples;
  it is +1 sample (3.5 ms, gyro late) on both trials.  ``lag=None`` estimates it, ``lag=0``
  compares sample i with mocap sample i;
* error at T s after ``i_m``: the full rotation angle between the strapdown and mocap attitudes,
  median over the mocap-valid samples within ±0.1 s of ``i_m + T fs`` (mocap has NaN gaps and
  ~0.05° sample noise).
* ``start="recording"`` instead integrates from the first sample of the file (the body is at rest
  until ``i_m``, so the same initial attitude applies) and measures T from there -- the other
  reading of "error at 10, 30, 60 s"; both are reported in benchmarks/results/strapdown.md.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from subsea_imu_ros.core import angles
from subsea_imu_ros.core import quaternion as Q
from subsea_imu_ros.core import strapdown as S
from subsea_imu_ros.core.types import ImuSamples

TRIALS = {"05": "05_undisturbed_slow_rotation_with_breaks_B", "09": "09_undisturbed_fast_rotation_with_breaks_B"}


def load(folder: Path, trial: str) -> dict:
    import h5py

    name = TRIALS[trial]
    meta = json.loads((folder / "trials.json").read_text())["trials"][name]
    with h5py.File(folder / f"{name}.hdf5", "r") as f:
        fs = float(f.attrs["sampling_rate"])
        out = {"fs": fs, "gyr": f["imu_gyr"][:], "acc": f["imu_acc"][:],
               "q_mocap": Q.from_wxyz(f["opt_quat"][:]), "movement": f["movement"][:].astype(bool),
               "description": meta["description"]}
    n = len(out["gyr"])
    out["t_ns"] = np.round(np.arange(n) * 1e9 / fs).astype(np.int64)
    return out


def _mean_attitude(q: np.ndarray) -> np.ndarray:
    q = q[np.all(np.isfinite(q), axis=1)]
    sign = np.sign(q @ q[0])
    return Q.normalize((q * sign[:, None]).sum(axis=0))


def estimate_lag(d: dict, max_lag: int = 5) -> int:
    """Whole-sample lag of the gyro behind the mocap (see module docstring)."""
    qm, fs = d["q_mocap"], d["fs"]
    w_m = Q.to_rotvec(Q.multiply(Q.conjugate(qm[:-2]), qm[2:])) * fs / 2.0  # at samples 1..n-2
    w_g = d["gyr"][1:-1]
    ok = np.all(np.isfinite(w_m), axis=1) & d["movement"][1:-1]
    best = None
    for lag in range(-max_lag, max_lag + 1):
        a = w_g[max(0, lag):len(w_g) + min(0, lag)]
        b = w_m[max(0, -lag):len(w_m) + min(0, -lag)]
        o = ok[max(0, -lag):len(w_m) + min(0, -lag)]
        rms = float(np.sqrt(np.mean(np.sum((a[o] - b[o]) ** 2, axis=1))))
        if best is None or rms < best[1]:
            best = (lag, rms)
    return best[0]


def evaluate(d: dict, times_s=(10.0, 30.0, 60.0), init: str = "level", lag: int | None = None,
             coning: bool = True, seed_update: bool = False, start: str = "motion") -> dict:
    fs, qm = d["fs"], d["q_mocap"]
    i_m = int(np.nonzero(d["movement"])[0][0])
    if start not in ("motion", "recording"):
        raise ValueError(f"start must be 'motion' or 'recording', not {start!r}")
    i0 = i_m if start == "motion" else 0
    win = slice(i_m - int(round(3.0 * fs)), i_m)
    q_mean = _mean_attitude(qm[win])
    if init == "level":
        q0 = S.align(d["acc"][win].mean(axis=0), float(angles.heading_deg(q_mean)))
    else:
        q0 = q_mean
    bias = d["gyr"][:i_m].mean(axis=0)
    imu = ImuSamples(d["t_ns"], d["gyr"] - bias, d["acc"])
    if seed_update:
        tr = S.integrate_seed(imu[i0:], q0)
    else:
        tr = S.integrate(imu, q0, t0_ns=int(d["t_ns"][i0]), coning=coning)
    if lag is None:
        lag = estimate_lag(d)
    n = len(qm)
    ref = np.full((len(tr), 4), np.nan)
    idx = i0 + np.arange(len(tr)) - lag  # mocap sample compared with strapdown sample i0 + k
    ok = (idx >= 0) & (idx < n)
    ref[ok] = qm[idx[ok]]
    err = np.degrees(Q.angle_between(tr.q_nb, ref))
    half = int(round(0.1 * fs))
    out = {"lag_samples": lag, "motion_start_s": i_m / fs, "start_s": i0 / fs, "errors_deg": {}}
    for T in times_s:
        k = int(round(T * fs))
        e = err[max(k - half, 0):k + half + 1]
        e = e[np.isfinite(e)]
        out["errors_deg"][T] = float(np.median(e)) if len(e) else float("nan")
    return out
