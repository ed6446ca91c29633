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
more than the arithmetic). :func:`adhesion_extent` keeps only what a run's validity
check needs (the maximum use and its first excess): the same arithmetic per sample in
registers, the law's divisions and square root only where a cheaper upper bound cannot
rule a wheel out (:func:`_extent_pass`). :func:`contact_forces` and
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
from .pointers import data_pointer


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


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _law(jw, j1, r_cos, cos_d, s_sin_d, lim_lon, lim_lat):
    """The law's per-wheel constants (:func:`_law_arrays`, C-contiguous) as a tuple of
    pointers (:mod:`.pointers`) for the leaves below: binding a pointer in a per-sample
    loop costs nothing, binding an array a reference count. ``jw`` is (4, 3): Jw_ij is
    element 3 i + j."""
    return (
        data_pointer(jw),
        data_pointer(j1),
        data_pointer(r_cos),
        data_pointer(cos_d),
        data_pointer(s_sin_d),
        data_pointer(lim_lon),
        data_pointer(lim_lat),
    )


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _spin_balance(law, i, torque, mres, a0, a1, a2):
    """R lambda cos(delta) of wheel i, M - M_res - J1 phi_ddot [N m] (module docstring),
    from its torque and resistance moment [N m] and the body acceleration a0..a2 (the
    wheel acceleration Jw a summed left to right, as :func:`contact_forces`)."""
    jw = law[0]
    wacc = jw[3 * i] * a0 + jw[3 * i + 1] * a1 + jw[3 * i + 2] * a2
    return torque - mres - law[1][i] * wacc


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _wheel_contact(law, i, spin):
    """The contact law of the module docstring for wheel i from its spin balance
    (:func:`_spin_balance`) [N m]: (F_long, F_lat) [N] and the adhesion use [-]. The same
    arithmetic, in the same order, as :func:`contact_forces` and :func:`adhesion_use`."""
    lam = spin / law[2][i]
    f_long = lam * law[3][i]
    f_lat = lam * law[4][i]
    u = f_long / law[5][i]
    w = f_lat / law[6][i]
    return f_long, f_lat, math.sqrt(u * u + w * w)


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _contact_pass(torques, held, lo, hi, jw, j1, r_cos, cos_d, s_sin_d, lim_lon, lim_lat, out):
    """:func:`_wheel_contact` for the samples lo..hi-1 of a run, in place in rows
    0..hi-lo-1 of the kernel's outputs (``out``: rates, resistance, accel, stuck_wheels,
    force (n, 4, 2), use). A sample held at rest (``held``) gets every wheel stuck, zero
    rates and accelerations first."""
    law = _law(jw, j1, r_cos, cos_d, s_sin_d, lim_lon, lim_lat)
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
            spin = _spin_balance(
                law, i, torques[n, i], mres[j, i], accel[j, 0], accel[j, 1], accel[j, 2]
            )
            force[j, i, 0], force[j, i, 1], use[j, i] = _wheel_contact(law, i, spin)


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _outputs(n):
    """Result arrays of n samples for the two passes of :func:`derived_signals` (rates,
    resistance, accel, stuck wheels, contact force, adhesion use)."""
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


