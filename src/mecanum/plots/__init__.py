"""Figures. Every function returns a matplotlib Figure; :func:`save` writes PNG (and SVG)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; no display is needed or assumed

from matplotlib.figure import Figure  # noqa: E402

from ..io import atomic_write_bytes  # noqa: E402


def save(fig: Figure, path: str | Path, svg: bool = False, dpi: int = 120) -> Path:
    """Save ``fig`` as PNG at ``path`` (and SVG beside it if ``svg``), atomically; close it."""
    import io

    import matplotlib.pyplot as plt

    path = Path(path).with_suffix(".png")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    atomic_write_bytes(path, buf.getvalue())
    if svg:
        buf = io.BytesIO()
        fig.savefig(buf, format="svg", bbox_inches="tight")
        atomic_write_bytes(path.with_suffix(".svg"), buf.getvalue())
    plt.close(fig)
    return path
