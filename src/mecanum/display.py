"""Rich displays in Jupyter: the ``_repr_html_`` and short ``__repr__`` of every result.

One module renders them all (each class has a one-line ``_repr_html_`` that calls
:func:`html`, and a ``__repr__`` that calls :func:`text` where the default would print
arrays): a compact header (model, vehicle, surface, duration, step), a small table of the
headline numbers with their units, the warnings highlighted (adhesion exceeded, stalled,
not identifiable, a limit not met) and, for runs, a small inline SVG of the path drawn
from the data (no matplotlib: cheap, and the backend is never touched).

Every string that comes from the user (names, notes, titles, file names) is escaped with
:func:`html.escape`; numbers are formatted here. The output is well-formed XML (one
``<div>`` root), so it can be parsed and checked. Classes are recognised by name and read
by attribute: this module imports nothing of the package, so any layer may call it.
"""

from __future__ import annotations

import html as _html
import math
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np

#: At most this many points in a path sketch (our choice: a few kB of SVG per run).
SKETCH_POINTS = 200

#: At most this many rows in a table of vehicles, cases or estimates (our choice).
MAX_ROWS = 12

_STYLE = (
    "font-family:sans-serif;font-size:12px;line-height:1.35;max-width:760px;"
    "border:1px solid #ccc;border-radius:4px;padding:6px 10px;margin:2px 0"
)
_WARN = "background:#fff3cd;border-left:4px solid #e0a800;padding:2px 6px;margin:3px 0"
_OK = "color:#1e7e34"
_TABLE = "border-collapse:collapse;margin:4px 0"
_CELL = "padding:1px 8px;border-bottom:1px solid #eee;text-align:right"
_HEAD = "padding:1px 8px;border-bottom:1px solid #999;text-align:right"


# ---- formatting -------------------------------------------------------------------------
def esc(value: Any) -> str:
    """Any value as escaped text (quotes too)."""
    return _html.escape(str(value), quote=True)


def num(x: Any, digits: int = 4) -> str:
    """A number at ``digits`` significant digits; None and NaN as an en dash."""
    if x is None:
        return "&#8211;"
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    if isinstance(x, str):
        return esc(x)
    try:
        v = float(x)
    except (TypeError, ValueError):
        return esc(x)
    if math.isnan(v):
        return "&#8211;"
    if math.isinf(v):
        return "&#8734;" if v > 0 else "&#8722;&#8734;"
    return esc(f"{v:.{digits}g}")


def _table(header: Sequence[str], rows: Iterable[Sequence[str]], first_left: bool = True) -> str:
    """A table; ``header`` and cells are HTML already (escape before)."""
    left = ";text-align:left"
    head = "".join(
        f'<th style="{_HEAD}{left if (i == 0 and first_left) else ""}">{h}</th>'
        for i, h in enumerate(header)
    )
    body = []
    for r in rows:
        cells = "".join(
            f'<td style="{_CELL}{left if (i == 0 and first_left) else ""}">{c}</td>'
            for i, c in enumerate(r)
        )
        body.append(f"<tr>{cells}</tr>")
    rows_html = "".join(body)
    return (
        f'<table style="{_TABLE}"><thead><tr>{head}</tr></thead><tbody>{rows_html}</tbody></table>'
    )


def _quantities(rows: Iterable[tuple[str, Any, str]]) -> str:
    """A two-column table of (name, value, unit)."""
    return _table(
        ["quantity", "value", "unit"],
        [(esc(n), num(v), esc(u)) for n, v, u in rows],
    )


def _header(kind: str, fields: Iterable[tuple[str, Any]]) -> str:
    parts = [f"<b>{esc(kind)}</b>"]
    for k, v in fields:
        if v is not None:
            parts.append(f"{esc(k)} <code>{v if isinstance(v, _Raw) else esc(v)}</code>")
    return f'<div style="margin-bottom:3px">{" &#183; ".join(parts)}</div>'


