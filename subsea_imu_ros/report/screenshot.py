"""Headless-browser screenshots of a report page (Debian's ``chromium``), for the README and tests.

Optional: nothing else depends on a browser.  :func:`find_chromium` returns None when there is none.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

from ..core.errors import SubseaImuError

__all__ = ["find_chromium", "screenshot"]

_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def find_chromium() -> str | None:
    """Path of a Chromium/Chrome executable on PATH, or None."""
    for name in _NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def screenshot(html_path: str | Path, png_path: str | Path, *, width: int = 1100, height: int = 2400,
               timeout_s: float = 90.0) -> Path:
    """Render ``html_path`` headless at ``width`` x ``height`` CSS pixels into ``png_path``."""
    exe = find_chromium()
    if exe is None:
        raise SubseaImuError("no chromium found on PATH (Debian: apt-get install chromium)")
    html_path = Path(html_path).resolve()
    png_path = Path(png_path).resolve()
    with tempfile.TemporaryDirectory(prefix="subsea-imu-chromium-") as profile:
        cmd = [
            exe, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--no-first-run",
            "--disable-extensions", f"--user-data-dir={profile}", f"--window-size={width},{height}",
            "--virtual-time-budget=5000", f"--screenshot={png_path}", html_path.as_uri(),
        ]
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
        except subprocess.TimeoutExpired as err:
            raise SubseaImuError(f"chromium did not finish the screenshot within {timeout_s:g} s") from err
    if proc.returncode != 0 or not png_path.is_file():
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["no output"]
        raise SubseaImuError(f"chromium screenshot failed (exit {proc.returncode}): {tail[0]}")
    return png_path
