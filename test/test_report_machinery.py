"""The report machinery on its own: PNG rendering, page writing (embedded or beside the page),
long-signal thinning, and the optional-dependency rules (matplotlib only when plotting)."""

from __future__ import annotations

import io
import re
import subprocess
import sys

import numpy as np
import pytest
from conftest import REPO

pytest.importorskip("matplotlib", reason="the [report] extra (matplotlib) is not installed")

from subsea_imu_ros.report.mpl import envelope, new_figure, png_bytes
from subsea_imu_ros.report.page import ReportPage, fmt


def png_pixel_std(png: bytes) -> float:
    """Standard deviation of the grey levels of a PNG (0 for a blank image)."""
    from matplotlib.image import imread

    img = imread(io.BytesIO(png), format="png")
    return float(np.asarray(img)[..., :3].mean(axis=-1).std())


def _small_fig():
    fig = new_figure(3.0, 2.0, dpi=50)
    ax = fig.subplots()
    ax.plot(np.arange(10), np.arange(10) ** 2)
    return fig


def test_png_of_a_plot_is_not_blank_and_of_an_empty_figure_is():
    assert png_pixel_std(png_bytes(_small_fig())) > 0.02
    assert png_pixel_std(png_bytes(new_figure(2.0, 2.0, dpi=30))) == 0.0


def test_envelope_keeps_the_extremes_and_bounds_the_length():
    t = np.arange(100_000) * 0.01
    y = np.sin(t)
    y[54_321] = 50.0
    y[7_777] = -60.0
    tt, yy = envelope(t, y, max_points=1000)
    assert len(tt) <= 1000 and np.all(np.diff(tt) > 0)
    assert yy.max() == 50.0 and yy.min() == -60.0
    t2, y2 = envelope(t[:500], y[:500], max_points=1000)
    assert np.array_equal(y2, y[:500])


def test_page_embedded_has_only_data_uris_and_separate_mode_references_files_that_exist(tmp_path):
    page = ReportPage("t", "s")
    page.heading("Summary")
    page.table(["a", "b"], [[1, 2.3456], [None, float("nan")]], caption="c <b>")
    page.warnings(["x < y"])
    page.figure("plot_one", _small_fig(), "caption")
    emb = page.write(tmp_path / "emb")
    text = emb.read_text()
    srcs = re.findall(r'(?:src|href)="([^"]+)"', text)
    assert srcs and all(s.startswith("data:image/png;base64,") for s in srcs)
    assert "c &lt;b&gt;" in text and "x &lt; y" in text and "—" in text and "2.35" in text
    sep = page.write(tmp_path / "sep", embed=False)
    srcs = re.findall(r'(?:src|href)="([^"]+)"', sep.read_text())
    assert srcs == ["plot_one.png"] and (sep.parent / "plot_one.png").read_bytes() == page.images[0].png
    with pytest.raises(Exception, match="used twice"):
        page.figure("plot_one", page.images[0].png)
    with pytest.raises(Exception, match="lower-case"):
        page.figure("Bad Name", page.images[0].png)


def test_fmt_cells():
    assert fmt(None) == "—" and fmt(float("inf")) == "—" and fmt(3) == "3" and fmt(1.23456, 3) == "1.235"
    assert fmt([1.0, 2.0]) == "(1.00, 2.00)" and fmt(np.float64(2.5)) == "2.50" and fmt(True) == "yes"


def test_missing_matplotlib_gives_a_one_line_install_hint():
    code = (
        "import sys; sys.modules['matplotlib'] = None\n"
        "from subsea_imu_ros.core.errors import SubseaImuError\n"
        "from subsea_imu_ros.report.mpl import new_figure\n"
        "try:\n    new_figure()\nexcept SubseaImuError as e:\n    print(e); sys.exit(0)\nsys.exit(1)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "matplotlib" in proc.stdout and "subsea_imu_ros[report]" in proc.stdout


def test_nodes_adapters_and_core_never_import_matplotlib():
    code = (
        "import importlib, pkgutil, sys\n"
        "import subsea_imu_ros, subsea_imu_ros.core\n"
        "mods = ['subsea_imu_ros.' + m.name for m in pkgutil.iter_modules(subsea_imu_ros.__path__)"
        " if m.name not in ('report', 'cli', 'demo')]\n"
        "mods += ['subsea_imu_ros.core.' + m.name for m in pkgutil.iter_modules(subsea_imu_ros.core.__path__)]\n"
        "try:\n    import subsea_imu_ros.nodes as N\n"
        "    mods += ['subsea_imu_ros.nodes.' + m.name for m in pkgutil.iter_modules(N.__path__)]\n"
        "except ImportError:\n    pass\n"
        "for m in mods:\n    importlib.import_module(m)\n"
        "print(len(mods), 'matplotlib' in sys.modules)\n"
        "sys.exit(1 if 'matplotlib' in sys.modules else 0)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
