"""Progress bars: drawn on a terminal only, never for --json or pipes, never before the delay."""

from __future__ import annotations

import io

import pytest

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


def _run_with_tty_stderr(args: list[str], cwd) -> tuple[int, str, str]:
    """Run ``python -m subsea_imu_ros.cli ARGS`` with stderr on a pseudo-terminal, stdout piped."""
    import os
    import pty
    import subprocess
    import sys
    import threading

    master, slave = pty.openpty()
    chunks: list[bytes] = []

    def drain():
        while True:
            try:
                data = os.read(master, 4096)
            except OSError:
                return
            if not data:
                return
            chunks.append(data)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    proc = subprocess.run([sys.executable, "-m", "subsea_imu_ros.cli", *args], cwd=cwd, stdout=subprocess.PIPE,
                          stderr=slave, timeout=120)
    os.close(slave)
    reader.join(timeout=5)
    os.close(master)
    return proc.returncode, proc.stdout.decode(), b"".join(chunks).decode(errors="replace")


@pytest.mark.slow
def test_report_draws_a_bar_on_a_terminal_but_not_with_json(tmp_path):
    pytest.importorskip("matplotlib")
    from conftest import REPO

    bag = REPO / "bags" / "drop_exp1_mems"
    rc, out, err = _run_with_tty_stderr(["report", str(bag), "-o", str(tmp_path / "a"), "--dpi", "40"], REPO)
    assert rc == 0 and "wrote" in out
    assert "\rreport [" in err and "100%" in err
    rc, out, err = _run_with_tty_stderr(["report", str(bag), "-o", str(tmp_path / "b"), "--json"], REPO)
    assert rc == 0 and out.lstrip().startswith("{")
    assert "report [" not in err
