"""Must-show accuracy on simulated ``mems`` drops (core.simulate): in-run gyro bias at its
statistical limit, and the launch summary against the truth with a bench calibration of the unit."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from _launch_sim import CASES, calibrated_case

from subsea_imu_ros.core.angles import angle_diff_deg
from subsea_imu_ros.core.inrun_bias import estimate_inrun_biases
from subsea_imu_ros.core.segments import segment_launch
from subsea_imu_ros.core.sensor_model import preset
from subsea_imu_ros.core.simulate import DropParams, simulate_session
from subsea_imu_ros.core.summary import compute_launch_summary


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5, 6])
def test_gyro_bias_of_mems_drops_is_within_3_sigma_of_noise_over_sqrt_n(seed):
    # the mems preset (turn-on bias, temperature drift, scale, misalignment, noise, quantisation,
    # dropped samples, jitter) without the random bias instability, so the true bias is known:
    # b(T) = b + c (T - T_ref) at the true sensor temperature of every rest sample
    m = preset("mems")
    sensor = m.replace(gyro=dataclasses.replace(m.gyro, bias_instability=0.0))
    ses = simulate_session("drop", sensor, seed=seed, drop=DropParams(hang_s=10.0, rest_s=12.0,
                                                                   initial_azimuth_deg=30.0 * seed))
    imu, sen = ses.imu, ses.truth["sensor"]
    seg = segment_launch(imu)
    b = estimate_inrun_biases(imu, rest_window=seg.rest, hang_window=seg.hang)
    i0, i1 = b.gyro_windows[0]
    temp = ses.model.temperature_c((imu.t_ns[i0:i1] - imu.t_ns[0]) / 1e9)
    true = np.asarray(sen["b_g"]) + np.outer(temp - sen["reference_temperature_c"], sen["b_g_temp_coeff_per_c"]).mean(0)
    limit = sen["gyro_noise_std"] / np.sqrt(b.n_gyro)  # noise / sqrt(N)
    assert b.sigma_b_g == pytest.approx(np.full(3, limit), rel=0.1)
    assert np.all(np.abs(b.b_g - true) < 3 * limit), (b.b_g - true) / limit


@pytest.fixture(scope="module", params=CASES[:3], ids=["exp1", "exp2", "exp3"])
def seed_experiment(request, tmp_path_factory):
    ses, cal = calibrated_case(request.param, tmp_path_factory.mktemp("bench"))
    tr = ses.truth
    s = compute_launch_summary(ses.imu, initial_azimuth_deg=tr["initial_azimuth_deg"], calibration=cal,
                               temperature=ses.temperature)
    return s, tr


def _az_tol(incl):
    return 2.0 if incl >= 4.0 else 5.0


def test_corrected_algorithm_one_meets_the_targets(seed_experiment):
    s, tr = seed_experiment
    assert abs(s["final_inclination_deg"] - tr["final_inclination_deg"]) < 0.15
    assert abs(angle_diff_deg(s["final_azimuth_deg"], tr["final_azimuth_deg"])) < _az_tol(tr["final_inclination_deg"])
    assert abs(angle_diff_deg(s["final_heading_deg"], tr["final_heading_deg"])) < 2.0
    assert s["terminal_velocity_mps"] == pytest.approx(tr["terminal_velocity_mps"], rel=0.01)
    assert abs(s["velocity_at_rest_mps"]) < 0.5


def test_strapdown_position_and_velocity_meet_the_targets(seed_experiment):
    s, tr = seed_experiment
    sd = s["strapdown"]
    err = np.linalg.norm(np.subtract(sd["final_position_m"], tr["final_position_m"]))
    assert err < 0.02 * tr["path_length_m"]
    assert sd["terminal_velocity_mps"] == pytest.approx(tr["terminal_velocity_mps"], rel=0.01)
    assert abs(sd["final_inclination_deg"] - tr["final_inclination_deg"]) < 0.3


def test_algorithms_one_and_two_agree(seed_experiment):
    s, _ = seed_experiment
    sd = s["strapdown"]
    assert abs(sd["final_inclination_deg"] - s["final_inclination_deg"]) < 0.3
    assert abs(angle_diff_deg(sd["final_azimuth_deg"], s["final_azimuth_deg"])) < 3.0
    assert sd["terminal_velocity_mps"] == pytest.approx(s["terminal_velocity_mps"], rel=0.01)


def test_uncorrected_algorithm_one_shows_the_seed_effect(seed_experiment):
    s, tr = seed_experiment
    u = s["uncorrected"]
    # without the in-run biases the axial bias integrates into the speed and the transverse ones
    # turn the azimuth; the speed does not return to zero at rest (seed Fig. 7)
    assert abs(u["terminal_velocity_mps"] / tr["terminal_velocity_mps"] - 1) > 0.02
    assert abs(u["velocity_at_rest_mps"]) > 5 * abs(s["velocity_at_rest_mps"])
    assert abs(angle_diff_deg(u["final_azimuth_deg"], tr["final_azimuth_deg"])) > abs(
        angle_diff_deg(s["final_azimuth_deg"], tr["final_azimuth_deg"]))
