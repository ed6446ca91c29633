"""Compiled hot path: right-hand side with exact per-wheel stick-slip, the RK4 step with
event location, and the batch integrators.

Both no-slip models reduce to the same per-vehicle form (see :mod:`.exact`, :mod:`.paper`):

    nu_dot = B M - B_res M_res + omega (vy c_x - vx c_y) + a_ext
    v_i    = (JR nu)_i              (rolling speed of wheel i, JR_i = R_i Jw_i)
    M_res_i = P_i R_i (K v_i + F0 sign(v_i))        for a rolling wheel (v_i != 0)

so one kernel serves both, for any batch of vehicles (arrays N x state). The state of a
vehicle is (X, Y, psi, vx, vy, omega): world pose and body twist, SI units.

Stick-slip (the set-valued Coulomb law; docs/design.md 3, "it must behave at v = 0"; the
derivation is in docs/models.md). A wheel that does not roll (|v_i| <= :data:`VZERO`) has a
resistance moment anywhere in [-b_i, b_i], b_i = F0 P_i R_i (its breakaway moment). For the
set S of such wheels that stay stuck, the holding moments h_S keep their rolling speeds at
zero:

    JR_S nu_dot = 0   <=>   G_SS h_S = JR_S a_free,   G = JR B_res,

with a_free the acceleration with every other wheel's resistance and no moment on S. The
kernel takes the minimum-norm solution h_S = X_S JR_S a_free (X_S the pseudo-inverse of
G_SS, tabulated per S in the parameter row); when G_SS is singular with a one-dimensional
null space n_S (redundant constraints: all four wheels, or two wheels of one side at 0 deg)
it moves along n_S to the holding moments nearest the minimum-norm ones that respect the
bounds (the motion does not depend on that choice). Which wheels stay stuck
(:func:`_mode`): start with every non-rolling wheel; while the bounds cannot all be met,
release the wheel with the largest |h_i| / b_i, rolling away in the direction of sign(h_i).

Events. Within a step the mode (S, and the Coulomb sign of every other wheel) is fixed, so
the right-hand side is smooth. After the step the kernel checks whether a rolling wheel
crossed zero speed or a stuck wheel's bounds stopped holding; if so it locates the event
inside the step (:func:`_locate`: a safeguarded regula falsi on the step length, to the
resolution of :data:`BISECTIONS` halvings, ~1e-15 of the step), integrates to it (moved on
past a rounding-level disagreement by :func:`_past_event`), re-solves the mode there and
continues with the rest of the step. A vehicle with all four wheels stuck is at rest (JR
has rank 3) and is held exactly.

The common step (:func:`_step_one_mode`) skips the mode solve and the event location: when
every wheel rolls, or the wheels at rest form a set S with G_SS of full rank whose margin
is met, it steps in that mode with the tabulated projection P_S = I - B_res X_S JR_S and
accepts the step if the end test finds no event (the general path would have taken the
same step). Compile time: besides small leaf functions only the common step's written-out
RK4 stages are inlined at numba level; the event steps' stage loop, the event test and the
mode solve are calls (docs/models.md, performance notes).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .layout import KERNEL_PARAMS as _L
from .pointers import data_pointer
from .resistance import rolling_moment

# ---- parameter row offsets (generated from the one declaration in :mod:`.layout`) ------
B0 = _L.offset("B")  # B, 3 x 4 row-major
BR0 = _L.offset("B_res")  # B_res, 3 x 4
JW0 = _L.offset("Jw")  # Jw, 4 x 3
R0 = _L.offset("R")  # radii (4)
P0 = _L.offset("P")  # loads (4)
X0 = _L.offset("x")  # wheel x (4)
Y0 = _L.offset("y")  # wheel y (4)
CX0 = _L.offset("c_x")  # c_x (3)
CY0 = _L.offset("c_y")  # c_y (3)
AE0 = _L.offset("a_ext")  # a_ext (3)
IK = _L.offset("K")  # K
IF0 = _L.offset("F0")  # F0
J10 = _L.offset("J1")  # spin inertias J1 (4)
CD0 = _L.offset("cos_delta")  # cos(delta) (4)
SD0 = _L.offset("s_sin_delta")  # s_i sin(delta) (4)
JR0 = _L.offset("JR")  # rolling-speed Jacobian R_i Jw_i, 4 x 3 (derived, for speed)
PRK0 = _L.offset("PRK")  # P_i R_i K (4) (derived)
PRF0 = _L.offset("PRF0")  # P_i R_i F0 (4) (derived)
IRANK = _L.offset("JR_rank3")  # 1.0 if JR has rank 3
G0 = _L.offset("G")  # G = JR B_res, 4 x 4
XM0 = _L.offset("X_modes")  # 16 x 4 x 4 pseudo-inverses per stuck set
NM0 = _L.offset("N_modes")  # 16 x 4 null vectors per stuck set
PM0 = _L.offset("P_modes")  # 16 x 3 x 3 projections I - B_res X_S JR_S per stuck set
HM0 = _L.offset("H_modes")  # 16 x 4 x 3 holding moments per unit free acceleration
SM0 = _L.offset("simple_modes")  # 16 flags: G_SS of full rank
N_PARAMS = _L.size

STATE_DIM = 6

#: A wheel whose rolling speed is at most this is not rolling [m/s] (our choice: far below
#: any physical speed, far above the rounding of a stuck wheel's speed, ~1e-16 m/s).
VZERO = 1e-10
#: An event is located to 2^-BISECTIONS of the step (the resolution of this many halvings;
#: our choice), by :func:`_locate`.
BISECTIONS = 50
#: At most this many events inside one step; beyond, the step is accepted as it is
#: (a guard against an endless chain of events; our choice).
MAX_EVENTS = 16
#: Null-vector components below this count as zero (the vector has unit length).
NULL_TOL = 1e-12


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def schedule(knot_t, knot_m):
    """The torque schedule knot_t (K,) [s], knot_m (1 or N, K, 4) [N m] (both C-contiguous)
    as the tuple of plain values the step functions take: (pointer to knot_t, pointer to
    knot_m, K, rows of knot_m). Binding a pointer costs nothing, binding an array a
    reference count (:mod:`.pointers`); the arrays must outlive the tuple."""
    return data_pointer(knot_t), data_pointer(knot_m), knot_t.shape[0], knot_m.shape[0]


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _torques_knots(t, sched, kk, left):
    """:func:`_torques4_side` for a schedule with more than one knot (a call, not inlined:
    the searchsorted is rare work and much IR)."""
    n = sched[2]
    knot_t = nb.carray(sched[0], n)
    m = sched[1]
    if t < knot_t[0] or (t == knot_t[0] and not left):
        j = 0
        w = 0.0
    elif t > knot_t[n - 1] or (t == knot_t[n - 1] and not left):
        j = n - 1
        w = 0.0
    else:
        if left:
            j = np.searchsorted(knot_t, t, side="left") - 1
        else:
            j = np.searchsorted(knot_t, t, side="right") - 1
        j = min(max(j, 0), n - 2)
        t0 = knot_t[j]
        t1 = knot_t[j + 1]
        w = (t - t0) / (t1 - t0) if t1 > t0 else 1.0
    b = 4 * (n * kk + j)  # knot j of schedule row kk
    if w == 0.0:
        return m[b], m[b + 1], m[b + 2], m[b + 3]
    u = 1.0 - w
    return (
        u * m[b] + w * m[b + 4],
        u * m[b + 1] + w * m[b + 5],
        u * m[b + 2] + w * m[b + 6],
        u * m[b + 3] + w * m[b + 7],
    )


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _torques4_side(t, sched, k, left):
    """Piecewise-linear torque schedule ``sched`` (:func:`schedule`) of vehicle k at time t
    (held outside the knots), as a 4-tuple [N m]. At a repeated knot time (a step)
    ``left`` picks the value before the step (for the end of an integration step),
    otherwise the value after it. Constant torques (one knot) inline; a schedule with
    knots by :func:`_torques_knots`."""
    kk = np.int64(k if sched[3] > 1 else 0)  # int64, also for a literal k
    if sched[2] == 1:
        m = sched[1]
        b = 4 * kk
        return m[b], m[b + 1], m[b + 2], m[b + 3]
    # left as a plain bool: the callers' literal True / False would compile it twice
    return _torques_knots(t, sched, kk, np.bool_(left))


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _torques4(t, sched, k):
    """Torques at t, right-continuous at a step (the value that starts there)."""
    return _torques4_side(t, sched, k, False)


@nb.njit(cache=True, error_model="numpy", nogil=True)
def schedule_values(t, knot_t, knot_m, out):
    """Torques of every schedule at the times t (n,), right-continuous at a step as the
    integrator sees them; ``out`` has shape (knot_m.shape[0], n, 4)."""
    sched = schedule(knot_t, knot_m)
    for k in range(knot_m.shape[0]):
        for j in range(t.shape[0]):
            out[k, j, 0], out[k, j, 1], out[k, j, 2], out[k, j, 3] = _torques4_side(
                t[j], sched, k, False
            )


@nb.njit(cache=True, error_model="numpy", nogil=True)
def torque_at_side(t, knot_t, knot_m, k, left, out):
    """As :func:`_torques4_side`, written into ``out`` (4,)."""
    out[0], out[1], out[2], out[3] = _torques4_side(t, schedule(knot_t, knot_m), k, left)


#: Largest angle [rad] for which :func:`rotate_small` uses its Taylor series (to d^10 the
#: remainder is below 1e-15 there; our choice). Larger increments use the library sin/cos.
SMALL_ANGLE_RAD = 0.3


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def rotate_taylor(c, s, d):
    """(cos(a + d), sin(a + d)) from c = cos a, s = sin a, by the Taylor series of cos d and
    sin d to d^10 / d^11; valid for |d| <= SMALL_ANGLE_RAD. No library call: the blocked
    kernel's vector loop uses it as is."""
    d2 = d * d
    cd = 1.0 - d2 * (
        0.5 - d2 * (1.0 / 24.0 - d2 * (1.0 / 720.0 - d2 * (1.0 / 40320.0 - d2 / 3628800.0)))
    )
    sd = d * (
        1.0
        - d2
        * (
            1.0 / 6.0
            - d2 * (1.0 / 120.0 - d2 * (1.0 / 5040.0 - d2 * (1.0 / 362880.0 - d2 / 39916800.0)))
        )
    )
    return c * cd - s * sd, s * cd + c * sd


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def rotate_small(c0, s0, d):
    """cos(psi + d), sin(psi + d) from c0 = cos psi, s0 = sin psi and an increment d:
    :func:`rotate_taylor` for |d| <= SMALL_ANGLE_RAD (every RK4 stage unless the yaw rate
    is hundreds of rad/s), which saves three of the four sin/cos pairs of a step; otherwise
    the library functions."""
    if abs(d) <= SMALL_ANGLE_RAD:
        return rotate_taylor(c0, s0, d)
    cd = math.cos(d)
    sd = math.sin(d)
    return c0 * cd - s0 * sd, s0 * cd + c0 * sd


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _v(p, i, vx, vy, om):
    """Rolling speed of wheel i [m/s]."""
    return p[JR0 + 3 * i] * vx + p[JR0 + 3 * i + 1] * vy + p[JR0 + 3 * i + 2] * om


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _sel(i, a, b, c, d):
    return a if i == 0 else (b if i == 1 else (c if i == 2 else d))


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _drive(p, m0, m1, m2, m3):
    """Frictionless generalised acceleration at rest, B M + a_ext (3 components)."""
    bm0 = p[B0] * m0 + p[B0 + 1] * m1 + p[B0 + 2] * m2 + p[B0 + 3] * m3 + p[AE0]
    bm1 = p[B0 + 4] * m0 + p[B0 + 5] * m1 + p[B0 + 6] * m2 + p[B0 + 7] * m3 + p[AE0 + 1]
    bm2 = p[B0 + 8] * m0 + p[B0 + 9] * m1 + p[B0 + 10] * m2 + p[B0 + 11] * m3 + p[AE0 + 2]
    return bm0, bm1, bm2


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _afree(p, vx, vy, om, bm0, bm1, bm2, smask, s0, s1, s2, s3):
    """Body acceleration with the resistance of every wheel outside the stuck set
    ``smask`` (Coulomb signs s0..s3) and no moment on the stuck ones.

    Written as a loop over the wheels (not four inlined calls): a quarter of the IR for
    numba to type at every use (compile time), unrolled by LLVM all the same."""
    a0 = om * (vy * p[CX0] - vx * p[CY0]) + bm0
    a1 = om * (vy * p[CX0 + 1] - vx * p[CY0 + 1]) + bm1
    a2 = om * (vy * p[CX0 + 2] - vx * p[CY0 + 2]) + bm2
    for i in range(4):
        if (smask >> i) & 1 == 0:
            v = p[JR0 + 3 * i] * vx + p[JR0 + 3 * i + 1] * vy + p[JR0 + 3 * i + 2] * om
            q = rolling_moment(p[PRK0 + i], p[PRF0 + i], v, _sel(i, s0, s1, s2, s3))
            a0 -= p[BR0 + i] * q
            a1 -= p[BR0 + 4 + i] * q
            a2 -= p[BR0 + 8 + i] * q
    return a0, a1, a2


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _hold(p, smask, a0, a1, a2):
    """Minimum-norm holding moments h (4; zero outside the stuck set) that keep the stuck
    wheels' rolling speeds at zero, given the free acceleration a [N m]."""
    r0 = _v(p, 0, a0, a1, a2) if smask & 1 else 0.0
    r1 = _v(p, 1, a0, a1, a2) if smask & 2 else 0.0
    r2 = _v(p, 2, a0, a1, a2) if smask & 4 else 0.0
    r3 = _v(p, 3, a0, a1, a2) if smask & 8 else 0.0
    b = XM0 + 16 * smask
    h0 = p[b] * r0 + p[b + 1] * r1 + p[b + 2] * r2 + p[b + 3] * r3
    h1 = p[b + 4] * r0 + p[b + 5] * r1 + p[b + 6] * r2 + p[b + 7] * r3
    h2 = p[b + 8] * r0 + p[b + 9] * r1 + p[b + 10] * r2 + p[b + 11] * r3
    h3 = p[b + 12] * r0 + p[b + 13] * r1 + p[b + 14] * r2 + p[b + 15] * r3
    return h0, h1, h2, h3


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _bounded(p, smask, h0, h1, h2, h3):
    """Holding moments within the bounds where the null space allows, and the holding
    margin (>= 0 iff every stuck wheel can be held within its breakaway moment) [N m].

    Along a one-dimensional null vector n of G_SS the holding moments h + alpha n all give
    the same motion; alpha is the one nearest 0 inside the feasible interval [lo, hi] (the
    midpoint if it is empty), and the margin is hi - lo (min over wheels with n_i = 0 of
    b_i - |h_i| as well). Without a null vector the margin is min_i (b_i - |h_i|).
    Continuous in the state: it is the event function of a release.
    """
    nb_ = NM0 + 4 * smask
    lo = -1e300
    hi = 1e300
    fixed = 1e300
    have = False
    for i in range(4):
        if (smask >> i) & 1:
            b = p[PRF0 + i]
            h = _sel(i, h0, h1, h2, h3)
            n = p[nb_ + i]
            if abs(n) > NULL_TOL:
                have = True
                u = (b - h) / n
                w = (-b - h) / n
                if n < 0.0:
                    u, w = w, u
                lo = max(lo, w)
                hi = min(hi, u)
            else:
                fixed = min(fixed, b - abs(h))
    if not have:
        return h0, h1, h2, h3, fixed
    alpha = min(max(0.0, lo), hi) if lo <= hi else 0.5 * (lo + hi)
    return (
        h0 + alpha * p[nb_],
        h1 + alpha * p[nb_ + 1],
        h2 + alpha * p[nb_ + 2],
        h3 + alpha * p[nb_ + 3],
        min(hi - lo, fixed),
    )


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _acc_mode(p, vx, vy, om, bm0, bm1, bm2, smask, s0, s1, s2, s3):
    """Body acceleration (vx', vy', omega') in the mode (stuck set ``smask``, Coulomb
    signs s0..s3 of the other wheels) from the twist and the drive term B M + a_ext:
    the free acceleration projected by P_S = I - B_res X_S JR_S (the minimum-norm holding
    moments' effect, tabulated per set)."""
    a0, a1, a2 = _afree(p, vx, vy, om, bm0, bm1, bm2, smask, s0, s1, s2, s3)
    if smask == 0:
        return a0, a1, a2
    b = PM0 + 9 * smask
    return (
        p[b] * a0 + p[b + 1] * a1 + p[b + 2] * a2,
        p[b + 3] * a0 + p[b + 4] * a1 + p[b + 5] * a2,
        p[b + 6] * a0 + p[b + 7] * a1 + p[b + 8] * a2,
    )


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _margin_simple(p, smask, a0, a1, a2):
    """Holding margin min_S (b_i - |h_i|) of a stuck set whose G_SS has full rank
    (``simple_modes``), with h = H_S a_free [N m]; >= 0 iff every wheel of S is held."""
    b = HM0 + 12 * smask
    mg = 1e300
    for i in range(4):
        if (smask >> i) & 1:
            h = p[b + 3 * i] * a0 + p[b + 3 * i + 1] * a1 + p[b + 3 * i + 2] * a2
            mg = min(mg, p[PRF0 + i] - abs(h))
    return mg


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _sign_or_zero(v):
    """(candidate bit, Coulomb sign): a wheel with |v| <= VZERO is a candidate (sign 0)."""
    if abs(v) <= VZERO:
        return 1, 0.0
    return 0, (1.0 if v > 0.0 else -1.0)


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _release(p, smask, s0, s1, s2, s3, vx, vy, om, bm0, bm1, bm2):
    """Release from the stuck set, one at a time, the wheel with the largest |h_i| / b_i
    while the bounds cannot all be met (that wheel rolls off in the direction sign(h_i)).
    Returns the final (stuck set, s0..s3)."""
    for _ in range(4):
        if smask == 0:
            break
        a0, a1, a2 = _afree(p, vx, vy, om, bm0, bm1, bm2, smask, s0, s1, s2, s3)
        h0, h1, h2, h3 = _hold(p, smask, a0, a1, a2)
        # consistency: can the stuck set be held at all (G_SS h = r)? Always for the exact
        # model (G_SS = R J_S M^-1 J_S^T); a rank-deficient printed model may not: then the
        # wheel with the largest residual rolls off, along its residual acceleration
        worst = -1
        we = 0.0
        scale = 0.0
        sw = 0.0
        for i in range(4):
            if (smask >> i) & 1:
                ri = _v(p, i, a0, a1, a2)
                e = ri - (
                    p[G0 + 4 * i] * h0
                    + p[G0 + 4 * i + 1] * h1
                    + p[G0 + 4 * i + 2] * h2
                    + p[G0 + 4 * i + 3] * h3
                )
                scale = max(scale, abs(ri))
                if abs(e) > we:
                    we = abs(e)
                    worst = i
                    sw = 1.0 if e > 0.0 else -1.0
        if we > 1e-9 * scale + 1e-300:
            if worst == 0:
                s0 = sw
            elif worst == 1:
                s1 = sw
            elif worst == 2:
                s2 = sw
            else:
                s3 = sw
            smask &= ~(1 << worst)
            continue
        h0, h1, h2, h3, margin = _bounded(p, smask, h0, h1, h2, h3)
        if margin >= 0.0:
            break
        worst = -1
        wr = -1.0
        for i in range(4):
            if (smask >> i) & 1:
                h = abs(_sel(i, h0, h1, h2, h3))
                b = p[PRF0 + i]
                r = h / b if b > 0.0 else (math.inf if h > 0.0 else 0.0)
                if r > wr:
                    wr = r
                    worst = i
        sw = 1.0 if _sel(worst, h0, h1, h2, h3) > 0.0 else -1.0
        if worst == 0:
            s0 = sw
        elif worst == 1:
            s1 = sw
        elif worst == 2:
            s2 = sw
        else:
            s3 = sw
        smask &= ~(1 << worst)
    return smask, s0, s1, s2, s3


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _mode(p, vx, vy, om, bm0, bm1, bm2):
    """The mode at a state: (stuck set, candidate set, Coulomb signs s0..s3).

    Candidates are the wheels that do not roll (|v| <= VZERO); the stuck set starts as all
    of them and loses wheels by :func:`_release` while the bounds cannot all be met."""
    c0, s0 = _sign_or_zero(_v(p, 0, vx, vy, om))
    c1, s1 = _sign_or_zero(_v(p, 1, vx, vy, om))
    c2, s2 = _sign_or_zero(_v(p, 2, vx, vy, om))
    c3, s3 = _sign_or_zero(_v(p, 3, vx, vy, om))
    cand = c0 | (c1 << 1) | (c2 << 2) | (c3 << 3)
    if cand == 0:
        return 0, 0, s0, s1, s2, s3
    smask, s0, s1, s2, s3 = _release(p, cand, s0, s1, s2, s3, vx, vy, om, bm0, bm1, bm2)
    return smask, cand, s0, s1, s2, s3


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _step_start(p, ps, t, tau, sched, k):
    """What both codings of the fixed-mode RK4 step start from: the half step, the drive
    term B M + a_ext at t, cos and sin of the heading, whether the torques vary in time."""
    m0, m1, m2, m3 = _torques4(t, sched, k)
    d0, d1, d2 = _drive(p, m0, m1, m2, m3)
    return 0.5 * tau, d0, d1, d2, math.cos(ps), math.sin(ps), sched[2] > 1


