"""Contact physics of the no-slip models: the floor force each wheel needs, and its use of
the adhesion available (docs/design.md 3, "Grip").

Massless rollers that turn freely about their axes can only be pushed along the roller
axis gamma_i = (cos delta_i, s_i sin delta_i) (wheel frame: along, across the rolling
direction). The spin balance of wheel i, J1 phi_ddot = M - M_res - R lambda cos delta,
gives the magnitude of that force,

    lambda_i = (M_i - M_res_i - J1_i phi_ddot_i) / (R_i cos delta_i),

so F_long = lambda cos delta, F_lat = lambda s sin delta [N]. Against the elliptic adhesion
limit theta_lon N, theta_lat N its use is

    use_i = hypot(F_long / (theta_lon N_i), F_lat / (theta_lat N_i)),

and use > 1 marks where the no-slip model stops being valid (the wheel would slip).

:func:`derived_signals` computes every recorded output of a run in two compiled passes
(:func:`.kernel.outputs_block`, then :func:`_contact_pass`) that write the result arrays
directly: no numpy temporaries (for a long run, the page faults of fresh temporaries cost
more than the arithmetic). :func:`adhesion_extent` runs the same passes block by block
and keeps only what a run's validity check needs. :func:`contact_forces` and
:func:`adhesion_use` are the same law on arrays, for callers with their own signals.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..surface import Surface
from ..vehicle import Vehicle
from . import kernel as K
from .layout import PackedRow


def contact_forces(
    torques: np.ndarray,
    resistance: np.ndarray,
    wheel_acc: np.ndarray,
    vehicle: Vehicle,
) -> tuple[np.ndarray, np.ndarray]:
    """(F_long, F_lat) (n, 4) [N] each wheel needs from the floor (module docstring) from
    torques and resistance moments (n, 4) [N m] and wheel accelerations (n, 4) [rad/s^2]."""
    delta = vehicle.roller_angles_rad
    cos_d = np.cos(delta)
    lam = (torques - resistance - vehicle.spin_inertias_kgm2 * wheel_acc) / (
        vehicle.radii_m * cos_d
    )
    return lam * cos_d, lam * (vehicle.handedness * np.sin(delta))


def adhesion_use(f_long: np.ndarray, f_lat: np.ndarray, vehicle: Vehicle, surface: Surface):
    """Use of the elliptic adhesion limit (module docstring) [-], shape of the forces."""
    normal = vehicle.loads_N
    u = f_long / (surface.adhesion_longitudinal * normal)
    w = f_lat / (surface.adhesion_lateral * normal)
    return np.sqrt(u * u + w * w)  # not np.hypot: 10x its speed; no overflow at these sizes


#: Samples per block of :func:`adhesion_extent` (scratch that stays in the cache; our
#: choice).
EXTENT_BLOCK = 256


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _contact_pass(torques, held, lo, hi, jw, j1, r_cos, cos_d, s_sin_d, lim_lon, lim_lat, out):
    """The contact law of the module docstring for the samples lo..hi-1 of a run, in place
    in rows 0..hi-lo-1 of the kernel's outputs (``out``: rates, resistance, accel,
    stuck_wheels, force (n, 4, 2), use). A sample held at rest (``held``) gets every wheel
    stuck, zero rates and accelerations first. The same arithmetic, in the same order, as
    :func:`contact_forces` and :func:`adhesion_use` (the wheel acceleration Jw a summed
    left to right)."""
    rates, mres, accel, stuck, force, use = out
    for j in range(hi - lo):
        n = j + lo
        if held[n]:  # held at rest by the integrator: the body does not accelerate
            accel[j, 0] = 0.0
            accel[j, 1] = 0.0
            accel[j, 2] = 0.0
        for i in range(4):
            if held[n]:
                stuck[j, i] = True
                rates[j, i] = 0.0
            wacc = jw[i, 0] * accel[j, 0] + jw[i, 1] * accel[j, 1] + jw[i, 2] * accel[j, 2]
            lam = (torques[n, i] - mres[j, i] - j1[i] * wacc) / r_cos[i]
            f_long = lam * cos_d[i]
            f_lat = lam * s_sin_d[i]
            force[j, i, 0] = f_long
            force[j, i, 1] = f_lat
            u = f_long / lim_lon[i]
            w = f_lat / lim_lat[i]
            use[j, i] = math.sqrt(u * u + w * w)


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _outputs(n):
    """Result arrays of n samples for the two passes (rates, resistance, accel, stuck
    wheels, contact force, adhesion use): a whole run's, or one block's scratch."""
    return (
        np.empty((n, 4)),
        np.empty((n, 4)),
        np.empty((n, 3)),
        np.empty((n, 4), dtype=np.bool_),  # outputs_block writes every flag
        np.empty((n, 4, 2)),
        np.empty((n, 4)),
    )


def _law_arrays(params: PackedRow, vehicle: Vehicle, surface: Surface) -> tuple[np.ndarray, ...]:
    """The per-wheel constants of the contact law for :func:`_contact_pass`: Jw, J1,
    R cos(delta), cos(delta), s sin(delta), theta_lon N, theta_lat N (as
    :func:`contact_forces` and :func:`adhesion_use` form them)."""
    delta = vehicle.roller_angles_rad
    cos_d = np.cos(delta)
    normal = vehicle.loads_N
    return tuple(
        np.ascontiguousarray(a, dtype=float)  # one compiled specialisation
        for a in (
            params.Jw,
            vehicle.spin_inertias_kgm2,
            vehicle.radii_m * cos_d,
            cos_d,
            vehicle.handedness * np.sin(delta),
            surface.adhesion_longitudinal * normal,
            surface.adhesion_lateral * normal,
        )
    )


def _pass_inputs(
    states: np.ndarray,
    torques: np.ndarray,
    stuck: np.ndarray,
    params: PackedRow,
    vehicle: Vehicle,
    surface: Surface,
) -> tuple[np.ndarray, ...]:
    """The arguments of the two compiled passes, in one layout each (one compiled
    specialisation): states, torques (C-contiguous float), the held flags (bool), the
    parameter row, then :func:`_law_arrays`."""
    return (
        np.ascontiguousarray(states, dtype=float),
        np.ascontiguousarray(torques, dtype=float),
        np.ascontiguousarray(stuck, dtype=np.bool_),
        params.row,
        *_law_arrays(params, vehicle, surface),
    )


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _extent_pass(states, torques, held, row, jw, j1, r_cos, cos_d, s_sin_d, lim_lon, lim_lat):
    """(max adhesion use, first sample with use > 1 or -1) of a run, block by block
    through scratch arrays of :data:`EXTENT_BLOCK` samples (the same two passes as
    :func:`derived_signals`, nothing of length n kept). NaN if any use is NaN (as np.max)."""
    n = states.shape[0]
    m = min(n, EXTENT_BLOCK)
    out = _outputs(m)
    use = out[5]
    top = -math.inf
    nan = False
    first = -1
    for lo in range(0, n, m):
        hi = min(n, lo + m)
        K.outputs_block(states, torques, row, lo, hi, out[0], out[1], out[2], out[3])
        _contact_pass(torques, held, lo, hi, jw, j1, r_cos, cos_d, s_sin_d, lim_lon, lim_lat, out)
        for j in range(hi - lo):
            for i in range(4):
                u = use[j, i]
                if u > top:
                    top = u
                elif not u <= top:
                    nan = True
                if first < 0 and u > 1.0:
                    first = lo + j
    return (math.nan if nan else top), first


def adhesion_extent(
    states: np.ndarray,
    torques: np.ndarray,
    stuck: np.ndarray,
    params: PackedRow,
    vehicle: Vehicle,
    surface: Surface,
) -> tuple[float, int | None]:
    """(max adhesion use, index of the first sample where it exceeds 1, or None) of the
    run :func:`derived_signals` describes, without its arrays: what a run's validity
    check needs (the arrays are made when a signal is first read)."""
    top, first = _extent_pass(*_pass_inputs(states, torques, stuck, params, vehicle, surface))
    return float(top), (None if first < 0 else int(first))


def derived_signals(
    states: np.ndarray,
    torques: np.ndarray,
    stuck: np.ndarray,
    params: PackedRow,
    vehicle: Vehicle,
    surface: Surface,
) -> dict[str, np.ndarray]:
    """Wheel rates, resistance (the holding moment for a stuck wheel), accelerations,
    per-wheel stuck flags, contact forces and adhesion use along a recorded run of one
    vehicle (states (n, 6), torques (n, 4), stuck (n,) vehicle held at rest)."""
    states, torques, held, row, *law = _pass_inputs(
        states, torques, stuck, params, vehicle, surface
    )
    n = states.shape[0]
    out = _outputs(n)
    K.outputs_block(states, torques, row, 0, n, *out[:4])
    _contact_pass(torques, held, 0, n, *law, out)
    rates, mres, accel, wheels_stuck, force, use = out
    return {
        "accel": accel,
        "wheel_rates": rates,
        "resistance": mres,
        "stuck_wheels": wheels_stuck,
        "contact_force": force,
        "adhesion_use": use,
    }
