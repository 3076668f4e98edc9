"""The integrator in process behind replay and calibration: every Imu message processed at rate 0
and rate 10, the live trajectory equal to the batch core's strapdown from the same alignment, the
corrected solution equal to the batch core's corrected Algorithm II, stamp faults reported, reset."""

import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_fixtures import RosContext, short_drop, spin_until, write_session_bag
from std_srvs.srv import Trigger

from subsea_imu_ros.bagio import read_imu
from subsea_imu_ros.conversions import Imu, Odometry, Path, samples_to_imu_msgs, stamp_to_ns
from subsea_imu_ros.core.quality import clean_samples
from subsea_imu_ros.core.strapdown import integrate
from subsea_imu_ros.core.types import ImuSamples
from subsea_imu_ros.nodes.calibration import CalibrationNode
from subsea_imu_ros.nodes.integrator import IntegratorNode, corrected_batch
from subsea_imu_ros.nodes.replay import ReplayNode
from subsea_imu_ros.qos import imu_publisher_qos, latched_qos

pytestmark = pytest.mark.ros


@pytest.fixture(scope="module")
def drop_bag(tmp_path_factory):
    s = short_drop(seed=11)
    return write_session_bag(s, tmp_path_factory.mktemp("integ") / "drop")


@pytest.fixture
def ctx():
    c = RosContext()
    yield c
    c.close()


def _p(**kw):
    return [Parameter(k, value=v) for k, v in kw.items()]


def _chain(ctx, bag, rate):
    integ = ctx.add(IntegratorNode(context=ctx.context, parameter_overrides=_p(
        imu_qos="reliable", initial_azimuth_deg=30.0, idle_finish=0.3, correction_period=0.2)))
    cal = ctx.add(CalibrationNode(context=ctx.context, parameter_overrides=_p(imu_qos="reliable")))
    ex = SingleThreadedExecutor(context=ctx.context)
    for n in (integ, cal):
        ex.add_node(n)
    assert spin_until(ex, lambda: cal.pub.get_subscription_count() >= 1, 10)
    rp = ctx.add(ReplayNode(context=ctx.context, parameter_overrides=_p(
        bag=str(bag), rate=rate, wait_for_subscribers=1, progress_period=0.0)))
    ex.add_node(rp)
    return ex, rp, cal, integ


@pytest.mark.parametrize("rate", [0.0, 10.0])
def test_integrator_processes_every_message_and_matches_batch(ctx, drop_bag, rate):
    imu = read_imu(drop_bag)
    n = len(imu)
    ex, rp, cal, integ = _chain(ctx, drop_bag, rate)
    assert spin_until(ex, lambda: integ.received >= n and integ._finished, 60)
    assert rp.published == n and cal.published == n and integ.received == n
    assert integ.dropped_backwards == 0 and integ.dropped_nonfinite == 0
    live = integ.trajectory
    start = integ.align_index
    assert len(live) == n - start  # one state per sample from the alignment on
    batch = integrate(imu[start:], integ.q0_nb, gravity_mps2=9.80665, max_dt_ratio=None)
    assert np.array_equal(live.t_ns, batch.t_ns)
    np.testing.assert_allclose(live.p_n, batch.p_n, atol=1e-9)
    np.testing.assert_allclose(live.v_n, batch.v_n, atol=1e-10)
    np.testing.assert_allclose(live.q_nb, batch.q_nb, atol=1e-12)


def test_corrected_solution_equals_batch_core_and_is_published(ctx, drop_bag):
    pytest.importorskip("subsea_imu_ros.core.summary")
    imu = read_imu(drop_bag)
    sink = ctx.add(Node("sink", context=ctx.context))
    got_odom, got_path = [], []
    sink.create_subscription(Odometry, "strapdown/corrected/odometry", got_odom.append, latched_qos())
    sink.create_subscription(Path, "strapdown/corrected/path", got_path.append, latched_qos())
    ex, rp, cal, integ = _chain(ctx, drop_bag, 0.0)
    ex.add_node(sink)
    assert spin_until(ex, lambda: integ.corrected_samples == len(imu) and got_odom
                      and stamp_to_ns(got_odom[-1].header.stamp) == imu.t_ns[-1], 60)
    _, _, want = corrected_batch(imu, initial_azimuth_deg=30.0, gravity_mps2=9.80665, nav_frame="enu")
    _, _, sd = integ.corrected
    assert sd.to_dict() == want.to_dict()
    np.testing.assert_array_equal(sd.trajectory.p_n, want.trajectory.p_n)
    o = got_odom[-1].pose.pose.position
    np.testing.assert_allclose([o.x, o.y, o.z], want.trajectory.p_n[-1], rtol=0, atol=1e-12)
    assert got_path and len(got_path[-1].poses) > 10


