"""Figures of "where wheel slip matters" (:mod:`mecanum.studies.slip_study`): the model
``slip`` against ``exact``. Colour = floor, line style = model (as the study's figures);
legends sit outside the data. Single-panel functions take ``ax=`` and return the Axes,
multi-panel ones take ``fig=`` and return the Figure; None when there is nothing to draw.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure, SubFigure

from . import new_figure
from .study import _legend_outside, _ls


def _floor_colours(floors: list[str]) -> dict[str, str]:
    return {f: f"C{j}" for j, f in enumerate(floors)}


def traction_limited_acceleration(
    acc: pd.DataFrame, *, fig: Figure | SubFigure | None = None
) -> Figure | SubFigure | None:
    """Mean forward acceleration vx(T)/T [m/s^2] against the torque per wheel [N m], per
    floor (colour) and model (line style), with each floor's bound theta_x g (thin dashed)
    and the onset of adhesion use > 1 of the exact model's run (triangle: the first torque
    of the sweep whose run reports it). Two panels: the whole range and a zoom on the
    bounds. Drawn into ``fig`` (default: a new figure); returns the Figure."""
    if acc.empty:
        return None
    fig = new_figure(fig, (12.0, 4.4))
    axs = fig.subplots(1, 2)
    floors = list(dict.fromkeys(acc.surface))
    colours = _floor_colours(floors)
    models = list(dict.fromkeys(acc.model))
    tq = acc.torque_Nm
    for ax in axs:
        for f in floors:
            g = acc[acc.surface == f]
            for m in models:
                gm = g[g.model == m].sort_values("torque_Nm")
                ax.plot(gm.torque_Nm, gm.accel_m_s2, color=colours[f], ls=_ls(m), lw=1.4,
                        marker=".")  # fmt: skip
            bound = float(g.adhesion_bound_m_s2.iloc[0])
            ax.hlines(bound, float(tq.min()), float(tq.max()), color=colours[f], lw=0.8,
                      ls=(0, (4, 3)))  # fmt: skip
            ex = g[(g.model == "exact") & np.isfinite(g.adhesion_exceeded_from_s.astype(float))]
            if len(ex):
                first = ex.sort_values("torque_Nm").iloc[0]
                ax.plot(first.torque_Nm, first.accel_m_s2, "v", color=colours[f], ms=8, mec="k")
        ax.set_xlabel("torque per wheel M [N m]")
        ax.set_ylabel("mean forward acceleration $v_x(T)/T$ [m/s$^2$]")
        ax.grid(True, alpha=0.3)
    top = 1.15 * float(acc.adhesion_bound_m_s2.max())
    axs[1].set_ylim(0.0, top)
    axs[0].set_title("Whole range: exact grows linearly")
    axs[1].set_title(r"Zoom: slip saturates below $\theta_x g$")
    window = acc.attrs.get("window_s")
    fig.suptitle(
        "Forward acceleration from rest, equal torques: no-slip (exact) against wheel slip"
        + (f" (T = {window:g} s)" if window else "")
    )
    _legend_outside(
        axs[1],
        colours,
        models,
        [
            (r"$\theta_x g$ (bound)", dict(color="0.3", lw=0.8, ls=(0, (4, 3)))),
            ("exact: adhesion use > 1", dict(color="0.5", marker="v", mec="k", ls="none")),
        ],
        title="floor",
    )
    return fig


def lateral_efficiency(
    eff: pd.DataFrame, *, fig: Figure | SubFigure | None = None
) -> Figure | SubFigure | None:
    """Three panels against the roller angle [deg], per floor (colour) and model (line
    style): lateral energy per metre at the common speed [J/m], its ratio to forward
    travel [-], and the lateral speed ``slip`` holds under the exact model's torques as a
    fraction of the exact model's [-]. Drawn into ``fig`` (default: a new figure)."""
    df = eff[eff.case.map(lambda c: "," not in str(c)) & eff.model.isin(["exact", "slip"])]
    if df.empty:
        return None
    df = df.assign(angle=df.case.astype(float))
    fig = new_figure(fig, (13.0, 4.0))
    axs = fig.subplots(1, 3)
    floors = list(dict.fromkeys(df.surface))
    colours = _floor_colours(floors)
    models = list(dict.fromkeys(df.model))
    lat = df[df.direction == "lateral"]
    for f in floors:
        for m in models:
            g = lat[(lat.surface == f) & (lat.model == m)].sort_values("angle")
            if g.empty:
                continue
            kw: dict[str, Any] = dict(color=colours[f], ls=_ls(m), lw=1.4, marker=".")
            axs[0].plot(g.angle, g.energy_per_metre_J_m, **kw)
            axs[1].plot(g.angle, g.ratio_to_forward, **kw)
            if m == "slip" and "speed_ratio_to_exact" in g:
                axs[2].plot(g.angle, g.speed_ratio_to_exact, **kw)
    axs[1].axhline(1.0, color="k", lw=0.8, ls=":")
    axs[2].axhline(1.0, color="k", lw=0.8, ls=_ls("exact"))
    v = float(df.speed_m_s.iloc[0])
    axs[0].set_ylabel(f"lateral energy per metre at {v:g} m/s [J/m]")
    axs[1].set_ylabel("lateral / forward energy per metre [-]")
    axs[2].set_ylabel("slip speed / exact speed, same torques [-]")
    axs[0].set_title("Energy per metre, lateral")
    axs[1].set_title("Lateral against forward travel")
    axs[2].set_title("Lateral speed under the exact model's torques")
    axs[2].set_ylim(-0.05, 1.1)
    for a in axs:
        a.set_xlabel("roller angle delta [deg]")
        a.grid(True, alpha=0.3)
    _legend_outside(axs[2], colours, models, title="floor")
    return fig
