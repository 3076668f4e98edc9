"""matplotlib access for the reports: lazy import, Agg rendering, no pyplot global state.

Figures are ``matplotlib.figure.Figure`` objects rendered straight to PNG, so nothing depends on
a display or an interactive backend, and figures are freed as soon as they go out of scope.
"""

from __future__ import annotations

import io

import numpy as np

from ..core.errors import SubseaImuError

__all__ = ["require_matplotlib", "new_figure", "png_bytes", "envelope", "PHASE_COLORS"]

INSTALL_HINT = "pip install 'subsea_imu_ros[report]' (or: pip install matplotlib)"

# Colours of the launch phases, shared by every plot that shades them.
PHASE_COLORS = {
    "hang": "#9ecae1", "free_fall": "#fdae6b", "impact": "#fb6a4a", "penetration": "#bcbddc", "rest": "#a1d99b",
}


def require_matplotlib():
    """Import matplotlib or raise SubseaImuError with the install hint."""
    try:
        import matplotlib
    except ImportError as err:
        raise SubseaImuError(f"plots and reports need matplotlib, which is not installed: {INSTALL_HINT}") from err
    # No backend switch needed: figures are plain Figure objects drawn on an explicit Agg canvas,
    # whatever backend pyplot would use in this process.
    return matplotlib


def new_figure(width_in: float = 7.0, height_in: float = 3.6, dpi: int = 100):
    """A fresh ``matplotlib.figure.Figure`` (constrained layout) of the given size in inches."""
    require_matplotlib()
    from matplotlib.figure import Figure

    return Figure(figsize=(width_in, height_in), dpi=dpi, layout="constrained")


def png_bytes(fig, dpi: int | None = None) -> bytes:
    """Render a Figure to PNG bytes with Agg."""
    require_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi or fig.dpi)
    return buf.getvalue()


def envelope(t: np.ndarray, y: np.ndarray, max_points: int = 4000) -> tuple[np.ndarray, np.ndarray]:
    """Thin a long signal for plotting, keeping each bin's min and max (spikes stay visible).

    ``t`` (n,), ``y`` (n,) or (n, k).  Returns at most ~``max_points`` samples, in time order.
    """
    t = np.asarray(t)
    y = np.asarray(y)
    n = t.shape[0]
    if n <= max_points:
        return t, y
    bins = max(1, max_points // 2)
    edges = np.linspace(0, n, bins + 1).astype(int)
    keep = []
    y2 = y.reshape(n, -1)
    ref = np.linalg.norm(y2, axis=1) if y2.shape[1] > 1 else y2[:, 0]
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        if b <= a:
            continue
        seg = ref[a:b]
        i, j = a + int(np.argmin(seg)), a + int(np.argmax(seg))
        keep.extend(sorted({i, j}))
    idx = np.asarray(keep)
    return t[idx], y[idx]
