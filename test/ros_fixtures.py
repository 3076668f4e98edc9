"""Helpers for the node tests: short simulated bags, an rclpy context, bounded spinning.

Every wait here is bounded (a deadline) and polls a condition; nothing sleeps to synchronise.
"""

from __future__ import annotations

import time
from pathlib import Path

import rclpy

from subsea_imu_ros.bagio import write_imu_bag
from subsea_imu_ros.core.sensor_model import preset
from subsea_imu_ros.core.simulate import DropParams, simulate_session, write_truth


def short_drop(seed: int = 3, sensor: str = "mems", rate_hz: float = 100.0, **kw):
    """A complete, short drop session (hang 4 s, fall 3 s, penetration 1 s, rest 5 s)."""
    p = dict(rate_hz=rate_hz, hang_s=4.0, fall_time_s=3.0, penetration_s=1.0, rest_s=5.0,
             terminal_velocity_mps=20.0, initial_azimuth_deg=30.0)
    p.update(kw)
    return simulate_session("drop", sensor=preset(sensor), seed=seed, drop=DropParams(**p))


def write_session_bag(session, path: Path, storage: str = "mcap", temperature: bool = True) -> Path:
    write_imu_bag(path, session.imu, session.temperature if temperature else None, storage=storage)
    write_truth(session.truth, path)
    return path


def spin_until(executor, predicate, timeout_s: float = 10.0, step_s: float = 0.05) -> bool:
    """Spin ``executor`` until ``predicate()`` or the deadline; returns predicate()."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            return bool(predicate())
        executor.spin_once(timeout_sec=step_s)
    return True


class RosContext:
    """rclpy.init() for one test, with guaranteed teardown of nodes and the context."""

    def __init__(self, args=None):
        self.context = rclpy.Context()
        rclpy.init(args=args, context=self.context)
        self.nodes = []

    def add(self, node):
        self.nodes.append(node)
        return node

    def close(self):
        for n in reversed(self.nodes):
            try:
                n.destroy_node()
            except Exception:
                pass
        rclpy.try_shutdown(context=self.context)
