"""The per-vehicle linear form shared by every dynamic model, and its packing for the kernel.

A no-slip model is a function ``form(vehicle, external_force_body, ...) -> ModelForm``; the
kernel in :mod:`.kernel` integrates any ``ModelForm`` (see :mod:`.noslip`). See
:mod:`.kernel` for the equation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..surface import Surface
from ..vehicle import G_STANDARD, Vehicle, VehicleArrays, stack_vehicles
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


#: Largest Frobenius condition number ||A|| ||A^-1|| at which a stuck set's G_SS is inverted
#: in closed form (our choice: the inverse is then good to ~1e-10 relative, and the matrix
#: is certainly of full rank at the SVD's decision, sv_min > 1e-10 sv_max); the others,
#: singular or nearly so, take the SVD.
_CLOSED_FORM_MAX_COND = 1e6


def _closed_inverse(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverses of a stack of 1 x 1, 2 x 2 or 3 x 3 matrices (..., s, s) by the adjugate,
    A^-1 = adj(A) / det(A), and whether each is well conditioned enough to be used
    (Frobenius condition number <= :data:`_CLOSED_FORM_MAX_COND`; False where singular).
    Elementwise arithmetic over the stack: no LAPACK call per matrix."""
    s = a.shape[-1]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        if s == 1:
            inv = 1.0 / a
        elif s == 2:
            det = a[..., 0, 0] * a[..., 1, 1] - a[..., 0, 1] * a[..., 1, 0]
            adj = np.stack(
                [
                    np.stack([a[..., 1, 1], -a[..., 0, 1]], axis=-1),
                    np.stack([-a[..., 1, 0], a[..., 0, 0]], axis=-1),
                ],
                axis=-2,
            )
            inv = adj / det[..., None, None]
        else:  # 3 x 3: the columns of adj(A) are the cross products of A's rows
            r0, r1, r2 = a[..., 0, :], a[..., 1, :], a[..., 2, :]
            c0 = np.cross(r1, r2)
            det = np.sum(r0 * c0, axis=-1)
            adj = np.stack([c0, np.cross(r2, r0), np.cross(r0, r1)], axis=-1)
            inv = adj / det[..., None, None]
        cond = np.sqrt(np.sum(a * a, axis=(-2, -1)) * np.sum(inv * inv, axis=(-2, -1)))
    ok = cond <= _CLOSED_FORM_MAX_COND  # False for nan and inf (singular)
    return inv, ok


def _svd_tables(gs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pseudo-inverse, line null vector (zeros unless the null space is a line) and
    full-rank flag of a stack of square matrices (M, s, s) by SVD, rank decisions at 1e-10
    of the largest singular value (our choice)."""
    size = gs.shape[-1]
    u, sv, vt = np.linalg.svd(gs)
    keep = sv > 1e-10 * sv[..., :1]  # rank decision per matrix
    inv = np.where(keep, 1.0 / np.where(keep, sv, 1.0), 0.0)
    pinv = np.einsum("mji,mj,mlj->mil", vt, inv, u)  # V diag(1/s) U^T
    line = np.sum(keep, axis=1) == size - 1  # a one-dimensional null space
    null = np.where(line[:, None], vt[:, -1, :], 0.0)
    return pinv, null, np.all(keep, axis=1)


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

    Sets of one to three wheels whose G_SS is well conditioned (the usual case) are
    inverted in closed form (:func:`_closed_inverse`); the others, and the set of all four
    wheels (G = JR B_res has rank 3 at most), by SVD with rank decisions at 1e-10 of the
    largest singular value (our choice), one call per set size for the whole stack. Each
    matrix's numbers depend on that matrix only, so a vehicle gets the same tables alone
    and in a batch.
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
        if size < 4:
            pinv, ok = _closed_inverse(gs)
            null = np.zeros(gs.shape[:-1])
            rank_full = ok.astype(float)
        else:
            pinv = np.empty_like(gs)
            null = np.empty(gs.shape[:-1])
            rank_full = np.empty(gs.shape[:2])
            ok = np.zeros(gs.shape[:2], dtype=bool)
        if not np.all(ok):
            hard = ~ok
            pinv[hard], null[hard], rank_full[hard] = _svd_tables(gs[hard])
        m = np.array(masks)
        xs[:, m[:, None, None], idx[:, :, None], idx[:, None, :]] = pinv
        ns[:, m[:, None], idx] = null
        full[:, m] = rank_full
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


def _rank3(jr: np.ndarray) -> np.ndarray:
    """Whether each JR of a stack (N, 4, 3) has rank 3, decided at 1e-10 of its largest
    entry as before (numpy's matrix_rank); a JR whose Gram matrix JR^T JR is well
    conditioned (:func:`_closed_inverse`) has rank 3 without an SVD."""
    _, ok = _closed_inverse(np.swapaxes(jr, 1, 2) @ jr)
    rank3 = ok.copy()
    if not np.all(ok):
        hard = ~ok
        tol = 1e-10 * np.abs(jr[hard]).max(axis=(1, 2))
        rank3[hard] = np.linalg.matrix_rank(jr[hard], tol=tol) == 3
    return rank3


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
    vehicles: list[Vehicle] | VehicleArrays,
    surfaces: list[Surface],
    tables: list[np.ndarray] | None = None,
) -> np.ndarray:
    """Kernel parameter rows (N, :data:`.layout.KERNEL_PARAMS` size) for N vehicles at once
    (a list, or their :class:`~mecanum.vehicle.VehicleArrays` gathered once by the caller);
    the tables of :func:`form_tables`, stacked, are computed here for all of them if not
    given. ``forms`` is a list of forms, or one form whose arrays carry the leading axis N
    (a model's ``form_many``)."""
    va = stack_vehicles(vehicles)
    n = len(va)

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
    radii = va.radii_m
    loads = va.loads_N
    pos = va.positions_m
    d = va.roller_angles_rad
    hand = va.handedness
    kk = np.array([s.rolling_K_s_per_m for s in surfaces], dtype=float)[:, None]
    f0 = np.array([s.rolling_F0 for s in surfaces], dtype=float)[:, None]
    g, xs, ns, ps, hs, full = tables if tables is not None else _tables(b_res, jw, radii)
    pr = loads * radii
    jr = radii[:, :, None] * jw
    rank3 = _rank3(jr)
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
        "J1": va.spin_inertias_kgm2,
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
