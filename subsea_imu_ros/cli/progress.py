"""Progress bars for long ``subsea-imu`` commands: on stderr, only when it is a terminal.

Rules (BRIEF/CONVENTIONS): never on stdout (that is for results and ``--json``), silent when stderr
is not a TTY (pipes, CI logs, tests) and when the command runs with ``--json``, and silent for
work that ends quickly (nothing is drawn before ``delay_s``).  Usage::

    with progress_bar(total, "simulate", enabled=not args.json) as bar:
        for block in blocks:
            ...
            bar.update(len(block))

``total`` may be None for an unknown amount (a counter with a rate instead of a bar).
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["Progress", "progress_bar", "is_terminal"]


def is_terminal(stream) -> bool:
    """True when ``stream`` is an interactive terminal."""
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # closed or not a real stream
        return False


class Progress:
    """A one-line progress bar redrawn with ``\\r``; all methods are no-ops when disabled."""

    def __init__(self, total: float | None, label: str, *, enabled: bool = True, stream: TextIO | None = None,
                 delay_s: float = 0.5, min_interval_s: float = 0.1, width: int = 28, unit: str = ""):
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = bool(enabled) and is_terminal(self.stream)
        self.total = None if total is None else max(float(total), 0.0)
        self.label = label
        self.description = ""
        self.done = 0.0
        self.unit = unit
        self.width = width
        self.delay_s = delay_s
        self.min_interval_s = min_interval_s
        self._t0 = time.monotonic()
        self._last_draw = -1.0
        self._drawn = False
        self._last_len = 0

    # -- public ---------------------------------------------------------------------------------
    def update(self, n: float = 1) -> None:
        self.done += n
        self._maybe_draw()

    def set(self, done: float) -> None:
        self.done = float(done)
        self._maybe_draw()

    def set_description(self, text: str) -> None:
        self.description = text
        self._maybe_draw()

    def close(self) -> None:
        if self.enabled and self._drawn:
            self._draw(final=True)
            self.stream.write("\n")
            self.stream.flush()
        self.enabled = False

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- drawing --------------------------------------------------------------------------------
    def line(self, now: float | None = None) -> str:
        """The text of the bar as it would be drawn now."""
        elapsed = (time.monotonic() if now is None else now) - self._t0
        desc = f" {self.description}" if self.description else ""
        if self.total:
            frac = min(max(self.done / self.total, 0.0), 1.0)
            filled = int(round(frac * self.width))
            eta = ""
            if 0 < frac < 1:
                eta = f" eta {elapsed * (1 - frac) / frac:.0f}s"
            return (f"{self.label} [{'#' * filled}{'.' * (self.width - filled)}] {100 * frac:3.0f}%"
                    f"{desc} {elapsed:.0f}s{eta}")
        rate = self.done / elapsed if elapsed > 0 else 0.0
        return f"{self.label} {self.done:.0f}{self.unit} ({rate:.0f}{self.unit}/s){desc} {elapsed:.0f}s"

    def _maybe_draw(self) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self._t0 < self.delay_s or now - self._last_draw < self.min_interval_s:
            return
        self._draw(now=now)

    def _draw(self, now: float | None = None, final: bool = False) -> None:
        text = self.line(now)
        pad = " " * max(self._last_len - len(text), 0)
        self.stream.write("\r" + text + pad)
        self.stream.flush()
        self._last_len = len(text)
        self._last_draw = time.monotonic() if now is None else now
        self._drawn = True


def progress_bar(total: float | None, label: str, *, enabled: bool = True, stream: TextIO | None = None,
                 **kw) -> Progress:
    """A :class:`Progress` on stderr; ``enabled=False`` (e.g. ``--json``) or a non-TTY makes it silent."""
    return Progress(total, label, enabled=enabled, stream=stream, **kw)