def _sub_mode_unrolled(p, x, y, ps, vx, vy, om, t, tau, sched, k, smask, s0, s1, s2, s3):
    """One fixed-mode RK4 step of length tau from t; returns the new state (6-tuple).
    Stuck set ``smask`` (0: every wheel rolls), Coulomb signs s0..s3 of the others.

    The four stages written out: the hot path's copy (:data:`_sub_mode_inline`); the
    general path calls :func:`_sub_mode`, the same arithmetic as a loop over the stages."""
    h, d0, d1, d2, c0, sn0, varying = _step_start(p, ps, t, tau, sched, k)
    # stage 1
    a3, a4, a5 = _acc_mode(p, vx, vy, om, d0, d1, d2, smask, s0, s1, s2, s3)
    a0 = vx * c0 - vy * sn0
    a1 = vx * sn0 + vy * c0
    if varying:  # time-varying torques: drive term at the mid and end times
        m0, m1, m2, m3 = _torques4(t + h, sched, k)
        d0, d1, d2 = _drive(p, m0, m1, m2, m3)
    # stage 2
    bvx = vx + h * a3
    bvy = vy + h * a4
    bom = om + h * a5
    cb, sb = rotate_small(c0, sn0, h * om)
    b3, b4, b5 = _acc_mode(p, bvx, bvy, bom, d0, d1, d2, smask, s0, s1, s2, s3)
    b0 = bvx * cb - bvy * sb
    b1 = bvx * sb + bvy * cb
    # stage 3
    cvx = vx + h * b3
    cvy = vy + h * b4
    com = om + h * b5
    cc, sc = rotate_small(c0, sn0, h * bom)
    c3, c4, c5 = _acc_mode(p, cvx, cvy, com, d0, d1, d2, smask, s0, s1, s2, s3)
    cx0 = cvx * cc - cvy * sc
    cx1 = cvx * sc + cvy * cc
    if varying:
        # end of the step: the value just before t + tau (a step there belongs to the next)
        m0, m1, m2, m3 = _torques4_side(t + tau, sched, k, True)
        d0, d1, d2 = _drive(p, m0, m1, m2, m3)
    # stage 4
    dvx = vx + tau * c3
    dvy = vy + tau * c4
    dom = om + tau * c5
    cd, sd = rotate_small(c0, sn0, tau * com)
    d3, d4, d5 = _acc_mode(p, dvx, dvy, dom, d0, d1, d2, smask, s0, s1, s2, s3)
    e0 = dvx * cd - dvy * sd
    e1 = dvx * sd + dvy * cd
    w = tau / 6.0
    return (
        x + w * (a0 + 2.0 * b0 + 2.0 * cx0 + e0),
        y + w * (a1 + 2.0 * b1 + 2.0 * cx1 + e1),
        ps + w * (om + 2.0 * bom + 2.0 * com + dom),
        vx + w * (a3 + 2.0 * b3 + 2.0 * c3 + d3),
        vy + w * (a4 + 2.0 * b4 + 2.0 * c4 + d4),
        om + w * (a5 + 2.0 * b5 + 2.0 * c5 + d5),
    )


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _sub_mode(p, x, y, ps, vx, vy, om, t, tau, sched, k, smask, s0, s1, s2, s3):
    """:func:`_sub_mode_unrolled` (one fixed-mode RK4 step of length tau from t; the new
    state as a 6-tuple) as a loop over the four stages: the same operations in the same
    order, so bitwise the same state (a test compares them), with one use of the stage
    function instead of four. That is a third of the IR for numba to inline, type and
    lower: the scalar batch kernel's cold compile took 22.2 s with the unrolled stages
    here and 18.3 s with the loop (measured back to back in fresh caches). LLVM does not
    unroll the loop: only the event steps take it (every probe of :func:`_locate`), the
    common step inlines the unrolled stages (:data:`_sub_mode_inline`)."""
    h, d0, d1, d2, c0, sn0, varying = _step_start(p, ps, t, tau, sched, k)
    # stage j's twist and heading, from stage j-1's derivatives (k3..k5) and yaw rate
    svx = vx
    svy = vy
    som = om
    cs = c0
    ss = sn0
    k3 = 0.0
    k4 = 0.0
    k5 = 0.0
    q0 = 0.0
    q1 = 0.0
    q2 = 0.0
    q3 = 0.0
    q4 = 0.0
    q5 = 0.0
    for st in range(4):
        if st > 0:
            f = tau if st == 3 else h
            cs, ss = rotate_small(c0, sn0, f * som)
            svx = vx + f * k3
            svy = vy + f * k4
            som = om + f * k5
            if varying and st == 1:
                m0, m1, m2, m3 = _torques4(t + h, sched, k)
                d0, d1, d2 = _drive(p, m0, m1, m2, m3)
            elif varying and st == 3:
                m0, m1, m2, m3 = _torques4_side(t + tau, sched, k, True)
                d0, d1, d2 = _drive(p, m0, m1, m2, m3)
        k3, k4, k5 = _acc_mode(p, svx, svy, som, d0, d1, d2, smask, s0, s1, s2, s3)
        k0 = svx * cs - svy * ss
        k1 = svx * ss + svy * cs
        # the weighted sum of the stage derivatives, summed in the unrolled order:
        # ((k_1 + 2 k_2) + 2 k_3) + k_4 (1.0 * k_4 is k_4 exactly)
        if st == 0:
            q0 = k0
            q1 = k1
            q2 = som
            q3 = k3
            q4 = k4
            q5 = k5
        else:
            g = 1.0 if st == 3 else 2.0
            q0 = q0 + g * k0
            q1 = q1 + g * k1
            q2 = q2 + g * som
            q3 = q3 + g * k3
            q4 = q4 + g * k4
            q5 = q5 + g * k5
    w = tau / 6.0
    return (x + w * q0, y + w * q1, ps + w * q2, vx + w * q3, vy + w * q4, om + w * q5)


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _sub(p, x, y, ps, vx, vy, om, t, tau, sched, k, smask, s0, s1, s2, s3):
    """One fixed-mode RK4 step of length tau from t; returns the new state (6-tuple)."""
    if smask == 15 and p[IRANK] > 0.5:  # all four stuck: JR nu = 0, JR of rank 3: nu = 0
        return x, y, ps, 0.0, 0.0, 0.0
    return _sub_mode(p, x, y, ps, vx, vy, om, t, tau, sched, k, smask, s0, s1, s2, s3)


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _event_value(p, vx, vy, om, t_end, sched, k, smask, cand, s0, s1, s2, s3):
    """The event function of a fixed-mode step, at its end state: negative iff the mode
    stopped holding (:func:`_event`). The smallest of the rolling wheels' signed speeds
    sign(v_i) v_i (plus VZERO for a wheel that started at rest, which may roll off that
    far against its sign) and, with wheels stuck, their holding margin [N m] under the
    torques just before t_end. Continuous in the state, so :func:`_locate` interpolates
    it; only its sign is compared, so mixing m/s and N m in the minimum does no harm. A
    NaN term is passed over (the comparisons are false), as a NaN never was an event."""
    f = 1e300
    for i in range(4):
        if (smask >> i) & 1 == 0:
            sv = _sel(i, s0, s1, s2, s3) * _v(p, i, vx, vy, om)
            g = sv + VZERO if (cand >> i) & 1 else sv
            f = g if g < f else f
    if smask == 0:
        return f
    m0, m1, m2, m3 = _torques4_side(t_end, sched, k, True)
    bm0, bm1, bm2 = _drive(p, m0, m1, m2, m3)
    a0, a1, a2 = _afree(p, vx, vy, om, bm0, bm1, bm2, smask, s0, s1, s2, s3)
    if p[SM0 + smask] > 0.5:  # unique holding moments: no null space to move along
        mg = _margin_simple(p, smask, a0, a1, a2)
    else:
        h0, h1, h2, h3 = _hold(p, smask, a0, a1, a2)
        mg = _bounded(p, smask, h0, h1, h2, h3)[4]
    return mg if mg < f else f


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _event(p, vx, vy, om, t_end, sched, k, smask, cand, s0, s1, s2, s3):
    """True if the mode stopped holding by the end of a fixed-mode step: a rolling wheel
    crossed zero speed (one that started at rest and rolls off: moved against its sign by
    more than VZERO), or the stuck wheels' holding margin turned negative."""
    return _event_value(p, vx, vy, om, t_end, sched, k, smask, cand, s0, s1, s2, s3) < 0.0


