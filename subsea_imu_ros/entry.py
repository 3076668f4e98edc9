"""Start-up of the node executables, safe against signals while they are still importing.

A node executable spends its first ~0.5 s importing rclpy, numpy and the message packages before
:func:`subsea_imu_ros.nodes._main.run` installs the handlers that turn SIGINT/SIGTERM into a clean
exit; a signal in that window used to end the process with a KeyboardInterrupt traceback (SIGINT)
or -SIGTERM.  The executables (``subsea_imu_ros/scripts/<name>``, installed by setup.py to
``lib/subsea_imu_ros``) are three-line scripts whose first statement imports this module, and
**importing it installs a handler** for both signals that only records the signal, so nothing
heavy runs unprotected; :func:`~subsea_imu_ros.nodes._main.run` asks :func:`signalled_during_start_up`
first thing and, if so, exits 0 without starting ROS.  (The handler must not raise: a SystemExit
raised inside a library's import can be swallowed by its ``except:`` and the signal lost.)  (setuptools' console-script wrappers
import importlib.metadata first, ~0.1 s unprotected, which is why the node executables are plain
scripts.)  Only the interpreter's own start-up (tens of ms, before any line of ours) is left.

Import this module only from an executable: the handlers are process-wide.  The ``subsea-imu``
command line does not use it: it exits 130 / 143 on purpose.
"""

from __future__ import annotations

import signal

__all__ = ["start", "signalled_during_start_up", "NODES"]

NODES = ("replay", "calibration", "integrator", "summary", "pipeline")


_received: list[int] = []


def _record(signum, _frame) -> None:
    _received.append(signum)


def signalled_during_start_up() -> bool:
    """True once SIGINT or SIGTERM has arrived since this module was imported."""
    return bool(_received)


for _sig in (signal.SIGINT, signal.SIGTERM):
    signal.signal(_sig, _record)


def start(name: str) -> int:
    """Import ``subsea_imu_ros.nodes.<name>`` and run its ``main()`` (which replaces the handlers
    with the node's own before ``rclpy.init``)."""
    if name not in NODES:
        raise SystemExit(f"error: unknown node executable {name!r} (one of {', '.join(NODES)})")
    import importlib

    return importlib.import_module(f"subsea_imu_ros.nodes.{name}").main()
