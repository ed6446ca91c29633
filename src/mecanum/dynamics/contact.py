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

import functools
import math

import numba as nb
import numpy as np

from ..surface import Surface
from ..vehicle import Vehicle
from . import kernel as K
from .integrate import announce_compile
from .layout import PackedRow
from .pointers import data_pointer
from .resistance import rolling_moment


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
    return (np.ascontiguousarray(params.Jw, dtype=float), *_wheel_law(vehicle, surface))


@functools.lru_cache(maxsize=256)
def _wheel_law(vehicle: Vehicle, surface: Surface) -> tuple[np.ndarray, ...]:
    """:func:`_law_arrays` after Jw, once per distinct vehicle and floor (immutable values:
    a run's validity check then forms none of them; our choice of size as the model's
    packed rows, :mod:`.noslip`). The arrays are shared, never written (the compiled
    passes only read them; not flagged read-only, which would make them another compiled
    specialisation)."""
    delta = vehicle.roller_angles_rad
    cos_d = np.cos(delta)
    normal = vehicle.loads_N
    return tuple(
        np.ascontiguousarray(a, dtype=float)  # one compiled specialisation
        for a in (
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


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _spins(p, law, vx, vy, om, m0, m1, m2, m3, held):
    """:func:`_spin_balance` of the four wheels of one sample of twist (vx, vy, om) and
    torques m0..m3 (``p`` a pointer to the parameter row, ``law`` from :func:`_law`):
    :func:`.kernel.sample_outputs`, with the body acceleration zero for a sample held at
    rest (as :func:`_contact_pass`). A call, not inlined: the extent's passes use it for
    the samples their screening cannot decide, and each inlined copy of sample_outputs
    cost seconds of compilation."""
    _, a0, a1, a2, q0, q1, q2, q3 = K.sample_outputs(p, vx, vy, om, m0, m1, m2, m3)
    if held:  # held at rest by the integrator: the body does not accelerate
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
def _sample_spins(p, law, states, torques, held, n):
    """:func:`_spins` of sample n of a run."""
    return _spins(
        p, law, states[n, 3], states[n, 4], states[n, 5],
        torques[n, 0], torques[n, 1], torques[n, 2], torques[n, 3], held[n],
    )  # fmt: skip


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _bound(spin, k):
    """Upper bound of a wheel's rounded use^2 from its spin balance (:func:`_extent_pass`):
    +inf for a NaN, so that it is never screened out."""
    x = spin * spin * k + SCREEN_ABSOLUTE
    return x if x == x else math.inf


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _screen_factors(r_cos, cos_d, s_sin_d, lim_lon, lim_lat):
    """k_i of :func:`_extent_pass` (4,): a wheel's use squared per spin balance squared,
    ((cos delta / theta_lon N)^2 + (s sin delta / theta_lat N)^2) / (R cos delta)^2
    [1 / (N m)^2], widened by :data:`SCREEN_RELATIVE`."""
    k = np.empty(4)
    for i in range(4):
        k[i] = (
            ((cos_d[i] / lim_lon[i]) ** 2 + (s_sin_d[i] / lim_lat[i]) ** 2)
            / (r_cos[i] * r_cos[i])
            * (1.0 + SCREEN_RELATIVE)
        )
    return k


# ---- the first pass of the extent, vectorised over the samples of a block ---------------
# sample_outputs' common case, the mode the wheels at rest form (every wheel rolling, or a
# stuck set S whose G_SS has full rank and whose holding margin is met), is the same
# arithmetic for every sample of a block in that mode: one loop over the block's samples
# (the "lanes") with no branch and no call, which the compiler vectorises (AVX: 4 samples
# per instruction; checked in the assembly: packed ymm arithmetic). The loop takes S from
# the block's first sample and flags every lane whose own mode is another (a wheel at rest
# outside S or rolling inside it, a margin not met, a sample held at rest, a NaN); those
# samples are redone by the scalar sample_outputs. The lane loop is the scalar
# arithmetic, operation for operation (no fastmath: no reassociation, no contraction), with
# the wheels in "slots": S's wheels first, then the rolling ones, each in ascending order
# (the order in which sample_outputs sums them), so that the loop for |S| = s stuck wheels
# is one of three compiled loops (s = 0, 1, 2) with s a constant in it; a block of three
# stuck wheels (one wheel rolling: rare but for a moment before rest) takes the scalar pass
# (our choice: each loop costs 1.5-2 s of a cold cache's compilation). It leaves out the
# holding moments' products with the zero rolling speeds of the wheels outside S (X_S r
# with r_j = 0 there):
# adding a product x * 0.0 (x finite) changes a sum at most in the sign of a zero result,
# such a sign changes no non-zero result of +, - or * after it, and the bound squares the
# spin balance: the bounds are bitwise those of the scalar pass (tested, lane by lane).
_LANES = SCREEN_BLOCK
# rows of the block buffer (row r, lane j at r * _LANES + j): twist, torques, held
_W_VX = 0
_W_VY = 1
_W_OM = 2
_W_M = 3  # torques of wheels 1..4: 4 rows
_W_HELD = 7  # 1.0 where the integrator held the vehicle at rest
_W_ROWS = 8
# rows of the lane results: the bound per slot, their maximum, the flag
_O_BOUND = 0  # 4 rows
_O_MAX = 4
_O_OK = 5  # 1.0: the lane's mode is the block's, its bounds are the scalar pass's
_O_ROWS = 6
# the constants of a block's mode (:func:`_screen_slots`): B (3 x 4), a_ext, c_x, c_y, then
# per slot k (at _C_SLOT + _C_STRIDE k) its wheel i's JR_i (3), P R K, P R F0, column i of
# B_res (3), row i of H_S (3), X_S[i, j] for the stuck slots' wheels j (3), J1, Jw_i (3), k_i
_C_B = 0
_C_AE = 12
_C_CX = 15
_C_CY = 18
_C_SLOT = 21
_K_JR = 0
_K_PRK = 3
_K_PRF0 = 4
_K_BR = 5
_K_H = 8
_K_X = 11
_K_J1 = 14
_K_JW = 15
_K_FACTOR = 18
_C_STRIDE = 19
_C_SIZE = _C_SLOT + 4 * _C_STRIDE


# The helpers below are inlined by numba (the vectoriser needs one loop body with no call)
# and written flat, with no inlined helper of their own: numba copies an inlined function's
# code once per call site, nested ones included, and a first version with a helper per
# parameter load took ~25 s per loop to compile.


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _lane_free(s, c, k, vx, vy, om, a0, a1, a2, ok):
    """Slot k's part of the free acceleration (kernel._afree: a rolling wheel's
    resistance at its Coulomb sign; none for a stuck one), the flag updated with its
    mode (at rest iff stuck), and its resistance moment."""
    b = _C_SLOT + _C_STRIDE * k
    v = c[b + _K_JR] * vx + c[b + _K_JR + 1] * vy + c[b + _K_JR + 2] * om
    rest = abs(v) <= K.VZERO
    if k < s:
        return a0, a1, a2, ok & rest, 0.0
    q = rolling_moment(c[b + _K_PRK], c[b + _K_PRF0], v, 1.0 if v > 0.0 else -1.0)
    return (
        a0 - c[b + _K_BR] * q,
        a1 - c[b + _K_BR + 1] * q,
        a2 - c[b + _K_BR + 2] * q,
        ok & (not rest),
        q,
    )


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _lane_rest(s, c, k, a0, a1, a2, ok):
    """For stuck slot k: the flag updated with its holding margin b - |H_S a_free| >= 0
    (kernel._margin_simple), and its rolling acceleration JR a_free (kernel._hold's r);
    for another, (flag, 0)."""
    if k >= s:
        return ok, 0.0
    b = _C_SLOT + _C_STRIDE * k
    h = c[b + _K_H] * a0 + c[b + _K_H + 1] * a1 + c[b + _K_H + 2] * a2
    r = c[b + _K_JR] * a0 + c[b + _K_JR + 1] * a1 + c[b + _K_JR + 2] * a2
    return ok & (c[b + _K_PRF0] - abs(h) >= 0.0), r


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _lane_hold(s, c, k, r0, r1, r2, a0, a1, a2):
    """For stuck slot k: its minimum-norm holding moment, X_S r over the stuck slots'
    rolling accelerations (kernel._hold, its zero terms left out: see above), and the
    acceleration with it taken off (sample_outputs); for another, (0, a)."""
    if k >= s:
        return 0.0, a0, a1, a2
    b = _C_SLOT + _C_STRIDE * k
    h = c[b + _K_X] * r0
    if s > 1:
        h = h + c[b + _K_X + 1] * r1
    if s > 2:
        h = h + c[b + _K_X + 2] * r2
    return h, a0 - c[b + _K_BR] * h, a1 - c[b + _K_BR + 1] * h, a2 - c[b + _K_BR + 2] * h


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _lane_bound(c, k, m, q, a0, a1, a2):
    """:func:`_bound` of slot k's spin balance (:func:`_spin_balance`) from its torque m
    and resistance q [N m] and the body acceleration."""
    b = _C_SLOT + _C_STRIDE * k
    wacc = c[b + _K_JW] * a0 + c[b + _K_JW + 1] * a1 + c[b + _K_JW + 2] * a2
    spin = m - q - c[b + _K_J1] * wacc
    x = spin * spin * c[b + _K_FACTOR] + SCREEN_ABSOLUTE
    return x if x == x else math.inf


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _lanes(s, m, c, w, out, m_0, m_1, m_2, m_3):
    """The screening bounds of lanes 0..m-1 of a block in the mode of the constants ``c``
    with s stuck wheels (a constant at each use): block buffer ``w`` (only read), results
    ``out`` (only written); m_k is the row of ``w`` with slot k's torque. Indices are
    unsigned: numba then emits no negative-index wraparound select, which hides the access
    pattern from the vectoriser."""
    nb.literally(s)  # one compiled loop per number of stuck wheels, s a constant in it
    L = nb.uint64(_LANES)
    for j in range(nb.uint64(0), nb.uint64(m)):
        vx = w[_W_VX * L + j]
        vy = w[_W_VY * L + j]
        om = w[_W_OM * L + j]
        t0 = w[_W_M * L + j]
        t1 = w[(_W_M + 1) * L + j]
        t2 = w[(_W_M + 2) * L + j]
        t3 = w[(_W_M + 3) * L + j]
        # kernel._drive and the first terms of kernel._afree, in their order
        a0 = om * (vy * c[_C_CX] - vx * c[_C_CY]) + (
            c[_C_B] * t0 + c[_C_B + 1] * t1 + c[_C_B + 2] * t2 + c[_C_B + 3] * t3 + c[_C_AE]
        )
        a1 = om * (vy * c[_C_CX + 1] - vx * c[_C_CY + 1]) + (
            c[_C_B + 4] * t0 + c[_C_B + 5] * t1 + c[_C_B + 6] * t2 + c[_C_B + 7] * t3
            + c[_C_AE + 1]
        )  # fmt: skip
        a2 = om * (vy * c[_C_CX + 2] - vx * c[_C_CY + 2]) + (
            c[_C_B + 8] * t0 + c[_C_B + 9] * t1 + c[_C_B + 10] * t2 + c[_C_B + 11] * t3
            + c[_C_AE + 2]
        )  # fmt: skip
        ok = w[_W_HELD * L + j] == 0.0
        a0, a1, a2, ok, q0 = _lane_free(s, c, 0, vx, vy, om, a0, a1, a2, ok)
        a0, a1, a2, ok, q1 = _lane_free(s, c, 1, vx, vy, om, a0, a1, a2, ok)
        a0, a1, a2, ok, q2 = _lane_free(s, c, 2, vx, vy, om, a0, a1, a2, ok)
        a0, a1, a2, ok, q3 = _lane_free(s, c, 3, vx, vy, om, a0, a1, a2, ok)
        ok, r0 = _lane_rest(s, c, 0, a0, a1, a2, ok)
        ok, r1 = _lane_rest(s, c, 1, a0, a1, a2, ok)
        ok, r2 = _lane_rest(s, c, 2, a0, a1, a2, ok)
        h0, a0, a1, a2 = _lane_hold(s, c, 0, r0, r1, r2, a0, a1, a2)
        h1, a0, a1, a2 = _lane_hold(s, c, 1, r0, r1, r2, a0, a1, a2)
        h2, a0, a1, a2 = _lane_hold(s, c, 2, r0, r1, r2, a0, a1, a2)
        # a stuck wheel's resistance is its holding moment (within its bounds: no null space)
        b0 = _lane_bound(c, 0, w[m_0 * L + j], h0 if s > 0 else q0, a0, a1, a2)
        b1 = _lane_bound(c, 1, w[m_1 * L + j], h1 if s > 1 else q1, a0, a1, a2)
        b2 = _lane_bound(c, 2, w[m_2 * L + j], h2 if s > 2 else q2, a0, a1, a2)
        b3 = _lane_bound(c, 3, w[m_3 * L + j], q3, a0, a1, a2)
        out[(_O_BOUND) * L + j] = b0
        out[(_O_BOUND + 1) * L + j] = b1
        out[(_O_BOUND + 2) * L + j] = b2
        out[(_O_BOUND + 3) * L + j] = b3
        # max as selects (the builtin is a call when the vectoriser runs)
        x01 = b0 if b0 > b1 else b1
        x23 = b2 if b2 > b3 else b3
        out[_O_MAX * L + j] = x01 if x01 > x23 else x23
        out[_O_OK * L + j] = 1.0 if ok else 0.0


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _screen_slots(p, smask, law, k, c, slot):
    """The constants ``c`` of the lane loop for the stuck set ``smask`` and the wheel of
    each slot (``slot``, (4,) int64); returns the number of stuck wheels, or -1 where the
    lane loop does not apply: three or four wheels (no compiled loop), a set whose G_SS is
    not of full rank (a redundant set: the scalar pass's full mode solve), a null vector
    (its holding moments would move along it), or a constant that is not finite (the
    left-out zero terms would not be zero)."""
    if smask != 0 and (smask in (7, 11, 13, 14, 15) or p[K.SM0 + smask] < 0.5):
        return -1
    s = 0
    for i in range(4):
        if (smask >> i) & 1:
            slot[s] = i
            s += 1
    r = s
    for i in range(4):
        if (smask >> i) & 1 == 0:
            slot[r] = i
            r += 1
    for f in range(12):
        c[_C_B + f] = p[K.B0 + f]
    for d in range(3):
        c[_C_AE + d] = p[K.AE0 + d]
        c[_C_CX + d] = p[K.CX0 + d]
        c[_C_CY + d] = p[K.CY0 + d]
    jw = law[0]
    for kk in range(4):
        i = slot[kk]
        b = _C_SLOT + _C_STRIDE * kk
        for d in range(3):
            c[b + _K_JR + d] = p[K.JR0 + 3 * i + d]
            c[b + _K_BR + d] = p[K.BR0 + 4 * d + i]
            c[b + _K_H + d] = p[K.HM0 + 12 * smask + 3 * i + d]
            c[b + _K_X + d] = p[K.XM0 + 16 * smask + 4 * i + slot[d]] if d < s else 0.0
            c[b + _K_JW + d] = jw[3 * i + d]
        c[b + _K_PRK] = p[K.PRK0 + i]
        c[b + _K_PRF0] = p[K.PRF0 + i]
        c[b + _K_J1] = law[1][i]
        c[b + _K_FACTOR] = k[i]
        if (smask >> i) & 1 and p[K.NM0 + 4 * smask + i] != 0.0:
            return -1
    for f in range(_C_SIZE):
        if not math.isfinite(c[f]):
            return -1
    return s


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _rest_set(p, vx, vy, om):
    """The wheels at rest at a twist (bit i: wheel i + 1), as kernel._mode's candidates."""
    c0 = K._sign_or_zero(K._v(p, 0, vx, vy, om))[0]
    c1 = K._sign_or_zero(K._v(p, 1, vx, vy, om))[0]
    c2 = K._sign_or_zero(K._v(p, 2, vx, vy, om))[0]
    c3 = K._sign_or_zero(K._v(p, 3, vx, vy, om))[0]
    return c0 | (c1 << 1) | (c2 << 2) | (c3 << 3)


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _screen_pass(p, law, k, states, torques, held, vector, block_bound, sample_bound):
    """The first pass of :func:`_extent_pass`: ``block_bound[b]``, the largest
    :func:`_bound` of the samples of block b (:data:`SCREEN_BLOCK` samples), by the lane
    loop in the mode of the block's first sample where it applies and by
    :func:`_sample_spins` elsewhere (everywhere when ``vector`` is False). Writes each
    sample's four bounds to ``sample_bound`` (n, 4) if that has rows (for the tests).
    Returns the number of samples the lane loop decided."""
    n = states.shape[0]
    w = np.zeros(_W_ROWS * _LANES)
    out = np.zeros(_O_ROWS * _LANES)
    sp = data_pointer(states)
    tp = data_pointer(torques)
    hp = data_pointer(held)
    wp = data_pointer(w)
    op = data_pointer(out)
    L = nb.uint64(_LANES)
    c = np.empty(_C_SIZE)
    slot = np.zeros(4, dtype=np.int64)
    keep = sample_bound.shape[0] > 0
    loaded = -1
    s = -1
    decided = 0
    for b in range(block_bound.shape[0]):
        lo = b * _LANES
        m = min(n, lo + _LANES) - lo
        rest = _rest_set(p, states[lo, 3], states[lo, 4], states[lo, 5]) if vector else -1
        if rest != loaded:
            s = _screen_slots(p, rest, law, k, c, slot) if vector else -1
            loaded = rest
        if s >= 0:  # the block's samples by rows (pointers, unsigned: no wraparound test)
            for j in range(nb.uint64(0), nb.uint64(m)):
                n6 = nb.uint64(6) * (nb.uint64(lo) + j)
                n4 = nb.uint64(4) * (nb.uint64(lo) + j)
                wp[_W_VX * L + j] = sp[n6 + 3]
                wp[_W_VY * L + j] = sp[n6 + 4]
                wp[_W_OM * L + j] = sp[n6 + 5]
                wp[_W_M * L + j] = tp[n4]
                wp[(_W_M + 1) * L + j] = tp[n4 + 1]
                wp[(_W_M + 2) * L + j] = tp[n4 + 2]
                wp[(_W_M + 3) * L + j] = tp[n4 + 3]
                wp[_W_HELD * L + j] = 1.0 if hp[nb.uint64(lo) + j] else 0.0
            r0 = nb.uint64(_W_M + slot[0])  # the rows of the slots' torques
            r1 = nb.uint64(_W_M + slot[1])
            r2 = nb.uint64(_W_M + slot[2])
            r3 = nb.uint64(_W_M + slot[3])
            if s == 0:  # literal arguments: one compiled loop each
                _lanes(0, m, c, w, out, r0, r1, r2, r3)
            elif s == 1:
                _lanes(1, m, c, w, out, r0, r1, r2, r3)
            else:
                _lanes(2, m, c, w, out, r0, r1, r2, r3)
        x = -math.inf
        for j in range(nb.uint64(0), nb.uint64(m)):
            nj = lo + nb.int64(j)  # the sample
            if s >= 0 and op[_O_OK * L + j] != 0.0:
                y = op[_O_MAX * L + j]
                x = y if y > x else x  # (no NaN: a NaN bound is +inf)
                decided += 1
                if keep:
                    for kk in range(4):
                        sample_bound[nj, slot[kk]] = op[(_O_BOUND + kk) * L + j]
                continue
            s0, s1, s2, s3 = _sample_spins(p, law, states, torques, held, nj)
            b0, b1, b2, b3 = _bound(s0, k[0]), _bound(s1, k[1]), _bound(s2, k[2]), _bound(s3, k[3])
            x = max(x, b0, b1, b2, b3)
            if keep:
                sample_bound[nj, 0] = b0
                sample_bound[nj, 1] = b1
                sample_bound[nj, 2] = b2
                sample_bound[nj, 3] = b3
        block_bound[b] = x
    return decided


@nb.njit(cache=True, error_model="numpy", nogil=True)
def screen_bounds(
    states,
    torques,
    held,
    row,
    jw,
    j1,
    r_cos,
    cos_d,
    s_sin_d,
    lim_lon,
    lim_lat,
    vector,
    sample_bound,
):
    """Every sample's four screening bounds (n, 4) of :func:`_extent_pass`'s first pass,
    into ``sample_bound``, by the lane loop where it applies (``vector``) or by the scalar
    pass alone: for the tests, which compare the two bitwise. Returns the number of
    samples the lane loop decided."""
    n = states.shape[0]
    block_bound = np.empty((n + SCREEN_BLOCK - 1) // SCREEN_BLOCK)
    k = _screen_factors(r_cos, cos_d, s_sin_d, lim_lon, lim_lat)
    law = _law(jw, j1, r_cos, cos_d, s_sin_d, lim_lon, lim_lat)
    return _screen_pass(
        data_pointer(row), law, k, states, torques, held, vector, block_bound, sample_bound
    )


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
    :data:`SCREEN_BLOCK` samples (:func:`_screen_pass`, vectorised over the samples of a
    block); the block of the largest then gets the exact law, which
    sets the threshold (the maximum use squared, shrunk by the same slack, and 1 while no
    use above 1 is found); a second pass, in order, evaluates the blocks, and in them the
    wheels, whose bound reaches the threshold: a wheel below it can neither raise the
    maximum nor be the first excess, so the result is bitwise that of evaluating every
    wheel (where the maximum is rising to the end of the run, the first pass's seed saves
    re-evaluating every sample)."""
    p = data_pointer(row)
    law = _law(jw, j1, r_cos, cos_d, s_sin_d, lim_lon, lim_lat)
    k = _screen_factors(r_cos, cos_d, s_sin_d, lim_lon, lim_lat)
    n = states.shape[0]
    n_blocks = (n + SCREEN_BLOCK - 1) // SCREEN_BLOCK
    block_bound = np.empty(n_blocks)
    _screen_pass(p, law, k, states, torques, held, True, block_bound, np.empty((0, 4)))
    best = 0
    for b in range(n_blocks):
        if block_bound[b] > block_bound[best]:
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
    announce_compile("validity", _extent_pass)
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
