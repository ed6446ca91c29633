"""Reference paths for trajectory tracking (paper section 4, Fig. 13) and their projection.

A reference is a *geometric path* in the world plane, not a time law: the vehicle of the
paper is torque-driven (0.1 N m per wheel gives whatever speed the resistance allows, 1.17 m/s
steady on concrete, section 3), so "tracking a sinusoid of wavelength 5 m" means keeping the
centre of mass on the curve Y = A sin(2 pi X / lambda) at whatever speed it travels. The
tracking error is the distance to that curve, measured at the nearest point.

Every path is stored as a dense table of samples (a :class:`ReferencePath`): position, unit
tangent, curvature and arc length, computed from closed forms (sinusoid, line, circle,
figure-eight) or from a parametric cubic spline through waypoints (CSV ``x_m,y_m``). The
projection of a point onto the path (:func:`project`, compiled) is the nearest point of the
polyline through the samples, searched in a window of arc length around the previous
projection (so that a self-crossing path such as the figure-eight is followed branch by
branch); within a segment the tangent and curvature are interpolated linearly.

Sign convention (our choice, the usual one): the cross-track error e is positive when the
vehicle is to the LEFT of the path (seen along the path direction), e = t x (p - c) with t
the unit tangent and c the nearest path point; the path normal n = (-t_y, t_x) points left.
The rate of the error is exact, de/dt = v . n (v the world velocity of the centre of mass;
the foot point slides along the path and n turns about it, neither changes e to first order).

Every path type is registered in :data:`REFERENCE_PATHS` (name -> builder function). The
builder's signature is the one place of its parameters and their defaults: the TOML schema
(``[reference]``, :mod:`mecanum.tracking.schema`) reads both from it, so a new path type is
one decorated function here (see docs/architecture.md).

Sample spacing (our choice): 5 mm, which keeps the chord error below kappa h^2 / 8 = 2.5 um
for the sinusoid of the paper's case (kappa_max = 0.79 1/m), far below the 1 cm accuracy
asked of the controller.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numba as nb
import numpy as np

from ..errors import UserInputError
from ..registry import Registry

#: Sample spacing of the path tables [m] (our choice, see the module docstring).
DEFAULT_SPACING_M = 0.005

#: Half-width of the projection search window [m of arc length] (our choice: a vehicle at
#: 2 m/s moves 2 cm per 10 ms control period; 0.5 m also tolerates a start 0.5 m off the path
#: while keeping a figure-eight's other branch (several metres of arc away) out of reach).
DEFAULT_WINDOW_M = 0.5

# columns of ReferencePath.table
PX, PY, TX, TY, KAPPA, S = 0, 1, 2, 3, 4, 5

# outputs of project() (array of length N_PROJ)
P_E = 0  # signed cross-track error [m], left positive
P_PSI = 1  # path tangent heading [rad]
P_KAPPA = 2  # path curvature [1/m] (left turn positive)
P_S = 3  # arc length of the foot point (unwrapped over laps) [m]
P_TX = 4
P_TY = 5
P_CX = 6  # foot point
P_CY = 7
N_PROJ = 8

#: The reference path types: name -> builder(**SI keyword parameters) -> ReferencePath.
#: Builders take keyword parameters with defaults (the one place of defaults), validate them
#: (UserInputError naming ``reference.<parameter>``) and may take ``points_m`` (an (k, 2)
#: array [m], read from a CSV file in TOML) and angles in ``*_rad`` (``*_deg`` in TOML).
REFERENCE_PATHS: Registry[Callable[..., ReferencePath]] = Registry(
    "reference path", "reference.type"
)


def reference_path(kind: str, **params) -> ReferencePath:
    """The registered path ``kind`` built with ``params`` (SI units; the others keep
    their defaults), e.g. ``reference_path("circle", radius_m=3.0)``."""
    return REFERENCE_PATHS.lookup(kind)(**params)


@dataclass(frozen=True)
class ReferencePath:
    """A sampled geometric path (SI units).

    Attributes:
        kind: the registered name of its type (:data:`REFERENCE_PATHS`): "sinusoid",
            "line", "circle", "figure_eight", "waypoints", ...
        table: (n, 6) samples: x, y [m], unit tangent tx, ty [-], curvature kappa [1/m]
            (positive = turning left), arc length s [m] from the first sample.
        closed: True if the path is a loop (the last sample equals the first); the projection
            then continues over laps and the arc length keeps growing.
        params: the parameters that defined it (for files and plots).
        settle_arc_length_m: arc length after which the "settled" metrics are taken (for
            the sinusoid: one wavelength of arc, as asked for the paper's Fig. 13 case).
    """

    kind: str
    table: np.ndarray
    closed: bool
    params: dict
    settle_arc_length_m: float

    @property
    def length_m(self) -> float:
        """Arc length of the sampled path (one lap for a closed path) [m]."""
        return float(self.table[-1, S])

    @property
    def x(self) -> np.ndarray:
        return self.table[:, PX]

    @property
    def y(self) -> np.ndarray:
        return self.table[:, PY]

    @property
    def heading(self) -> np.ndarray:
        """Tangent heading atan2(ty, tx) of every sample [rad]."""
        return np.arctan2(self.table[:, TY], self.table[:, TX])

    def start_pose(self) -> tuple[float, float, float]:
        """(X [m], Y [m], psi [rad]) of the path's first point with its tangent heading."""
        return float(self.table[0, PX]), float(self.table[0, PY]), float(self.heading[0])

    def window_segments(self, window_m: float = DEFAULT_WINDOW_M) -> int:
        """Number of segments each side of the previous projection that :func:`project`
        searches for a window of ``window_m`` metres of arc."""
        h = self.length_m / max(self.table.shape[0] - 1, 1)
        # never wider than the whole table (a tiny path would overflow the kernel's int64)
        return max(2, min(int(math.ceil(min(window_m / h, 1e12))), self.table.shape[0]))

    def project(self, x: np.ndarray, y: np.ndarray, window_m: float = DEFAULT_WINDOW_M):
        """Project a sequence of points (a trajectory, in order) onto the path.

        Returns a dict of arrays: ``e`` signed cross-track error [m] (left positive),
        ``psi_ref`` tangent heading [rad], ``kappa`` [1/m], ``s`` arc length [m],
        ``cx, cy`` foot points [m]. The first point is projected by a global search, the
        others in the window around the previous one (as the controller does).
        """
        x = np.ascontiguousarray(x, dtype=float)
        y = np.ascontiguousarray(y, dtype=float)
        out = np.empty((x.size, N_PROJ))
        project_sequence(self.table, self.closed, x, y, self.window_segments(window_m), out)
        return {
            "e": out[:, P_E],
            "psi_ref": out[:, P_PSI],
            "kappa": out[:, P_KAPPA],
            "s": out[:, P_S],
            "cx": out[:, P_CX],
            "cy": out[:, P_CY],
            "tx": out[:, P_TX],
            "ty": out[:, P_TY],
        }


# ---------------------------------------------------------------------------------------
# construction


def _from_samples(
    kind: str,
    x: np.ndarray,
    y: np.ndarray,
    dx: np.ndarray,
    dy: np.ndarray,
    ddx: np.ndarray,
    ddy: np.ndarray,
    closed: bool,
    params: dict,
    settle: float,
) -> ReferencePath:
    """Table from positions and first/second derivatives w.r.t. any curve parameter."""
    speed = np.hypot(dx, dy)
    if np.any(speed <= 0):
        raise UserInputError("reference", kind, "a regular curve (non-zero tangent)")
    tx, ty = dx / speed, dy / speed
    kappa = (dx * ddy - dy * ddx) / speed**3
    seg = np.hypot(np.diff(x), np.diff(y))
    s = np.concatenate([[0.0], np.cumsum(seg)])
    table = np.column_stack([x, y, tx, ty, kappa, s])
    if closed:
        table[-1, :5] = table[0, :5]
    return ReferencePath(kind, np.ascontiguousarray(table), closed, params, float(settle))


def _rotate(x, y, ang, x0, y0):
    c, s = math.cos(ang), math.sin(ang)
    return x0 + c * x - s * y, y0 + s * x + c * y


def _placed(
    kind: str,
    local: tuple[np.ndarray, ...],
    ang: float,
    x0: float,
    y0: float,
    closed: bool,
    params: dict,
    settle: float,
) -> ReferencePath:
    """A path given in its own frame, (x, y, dx, dy, ddx, ddy) w.r.t. its curve parameter,
    rotated by ``ang`` [rad] and moved to (x0, y0) [m]: positions move and turn, the
    derivatives only turn."""
    x, y, dx, dy, ddx, ddy = local
    xw, yw = _rotate(x, y, ang, x0, y0)
    dxw, dyw = _rotate(dx, dy, ang, 0.0, 0.0)
    ddxw, ddyw = _rotate(ddx, ddy, ang, 0.0, 0.0)
    return _from_samples(kind, xw, yw, dxw, dyw, ddxw, ddyw, closed, params, settle)


@REFERENCE_PATHS.register("sinusoid")
def sinusoid(
    amplitude_m: float = 0.5,
    wavelength_m: float = 5.0,
    length_m: float = 40.0,
    x0_m: float = 0.0,
    y0_m: float = 0.0,
    heading_rad: float = 0.0,
    spacing_m: float = DEFAULT_SPACING_M,
) -> ReferencePath:
    """The paper's Fig. 13 path: y = A sin(2 pi x / lambda) along an axis of direction
    ``heading_rad`` through (x0, y0), for 0 <= x <= length [m]. Defaults A = 0.5 m,
    lambda = 5 m: the Fig. 13 case as this project takes it (the paper's text gives no
    numbers and the figure did not survive); length 40 m (our choice: longer than the
    23 m a 20 s run covers at the paper's steady 1.17 m/s). Settles after one wavelength of
    arc."""
    _pos("reference.amplitude_m", amplitude_m, zero_ok=True)
    _pos("reference.wavelength_m", wavelength_m)
    _pos("reference.length_m", length_m)
    k = 2.0 * math.pi / wavelength_m
    # parameter u = x; |c'(u)| <= sqrt(1 + (A k)^2): choose n so that ds <= spacing
    n = int(math.ceil(length_m * math.sqrt(1 + (amplitude_m * k) ** 2) / spacing_m)) + 1
    u = np.linspace(0.0, length_m, n)
    yy = amplitude_m * np.sin(k * u)
    dx, dy = np.ones_like(u), amplitude_m * k * np.cos(k * u)
    ddx, ddy = np.zeros_like(u), -amplitude_m * k * k * np.sin(k * u)
    # arc length of one wavelength (the settle length)
    m = 20001
    uu = np.linspace(0.0, wavelength_m, m)
    arc = float(np.trapezoid(np.sqrt(1 + (amplitude_m * k * np.cos(k * uu)) ** 2), uu))
    params = dict(
        type="sinusoid",
        amplitude_m=amplitude_m,
        wavelength_m=wavelength_m,
        length_m=length_m,
        x0_m=x0_m,
        y0_m=y0_m,
        heading_rad=heading_rad,
    )
    local = (u, yy, dx, dy, ddx, ddy)
    return _placed("sinusoid", local, heading_rad, x0_m, y0_m, False, params, arc)


@REFERENCE_PATHS.register("line")
def line(
    length_m: float = 40.0,
    x0_m: float = 0.0,
    y0_m: float = 0.0,
    heading_rad: float = 0.0,
    settle_arc_length_m: float = 5.0,
    spacing_m: float = DEFAULT_SPACING_M,
) -> ReferencePath:
    """Straight line from (x0, y0) in direction ``heading_rad``, ``length_m`` long (40 m, our
    choice as for :func:`sinusoid`; start the vehicle off it with ``[initial]`` to test the
    approach). Settles after 5 m (our choice)."""
    _pos("reference.length_m", length_m)
    n = int(math.ceil(length_m / spacing_m)) + 1
    u = np.linspace(0.0, length_m, n)
    z = np.zeros_like(u)
    params = dict(type="line", length_m=length_m, x0_m=x0_m, y0_m=y0_m, heading_rad=heading_rad)
    local = (u, z, np.ones_like(u), z, z, z)
    return _placed("line", local, heading_rad, x0_m, y0_m, False, params, settle_arc_length_m)


@REFERENCE_PATHS.register("circle")
def circle(
    radius_m: float = 2.0,
    x0_m: float = 0.0,
    y0_m: float = 0.0,
    heading_rad: float = 0.0,
    clockwise: bool = False,
    settle_arc_length_m: float | None = None,
    spacing_m: float = DEFAULT_SPACING_M,
) -> ReferencePath:
    """Circle of ``radius_m`` that starts at (x0, y0) with tangent heading ``heading_rad``,
    counter-clockwise (left turns) unless ``clockwise``. A closed path (laps continue).
    Settles after a quarter lap (our choice)."""
    _pos("reference.radius_m", radius_m)
    n = int(math.ceil(2 * math.pi * radius_m / spacing_m)) + 1
    sgn = -1.0 if clockwise else 1.0
    u = np.linspace(0.0, 2 * math.pi, n)
    # local frame: start at origin heading +x, centre at (0, sgn R)
    x = radius_m * np.sin(u)
    y = sgn * radius_m * (1.0 - np.cos(u))
    dx, dy = radius_m * np.cos(u), sgn * radius_m * np.sin(u)
    ddx, ddy = -radius_m * np.sin(u), sgn * radius_m * np.cos(u)
    settle = 0.5 * math.pi * radius_m if settle_arc_length_m is None else settle_arc_length_m
    params = dict(
        type="circle",
        radius_m=radius_m,
        x0_m=x0_m,
        y0_m=y0_m,
        heading_rad=heading_rad,
        clockwise=clockwise,
    )
    local = (x, y, dx, dy, ddx, ddy)
    return _placed("circle", local, heading_rad, x0_m, y0_m, True, params, settle)


@REFERENCE_PATHS.register("figure_eight")
def figure_eight(
    half_width_m: float = 3.0,
    half_height_m: float = 1.5,
    x0_m: float = 0.0,
    y0_m: float = 0.0,
    heading_rad: float = 0.0,
    settle_arc_length_m: float = 3.0,
    spacing_m: float = DEFAULT_SPACING_M,
) -> ReferencePath:
    """Figure-eight (a 1:2 Lissajous curve, our choice) x = a sin u, y = b sin u cos u,
    rotated so that it starts at (x0, y0) with tangent heading ``heading_rad`` at its crossing
    point. Closed; the projection follows it branch by branch. Settles after 3 m (our choice)."""
    a = _pos("reference.half_width_m", half_width_m)
    b = _pos("reference.half_height_m", half_height_m)
    # length estimate for sampling: perimeter <= 4 (a + b)
    n = int(math.ceil(4 * (a + b) / spacing_m)) + 1
    u = np.linspace(0.0, 2 * math.pi, n)
    x, y = a * np.sin(u), b * np.sin(u) * np.cos(u)
    dx, dy = a * np.cos(u), b * np.cos(2 * u)
    ddx, ddy = -a * np.sin(u), -2 * b * np.sin(2 * u)
    rot = heading_rad - math.atan2(b, a)  # tangent at u = 0 is (a, b)
    params = dict(
        type="figure_eight",
        half_width_m=a,
        half_height_m=b,
        x0_m=x0_m,
        y0_m=y0_m,
        heading_rad=heading_rad,
    )
    local = (x, y, dx, dy, ddx, ddy)
    return _placed("figure_eight", local, rot, x0_m, y0_m, True, params, settle_arc_length_m)


@REFERENCE_PATHS.register("waypoints")
def waypoints(
    points_m: np.ndarray,
    smooth: bool = True,
    settle_arc_length_m: float = 2.0,
    spacing_m: float = DEFAULT_SPACING_M,
    source: str | None = None,
) -> ReferencePath:
    """A path through waypoints (k, 2) [m], in order. ``smooth``: a parametric cubic spline
    (scipy ``CubicSpline``, chord-length parameter, not-a-knot ends; our choice: it keeps
    the tangent continuous so that the heading reference has no jumps); otherwise the polyline
    itself (tangent jumps at the corners, curvature 0). Settles after 2 m (our choice)."""
    pts = np.asarray(points_m, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2 or not np.all(np.isfinite(pts)):
        raise UserInputError(
            "reference.waypoints", f"shape {list(pts.shape)}", "at least 2 finite (x_m, y_m) rows"
        )
    chord = np.hypot(*np.diff(pts, axis=0).T)
    if np.any(chord <= 0):
        k = int(np.argmax(chord <= 0))
        raise UserInputError(
            "reference.waypoints", f"rows {k + 1} and {k + 2} equal", "distinct consecutive points"
        )
    params = dict(type="waypoints", n_points=int(pts.shape[0]), smooth=smooth, source=source)
    if smooth and pts.shape[0] >= 3:
        from scipy.interpolate import CubicSpline

        u_k = np.concatenate([[0.0], np.cumsum(chord)])
        cs = CubicSpline(u_k, pts, bc_type="not-a-knot" if pts.shape[0] >= 4 else "natural")
        n = int(math.ceil(u_k[-1] / spacing_m * 1.2)) + 1
        u = np.linspace(0.0, u_k[-1], n)
        p, d1, d2 = cs(u), cs(u, 1), cs(u, 2)
        return _from_samples(
            "waypoints",
            p[:, 0],
            p[:, 1],
            d1[:, 0],
            d1[:, 1],
            d2[:, 0],
            d2[:, 1],
            False,
            params,
            settle_arc_length_m,
        )
    # polyline, densely resampled along each leg
    xs, ys, tx, ty = [], [], [], []
    for i in range(pts.shape[0] - 1):
        m = max(2, int(math.ceil(chord[i] / spacing_m)) + 1)
        f = np.linspace(0.0, 1.0, m)[: None if i == pts.shape[0] - 2 else -1]
        d = pts[i + 1] - pts[i]
        xs.append(pts[i, 0] + f * d[0])
        ys.append(pts[i, 1] + f * d[1])
        tx.append(np.full(f.size, d[0] / chord[i]))
        ty.append(np.full(f.size, d[1] / chord[i]))
    x, y = np.concatenate(xs), np.concatenate(ys)
    z = np.zeros_like(x)
    return _from_samples(
        "waypoints",
        x,
        y,
        np.concatenate(tx),
        np.concatenate(ty),
        z,
        z,
        False,
        params,
        settle_arc_length_m,
    )


def read_waypoints_csv(path: str | Path) -> np.ndarray:
    """Waypoints from a CSV file with a header ``x_m,y_m`` (SI units) -> (k, 2) [m]."""
    from ..io import read_text_input  # one reader for every user file (BOM, UTF-16, ...)

    path = Path(path)
    text = read_text_input(path, "reference.file")
    rows = list(csv.reader(line for line in text.splitlines() if line.strip()))
    if not rows or [c.strip() for c in rows[0]] != ["x_m", "y_m"]:
        head = rows[0] if rows else []
        raise UserInputError(
            "reference.file header", ",".join(head), "the header line 'x_m,y_m'", where=path.name
        )
    pts = []
    for k, r in enumerate(rows[1:], start=2):
        try:
            vals = [float(c) for c in r]
        except ValueError:
            raise UserInputError(f"line {k}", ",".join(r), "two numbers", where=path.name) from None
        if len(vals) != 2 or not all(math.isfinite(v) for v in vals):
            raise UserInputError(f"line {k}", ",".join(r), "two finite numbers", where=path.name)
        pts.append(vals)
    return np.array(pts, dtype=float).reshape(-1, 2)


def _pos(name: str, v: float, zero_ok: bool = False) -> float:
    x = float(v)
    if not math.isfinite(x) or x < 0 or (x == 0 and not zero_ok):
        raise UserInputError(name, v, "a finite number " + (">= 0" if zero_ok else "> 0"))
    return x


# ---------------------------------------------------------------------------------------
# compiled projection


@nb.njit(cache=True, inline="always", error_model="numpy")
def _seg_dist2(table, j, x, y, first, last):
    """Squared distance from (x, y) to segment j (j, j+1) and the fraction f of the foot.
    The first segment extends backwards and the last one forwards (open paths)."""
    x0 = table[j, 0]
    y0 = table[j, 1]
    dx = table[j + 1, 0] - x0
    dy = table[j + 1, 1] - y0
    l2 = dx * dx + dy * dy
    f = ((x - x0) * dx + (y - y0) * dy) / l2
    if f < 0.0 and not first:
        f = 0.0
    elif f > 1.0 and not last:
        f = 1.0
    ex = x - (x0 + f * dx)
    ey = y - (y0 + f * dy)
    return ex * ex + ey * ey, f


@nb.njit(cache=True, error_model="numpy")
def project(table, closed, x, y, idx, window, out):
    """Project (x, y) [m] onto the path; returns the new unwrapped segment index.

    ``idx`` < 0 asks for a global search (first call); otherwise segments idx - window ..
    idx + window are searched (unwrapped over laps for a closed path). Writes ``out``
    (length N_PROJ): e (left positive) [m], tangent heading [rad], curvature [1/m],
    arc length (unwrapped) [m], unit tangent, foot point.
    """
    nseg = table.shape[0] - 1
    lap_len = table[nseg, 5]
    best = 1e300
    bj = 0
    bf = 0.0
    if idx < 0:
        lo = 0
        hi = nseg - 1
    else:
        lo = idx - window
        hi = idx + window
        if not closed:
            lo = max(lo, 0)
            hi = min(hi, nseg - 1)
    for jj in range(lo, hi + 1):
        j = jj % nseg if closed else jj
        first = (not closed) and j == 0
        last = (not closed) and j == nseg - 1
        d2, f = _seg_dist2(table, j, x, y, first, last)
        if d2 < best:
            best = d2
            bj = jj
            bf = f
    j = bj % nseg if closed else bj
    lap = (bj - j) // nseg if closed else 0
    fc = min(1.0, max(0.0, bf))
    tx = (1.0 - fc) * table[j, 2] + fc * table[j + 1, 2]
    ty = (1.0 - fc) * table[j, 3] + fc * table[j + 1, 3]
    tn = math.sqrt(tx * tx + ty * ty)
    tx /= tn
    ty /= tn
    cx = table[j, 0] + bf * (table[j + 1, 0] - table[j, 0])
    cy = table[j, 1] + bf * (table[j + 1, 1] - table[j, 1])
    dist = math.sqrt(best)
    cr = tx * (y - cy) - ty * (x - cx)
    out[0] = dist if cr >= 0.0 else -dist
    out[1] = math.atan2(ty, tx)
    out[2] = (1.0 - fc) * table[j, 4] + fc * table[j + 1, 4]
    out[3] = lap * lap_len + table[j, 5] + bf * (table[j + 1, 5] - table[j, 5])
    out[4] = tx
    out[5] = ty
    out[6] = cx
    out[7] = cy
    return bj


@nb.njit(cache=True, error_model="numpy")
def project_sequence(table, closed, xs, ys, window, out):
    """:func:`project` along a sequence of points (global search for the first).

    For dense sequences the window shrinks to what the step between two points can need:
    twice the step plus 20 segments of margin (our choice), never more than ``window``; a
    foot point moves no faster than the point itself while the point is closer to the path
    than its radius of curvature."""
    nseg = table.shape[0] - 1
    h = table[nseg, 5] / nseg
    # int64, not the literal -1 (typed Literal[int](-1), a second compiled project())
    idx = np.int64(-1)
    for k in range(xs.shape[0]):
        w = window
        if k > 0:
            step = math.sqrt((xs[k] - xs[k - 1]) ** 2 + (ys[k] - ys[k - 1]) ** 2)
            w = min(window, 2 * int(math.ceil(step / h)) + 20)
        idx = project(table, closed, xs[k], ys[k], idx, w, out[k])