#: :func:`_sub_mode_unrolled` inlined into the hot path (the general path calls the loop,
#: :func:`_sub_mode`): inlining the loop instead made the single-vehicle kernel 13 % slower.
_sub_mode_inline = nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)(
    _sub_mode_unrolled
)


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _step_one_mode(p, x, y, ps, vx, vy, om, t, dt, sched, k):
    """The common step: the mode at its start (every wheel rolling, or a stuck set whose
    holding moments are unique and within their bounds) holds to its end, with no event
    inside. Returns (new state, True), or (anything, False) when the step needs the event
    handling of :func:`_step_events`.

    The test is exact, not a heuristic: a step is accepted here only if the general path
    would solve the same mode at its start (the candidates are the wheels at rest; they
    all stay stuck when the margin is met and G_SS has full rank) and would find no event
    at its end (rolling wheels keep their signs, the stuck wheels' margin stays >= 0)."""
    v0 = _v(p, 0, vx, vy, om)
    v1 = _v(p, 1, vx, vy, om)
    v2 = _v(p, 2, vx, vy, om)
    v3 = _v(p, 3, vx, vy, om)
    c0, s0 = _sign_or_zero(v0)
    c1, s1 = _sign_or_zero(v1)
    c2, s2 = _sign_or_zero(v2)
    c3, s3 = _sign_or_zero(v3)
    cand = c0 | (c1 << 1) | (c2 << 2) | (c3 << 3)
    if cand != 0:  # wheels at rest: they must form a full-rank set that holds now
        if p[SM0 + cand] < 0.5:  # redundant or inconsistent stuck set: the general path
            return (x, y, ps, vx, vy, om), False
        m0, m1, m2, m3 = _torques4(t, sched, k)
        bm0, bm1, bm2 = _drive(p, m0, m1, m2, m3)
        a0, a1, a2 = _afree(p, vx, vy, om, bm0, bm1, bm2, cand, s0, s1, s2, s3)
        if _margin_simple(p, cand, a0, a1, a2) < 0.0:  # a wheel breaks loose now
            return (x, y, ps, vx, vy, om), False
    # one call site of the inlined stage function (compile time: its IR once)
    nx = _sub_mode_inline(p, x, y, ps, vx, vy, om, t, dt, sched, k, cand, s0, s1, s2, s3)
    if cand == 0:  # every wheel rolls: the signs must hold to the end
        ok = (
            s0 * _v(p, 0, nx[3], nx[4], nx[5]) >= 0.0
            and s1 * _v(p, 1, nx[3], nx[4], nx[5]) >= 0.0
            and s2 * _v(p, 2, nx[3], nx[4], nx[5]) >= 0.0
            and s3 * _v(p, 3, nx[3], nx[4], nx[5]) >= 0.0
        )
        return nx, ok
    # the end test of a step with wheels at rest, a call: inlined here it cost 2.2 s of the
    # batch kernel's cold compile and gained nothing measurable (1 or 2 wheels held
    # throughout, every wheel rolling: alternated runs within their noise)
    if _event_value(p, nx[3], nx[4], nx[5], t + dt, sched, k, cand, cand, s0, s1, s2, s3) < 0.0:
        return nx, False
    # every wheel at rest at the end: the general path decides whether it is held there
    rest = True
    for i in range(4):
        if (cand >> i) & 1 == 0 and abs(_v(p, i, nx[3], nx[4], nx[5])) > VZERO:
            rest = False
    return nx, not rest


