"""The per-vehicle linear form shared by every dynamic model, and its packing for the kernel.

A no-slip model is a function ``form(vehicle, external_force_body, ...) -> ModelForm``; the
kernel in :mod:`.kernel` integrates any ``ModelForm`` (see :mod:`.noslip`). See
:mod:`.kernel` for the equation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..surface import Surface
from ..vehicle import G_STANDARD, Vehicle
from .layout import KERNEL_PARAMS


@dataclass(frozen=True)
class ModelForm:
    """Matrices of one vehicle's model (SI units).

    nu_dot = B M - B_res M_res + omega (vy c_x - vx c_y) + a_ext; wheel rates Jw nu.
    ``mass_matrix`` is the generalised inertia the model implies (used for energy), or
    None when the model has none (the printed paper model).
    """

    name: str
    B: np.ndarray  # (3, 4)
    B_res: np.ndarray  # (3, 4)
    Jw: np.ndarray  # (4, 3)
    c_x: np.ndarray  # (3,)
    c_y: np.ndarray  # (3,)
    a_ext: np.ndarray  # (3,)
    mass_matrix: np.ndarray | None


def slope_force(vehicle: Vehicle, slope_angle_rad: float) -> np.ndarray:
    """Body-frame gravity force (Fx, Fy, Mz) on a slope that falls along +x [N, N, N m]."""
    return np.array([vehicle.mass_kg * G_STANDARD * np.sin(slope_angle_rad), 0.0, 0.0])


#: The 15 non-empty stuck sets (bit masks), grouped by size.
_MASKS_BY_SIZE = {k: [m for m in range(1, 16) if bin(m).count("1") == k] for k in (1, 2, 3, 4)}


def mode_tables(g: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The stick-slip tables of the kernel for G = JR B_res (4 x 4, or a stack (N, 4, 4):
    then every table gets the leading axis N).

    For every set S of stuck wheels (bit mask 0..15, bit i = wheel i + 1): X_S, the
    pseudo-inverse of G restricted to the rows and columns of S (zeros elsewhere), which
    gives the minimum-norm holding moments h_S = X_S r_S that keep the rolling speeds of S
    at zero; and n_S, the unit null vector of G_SS when its null space is a line (the
    redundant case, e.g. two wheels of one side at 0 deg, or all four wheels), else zeros.
    The third table flags the sets whose G_SS has full rank (unique holding moments, and
    G_SS h = r always solvable): the kernels' cheap path for a step with stuck wheels.
    Rank decisions at 1e-10 of the largest singular value (our choice). One SVD call per
    set size for the whole stack.
    """
    g = np.asarray(g, dtype=float)
    single = g.ndim == 2
    g = g[None] if single else g
    n = g.shape[0]
    xs = np.zeros((n, 16, 4, 4))
    ns = np.zeros((n, 16, 4))
    full = np.zeros((n, 16))
    for size, masks in _MASKS_BY_SIZE.items():
        idx = np.array([[i for i in range(4) if m >> i & 1] for m in masks])  # (k, size)
        gs = g[:, idx[:, :, None], idx[:, None, :]]  # (N, k, size, size)
        u, sv, vt = np.linalg.svd(gs)
        keep = sv > 1e-10 * sv[..., :1]  # rank decision per matrix
        inv = np.where(keep, 1.0 / np.where(keep, sv, 1.0), 0.0)
        pinv = np.einsum("nkji,nkj,nklj->nkil", vt, inv, u)  # V diag(1/s) U^T
        m = np.array(masks)
        xs[:, m[:, None, None], idx[:, :, None], idx[:, None, :]] = pinv
        line = np.sum(keep, axis=2) == size - 1  # (N, k): a one-dimensional null space
        null = np.where(line[..., None], vt[..., -1, :], 0.0)  # (N, k, size)
        ns[:, m[:, None], idx] = null
        full[:, m] = np.all(keep, axis=2)
    return (xs[0], ns[0], full[0]) if single else (xs, ns, full)


def form_tables(form: ModelForm, vehicle: Vehicle) -> tuple[np.ndarray, ...]:
    """(G, X_modes, N_modes, P_modes, H_modes, simple_modes) of a model form for this
    vehicle (:func:`mode_tables`; P_S = I - B_res X_S JR_S and H_S = X_S JR_S turn the
    free body acceleration into the one with the set S held and into S's holding
    moments). They do not depend on the surface, so a sweep over floors computes them
    once."""
    return tuple(t[0] for t in _tables(form.B_res[None], form.Jw[None], vehicle.radii_m[None]))