class _Raw(str):
    """Already-formatted HTML (a number from :func:`num`)."""


def _seconds(x: float) -> _Raw:
    return _Raw(f"{num(x)} s")


def _warnings(lines: Iterable[str]) -> str:
    out = "".join(f'<div style="{_WARN}">&#9888; {esc(t)}</div>' for t in lines)
    return out


def _box(*parts: str, title: str | None = None) -> str:
    t = f' title="{esc(title)}"' if title else ""
    return f'<div class="mecanum-display" style="{_STYLE}"{t}>{"".join(parts)}</div>'


def _thin(n: int, k: int = SKETCH_POINTS) -> np.ndarray:
    """At most k indices over n samples, first and last included."""
    if n <= k:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, k).round().astype(int))


def sketch_path(
    x: np.ndarray,
    y: np.ndarray,
    ref: tuple[np.ndarray, np.ndarray] | None = None,
    width: int = 220,
    height: int = 150,
    label: str = "path (X, Y) [m]",
) -> str:
    """A small SVG of a path in the plane (equal axis scales, start dot, end cross), with an
    optional reference path dashed; empty if there is nothing finite to draw."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y)
    if not np.any(ok):
        return ""
    x, y = x[ok], y[ok]
    idx = _thin(x.size)
    xs, ys = [x[idx]], [y[idx]]
    if ref is not None:
        rx, ry = (np.asarray(a, float) for a in ref)
        r_ok = np.isfinite(rx) & np.isfinite(ry)
        rx, ry = rx[r_ok], ry[r_ok]
        if rx.size:
            ridx = _thin(rx.size)
            xs.append(rx[ridx])
            ys.append(ry[ridx])
    ax, ay = np.concatenate(xs), np.concatenate(ys)
    x0, x1, y0, y1 = ax.min(), ax.max(), ay.min(), ay.max()
    span = max(x1 - x0, y1 - y0, 1e-9)
    pad = 12.0
    scale = min((width - 2 * pad) / span, (height - 2 * pad - 12) / span)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2

    def to_svg(px: np.ndarray, py: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return width / 2 + (px - cx) * scale, (height - 12) / 2 - (py - cy) * scale + 2

    def pts(px: np.ndarray, py: np.ndarray) -> str:
        return " ".join(f"{a:.1f},{b:.1f}" for a, b in zip(*to_svg(px, py)))

    lines = []
    if len(xs) > 1:
        lines.append(
            f'<polyline points="{pts(xs[1], ys[1])}" fill="none" stroke="#999" '
            'stroke-width="1" stroke-dasharray="4,3"/>'
        )
    lines.append(
        f'<polyline points="{pts(xs[0], ys[0])}" fill="none" stroke="#1f77b4" stroke-width="1.5"/>'
    )
    (sx0, sx1), (sy0, sy1) = to_svg(xs[0][[0, -1]], ys[0][[0, -1]])
    lines.append(f'<circle cx="{sx0:.1f}" cy="{sy0:.1f}" r="3" fill="#2ca02c"/>')
    lines.append(
        f'<path d="M{sx1 - 3:.1f},{sy1 - 3:.1f} L{sx1 + 3:.1f},{sy1 + 3:.1f} '
        f'M{sx1 - 3:.1f},{sy1 + 3:.1f} L{sx1 + 3:.1f},{sy1 - 3:.1f}" stroke="#d62728" '
        'stroke-width="1.5"/>'
    )
    caption = f"{label}: {num(x1 - x0, 3)} x {num(y1 - y0, 3)} m"
    lines.append(
        f'<text x="{width / 2:.0f}" y="{height - 2}" font-size="10" text-anchor="middle" '
        f'fill="#555">{esc(caption)}</text>'
    )
    return (
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
        f'viewBox="0 0 {width} {height}" style="float:right;margin-left:8px" role="img">'
        f"<title>{esc(label)}</title>{''.join(lines)}</svg>"
    )


# ---- renderers --------------------------------------------------------------------------
def _validity_lines(v: dict[str, Any]) -> list[str]:
    out = []
    if v.get("adhesion_exceeded_from_s") is not None:
        out.append(
            f"adhesion exceeded from t = {v['adhesion_exceeded_from_s']:.4g} s (max use "
            f"{v.get('max_adhesion_use', float('nan')):.3g}): the wheels would slip; the "
            f"{v.get('model')} model's run is invalid from there (use model='slip')"
        )
    if v.get("stalled"):
        out.append(
            f"stalled: held at rest from t = {v['stalled_from_s']:.4g} s to the end "
            "(the torques cannot break the vehicle loose)"
        )
    return out


def _trajectory(tr) -> str:
    s = tr.summary()
    fp = s["final_pose"]
    head = _header(
        "Trajectory",
        [
            ("model", tr.model),
            ("vehicle", tr.vehicle.name),
            ("surface", tr.surface.name),
            ("duration", _seconds(s["duration_s"])),
            ("dt", _seconds(tr.dt_s)),
            ("samples", tr.t.size),
        ],
    )
    rows = [
        ("steady speed", s["steady_speed_m_s"], "m/s"),
        ("final speed", s["final_speed_m_s"], "m/s"),
        ("time to 2/3 of steady", s["time_to_two_thirds_steady_s"], "s"),
        ("distance", s["distance_m"], "m"),
        ("final X, Y", f"{num(fp['X_m'])}, {num(fp['Y_m'])}", "m"),
        ("final yaw psi", fp["psi_rad"], "rad"),
        ("motor energy", s["motor_energy_J"], "J"),
        ("max adhesion use", s["max_adhesion_use"], "-"),
    ]
    table = _table(
        ["quantity", "value", "unit"],
        [(esc(n), v if isinstance(v, str) else num(v), esc(u)) for n, v, u in rows],
    )
    title = tr.meta.get("title") if isinstance(tr.meta, dict) else None
    parts = [head]
    if title:
        parts.append(f"<div><i>{esc(title)}</i></div>")
    parts += [sketch_path(tr.X, tr.Y), table, _warnings(_validity_lines(tr.validity()))]
    return _box(*parts)


def _batch(b) -> str:
    t, st = np.asarray(b.t), np.asarray(b.states)
    n = st.shape[1]
    head = _header(
        "BatchTrajectory",
        [
            ("vehicles", n),
            ("samples", t.size),
            ("duration", _seconds(float(t[-1] - t[0]) if t.size else 0.0)),
        ],
    )
    rows = []
    for k in range(min(n, MAX_ROWS)):
        f = st[-1, k]
        rows.append(
            (
                esc(k),
                num(f[0]),
                num(f[1]),
                num(f[2]),
                num(math.hypot(f[3], f[4])),
                num(f[5]),
            )
        )
    table = _table(
        ["vehicle", "final X [m]", "final Y [m]", "final psi [rad]", "final speed [m/s]",
         "final omega [rad/s]"],
        rows,
    )  # fmt: skip
    more = (
        f"<div>... and {n - MAX_ROWS} more (batch[k] is one Trajectory)</div>"
        if n > MAX_ROWS
        else ""
    )
    sketch = sketch_path(st[:, 0, 0], st[:, 0, 1], label="vehicle 0 path") if n else ""
    return _box(head, sketch, table, more)


def _vehicle(v) -> str:
    head = _header(
        "Vehicle",
        [("name", v.name), ("mass", _Raw(f"{num(v.mass_kg)} kg")),
         ("yaw inertia", _Raw(f"{num(v.yaw_inertia_kgm2)} kg m^2"))],
    )  # fmt: skip
    rows = []
    for i, w in enumerate(v.wheels):
        rows.append(
            (
                esc(i + 1),
                num(w.x_m),
                num(w.y_m),
                num(w.radius_m),
                num(w.roller_angle_deg),
                num(w.load_N),
                num(w.spin_inertia_kgm2),
            )
        )
    table = _table(
        ["wheel", "x [m]", "y [m]", "radius [m]", "roller angle [deg]", "load [N]",
         "spin inertia [kg m^2]"],
        rows,
    )  # fmt: skip
    return _box(head, table, _provenance(v.provenance))


def _provenance(prov: dict[str, str]) -> str:
    if not prov:
        return ""
    items = "".join(f"<li><code>{esc(k)}</code>: {esc(t)}</li>" for k, t in prov.items())
    return (
        f"<details><summary>where the numbers come from</summary>"
        f'<ul style="margin:2px 0">{items}</ul></details>'
    )


def _surface(s) -> str:
    head = _header("Surface", [("name", s.name)])
    table = _quantities(
        [
            ("rolling K (f = K v + F0)", s.rolling_K_s_per_m, "s/m"),
            ("rolling F0 (breakaway ratio)", s.rolling_F0, "-"),
            ("adhesion along the wheel", s.adhesion_longitudinal, "-"),
            ("adhesion across the wheel", s.adhesion_lateral, "-"),
        ]
    )
    return _box(head, table, _provenance(s.provenance))


def _motor(m) -> str:
    head = _header("Motor", [("name", m.name)])
    rows = [
        ("torque constant", m.torque_constant_Nm_per_A, "N m/A"),
        ("back-EMF constant", m.back_emf_V_s_per_rad, "V s/rad"),
        ("winding resistance", m.resistance_ohm, "ohm"),
        ("supply voltage", m.supply_voltage_V, "V"),
        ("current limit", m.current_limit_A, "A"),
        ("gear ratio", m.gear_ratio, "-"),
        ("gear efficiency", m.gear_efficiency, "-"),
        ("stall torque at the wheel", m.stall_wheel_torque_Nm, "N m"),
        ("no-load wheel speed", m.no_load_wheel_speed_rad_s, "rad/s"),
    ]
    if m.battery is not None:
        rows.append(("battery energy", m.battery.energy_J, "J"))
    return _box(head, _quantities(rows), _provenance(m.provenance))


_TRACKING_ROWS = (
    ("RMS cross-track error", "rms_cross_track_m", "m"),
    ("max cross-track error", "max_cross_track_m", "m"),
    ("settle time", "settle_time_s", "s"),
    ("RMS cross-track after settling", "rms_cross_track_after_settle_m", "m"),
    ("RMS heading error", "rms_heading_error_rad", "rad"),
    ("motor energy", "motor_energy_J", "J"),
    ("energy per metre", "energy_per_metre_J_per_m", "J/m"),
    ("saturated fraction", "saturated_fraction", "-"),
    ("distance along the path", "distance_along_path_m", "m"),
    ("max adhesion use", "max_adhesion_use", "-"),
)


def _tracking(r) -> str:
    tr, m = r.trajectory, r.metrics
    ctl = getattr(r.controller, "kind", None) or type(r.controller).__name__
    head = _header(
        "TrackingResult",
        [
            ("controller", ctl),
            ("path", getattr(r.path, "kind", None) or type(r.path).__name__),
            ("model", tr.model),
            ("vehicle", tr.vehicle.name),
            ("surface", tr.surface.name),
            ("duration", _seconds(float(tr.t[-1] - tr.t[0]))),
            ("dt", _seconds(tr.dt_s)),
        ],
    )
    table = _quantities([(n, m.get(k), u) for n, k, u in _TRACKING_ROWS if k in m])
    warn = _validity_lines(tr.validity())
    if m.get("slip_predicted") and not warn:
        warn.append("the wheels' demand exceeds the adhesion somewhere on the run")
    clipped = {k: v for k, v in (r.clip_counts or {}).items() if v}
    if clipped:
        warn.append(
            "fuzzy inputs outside their universe (clipped): "
            + ", ".join(f"{k} {v} times" for k, v in clipped.items())
        )
    ref = np.asarray(r.ref_point)
    sketch = sketch_path(tr.X, tr.Y, (ref[:, 0], ref[:, 1]), label="path and reference")
    return _box(head, sketch, table, _warnings(warn))


def _estimate_rows(estimates: Sequence[Any]) -> list[tuple[str, ...]]:
    rows = []
    for e in estimates[:MAX_ROWS]:
        rows.append(
            (
                esc(e.surface),
                esc(e.coefficient + (f" ({e.direction})" if e.direction else "")),
                esc(e.method),
                num(e.estimate),
                num(e.std_error, 3),
                f"{num(e.ci_low)} &#8230; {num(e.ci_high)}",
                num(e.n),
            )
        )
    return rows


def _estimate_warnings(estimates: Sequence[Any]) -> list[str]:
    out = []
    for e in estimates:
        why = e.extra.get("not_identifiable") if isinstance(e.extra, dict) else None
        if why:
            out.append(f"{e.surface} {e.coefficient} ({e.method}) not identifiable: {why}")
        if isinstance(e.extra, dict) and e.extra.get("converged") is False:
            out.append(f"{e.surface} {e.coefficient}: the fit did not converge")
    return out


_EST_HEAD = ["surface", "coefficient", "method", "estimate", "std error", "95 % interval", "n"]


def estimates_html(estimates: Sequence[Any], title: str = "Identification") -> str:
    """A table of identified coefficients (:class:`~mecanum.identify.result.Estimate`), as
    :func:`mecanum.identify` and :func:`mecanum.identify_log` return them, with their
    warnings; units are in the coefficient names (``rolling_K_s_per_m`` [s/m])."""
    estimates = list(estimates)
    head = _header(title, [("estimates", len(estimates))])
    more = (
        f"<div>... and {len(estimates) - MAX_ROWS} more</div>" if len(estimates) > MAX_ROWS else ""
    )
    notes = [e.note for e in estimates[:MAX_ROWS] if e.note]
    note = "".join(f'<div style="color:#555">{esc(n)}</div>' for n in dict.fromkeys(notes))
    table = _table(_EST_HEAD, _estimate_rows(estimates))
    return _box(head, table, more, _warnings(_estimate_warnings(estimates)), note)


class Estimates(list):
    """A list of estimates that Jupyter shows as a table (``mecanum.display.Estimates(
    mc.identify(...))``)."""

    def _repr_html_(self) -> str:
        return estimates_html(self)


def _estimate(e) -> str:
    return estimates_html([e], title="Estimate")


def _log_fit(f) -> str:
    head = _header(
        "LogFit (drive-log identification)",
        [
            ("samples", np.asarray(f.t).size),
            ("dt", _seconds(f.dt_s)),
            ("simulations", f.n_simulations),
            ("wall time", _seconds(f.wall_s)),
        ],
    )
    sd = np.sqrt(np.clip(np.diag(np.asarray(f.cov, float)), 0.0, None))
    rows = [(esc(n), num(v), num(s, 3)) for n, v, s in zip(f.names, f.values, sd)]
    table = _table(["coefficient", "estimate", "std error (HAC)"], rows)
    res = np.asarray(f.residual_rms, float)
    off = np.asarray(f.speed_offsets_rad_s, float)
    extra = _quantities(
        [(f"wheel {i + 1} speed offset", off[i], "rad/s") for i in range(off.size)]
        + [(f"wheel {i + 1} residual RMS", res[i], "rad/s") for i in range(min(4, res.size))]
    )
    warn = [] if f.converged else [f"the optimiser did not converge: {f.message}"]
    return _box(head, table, extra, _warnings(warn))


def _sweep(o) -> str:
    s = o.summary
    plan = s.get("plan", {})
    sweep = plan.get("sweep", {})
    scen = plan.get("scenario", {})
    head = _header(
        "Sweep",
        [
            ("cases", s.get("n_cases")),
            ("method", sweep.get("method")),
            ("model", scen.get("model", "exact")),
            ("runner", s.get("runner")),
            ("folder", str(o.out_dir)),
        ],
    )
    ch = s.get("chunks", {})
    info = (
        f"<div>{num(ch.get('computed'))} chunks computed, {num(ch.get('reused'))} reused; "
        f"varied: {esc(', '.join(plan.get('vary', {})))}</div>"
    )
    rows = []
    for name in s.get("outputs_that_vary", [])[:MAX_ROWS]:
        st = s["outputs"].get(name, {})
        rows.append((esc(name), *(num(st.get(c)) for c in ("mean", "std", "min", "max"))))
    table = _table(["output (unit in the name)", "mean", "std", "min", "max"], rows)
    warn = []
    outs = s.get("outputs", {})
    for flag, text in (
        ("slip_predicted", "cases whose wheels would slip (no-slip model past the adhesion)"),
        ("stuck_at_end", "cases held at rest at the end (torque below breakaway)"),
    ):
        share = outs.get(flag, {}).get("share_true")
        if share:
            warn.append(f"{100 * share:.3g} % of {text}")
    return _box(head, info, table, _warnings(warn))


def _sizing(r) -> str:
    inv = r.inverse
    head = _header(
        "SizingResult",
        [
            ("vehicle", inv.vehicle.name),
            ("surface", inv.surface.name),
            ("motor", None if inv.motor is None else inv.motor.name),
            ("duration", _seconds(float(inv.t[-1] - inv.t[0]))),
            ("distance", _Raw(f"{num(r.distance_m)} m")),
        ],
    )
    cols = [
        ("peak torque [N m]", r.peak_torque_Nm),
        ("RMS torque [N m]", r.rms_torque_Nm),
        ("peak speed [rad/s]", r.peak_speed_rad_s),
        ("peak power [W]", r.peak_power_W),
        ("max adhesion use [-]", r.max_adhesion_use),
        ("RMS current [A]", r.rms_current_A),
        ("peak current [A]", r.peak_current_A),
    ]
    cols = [(n, a) for n, a in cols if a is not None]
    rows = [(esc(i + 1), *(num(a[i]) for _, a in cols)) for i in range(4)]
    table = _table(["wheel", *(esc(n) for n, _ in cols)], rows)
    energy = f"<div>energy per metre {num(r.energy_per_m_J)} J/m</div>"
    warn = []
    if not r.grip_ok:
        warn.append(f"grip not sufficient (adhesion use > 1) during {_intervals(r.grip_short_s)}")
    if r.motor_ok is False:
        warn.append(f"motor limits exceeded during {_intervals(r.motor_short_s)}")
    ok = []
    if r.grip_ok:
        ok.append("grip sufficient")
    if r.motor_ok:
        ok.append("motor within its limits")
    verdict = f'<div style="{_OK}">&#10003; {esc(", ".join(ok))}</div>' if ok else ""
    return _box(head, table, energy, verdict, _warnings(warn))


def _intervals(spans: Sequence[tuple[float, float]], k: int = 3) -> str:
    shown = ", ".join(f"{a:.3g}-{b:.3g} s" for a, b in spans[:k])
    return shown + (f" and {len(spans) - k} more" if len(spans) > k else "")


def _inverse(d) -> str:
    t = np.asarray(d.t)
    head = _header(
        "InverseDynamics",
        [
            ("vehicle", d.vehicle.name),
            ("surface", d.surface.name),
            ("motor", None if d.motor is None else d.motor.name),
            ("duration", _seconds(float(t[-1] - t[0]) if t.size else 0.0)),
            ("samples", t.size),
        ],
    )
    tq, wr, au = (np.abs(np.asarray(a, float)) for a in (d.torques, d.wheel_rates, d.adhesion_use))
    rows = [
        (esc(i + 1), num(np.max(tq[:, i])), num(np.max(wr[:, i])), num(np.max(au[:, i])))
        for i in range(4)
    ]
    table = _table(
        ["wheel", "peak |torque| [N m]", "peak |rate| [rad/s]", "max adhesion use [-]"], rows
    )
    warn = []
    if np.any(au > 1.0):
        first = float(t[np.argmax(np.any(au > 1.0, axis=1))])
        warn.append(f"adhesion exceeded from t = {first:.4g} s: the floor cannot give these forces")
    sat = getattr(d, "saturated", None)
    if sat is not None and np.any(sat):
        warn.append("the motor saturates: it cannot give these torques everywhere")
    return _box(head, table, _warnings(warn))


#: class name -> renderer (classes recognised by name: no imports of the package).
RENDERERS: dict[str, Callable[[Any], str]] = {
    "Trajectory": _trajectory,
    "BatchTrajectory": _batch,
    "Vehicle": _vehicle,
    "Surface": _surface,
    "Motor": _motor,
    "TrackingResult": _tracking,
    "Estimate": _estimate,
    "LogFit": _log_fit,
    "SweepOutcome": _sweep,
    "SizingResult": _sizing,
    "InverseDynamics": _inverse,
}


def html(obj: Any) -> str:
    """The rich HTML display of a package object (one ``<div>``; see the module doc)."""
    for cls in type(obj).__mro__:
        fn = RENDERERS.get(cls.__name__)
        if fn is not None:
            return fn(obj)
    if isinstance(obj, (list, tuple)) and obj and all(type(e).__name__ == "Estimate" for e in obj):
        return estimates_html(obj)
    raise TypeError(f"no HTML display for {type(obj).__name__}")


# ---- plain text -------------------------------------------------------------------------
def _name(x: Any) -> str:
    return repr(getattr(x, "name", type(x).__name__))


def text(obj: Any) -> str:
    """A one-line ``repr`` that names what the object is without printing its arrays."""
    kind = type(obj).__name__
    if kind == "BatchTrajectory":
        t, st = np.asarray(obj.t), np.asarray(obj.states)
        span = float(t[-1] - t[0]) if t.size else 0.0
        return f"<BatchTrajectory vehicles={st.shape[1]} samples={t.size} duration={span:g} s>"
    if kind == "TrackingResult":
        tr, m = obj.trajectory, obj.metrics
        return (
            f"<TrackingResult model={tr.model} vehicle={_name(tr.vehicle)} "
            f"surface={_name(tr.surface)} samples={tr.t.size} "
            f"rms_cross_track_m={m.get('rms_cross_track_m', float('nan')):.4g}>"
        )
    if kind == "Estimate":
        return (
            f"<Estimate {obj.surface!r} {obj.coefficient} ({obj.method}) = {obj.estimate:.6g} "
            f"+- {obj.std_error:.3g}, 95 % [{obj.ci_low:.6g}, {obj.ci_high:.6g}], n={obj.n}>"
        )
    if kind == "LogFit":
        vals = ", ".join(f"{n}={v:.6g}" for n, v in zip(obj.names, obj.values))
        return f"<LogFit {vals}; {obj.n_simulations} simulations, converged={obj.converged}>"
    if kind == "SweepOutcome":
        return (
            f"<SweepOutcome {len(obj.results)} cases in {str(obj.out_dir)!r}: "
            f"{obj.chunks_computed} chunks computed, {obj.chunks_reused} reused>"
        )
    if kind == "SizingResult":
        inv = obj.inverse
        return (
            f"<SizingResult vehicle={_name(inv.vehicle)} surface={_name(inv.surface)} "
            f"peak_torque_Nm={float(np.max(obj.peak_torque_Nm)):.4g} grip_ok={obj.grip_ok} "
            f"motor_ok={obj.motor_ok}>"
        )
    if kind == "InverseDynamics":
        t = np.asarray(obj.t)
        return (
            f"<InverseDynamics vehicle={_name(obj.vehicle)} surface={_name(obj.surface)} "
            f"samples={t.size} peak_torque_Nm={float(np.max(np.abs(obj.torques))):.4g}>"
        )
    return object.__repr__(obj)