@nb.njit(cache=True, error_model="numpy", nogil=True)
def rk4_step_events(s, t, dt, knot_t, knot_m, k, p, out):
    """One RK4 step of vehicle k from state s (6,) at time t [s] with the stick-slip events
    located inside the step (module docstring); writes the new state to ``out``. Returns
    the number of events handled, and whether the vehicle is held at rest at the end of
    the step (all four wheels stuck; its twist is then exactly zero)."""
    # the step functions take the arrays as pointers (no reference counts: docs/models.md)
    q = data_pointer(p)
    sched = schedule(knot_t, knot_m)
    sq = data_pointer(s)
    oq = data_pointer(out)
    nx, ok = _step_one_mode(q, sq[0], sq[1], sq[2], sq[3], sq[4], sq[5], t, dt, sched, k)
    if ok:
        oq[0], oq[1], oq[2], oq[3], oq[4], oq[5] = nx
        return 0, False
    return _step_events(sq, t, dt, sched, k, q, oq)


#: Where :func:`_locate`'s secant puts the event within 1 - PINCH of the bracket from one
#: end, it probes past it by twice that distance instead (our choice), so that the far end
#: comes up to the event as well (a secant alone moves only the near end there).
PINCH = 0.99


# inlined into its one caller, _step_events: a function of its own added ~1 s of compile
@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _locate(p, x, y, ps, vx, vy, om, tc, rem, nx, sched, k, smask, cand, s0, s1, s2, s3):
    """The step length in (0, rem] at which the mode of the state (x .. om) at tc stops
    holding, to within tol = rem * 2^-BISECTIONS (the resolution of BISECTIONS halvings of
    the step, which this replaces); nx is the state after the whole rem, where the event
    holds. Every probe is a step of the mode, and the side of the event it lies on is the
    sign of :func:`_event_value` there, the event test itself.

    The bracket [lo, hi] (event false at lo, true at hi) shrinks by regula falsi on
    :func:`_event_value`; where the secant puts the event within 1 - PINCH of the bracket
    from one end, the probe goes past the event by twice that distance instead, so that
    the far end comes up too (the secant alone moves only the near end there); and after
    every probe that did not halve the bracket, a halving, so that it narrows at least as
    fast as bisection every second probe. Measured on the stick-slip test's schedules (239
    events): 14.7 probes per event instead of 50 (22.6 with the Illinois rule in place of
    the pinch); the last ones are mostly halvings, where the function's values are at
    rounding level. (The event steps were a fifth of the blocked kernel's time on the
    benchmark batch.)
    Returns hi.
    """
    tol = rem * 2.0**-BISECTIONS
    lo = 0.0
    hi = rem
    f_lo = _event_value(p, vx, vy, om, tc, sched, k, smask, cand, s0, s1, s2, s3)
    f_hi = _event_value(p, nx[3], nx[4], nx[5], tc + rem, sched, k, smask, cand, s0, s1, s2, s3)
    halve = False
    for _ in range(2 * BISECTIONS):
        width = hi - lo
        if width <= tol:
            break
        if not halve and f_lo > 0.0 and f_hi < 0.0:  # finite, of opposite signs
            r = f_lo / (f_lo - f_hi)  # the secant's root, as a fraction of the bracket
            if r > PINCH:  # the root just below hi: probe past it, to bring lo up
                mid = hi - max(2.0 * width * (1.0 - r), tol)
            elif r < 1.0 - PINCH:  # just above lo
                mid = lo + max(2.0 * width * r, tol)
            else:
                mid = lo + width * r
        else:
            mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            mid = 0.5 * (lo + hi)
            if mid <= lo or mid >= hi:
                return hi
        ym = _sub(p, x, y, ps, vx, vy, om, tc, mid, sched, k, smask, s0, s1, s2, s3)
        f_m = _event_value(p, ym[3], ym[4], ym[5], tc + mid, sched, k, smask, cand, s0, s1, s2, s3)
        if f_m < 0.0:  # the event test (_event) at mid
            hi = mid
            f_hi = f_m
        else:
            lo = mid
            f_lo = f_m if f_m > 0.0 else 1e-300
        halve = hi - lo > 0.5 * width
    return hi


