"""``replay``: publish a recorded bag's IMU stream as if it were live.

Reads a rosbag2 (mcap, sqlite3) or ROS 1 bag with :mod:`subsea_imu_ros.bagio` and republishes the
recorded CDR bytes unchanged (header stamps untouched) with a raw publisher:

* ``imu/data_raw`` (sensor_msgs/Imu) from the bag's Imu topic (``topic``; default the only one);
* ``imu/temperature`` (sensor_msgs/Temperature) when the bag has a temperature topic;
* ``/clock`` (rosgraph_msgs/Clock, the message's recorded time) with ``publish_clock``.

Pacing follows the recorded (log) times scaled by ``rate``; a dedicated thread sleeps until each
message is due, so the executor stays free for the services.  ``rate: 0`` publishes as fast as the
subscribers take it: the reliable keep-all writer and a reliable keep-all subscriber
(``imu_qos: reliable`` on the nodes) hold a bounded number of unacknowledged messages (measured with
Fast DDS: 10,000 -- 5000 in the writer's history, 5000 in the reader's -- whatever ``qos_depth``);
then ``publish()`` blocks, and after the middleware's blocking time (Fast DDS: 100 ms, not settable
through rclpy) raises "cannot publish data" without having written the message.  That is
back-pressure, not an error: the replay waits and publishes the same message again, and only when
the subscribers have taken nothing for ``ack_timeout`` seconds does it stop, with that reason in
the log and exit status 1.  Nothing is lost and memory stays bounded however long the bag.  At the
end of the bag it waits for acknowledgements, logs a summary with the pacing error, and exits 0
(``exit_at_end``) or starts again (``loop``).

Services (private, e.g. ``/replay/pause``): ``~/pause``, ``~/resume`` (std_srvs/Trigger),
``~/set_paused`` (std_srvs/SetBool).  ``rate`` and ``loop`` may be changed at run time with
``set_parameters``.
"""

from __future__ import annotations

import queue
import sys
import threading
import time
from dataclasses import dataclass, field

import numpy as np
from rclpy.duration import Duration
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from std_srvs.srv import SetBool, Trigger

from .. import params as P
from ..bagio import ImuBagReader
from ..conversions import Clock, Imu, Temperature, clock_msg
from ..core.errors import ConfigError, DataError, SubseaImuError
from ..core.frames import NS_PER_S
from ..qos import clock_qos, imu_publisher_qos
from ._main import ExitRequest, run

__all__ = ["ReplayNode", "PacingStats", "main"]

# rate 0 flow control is the reliable writer's own back-pressure (see the module docstring): the
# former wait for every acknowledgement every 16384 messages came after the histories were full
# (10,000 messages), so it never prevented the blocking publish and each wait cost up to
# ack_timeout (it timed out, ignored, at 10 s).
IN_FLIGHT_MAX = 10_000  # unacknowledged messages a reliable keep-all writer + reader hold (measured)
# Pause between publish attempts on a full history, doubling up to the cap: a blocked publish()
# holds the GIL for the whole blocking time, so subscribers in the same process (the one-process
# pipeline) only take messages during these pauses.
RETRY_PAUSE_S = (0.01, 0.5)
PREFETCH = 4096  # messages read ahead of the publisher by the reader thread
SWITCH_INTERVAL_S = 0.0005  # GIL switch interval: a due message waits at most this for the GIL
_END = object()


@dataclass
class PacingStats:
    """Send-time error per published Imu message: |(send - start) - (recorded - start) / rate|."""

    errors_ns: list[int] = field(default_factory=list)

    def add(self, err_ns: int) -> None:
        self.errors_ns.append(abs(int(err_ns)))

    def summary(self) -> dict:
        if not self.errors_ns:
            return {"n": 0, "median_ms": float("nan"), "p99_ms": float("nan"), "max_ms": float("nan")}
        e = np.asarray(self.errors_ns, dtype=np.float64) / 1e6
        return {"n": int(e.size), "median_ms": float(np.median(e)), "p99_ms": float(np.percentile(e, 99)),
                "max_ms": float(e.max())}