def _tables(b_res: np.ndarray, jw: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, ...]:
    """:func:`form_tables` for stacks: B_res (N, 3, 4), Jw (N, 4, 3), radii (N, 4)."""
    jr = radii[:, :, None] * jw
    g = jr @ b_res
    xs, ns, full = mode_tables(g)
    hs = xs @ jr[:, None]  # (N, 16, 4, 3)
    ps = np.eye(3) - b_res[:, None] @ hs  # (N, 16, 3, 3)
    return g, xs, ns, ps, hs, full


def pack(
    form: ModelForm,
    vehicle: Vehicle,
    surface: Surface,
    tables: tuple[np.ndarray, ...] | None = None,
) -> np.ndarray:
    """One kernel parameter row (:data:`.layout.KERNEL_PARAMS`) for this vehicle;
    ``tables`` from :func:`form_tables` (computed here if not given)."""
    tabs = None if tables is None else [np.asarray(t)[None] for t in tables]
    return pack_many([form], [vehicle], [surface], tabs)[0]


def pack_many(
    forms: list[ModelForm] | ModelForm,
    vehicles: list[Vehicle],
    surfaces: list[Surface],
    tables: list[np.ndarray] | None = None,
) -> np.ndarray:
    """Kernel parameter rows (N, :data:`.layout.KERNEL_PARAMS` size) for N vehicles at once
    (the per-vehicle work is gathering their arrays; the tables of :func:`form_tables`,
    stacked, are computed here for all of them if not given). ``forms`` is a list of
    forms, or one form whose arrays carry the leading axis N (a model's ``form_many``)."""
    n = len(vehicles)

    def st(get) -> np.ndarray:
        return np.stack([np.asarray(get(k), dtype=float) for k in range(n)])

    if isinstance(forms, ModelForm):  # stacked already
        stacked = forms
    else:
        stacked = ModelForm(
            name=forms[0].name,
            B=st(lambda k: forms[k].B),
            B_res=st(lambda k: forms[k].B_res),
            Jw=st(lambda k: forms[k].Jw),
            c_x=st(lambda k: forms[k].c_x),
            c_y=st(lambda k: forms[k].c_y),
            a_ext=st(lambda k: forms[k].a_ext),
            mass_matrix=None,
        )
    b = np.asarray(stacked.B, dtype=float)
    b_res = np.asarray(stacked.B_res, dtype=float)
    jw = np.asarray(stacked.Jw, dtype=float)
    radii = st(lambda k: vehicles[k].radii_m)
    loads = st(lambda k: vehicles[k].loads_N)
    pos = st(lambda k: vehicles[k].positions_m)
    d = st(lambda k: vehicles[k].roller_angles_rad)
    hand = st(lambda k: vehicles[k].handedness)
    kk = np.array([s.rolling_K_s_per_m for s in surfaces], dtype=float)[:, None]
    f0 = np.array([s.rolling_F0 for s in surfaces], dtype=float)[:, None]
    g, xs, ns, ps, hs, full = tables if tables is not None else _tables(b_res, jw, radii)
    pr = loads * radii
    jr = radii[:, :, None] * jw
    tol = 1e-10 * np.abs(jr).max(axis=(1, 2))
    rank3 = np.linalg.matrix_rank(jr, tol=tol) == 3
    values = {
        "B": b,
        "B_res": b_res,
        "Jw": jw,
        "R": radii,
        "P": loads,
        "x": pos[:, :, 0],
        "y": pos[:, :, 1],
        "c_x": stacked.c_x,
        "c_y": stacked.c_y,
        "a_ext": stacked.a_ext,
        "K": kk[:, 0],
        "F0": f0[:, 0],
        "J1": st(lambda k: vehicles[k].spin_inertias_kgm2),
        "cos_delta": np.cos(d),
        "s_sin_delta": hand * np.sin(d),
        # derived constants folded for the hot loop
        "JR": jr,
        "PRK": pr * kk,
        "PRF0": pr * f0,
        "JR_rank3": rank3.astype(float),
        "G": g,
        "X_modes": xs,
        "N_modes": ns,
        "P_modes": ps,
        "H_modes": hs,
        "simple_modes": full,
    }
    rows = np.empty((n, KERNEL_PARAMS.size))
    for f in KERNEL_PARAMS.fields:
        rows[:, f.offset : f.stop] = np.asarray(values.pop(f.name), dtype=float).reshape(n, -1)
    if values:
        raise ValueError(f"unknown kernel fields {sorted(values)}")
    return rows