#: :func:`_past_event` moves the end of a located event on by at most 2^PAST_EVENT_DOUBLINGS
#: resolutions (2^-BISECTIONS of the step), doubling the distance each time (our choice:
#: ~1e-12 of the step, a thousand times the rounding-level window measured).
PAST_EVENT_DOUBLINGS = 20


# inlined into its one caller, _step_events: a function of its own added ~1 s of compile
@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _past_event(p, x, y, ps, vx, vy, om, tc, rem, hi, sched, k, smask, s0, s1, s2, s3):
    """The state at the located event (step length hi from tc), moved on past it until the
    mode solved there differs from the mode (smask, signs) the step had; returns that
    state and its step length as a 7-tuple.

    At a holding-margin event the margin crosses zero with a slope of order 0.04 N m/s
    while it is computed to ~1e-17 N m, so for ~1e-16 s around the crossing the mode
    solve (torques from the right at the new time) and :func:`_event` (from the left) can
    disagree by a rounding error: the mode is solved again unchanged, the event is found
    again at once, and the step chatters through its MAX_EVENTS and is accepted with the
    wheel held a whole step too long (seen as 5e-8 m/s in a blocked-kernel test). Moving
    on by doubling distances (from the located resolution up to 2^PAST_EVENT_DOUBLINGS of
    it) leaves that window; the cost is a mode solve per event, and the time moved is a
    rounding error of the event time."""
    tol = rem * 2.0**-BISECTIONS
    d = 0.0
    for j in range(PAST_EVENT_DOUBLINGS + 1):
        tau = hi + d if hi + d < rem else rem
        ym = _sub(p, x, y, ps, vx, vy, om, tc, tau, sched, k, smask, s0, s1, s2, s3)
        if tau >= rem:
            break
        m0, m1, m2, m3 = _torques4(tc + tau, sched, k)
        bm0, bm1, bm2 = _drive(p, m0, m1, m2, m3)
        nm, _c, n0, n1, n2, n3 = _mode(p, ym[3], ym[4], ym[5], bm0, bm1, bm2)
        if nm != smask or n0 != s0 or n1 != s1 or n2 != s2 or n3 != s3:
            break
        d = tol * 2.0**j
    return ym[0], ym[1], ym[2], ym[3], ym[4], ym[5], tau


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _step_events(s, t, dt, sched, k, p, out):
    """:func:`rk4_step_events` for a step with an event or a redundant stuck set: solve
    the mode, step, locate the event (:func:`_locate`), repeat."""
    x, y, ps, vx, vy, om = s[0], s[1], s[2], s[3], s[4], s[5]
    t_end = t + dt
    tc = t
    held = True
    n_ev = 0
    while True:
        m0, m1, m2, m3 = _torques4(tc, sched, k)
        bm0, bm1, bm2 = _drive(p, m0, m1, m2, m3)
        smask, cand, s0, s1, s2, s3 = _mode(p, vx, vy, om, bm0, bm1, bm2)
        if smask != 15 or p[IRANK] < 0.5:
            held = False
        rem = t_end - tc
        nx = _sub(p, x, y, ps, vx, vy, om, tc, rem, sched, k, smask, s0, s1, s2, s3)
        if n_ev >= MAX_EVENTS or not _event(
            p, nx[3], nx[4], nx[5], t_end, sched, k, smask, cand, s0, s1, s2, s3
        ):
            x, y, ps, vx, vy, om = nx
            break
        # locate the event: the shortest step after which the mode no longer holds, to
        # within rem * 2^-BISECTIONS (where BISECTIONS halvings would end); see _locate
        hi = _locate(p, x, y, ps, vx, vy, om, tc, rem, nx, sched, k, smask, cand, s0, s1, s2, s3)
        ym = _past_event(p, x, y, ps, vx, vy, om, tc, rem, hi, sched, k, smask, s0, s1, s2, s3)
        x, y, ps, vx, vy, om, hi = ym
        n_ev += 1
        tc = tc + hi
        if tc >= t_end:
            break
    if not held and p[IRANK] > 0.5:
        # came to rest inside the step: held from its end on if all four wheels stick there
        if (
            max(max(abs(_v(p, 0, vx, vy, om)), abs(_v(p, 1, vx, vy, om))),
                max(abs(_v(p, 2, vx, vy, om)), abs(_v(p, 3, vx, vy, om)))) <= VZERO
        ):  # fmt: skip
            m0, m1, m2, m3 = _torques4_side(t_end, sched, k, True)
            bm0, bm1, bm2 = _drive(p, m0, m1, m2, m3)
            if _mode(p, vx, vy, om, bm0, bm1, bm2)[0] == 15:
                held = True
                vx = 0.0
                vy = 0.0
                om = 0.0
    out[0] = x
    out[1] = y
    out[2] = ps
    out[3] = vx
    out[4] = vy
    out[5] = om
    return n_ev, held