#: Relative slack of :func:`_extent_pass`'s screening bound (our choice: a thousand times
#: the ~16 roundings by which the bound and the law's own arithmetic can differ, 2e-15).
SCREEN_RELATIVE = 1e-12
#: Absolute slack of the screening bound [-] (our choice: far above any subnormal rounding
#: of either chain, 2^-1074 times the law's constants, far below any use that matters).
SCREEN_ABSOLUTE = 1e-280
#: Samples per block of :func:`_extent_pass`'s screening (our choice: a block that cannot
#: be screened out costs its samples once more; few blocks hold a run's maximum).
SCREEN_BLOCK = 64


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _sample_spins(p, law, states, torques, held, n):
    """:func:`_spin_balance` of the four wheels at sample n (``p`` a pointer to the
    parameter row, ``law`` from :func:`_law`): :func:`.kernel.sample_outputs`, with the
    body acceleration zero for a sample held at rest (as :func:`_contact_pass`)."""
    m0 = torques[n, 0]
    m1 = torques[n, 1]
    m2 = torques[n, 2]
    m3 = torques[n, 3]
    _, a0, a1, a2, q0, q1, q2, q3 = K.sample_outputs(
        p, states[n, 3], states[n, 4], states[n, 5], m0, m1, m2, m3
    )
    if held[n]:  # held at rest by the integrator: the body does not accelerate
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
    return (
        _spin_balance(law, 0, m0, q0, a0, a1, a2),
        _spin_balance(law, 1, m1, q1, a0, a1, a2),
        _spin_balance(law, 2, m2, q2, a0, a1, a2),
        _spin_balance(law, 3, m3, q3, a0, a1, a2),
    )


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _bound(spin, k):
    """Upper bound of a wheel's rounded use^2 from its spin balance (:func:`_extent_pass`):
    +inf for a NaN, so that it is never screened out."""
    x = spin * spin * k + SCREEN_ABSOLUTE
    return x if x == x else math.inf


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _extent_block(p, law, states, torques, held, lo, hi, k, found):
    """The exact law on the wheels of samples lo..hi-1 that the screening cannot rule out,
    updating ``found`` = (max use, NaN seen, first sample with use > 1 or -1, threshold)
    (:func:`_extent_pass`)."""
    top, nan, first, threshold = found
    for n in range(lo, hi):
        spins = _sample_spins(p, law, states, torques, held, n)
        for i in range(4):
            spin = spins[i]
            if _bound(spin, k[i]) < threshold:
                continue
            u = _wheel_contact(law, i, spin)[2]
            if u > top:
                top = u
            elif not u <= top:
                nan = True
            if first < 0 and u > 1.0:
                first = n
            if top >= 0.0:  # else every use so far was NaN: nothing is decided yet
                threshold = top * top * (1.0 - SCREEN_RELATIVE)
                if first < 0:
                    threshold = min(threshold, 1.0)
    return top, nan, first, threshold


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _extent_pass(states, torques, held, row, jw, j1, r_cos, cos_d, s_sin_d, lim_lon, lim_lat):
    """(max adhesion use, first sample with use > 1 or -1) of a run, no array of its
    length written: the arithmetic of :func:`derived_signals`
    (:func:`.kernel.sample_outputs`, :func:`_spin_balance`, :func:`_wheel_contact`) where
    it can matter. NaN if any use is NaN (as np.max).

    A wheel's use squared is spin^2 k with k = ((cos delta / theta_lon N)^2 +
    (s sin delta / theta_lat N)^2) / (R cos delta)^2, so spin^2 k (1 + SCREEN_RELATIVE) +
    SCREEN_ABSOLUTE bounds the law's own rounded u^2 + w^2 from above without its
    divisions and square root. A first pass forms the bound's maximum per block of
    :data:`SCREEN_BLOCK` samples; the block of the largest then gets the exact law, which
    sets the threshold (the maximum use squared, shrunk by the same slack, and 1 while no
    use above 1 is found); a second pass, in order, evaluates the blocks, and in them the
    wheels, whose bound reaches the threshold: a wheel below it can neither raise the
    maximum nor be the first excess, so the result is bitwise that of evaluating every
    wheel (where the maximum is rising to the end of the run, the first pass's seed saves
    re-evaluating every sample)."""
    p = data_pointer(row)
    law = _law(jw, j1, r_cos, cos_d, s_sin_d, lim_lon, lim_lat)
    k = np.empty(4)
    for i in range(4):
        k[i] = (
            ((cos_d[i] / lim_lon[i]) ** 2 + (s_sin_d[i] / lim_lat[i]) ** 2)
            / (r_cos[i] * r_cos[i])
            * (1.0 + SCREEN_RELATIVE)
        )
    n = states.shape[0]
    n_blocks = (n + SCREEN_BLOCK - 1) // SCREEN_BLOCK
    block_bound = np.empty(n_blocks)
    best = 0
    for b in range(n_blocks):
        x = -math.inf
        for j in range(b * SCREEN_BLOCK, min(n, (b + 1) * SCREEN_BLOCK)):
            s0, s1, s2, s3 = _sample_spins(p, law, states, torques, held, j)
            x = max(x, _bound(s0, k[0]), _bound(s1, k[1]), _bound(s2, k[2]), _bound(s3, k[3]))
        block_bound[b] = x
        if x > block_bound[best]:
            best = b
    # the seed: only the maximum is kept from it (the first excess needs the samples in order)
    top, nan, _, _ = _extent_block(
        p, law, states, torques, held, best * SCREEN_BLOCK, min(n, (best + 1) * SCREEN_BLOCK),
        k, (-math.inf, np.bool_(False), np.int64(0), -math.inf),
    )  # fmt: skip
    threshold = top * top * (1.0 - SCREEN_RELATIVE) if top >= 0.0 else -math.inf
    # typed, not literal, members: one specialisation of _extent_block for every call
    found = (top, nan, np.int64(-1), min(threshold, 1.0))
    for b in range(n_blocks):
        if block_bound[b] >= found[3]:
            found = _extent_block(
                p, law, states, torques, held, b * SCREEN_BLOCK, min(n, (b + 1) * SCREEN_BLOCK),
                k, found,
            )  # fmt: skip
    top, nan, first, _ = found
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
