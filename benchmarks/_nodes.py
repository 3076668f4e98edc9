"""What the multi-process node benchmarks share: a node in a subprocess and a launch_summary call.

``Proc`` runs ``subsea_imu_ros.nodes.<name>`` with ``--ros-args -p ...`` in a subprocess, collects
its output in a thread, polls its peak RSS (``VmHWM``) while it runs and stops it with SIGINT;
``call_summary`` asks the ``launch_summary`` service from a separate client process.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

__all__ = ["Proc", "call_summary"]


class Proc:
    def __init__(self, name: str, params: list[str], env: dict):
        code = f"import sys; from subsea_imu_ros.nodes.{name} import main; sys.exit(main())"
        args = [sys.executable, "-c", code, "--ros-args"]
        for p in params:
            args += ["-p", p]
        self.name = name
        self.lines: list[str] = []
        self.p = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.t = threading.Thread(target=lambda: [self.lines.append(ln) for ln in self.p.stdout], daemon=True)
        self.t.start()
        self._hwm_mb: float | None = None  # VmHWM polled while it runs: known even if it exits early
        self._poll = threading.Thread(target=self._poll_hwm, daemon=True)
        self._poll.start()

    def _poll_hwm(self) -> None:
        while self.p.poll() is None:
            v = self._read_hwm()
            if v is not None:
                self._hwm_mb = v
            time.sleep(0.5)

    @property
    def out(self) -> str:
        return "".join(self.lines)

    def count(self, needle: str) -> int:
        return sum(needle in line for line in list(self.lines))

    def wait_for(self, needle: str, timeout_s: float, count: int = 1) -> bool:
        """Until ``needle`` has appeared in ``count`` lines (bounded); False on timeout or exit."""
        deadline = time.monotonic() + timeout_s
        while self.count(needle) < count and time.monotonic() < deadline and self.p.poll() is None:
            self.t.join(timeout=0.1)
        return self.count(needle) >= count

    def peak_rss_mb(self) -> float | None:
        v = self._read_hwm()
        return v if v is not None else self._hwm_mb

    def _read_hwm(self) -> float | None:
        try:
            for line in Path(f"/proc/{self.p.pid}/status").read_text().splitlines():
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
        except OSError:
            return None
        return None

    def stop(self, timeout_s: float = 60.0) -> int:
        if self.p.poll() is None:
            self.p.send_signal(signal.SIGINT)
        code = self.p.wait(timeout=timeout_s)
        self.t.join(timeout=5)
        return code


def call_summary(env: dict, timeout_s: float) -> dict:
    code = (
        "import json, sys, time, rclpy\n"
        "from rclpy.node import Node\nfrom std_srvs.srv import Trigger\n"
        "rclpy.init(); n = Node('bench_client'); c = n.create_client(Trigger, '/launch_summary')\n"
        "t = time.monotonic()\n"
        "while not c.service_is_ready() and time.monotonic() - t < 30: rclpy.spin_once(n, timeout_sec=0.1)\n"
        "f = c.call_async(Trigger.Request())\n"
        f"while not f.done() and time.monotonic() - t < {timeout_s}: rclpy.spin_once(n, timeout_sec=0.1)\n"
        "r = f.result(); print(json.dumps({'success': r.success, 'message': r.message}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=timeout_s + 60)
    return json.loads(out.stdout.strip().splitlines()[-1])