@nb.njit(cache=True, error_model="numpy", nogil=True)
def workspace():
    """Scratch space for :func:`rk4_step` (kept for API stability; the step needs none)."""
    return np.zeros(4)


@nb.njit(cache=True, error_model="numpy", nogil=True)
def rk4_step(s, t, dt, knot_t, knot_m, k, p, out, ws):
    """One RK4 step of vehicle k (see :func:`rk4_step_events`); returns True if the
    vehicle is held at rest (all four wheels stuck) at the end of the step. ``ws`` from
    :func:`workspace` (unused; kept for call compatibility)."""
    return rk4_step_events(s, t, dt, knot_t, knot_m, k, p, out)[1]


@nb.njit(cache=True, error_model="numpy", nogil=True)
def mode_of(s, m, p, sig):
    """The mode of one vehicle at state s (6,) under torques m (4,): returns
    (stuck set, candidate set) as bit masks (bit i = wheel i + 1) and writes the Coulomb
    signs of the wheels outside the stuck set into ``sig`` (4,)."""
    p = data_pointer(p)
    bm0, bm1, bm2 = _drive(p, m[0], m[1], m[2], m[3])
    smask, cand, sig[0], sig[1], sig[2], sig[3] = _mode(p, s[3], s[4], s[5], bm0, bm1, bm2)
    return smask, cand