def test_stamp_faults_are_dropped_counted_and_gaps_reported(ctx):
    s = short_drop(seed=2).imu[:600]
    t = s.t_ns.copy()
    t[300] = t[299]          # repeat
    t[400] = t[398] - 1      # backwards
    t[450:] += 200_000_000   # a 0.2 s gap
    faulty = s.with_values(t_ns=t)
    integ = ctx.add(IntegratorNode(context=ctx.context, parameter_overrides=_p(imu_qos="reliable")))
    src = ctx.add(Node("src", context=ctx.context))
    pub = src.create_publisher(Imu, "imu/data_calibrated", imu_publisher_qos())
    ex = SingleThreadedExecutor(context=ctx.context)
    ex.add_node(integ)
    ex.add_node(src)
    assert spin_until(ex, lambda: pub.get_subscription_count() >= 1, 10)
    for m in samples_to_imu_msgs(faulty):
        pub.publish(m)
    assert spin_until(ex, lambda: integ.received >= 600, 20)
    assert integ.dropped_backwards == 2 and integ.gaps == 1
    assert integ.sd is not None and len(integ.buffer) == 598
    # reset forgets everything
    cli = src.create_client(Trigger, "/integrator/reset")
    assert spin_until(ex, cli.service_is_ready, 10)
    fut = cli.call_async(Trigger.Request())
    assert spin_until(ex, fut.done, 10) and fut.result().success
    assert integ.sd is None and len(integ.buffer) == 0


def test_ned_frame_publishes_in_odom_ned(ctx, drop_bag):
    imu = read_imu(drop_bag)[:500]
    integ = ctx.add(IntegratorNode(context=ctx.context, parameter_overrides=_p(
        imu_qos="reliable", nav_frame="ned", idle_finish=0.2)))
    src = ctx.add(Node("src", context=ctx.context))
    pub = src.create_publisher(Imu, "imu/data_calibrated", imu_publisher_qos())
    odom = []
    src.create_subscription(Odometry, "strapdown/odometry", odom.append, 1000)
    ex = SingleThreadedExecutor(context=ctx.context)
    ex.add_node(integ)
    ex.add_node(src)
    assert spin_until(ex, lambda: pub.get_subscription_count() >= 1 and integ.odom_pub.get_subscription_count(), 10)
    for m in samples_to_imu_msgs(imu):
        pub.publish(m)
    assert spin_until(ex, lambda: integ._finished and len(odom) >= len(integ.trajectory), 20)
    assert odom[-1].header.frame_id == "odom_ned" and odom[-1].child_frame_id == "base_link"
    enu = integ.trajectory.p_n[-1]
    p = odom[-1].pose.pose.position
    np.testing.assert_allclose([p.x, p.y, p.z], [enu[1], enu[0], -enu[2]], atol=1e-12)
    # the covariance grows with time and is symmetric
    c0 = np.asarray(odom[1].pose.covariance).reshape(6, 6)
    c1 = np.asarray(odom[-1].pose.covariance).reshape(6, 6)
    assert np.trace(c1) >= np.trace(c0) and np.allclose(c1, c1.T)


def test_sample_faults_go_through_the_cores_sample_filter(ctx, capfd):
    """NaN/Inf, repeated and backward stamps and gaps: the integrator keeps exactly the samples the
    core's clean_samples keeps (SampleFilter), counts the same, logs each kind rate-limited, and
    integrates across the gaps like the batch core."""
    s = short_drop(seed=2).imu[:800]
    t, w, f = s.t_ns.copy(), s.omega_b.copy(), s.f_b.copy()
    w[100:120, 0] = np.nan       # 20 NaN samples in the hang (a hole the filter sees as a gap)
    f[130, 2] = np.inf
    t[300] = t[299]              # repeat
    t[400] = t[398] - 1          # backwards
    t[450:] += 100_000_000       # a 0.1 s gap
    t[600:] += 5_000_000_000     # a 5 s gap
    faulty = ImuSamples(t, w, f)
    cleaned, report = clean_samples(faulty, gap_factor=3.0)
    integ = ctx.add(IntegratorNode(context=ctx.context, parameter_overrides=_p(
        imu_qos="reliable", idle_finish=0.3, correct_after_rest=False)))
    src = ctx.add(Node("src", context=ctx.context))
    pub = src.create_publisher(Imu, "imu/data_calibrated", imu_publisher_qos())
    ex = SingleThreadedExecutor(context=ctx.context)
    ex.add_node(integ)
    ex.add_node(src)
    assert spin_until(ex, lambda: pub.get_subscription_count() >= 1, 10)
    for m in samples_to_imu_msgs(faulty):
        pub.publish(m)
    assert spin_until(ex, lambda: integ.received >= len(faulty) and integ._finished, 30)
    assert integ.dropped_nonfinite == report.nonfinite == 21
    assert integ.dropped_backwards == report.out_of_order_dropped == 2
    assert integ.gaps == len(report.gaps) == 3
    np.testing.assert_array_equal(integ.buffer.samples().t_ns, cleaned.t_ns)
    # every usable sample from the alignment on is integrated, across the gaps, as the batch core does
    start = integ.align_index
    live = integ.trajectory
    batch = integrate(cleaned[start:], integ.q0_nb, gravity_mps2=9.80665, max_dt_ratio=None)
    assert np.array_equal(live.t_ns, batch.t_ns)
    np.testing.assert_allclose(live.q_nb, batch.q_nb, atol=1e-12)
    np.testing.assert_allclose(live.p_n, batch.p_n, atol=1e-9)
    # logged with the counts, rate-limited (fewer lines than dropped samples)
    err = capfd.readouterr().err
    nan_lines = [line for line in err.splitlines() if "with NaN/Inf so far" in line]
    assert 1 <= len(nan_lines) < 21, err
    assert "integrating across it" in err and "time repeats" in err