class ReplayNode(Node):
    """Bag replay node (see module docstring).  ``defaults`` replaces parameter defaults."""

    def __init__(self, exit_request: ExitRequest | None = None, *, defaults=None, start_condition=None,
                 flow_condition=None, **node_kw):
        """``start_condition``: optional callable; playback also waits until it returns True (the
        pipeline uses it to wait until the downstream nodes are connected).  ``flow_condition``:
        optional callable; at rate 0 each message waits until it returns True (the one-process
        pipeline uses it to keep its subscribers' histories from filling: within one process Fast
        DDS never redelivers a message a full reader history refused, measured)."""
        super().__init__("replay", **node_kw)
        self._exit = exit_request or ExitRequest()
        self._start_condition = start_condition
        self._flow_condition = flow_condition
        self.cfg = P.ReplayConfig.from_values(P.declare(self, P.REPLAY, defaults))
        self._reader = ImuBagReader(self.cfg.bag, self.cfg.topic or None)
        r = self._reader
        self._topics = [r.topic] + ([r.temperature_topic] if r.temperature_topic else [])
        qos = imu_publisher_qos(self.cfg.qos_reliability, self.cfg.qos_depth)
        self.imu_pub = self.create_publisher(Imu, "imu/data_raw", qos)
        self.temp_pub = self.create_publisher(Temperature, "imu/temperature", qos) if r.temperature_topic else None
        self.clock_pub = self.create_publisher(Clock, "/clock", clock_qos()) if self.cfg.publish_clock else None
        self._pubs = {r.topic: self.imu_pub}
        if r.temperature_topic:
            self._pubs[r.temperature_topic] = self.temp_pub
        self.create_service(Trigger, "~/pause", self._srv_pause)
        self.create_service(Trigger, "~/resume", self._srv_resume)
        self.create_service(SetBool, "~/set_paused", self._srv_set_paused)
        self.add_on_set_parameters_callback(P.on_set(P.REPLAY, self._apply_params))

        # playback state, shared with the thread under _cv
        self._cv = threading.Condition()
        self._rate = self.cfg.rate
        self._loop = self.cfg.loop
        self._progress_period = self.cfg.progress_period
        self._paused = False
        self._stop = False
        self._anchor_wall_ns = 0
        self._anchor_bag_ns = 0
        self.published = 0  # Imu messages published (all loops)
        self.published_total = 0  # every message published on the IMU/temperature topics
        self.loops_done = 0
        self.backpressure_waits = 0  # publishes that found a full history and were retried
        self.finished = threading.Event()
        self.pacing = PacingStats()
        self.get_logger().info(
            f"bag {r.path} ({r.storage}): {r.message_count} Imu messages on {r.topic}"
            + (f", temperature on {r.temperature_topic}" if r.temperature_topic else "")
            + f"; rate {self._rate:g}{', loop' if self._loop else ''}"
            + (f", start_offset {self.cfg.start_offset:g} s" if self.cfg.start_offset else "")
        )
        if sys.getswitchinterval() > SWITCH_INTERVAL_S:
            sys.setswitchinterval(SWITCH_INTERVAL_S)
        self._thread = threading.Thread(target=self._play_guarded, name="replay", daemon=True)
        self._thread.start()

    # -- run-time control ------------------------------------------------------------------------
    def _reanchor(self, now_ns: int) -> None:
        """Keep the current bag position when the rate or pause state changes (holding _cv)."""
        if self._rate > 0 and not self._paused:
            self._anchor_bag_ns += int((now_ns - self._anchor_wall_ns) * self._rate)
        self._anchor_wall_ns = now_ns

    def _apply_params(self, changes: dict) -> None:
        with self._cv:
            now = time.monotonic_ns()
            if "rate" in changes:
                self._reanchor(now)
                self._rate = changes["rate"]
                self.get_logger().info(f"rate set to {self._rate:g}")
            if "loop" in changes:
                self._loop = changes["loop"]
            if "progress_period" in changes:
                self._progress_period = changes["progress_period"]
            self._cv.notify_all()

    def set_paused(self, paused: bool) -> str:
        with self._cv:
            if paused == self._paused:
                return "already paused" if paused else "not paused"
            now = time.monotonic_ns()
            self._reanchor(now)
            self._paused = paused
            self._cv.notify_all()
        msg = "paused" if paused else "resumed"
        self.get_logger().info(f"{msg} after {self.published} Imu messages")
        return msg

    @property
    def paused(self) -> bool:
        return self._paused

    def _srv_pause(self, _req, resp):
        resp.message = self.set_paused(True)
        resp.success = True
        return resp

    def _srv_resume(self, _req, resp):
        resp.message = self.set_paused(False)
        resp.success = True
        return resp

    def _srv_set_paused(self, req, resp):
        resp.message = self.set_paused(bool(req.data))
        resp.success = True
        return resp

    # -- the playback thread ---------------------------------------------------------------------
    def _play_guarded(self) -> None:
        try:
            code = self._play()
        except SubseaImuError as err:
            self.get_logger().error(str(err))
            code = err.exit_code
        except Exception as err:
            if self._stop:
                return
            self.get_logger().error(f"replay failed: {type(err).__name__}: {err}")
            code = 1
        self.finished.set()
        if code is None:
            return
        if code != 0 or self.cfg.exit_at_end:
            self._exit.request(code)

    def _wait(self, predicate, timeout_s: float | None) -> bool:
        """Wait (interruptibly) until predicate() or stop; False on timeout or stop."""
        deadline = None if not timeout_s else time.monotonic() + timeout_s
        with self._cv:
            while not self._stop and not predicate():
                remaining = None if deadline is None else deadline - time.monotonic()
                if remaining is not None and remaining <= 0:
                    return False
                self._cv.wait(0.01 if remaining is None else min(0.01, remaining))
            return not self._stop

    def _play(self) -> int | None:
        n_wait = self.cfg.wait_for_subscribers
        if n_wait:
            self.get_logger().info(f"waiting for {n_wait} subscription(s) on {self.imu_pub.topic_name}")
            ok = self._wait(lambda: self.imu_pub.get_subscription_count() >= n_wait,
                            self.cfg.wait_for_subscribers_timeout)
            if self._stop:
                return None
            if not ok:
                raise ConfigError(
                    f"only {self.imu_pub.get_subscription_count()} of {n_wait} subscriptions on "
                    f"{self.imu_pub.topic_name} after {self.cfg.wait_for_subscribers_timeout:g} s"
                )
        if self._start_condition is not None:
            ok = self._wait(self._start_condition, self.cfg.wait_for_subscribers_timeout)
            if self._stop:
                return None
            if not ok:
                raise ConfigError("the downstream nodes did not connect within "
                                  f"{self.cfg.wait_for_subscribers_timeout:g} s")
        while True:
            t_wall0 = time.monotonic()
            n_before = self.published
            n_total_before = self.published_total
            self._play_once()
            if self._stop:
                return None
            self._drain((self.published_total - n_total_before) / max(time.monotonic() - t_wall0, 1e-9))
            self.loops_done += 1
            st = self.pacing.summary()
            dur = time.monotonic() - t_wall0
            pacing = (f"; pacing |send - recorded| median {st['median_ms']:.3f} ms, p99 {st['p99_ms']:.3f} ms"
                      if self._rate > 0 and st["n"] else "")
            self.get_logger().info(
                f"end of bag: {self.published - n_before} Imu messages in {dur:.2f} s "
                f"({(self.published - n_before) / max(dur, 1e-9):.0f}/s){pacing}"
                + (f"; {self.backpressure_waits} publish(es) waited for the subscribers (history full)"
                   if self.backpressure_waits else "")
            )
            if not self._loop:
                return 0
            self.get_logger().info("loop: starting again")

    def _publish(self, pub, data) -> bool:
        """``pub.publish(data)``; on a full reliable history wait and publish it again (see the module
        docstring).  False if stopped meanwhile; DataError once the subscribers have taken nothing
        for ``ack_timeout`` s."""
        try:
            pub.publish(data)
            return True
        except _rclpy.RCLError as err:
            first = err
        self.backpressure_waits += 1
        if self.backpressure_waits == 1:
            self.get_logger().info(
                f"{pub.topic_name}: history full after {self.published_total} messages, waiting for the "
                "subscribers to take them (logged once; the count is in the end-of-bag line)"
            )
        t0 = time.monotonic()
        pause = RETRY_PAUSE_S[0]
        while True:
            waited = time.monotonic() - t0
            if waited >= self.cfg.ack_timeout:
                raise DataError(
                    f"{pub.topic_name}: the subscribers took no message for {waited:.1f} s (ack_timeout "
                    f"{self.cfg.ack_timeout:g} s; publish: {first}): stopping after {self.published} Imu "
                    f"messages of {self._reader.message_count}"
                )
            self._wait(lambda: False, min(pause, max(self.cfg.ack_timeout - waited, 0.001)))
            pause = min(2 * pause, RETRY_PAUSE_S[1])
            if self._stop:
                return False
            try:
                pub.publish(data)
                return True
            except _rclpy.RCLError:
                continue

    def _wait_acked(self, pub, timeout_s: float) -> bool:
        """``pub.wait_for_all_acked`` in 0.1 s slices, so a stop is seen within 0.1 s (destroy_node
        joins this thread for 5 s only).  False on timeout or stop."""
        deadline = time.monotonic() + timeout_s
        while not self._stop:
            if pub.wait_for_all_acked(Duration(seconds=min(0.1, max(0.0, deadline - time.monotonic())))):
                return True
            if time.monotonic() >= deadline:
                return False
        return False

    def _drain(self, send_rate: float) -> None:
        """Wait for every acknowledgement: ``ack_timeout`` plus the time the subscribers need for
        what can be in flight, estimated at the rate the messages were sent (at rate 0 the rate the
        subscribers took them)."""
        budget = self.cfg.ack_timeout + min(self.published_total, IN_FLIGHT_MAX) / max(send_rate, 1.0)
        for pub in self._pubs.values():
            if not self._wait_acked(pub, budget) and not self._stop:
                self.get_logger().warning(
                    f"{pub.topic_name}: not every subscriber acknowledged within {budget:.1f} s: the last "
                    f"messages may not have reached them"
                )

    def _read_ahead(self, out: queue.Queue, skip_before: int) -> None:
        """Reader thread: bag messages (from ``skip_before``) into ``out``, then _END or the error."""
        try:
            for msg in self._reader.iter_raw(self._topics):
                if self._stop:
                    return
                if msg.log_time_ns >= skip_before:
                    while not self._stop:
                        try:
                            out.put(msg, timeout=0.1)
                            break
                        except queue.Full:
                            continue
            out.put(_END)
        except BaseException as err:
            out.put(err)

    def _messages(self, skip_before: int):
        q: queue.Queue = queue.Queue(maxsize=PREFETCH)
        reader = threading.Thread(target=self._read_ahead, args=(q, skip_before), name="replay-read",
                                  daemon=True)
        reader.start()
        try:
            while not self._stop:
                try:
                    item = q.get(timeout=0.1)
                except queue.Empty:
                    continue
                if item is _END:
                    return
                if isinstance(item, BaseException):
                    raise item
                yield item
        finally:
            reader.join(timeout=5.0)

    def _play_once(self) -> None:
        r = self._reader
        skip_before = r.start_ns + int(round(self.cfg.start_offset * NS_PER_S))
        first = True
        imu_topic = r.topic
        clock_pub = self.clock_pub
        last_progress = time.monotonic()
        for msg in self._messages(skip_before):
            t = msg.log_time_ns
            with self._cv:
                if first:
                    self._anchor_wall_ns = time.monotonic_ns()
                    self._anchor_bag_ns = t
                    first = False
                while not self._stop:
                    if self._paused:
                        self._cv.wait(0.1)
                        continue
                    if self._rate <= 0:
                        break
                    due = self._anchor_wall_ns + int((t - self._anchor_bag_ns) / self._rate)
                    remaining = due - time.monotonic_ns()
                    if remaining <= 0:
                        break
                    self._cv.wait(remaining / NS_PER_S)
                if self._stop:
                    return
                rate = self._rate
                due = self._anchor_wall_ns + int((t - self._anchor_bag_ns) / rate) if rate > 0 else 0
            if rate <= 0 and self._flow_condition is not None and not self._flow_condition():
                if not self._wait(self._flow_condition, self.cfg.ack_timeout):
                    if self._stop:
                        return
                    raise DataError(f"the downstream nodes took no message for {self.cfg.ack_timeout:g} s "
                                    f"(ack_timeout): stopping after {self.published} Imu messages of "
                                    f"{r.message_count}")
            if clock_pub is not None:
                clock_pub.publish(clock_msg(t))
            if not self._publish(self._pubs[msg.topic], msg.cdr):
                return
            if rate > 0 and msg.topic == imu_topic:
                self.pacing.add(time.monotonic_ns() - due)
            self.published_total += 1
            if msg.topic == imu_topic:
                self.published += 1
            if self._progress_period > 0:
                now = time.monotonic()
                if now - last_progress >= self._progress_period:
                    last_progress = now
                    self.get_logger().info(
                        f"{self.published}/{r.message_count * (self.loops_done + 1)} Imu messages, "
                        f"bag time {(t - r.start_ns) / NS_PER_S:.2f} s"
                    )

    def destroy_node(self):
        with self._cv:
            self._stop = True
            self._cv.notify_all()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=5.0)
        self._reader.close()
        return super().destroy_node()


def main(args=None) -> int:
    return run([lambda ex: ReplayNode(ex)], name="replay", args=args)


if __name__ == "__main__":
    sys.exit(main())