@nb.njit(cache=True, error_model="numpy", nogil=True)
def deriv_mode(s, m, p, smask, sig, ds):
    """State derivative of one vehicle in a given mode (arrays, in place)."""
    p = data_pointer(p)
    bm0, bm1, bm2 = _drive(p, m[0], m[1], m[2], m[3])
    if smask == 15 and p[IRANK] > 0.5:
        for j in range(6):
            ds[j] = 0.0
        return
    a0, a1, a2 = _acc_mode(
        p, s[3], s[4], s[5], bm0, bm1, bm2, smask, sig[0], sig[1], sig[2], sig[3]
    )
    c = math.cos(s[2])
    sn = math.sin(s[2])
    ds[0] = s[3] * c - s[4] * sn
    ds[1] = s[3] * sn + s[4] * c
    ds[2] = s[5]
    ds[3] = a0
    ds[4] = a1
    ds[5] = a2


@nb.njit(cache=True, error_model="numpy", nogil=True)
def margin_of(s, m, p, smask, sig):
    """Holding margin of the stuck set at state s under torques m [N m] (>= 0: held;
    +inf for an empty set): the event function of a release."""
    if smask == 0:
        return np.inf
    p = data_pointer(p)
    bm0, bm1, bm2 = _drive(p, m[0], m[1], m[2], m[3])
    a0, a1, a2 = _afree(p, s[3], s[4], s[5], bm0, bm1, bm2, smask, sig[0], sig[1], sig[2], sig[3])
    h0, h1, h2, h3 = _hold(p, smask, a0, a1, a2)
    return _bounded(p, smask, h0, h1, h2, h3)[4]


@nb.njit(cache=True, error_model="numpy", nogil=True)
def deriv(s, m, p, ds):
    """State derivative of one vehicle in the mode of its state: ds = f(s, M) (arrays, in
    place; the right-hand side the integrators see between events)."""
    sig = np.empty(4)
    smask, _ = mode_of(s, m, p, sig)
    deriv_mode(s, m, p, smask, sig, ds)


@nb.njit(cache=True, error_model="numpy", nogil=True)
def is_stuck(s, m, p):
    """True if all four wheels of the vehicle are stuck at state s under torques m and that
    holds it at rest (JR of rank 3)."""
    sig = np.empty(4)
    return mode_of(s, m, p, sig)[0] == 15 and p[IRANK] > 0.5


@nb.njit(cache=True, error_model="numpy", nogil=True)
def wheel_terms(s, m, p, rates, mres):
    """Wheel rates [rad/s] and the rolling-resistance moments of the rolling wheels [N m]
    of one vehicle (in place); a wheel that does not roll gets 0 (its moment is set-valued:
    anything within its breakaway; see :func:`outputs_modes` for the holding moments)."""
    p = data_pointer(p)
    for i in range(4):
        v = _v(p, i, s[3], s[4], s[5])
        rates[i] = v / p[R0 + i]
        if abs(v) <= VZERO:
            mres[i] = 0.0
        else:
            mres[i] = rolling_moment(p[PRK0 + i], p[PRF0 + i], v, 1.0 if v > 0.0 else -1.0)


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _run_one(k, state0, t0, dt, n_steps, record_every, knot_t, knot_m, params, out, stuck):
    k = np.int64(k)
    s = state0[k].copy()
    nxt = np.empty(6)
    p = params[k]
    for j in range(6):
        out[0, k, j] = s[j]
    rec = 1
    count = 0
    for n in range(n_steps):
        held = rk4_step_events(s, t0 + n * dt, dt, knot_t, knot_m, k, p, nxt)[1]
        for j in range(6):
            s[j] = nxt[j]
        count += 1
        if count == record_every:  # a counter, not n % record_every: no division per step
            count = 0
            for j in range(6):
                out[rec, k, j] = s[j]
            stuck[rec - 1, k] = held
            rec += 1


