"""The fabrication template as a 1:1 PDF (matplotlib): print at 100 % to get the ring's size."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..files import atomic_path
from ..geometry import Ring
from ..template import JOINT_TICK_MM, LOADING_MARK_MM, SCALE_BAR_MM, template_marks, template_pieces

__all__ = ["write_template_pdf"]

_MM_PER_INCH = 25.4


def write_template_pdf(ring: Ring, path: str | Path, *, margin_mm: float = 10.0) -> Path:
    """The template (:mod:`ringfold.template`) as a PDF page whose size is the ring's
    extent plus ``margin_mm``, drawn with one millimetre of data per millimetre of paper
    (the axes fill the page): the centreline (arcs sampled every 0.5 degree), the loading
    points, the joint tick and the :data:`~ringfold.template.SCALE_BAR_MM` scale bar."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    pieces, marks = template_pieces(ring), template_marks(ring)
    points = []
    for p in pieces:
        n = max(2, math.ceil(abs(math.degrees(p.turning)) / 0.5) + 1)
        if p.curvature:
            phi = np.angle(p.start - p.centre) + np.linspace(0.0, p.turning, n)
            points.append(p.centre + abs(1.0 / p.curvature) * np.exp(1j * phi))
        else:
            points.append(np.array([p.start, p.end]))
    line = np.concatenate(points)
    u, v = line.real, line.imag
    umin, umax = float(u.min()), float(u.max())
    vmin, vmax = float(v.min()), float(v.max())
    x0, x1 = umin - margin_mm, umax + margin_mm
    y0, y1 = vmin - 2 * margin_mm, vmax + margin_mm
    fig = plt.figure(figsize=((x1 - x0) / _MM_PER_INCH, (y1 - y0) / _MM_PER_INCH))
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_axis_off()
    ax.plot(u, v, color="k", lw=0.6, gid="centreline")
    for z in marks["loading"]:
        ax.add_patch(plt.Circle((z.real, z.imag), LOADING_MARK_MM, fill=False, color="tab:blue", lw=0.5))
    joint, n = marks["joint"], marks["joint_normal"] * 0.5 * JOINT_TICK_MM
    ax.plot([(joint - n).real, (joint + n).real], [(joint - n).imag, (joint + n).imag], color="tab:red", lw=0.8,
            gid="joint")
    y = vmin - margin_mm
    ax.plot([umin, umin + SCALE_BAR_MM], [y, y], color="k", lw=1.0, gid="scale-bar", solid_capstyle="butt")
    ax.text(umin, y - 2.0, f"{SCALE_BAR_MM:g} mm", va="top", fontsize=7)
    ax.text(umax, y - 2.0, f"{ring.description}; print at 100 %", va="top", ha="right", fontsize=7)
    path = Path(path)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="pdf")
    finally:
        plt.close(fig)
    return path
