"""The shared node entry point (the Jazzy skeleton).

``run(factories)`` initialises rclpy, builds the nodes, spins them on one executor until shutdown
or until a node asks to exit (the replay at the end of its bag), and always ends with
``destroy_node()`` + ``rclpy.try_shutdown()``.  SIGINT and SIGTERM end it with exit status 0 and no
traceback (they set the exit flag the spin loop checks every 0.1 s); a :class:`~subsea_imu_ros.core.errors.SubseaImuError` at start-up (bad parameter, bad
bag) is logged as one line and exits with its code (2 usage, 1 data).
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from ..core.errors import SubseaImuError

__all__ = ["ExitRequest", "run", "make_executor"]


class ExitRequest:
    """A flag a node (or a signal) sets, with an exit code, to end the process cleanly.

    Thread- and signal-safe: ``request`` only stores the first code (no callbacks run).
    """

    def __init__(self) -> None:
        self._code: int | None = None
        self._lock = threading.Lock()

    def request(self, code: int = 0) -> None:
        with self._lock:
            if self._code is None:
                self._code = int(code)

    @property
    def requested(self) -> bool:
        return self._code is not None

    @property
    def code(self) -> int | None:
        return self._code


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
    # Our own SIGINT/SIGTERM handlers only set the exit flag: a KeyboardInterrupt raised inside a
    # callback that the EventsExecutor runs from C++ aborts the process (measured), so nothing raises.
    rclpy.init(args=sys.argv if args is None else args, signal_handler_options=SignalHandlerOptions.NO)
    exit_req = ExitRequest()
    previous = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        previous[sig] = signal.signal(sig, lambda *_: exit_req.request(0))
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
            code = exit_req.code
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
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return code