@nb.njit(cache=True, parallel=True, error_model="numpy", nogil=True)
def rk4_batch_parallel(state0, t0, dt, n_steps, record_every, knot_t, knot_m, params, out, stuck):
    """Integrate N vehicles (threads over vehicles). ``out`` has shape
    (n_steps // record_every + 1, N, 6); ``stuck[r, k]`` says whether the step that ended at
    record r + 1 held vehicle k at rest (all four wheels stuck)."""
    for k in nb.prange(state0.shape[0]):
        # prange's index is unsigned: as int64 the threads call the very _run_one the serial
        # loop compiles (a uint64 index compiled and linked the whole step a second time)
        _run_one(
            np.int64(k), state0, t0, dt, n_steps, record_every, knot_t, knot_m, params, out, stuck
        )


@nb.njit(cache=True, error_model="numpy", nogil=True)
def rk4_batch_serial(state0, t0, dt, n_steps, record_every, knot_t, knot_m, params, out, stuck):
    """As :func:`rk4_batch_parallel`, on one thread (lower call overhead for small N)."""
    for k in range(state0.shape[0]):
        _run_one(k, state0, t0, dt, n_steps, record_every, knot_t, knot_m, params, out, stuck)


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _wheel_output(p, i, smask, vx, vy, om, g, s):
    """Resistance moment of wheel i at a recorded sample [N m]: its bounded holding moment
    ``g`` if it is in the stuck set, else the rolling law at its speed and Coulomb sign."""
    if (smask >> i) & 1:
        return g
    return rolling_moment(p[PRK0 + i], p[PRF0 + i], _v(p, i, vx, vy, om), s)


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def sample_outputs(p, vx, vy, om, m0, m1, m2, m3):
    """The mode and outputs of one recorded sample of twist (vx, vy, om) under torques
    m0..m3 (``p`` a pointer to the parameter row): (stuck set, body acceleration a0..a2,
    resistance moments q0..q3, the holding moment for a stuck wheel). The mode as the
    integrator's fast path when the wheels at rest form a full-rank set that holds (or
    none is at rest), else the full solve. What :func:`outputs_block` records, as values
    for a pass that keeps only a reduction of them (the adhesion extent)."""
    bm0, bm1, bm2 = _drive(p, m0, m1, m2, m3)
    c0, s0 = _sign_or_zero(_v(p, 0, vx, vy, om))
    c1, s1 = _sign_or_zero(_v(p, 1, vx, vy, om))
    c2, s2 = _sign_or_zero(_v(p, 2, vx, vy, om))
    c3, s3 = _sign_or_zero(_v(p, 3, vx, vy, om))
    smask = c0 | (c1 << 1) | (c2 << 2) | (c3 << 3)
    a0, a1, a2 = _afree(p, vx, vy, om, bm0, bm1, bm2, smask, s0, s1, s2, s3)
    if smask != 0 and (
        p[SM0 + smask] < 0.5 or _margin_simple(p, smask, a0, a1, a2) < 0.0
    ):  # fmt: skip
        smask, _, s0, s1, s2, s3 = _mode(p, vx, vy, om, bm0, bm1, bm2)
        a0, a1, a2 = _afree(p, vx, vy, om, bm0, bm1, bm2, smask, s0, s1, s2, s3)
    g0 = g1 = g2 = g3 = 0.0
    if smask != 0:  # (with every wheel rolling, the usual sample, nothing is held)
        h0, h1, h2, h3 = _hold(p, smask, a0, a1, a2)
        # the motion follows from the minimum-norm moments (as in the integrator); the
        # reported holding moments are the ones within the bounds (same motion)
        g0, g1, g2, g3 = _bounded(p, smask, h0, h1, h2, h3)[:4]
        for i in range(4):
            if (smask >> i) & 1:
                h = _sel(i, h0, h1, h2, h3)
                a0 -= p[BR0 + i] * h
                a1 -= p[BR0 + 4 + i] * h
                a2 -= p[BR0 + 8 + i] * h
        if smask == 15 and p[IRANK] > 0.5:
            a0 = 0.0
            a1 = 0.0
            a2 = 0.0
    return (
        smask,
        a0,
        a1,
        a2,
        _wheel_output(p, 0, smask, vx, vy, om, g0, s0),
        _wheel_output(p, 1, smask, vx, vy, om, g1, s1),
        _wheel_output(p, 2, smask, vx, vy, om, g2, s2),
        _wheel_output(p, 3, smask, vx, vy, om, g3, s3),
    )


@nb.njit(cache=True, error_model="numpy", nogil=True)
def outputs_block(states, torques, p, lo, hi, rates, mres, accel, stuck):
    """:func:`outputs_modes` of the samples lo..hi-1, written to rows 0..hi-lo-1 of the
    outputs (a block of a run), by :func:`sample_outputs`."""
    p = data_pointer(p)
    for j in range(hi - lo):
        n = j + lo
        vx = states[n, 3]
        vy = states[n, 4]
        om = states[n, 5]
        smask, a0, a1, a2, q0, q1, q2, q3 = sample_outputs(
            p, vx, vy, om, torques[n, 0], torques[n, 1], torques[n, 2], torques[n, 3]
        )
        for i in range(4):
            if (smask >> i) & 1:
                stuck[j, i] = True
                rates[j, i] = 0.0
            else:
                stuck[j, i] = False
                rates[j, i] = _v(p, i, vx, vy, om) / p[R0 + i]
            mres[j, i] = _sel(i, q0, q1, q2, q3)
        accel[j, 0] = a0
        accel[j, 1] = a1
        accel[j, 2] = a2


@nb.njit(cache=True, error_model="numpy", nogil=True)
def outputs_modes(states, torques, p, rates, mres, accel, stuck):
    """Wheel rates [rad/s], resistance moments [N m] (the holding moment for a stuck wheel),
    body accelerations and per-wheel stuck flags along a recorded trajectory of one vehicle
    (states (n, 6), torques (n, 4)); arrays written in place."""
    # the first sample as an int64 variable: a literal 0 would compile outputs_block again
    lo = np.int64(0)
    outputs_block(states, torques, p, lo, states.shape[0], rates, mres, accel, stuck)


@nb.njit(cache=True, error_model="numpy", nogil=True)
def outputs(states, torques, params_row, rates, mres, accel):
    """As :func:`outputs_modes` without the stuck flags."""
    stuck = np.zeros((states.shape[0], 4), dtype=np.bool_)
    outputs_modes(states, torques, params_row, rates, mres, accel, stuck)
