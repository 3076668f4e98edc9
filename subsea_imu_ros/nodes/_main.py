"""The shared node entry point (the Jazzy skeleton).

``run(factories)`` initialises rclpy, builds the nodes, spins them on one executor until shutdown
or until a node asks to exit (the replay at the end of its bag), and always ends with
``destroy_node()`` + ``rclpy.try_shutdown()``.  SIGINT and SIGTERM end it with exit status 0 and no
traceback; a :class:`~subsea_imu_ros.core.errors.SubseaImuError` at start-up (bad parameter, bad
bag) is logged as one line and exits with its code (2 usage, 1 data).
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.task import Future

from ..core.errors import SubseaImuError

__all__ = ["ExitRequest", "run", "make_executor"]


class ExitRequest:
    """A future a node completes (with an exit code) to end the process cleanly."""

    def __init__(self) -> None:
        self.future = Future()

    def request(self, code: int = 0) -> None:
        if not self.future.done():
            self.future.set_result(int(code))

    @property
    def requested(self) -> bool:
        return self.future.done()


def make_executor(kind: str = "events"):
    """``events`` (rclpy.experimental.EventsExecutor, ~4x faster here) or ``single``."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    if kind == "single":
        return SingleThreadedExecutor()
    raise ValueError(f"unknown executor kind {kind!r}")


def _log_error(name: str, err: BaseException) -> None:
    try:
        rclpy.logging.get_logger(name).error(str(err))
    except Exception:
        pass
    sys.stderr.write(f"error: {err}\n")


def run(
    factories: Sequence[Callable[[ExitRequest], Node]],
    *,
    name: str = "subsea_imu_ros",
    executor: str = "events",
    args: list[str] | None = None,
) -> int:
    """Build the nodes from ``factories`` (each gets the shared :class:`ExitRequest`), spin, clean up.

    Returns the process exit status: 0 on SIGINT/SIGTERM or a node's normal exit request.
    """
    rclpy.init(args=sys.argv if args is None else args)
    exit_req = ExitRequest()
    nodes: list[Node] = []
    code = 0
    try:
        for make in factories:
            nodes.append(make(exit_req))
        ex = make_executor(executor)
        for n in nodes:
            ex.add_node(n)
        # spin_once in a loop: EventsExecutor.spin() / spin_until_future_complete() block in C++
        # and never see SIGINT/SIGTERM (measured), and the latter slows down with every call.
        while rclpy.ok() and not exit_req.requested:
            ex.spin_once(timeout_sec=0.1)
        if exit_req.requested:
            code = exit_req.future.result()
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 0
    except SubseaImuError as err:
        _log_error(name, err)
        code = err.exit_code
    finally:
        for n in reversed(nodes):
            try:
                n.destroy_node()
            except Exception:
                pass
        rclpy.try_shutdown()
    return code
