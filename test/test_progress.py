"""Progress bars: drawn on a terminal only, never for --json or pipes, never before the delay."""

from __future__ import annotations

import io

from subsea_imu_ros.cli.progress import Progress, progress_bar


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_bar_draws_on_a_terminal_and_ends_the_line():
    out = _Tty()
    with progress_bar(4, "work", stream=out, delay_s=0.0, min_interval_s=0.0) as bar:
        for _ in range(4):
            bar.update(1)
        bar.set_description("last step")
    text = out.getvalue()
    assert text.startswith("\rwork [") and "100%" in text and "last step" in text and text.endswith("\n")
    assert text.count("\r") >= 4


def test_bar_is_silent_when_not_a_terminal_or_disabled_or_quick():
    for stream, kw in ((io.StringIO(), {}), (_Tty(), {"enabled": False}), (_Tty(), {"delay_s": 60.0})):
        with progress_bar(10, "work", stream=stream, min_interval_s=0.0, **kw) as bar:
            bar.update(10)
        assert stream.getvalue() == "", kw


def test_bar_line_shows_fraction_eta_and_unknown_totals_show_a_rate():
    bar = Progress(200, "sim", stream=_Tty())
    bar.done = 50
    line = bar.line(now=bar._t0 + 10.0)
    assert "25%" in line and "eta 30s" in line and "#" * 7 in line
    counter = Progress(None, "read", stream=_Tty(), unit=" msg")
    counter.done = 1000
    assert "(100 msg/s)" in counter.line(now=counter._t0 + 10.0)
