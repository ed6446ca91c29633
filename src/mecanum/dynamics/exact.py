"""The exact planar model (the default; docs/design.md section 3).

Rigid body, massless rollers, no slip along the roller axes. Projecting the equations of
motion onto the admissible velocities (Kane / d'Alembert-Lagrange) gives, in the body frame,

    (diag(m, m, I_C) + J^T diag(J1_i) J) nu_dot = J^T (M - M_res) + m omega (vy, -vx, 0)

with J the wheel-rate Jacobian of :func:`mecanum.kinematics.jacobian`. Any roller angle per
wheel, any wheel layout. The last term is the body-frame Coriolis coupling: it does no work
and vanishes in pure translation.
"""

from __future__ import annotations

import numpy as np

from ..errors import UserInputError
from ..kinematics import jacobians
from ..vehicle import Vehicle, VehicleArrays, stack_vehicles
from .model import ModelForm
from .noslip import no_slip_model


def mass_matrix(vehicle: Vehicle) -> np.ndarray:
    """Generalised inertia diag(m, m, I_C) + J^T diag(J1) J [kg, kg, kg m^2] (docs/design.md 3;
    by :func:`_mass_matrices`, the one place the exact model's inertia is formed)."""
    return _mass_matrices([vehicle])[3][0]


def _mass_matrices(vehicles: list[Vehicle] | VehicleArrays) -> tuple[np.ndarray, ...]:
    """(J (N, 4, 3), J^T (N, 3, 4), m (N,), M (N, 3, 3)) of N vehicles (a list or their
    :class:`~mecanum.vehicle.VehicleArrays`), vectorised: J by
    :func:`mecanum.kinematics.jacobians`, M = diag(m, m, I_C) + J^T diag(J1) J."""
    va = stack_vehicles(vehicles)
    j = jacobians(va)
    j1 = va.spin_inertias_kgm2
    m = va.mass_kg
    jt = np.ascontiguousarray(np.swapaxes(j, 1, 2))
    mm = np.zeros((len(va), 3, 3))
    mm[:, 0, 0] = m
    mm[:, 1, 1] = m
    mm[:, 2, 2] = va.yaw_inertia_kgm2
    mm += jt @ (j1[:, :, None] * j)
    return j, jt, m, mm


def form(vehicle: Vehicle, external_force_body: np.ndarray | None = None) -> ModelForm:
    """The exact model's matrices for the kernel (see :mod:`.model`).

    ``external_force_body`` is a constant body-frame (Fx, Fy, Mz) [N, N, N m], e.g. gravity
    on a slope (:func:`.model.slope_force`). The same arithmetic as :func:`form_many` (one
    vehicle is a stack of one), so single and batched runs get bitwise the same rows.
    """
    f_ext = None if external_force_body is None else np.asarray(external_force_body, float)[None]
    stacked = form_many([vehicle], f_ext)
    return ModelForm(
        name="exact",
        B=stacked.B[0],
        B_res=stacked.B_res[0],
        Jw=stacked.Jw[0],
        c_x=stacked.c_x[0],
        c_y=stacked.c_y[0],
        a_ext=stacked.a_ext[0],
        mass_matrix=stacked.mass_matrix[0],
    )


def form_many(
    vehicles: list[Vehicle] | VehicleArrays, external_force_body: np.ndarray | None = None
) -> ModelForm:
    """:func:`form` of N vehicles at once (a list, or their
    :class:`~mecanum.vehicle.VehicleArrays`), as one :class:`ModelForm` whose arrays carry a
    leading axis N (B (N, 3, 4), ...); ``external_force_body`` (N, 3) or None. Vectorised
    over the vehicles (the batch set-up of :func:`mecanum.simulate_batch`): J and M by
    :func:`_mass_matrices`, B = M^-1 J^T, c = m M^-1 e_x, m M^-1 e_y, a_ext = M^-1 F_ext."""
    va = stack_vehicles(vehicles)
    n = len(va)
    j, jt, m, mm = _mass_matrices(va)
    minv = np.linalg.inv(mm)
    b = minv @ jt
    f_ext = np.zeros((n, 3)) if external_force_body is None else np.asarray(external_force_body)
    return ModelForm(
        name="exact",
        B=b,
        B_res=b,
        Jw=j,
        c_x=m[:, None] * minv[:, :, 0],
        c_y=m[:, None] * minv[:, :, 1],
        a_ext=(minv @ f_ext[:, :, None])[:, :, 0],
        mass_matrix=mm,
    )


def _refuse_options(options: dict) -> None:
    if options:
        key = sorted(options)[0]
        raise UserInputError(key, options[key], "no option with model = 'exact'")


def _form_no_options(
    vehicle: Vehicle, external_force_body: np.ndarray | None = None, **options
) -> ModelForm:
    _refuse_options(options)
    return form(vehicle, external_force_body)


def _form_many_no_options(
    vehicles: list[Vehicle] | VehicleArrays,
    external_force_body: np.ndarray | None = None,
    **options,
) -> ModelForm:
    _refuse_options(options)
    return form_many(vehicles, external_force_body)


def _any_vehicle(vehicle: Vehicle) -> None:
    """The exact model describes any roller angle per wheel and any layout."""


#: The registered exact model (:data:`mecanum.dynamics.MODELS` ``["exact"]``).
MODEL = no_slip_model(
    "exact",
    "exact planar model: rigid body, massless free rollers, no slip (docs/design.md 3)",
    _form_no_options,
    effective_mass_kg=lambda vehicle: vehicle.longitudinal_effective_mass_kg,
    check_vehicle=_any_vehicle,
    form_many=_form_many_no_options,
)
