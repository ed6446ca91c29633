"""Blocked, SIMD-friendly RK4 for large batches (same equations as :mod:`.kernel`).

The scalar kernel integrates one vehicle at a time; its step is bound by latency (one long
chain of dependent floating-point operations). Here a block of vehicles advances one step
together: the loop over the block's vehicles has no branches and no calls, so the compiler
vectorises it (AVX: 4 vehicles per instruction), and the block's parameters, stored
transposed (parameter-major), stay in cache for all steps.

Wheels held at rest stay in the vector loop: each vehicle's current stuck set S (the
wheels at rest) has its tables P_S, H_S (:mod:`.kernel`) copied into the block when S
changes, and a block with such vehicles runs :func:`_vector_step_held`, the scalar
kernel's fixed-mode step with the holding margin tested at the start and the end. What the
vector loop leaves out it hands back to the scalar :func:`.kernel.rk4_step_events`:

* a vehicle whose mode changes in the step: a rolling wheel at or through zero speed
  (|v| <= VZERO at a stage or at the end, or a sign change between them), a stuck wheel
  whose holding margin is not met, a wheel at rest that is not in the loaded stuck set;
* a redundant stuck set (G_SS singular, e.g. all four wheels: the vehicle held at rest);
* a vehicle turning faster than the small-angle rotation covers (|omega dt| > 0.3 rad).

cos/sin of the heading are carried as state and advanced by the step's rotation (the same
Taylor series, :func:`.kernel.rotate_taylor`), renormalised every step, so that no
library call sits in the vector loop. Results agree with the scalar kernel to rounding
(~1e-12 relative over 10^4 steps; tested), not bitwise.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from . import kernel as K
from .layout import VECTOR_FIELDS
from .resistance import rolling_moment_fast

#: Vehicles per block: 64 x 106 parameters = 54 kB, in L2 with the state (our choice,
#: measured best of 16..256 on this machine class).
BLOCK = 64
#: Largest heading increment per step the vector path handles [rad]: the range of the
#: kernel's Taylor rotation; faster-turning vehicles take the scalar path.
MAX_TURN_RAD = K.SMALL_ANGLE_RAD


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True, fastmath=True)
def _acc(P, i, vx, vy, om, g0, g1, g2):
    """Body acceleration of vehicle i of the block while every wheel rolls (Coulomb sign
    sign(v)), the smallest rolling speed |v| and a code of the four signs (bit i: wheel
    i + 1 rolls forward). Same equation as kernel._acc_mode with no stuck wheel."""
    a0 = om * (vy * P[K.CX0, i] - vx * P[K.CY0, i]) + g0
    a1 = om * (vy * P[K.CX0 + 1, i] - vx * P[K.CY0 + 1, i]) + g1
    a2 = om * (vy * P[K.CX0 + 2, i] - vx * P[K.CY0 + 2, i]) + g2
    vmin = 1e300
    code = 0.0
    bit = 1.0
    for w in range(4):
        v = P[K.JR0 + 3 * w, i] * vx + P[K.JR0 + 3 * w + 1, i] * vy + P[K.JR0 + 3 * w + 2, i] * om
        fwd = v > 0.0
        sgn = 1.0 if fwd else -1.0
        q = rolling_moment_fast(P[K.PRK0 + w, i], P[K.PRF0 + w, i], v, sgn)
        a0 -= P[K.BR0 + w, i] * q
        a1 -= P[K.BR0 + 4 + w, i] * q
        a2 -= P[K.BR0 + 8 + w, i] * q
        vmin = min(vmin, abs(v))
        code += bit if fwd else 0.0
        bit *= 2.0
    return a0, a1, a2, vmin, code


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True, fastmath=True)
def _code(P, i, vx, vy, om):
    """Smallest rolling speed and sign code (as :func:`_acc`) at a twist."""
    vmin = 1e300
    code = 0.0
    bit = 1.0
    for w in range(4):
        v = P[K.JR0 + 3 * w, i] * vx + P[K.JR0 + 3 * w + 1, i] * vy + P[K.JR0 + 3 * w + 2, i] * om
        vmin = min(vmin, abs(v))
        code += bit if v > 0.0 else 0.0
        bit *= 2.0
    return vmin, code


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True, fastmath=True)
def _g(P, i, m0, m1, m2, m3):
    """B M + a_ext of vehicle i of the block."""
    g0 = P[K.B0, i] * m0 + P[K.B0 + 1, i] * m1 + P[K.B0 + 2, i] * m2 + P[K.B0 + 3, i] * m3
    g1 = P[K.B0 + 4, i] * m0 + P[K.B0 + 5, i] * m1 + P[K.B0 + 6, i] * m2 + P[K.B0 + 7, i] * m3
    g2 = P[K.B0 + 8, i] * m0 + P[K.B0 + 9, i] * m1 + P[K.B0 + 10, i] * m2 + P[K.B0 + 11, i] * m3
    return g0 + P[K.AE0, i], g1 + P[K.AE0 + 1, i], g2 + P[K.AE0 + 2, i]


@nb.njit(cache=True, error_model="numpy", nogil=True, fastmath=True)
def _vector_step(n, dt, P, S, C, Sn, MA, MB, MC, flag):
    """One RK4 step of the n vehicles of a block (state S (6, n), heading cos/sin C, Sn),
    torques at t, t + dt/2, t + dt in MA, MB, MC (4, n). Sets flag[i] where the vector path
    does not apply (the caller redoes those vehicles with the scalar kernel)."""
    h = 0.5 * dt
    w6 = dt / 6.0
    for i in range(n):
        vx = S[3, i]
        vy = S[4, i]
        om = S[5, i]
        c0 = C[i]
        s0 = Sn[i]
        g0, g1, g2 = _g(P, i, MA[0, i], MA[1, i], MA[2, i], MA[3, i])
        a3, a4, a5, ua, ka = _acc(P, i, vx, vy, om, g0, g1, g2)
        a0 = vx * c0 - vy * s0
        a1 = vx * s0 + vy * c0
        g0, g1, g2 = _g(P, i, MB[0, i], MB[1, i], MB[2, i], MB[3, i])
        bvx = vx + h * a3
        bvy = vy + h * a4
        bom = om + h * a5
        cb, sb = K.rotate_taylor(c0, s0, h * om)
        b3, b4, b5, ub, kb = _acc(P, i, bvx, bvy, bom, g0, g1, g2)
        b0 = bvx * cb - bvy * sb
        b1 = bvx * sb + bvy * cb
        cvx = vx + h * b3
        cvy = vy + h * b4
        com = om + h * b5
        cc, sc = K.rotate_taylor(c0, s0, h * bom)
        c3, c4, c5, uc, kc = _acc(P, i, cvx, cvy, com, g0, g1, g2)
        cx0 = cvx * cc - cvy * sc
        cx1 = cvx * sc + cvy * cc
        g0, g1, g2 = _g(P, i, MC[0, i], MC[1, i], MC[2, i], MC[3, i])
        dvx = vx + dt * c3
        dvy = vy + dt * c4
        dom = om + dt * c5
        cd, sd = K.rotate_taylor(c0, s0, dt * com)
        d3, d4, d5, ud, kd = _acc(P, i, dvx, dvy, dom, g0, g1, g2)
        e0 = dvx * cd - dvy * sd
        e1 = dvx * sd + dvy * cd
        dpsi = w6 * (om + 2.0 * bom + 2.0 * com + dom)
        S[0, i] += w6 * (a0 + 2.0 * b0 + 2.0 * cx0 + e0)
        S[1, i] += w6 * (a1 + 2.0 * b1 + 2.0 * cx1 + e1)
        S[2, i] += dpsi
        S[3, i] = vx + w6 * (a3 + 2.0 * b3 + 2.0 * c3 + d3)
        S[4, i] = vy + w6 * (a4 + 2.0 * b4 + 2.0 * c4 + d4)
        S[5, i] = om + w6 * (a5 + 2.0 * b5 + 2.0 * c5 + d5)
        cn, sn = K.rotate_taylor(c0, s0, dpsi)
        r = 1.5 - 0.5 * (cn * cn + sn * sn)  # one Newton step of 1/sqrt: keeps c^2 + s^2 = 1
        C[i] = cn * r
        Sn[i] = sn * r
        ue, ke = _code(P, i, S[3, i], S[4, i], S[5, i])
        turn = max(abs(h * om), abs(h * bom), abs(dt * com), abs(dpsi))
        # a wheel at or through zero speed: the scalar kernel's stick-slip events apply
        slow = min(min(min(ua, ub), min(uc, ud)), ue) <= K.VZERO
        turned = ka != kb or ka != kc or ka != kd or ka != ke
        flag[i] = slow or turned or turn > MAX_TURN_RAD


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True, fastmath=True)
def _acc_held(P, i, vx, vy, om, g0, g1, g2, SK):
    """Free body acceleration of vehicle i of the block with the wheels of its stuck set
    (SK[w, i] = 1.0) carrying no resistance (kernel._afree), the smallest rolling speed of
    the other wheels, their sign code (as :func:`_acc`) and the code of the wheels at rest
    (bit w: |v_w| <= VZERO)."""
    a0 = om * (vy * P[K.CX0, i] - vx * P[K.CY0, i]) + g0
    a1 = om * (vy * P[K.CX0 + 1, i] - vx * P[K.CY0 + 1, i]) + g1
    a2 = om * (vy * P[K.CX0 + 2, i] - vx * P[K.CY0 + 2, i]) + g2
    vmin = 1e300
    code = 0.0
    rest = 0.0
    bit = 1.0
    for w in range(4):
        v = P[K.JR0 + 3 * w, i] * vx + P[K.JR0 + 3 * w + 1, i] * vy + P[K.JR0 + 3 * w + 2, i] * om
        fwd = v > 0.0
        sgn = 1.0 if fwd else -1.0
        # selects, not arithmetic masks (fastmath may reassociate x + 0 * 1e300), with
        # every load outside them (a load under a condition stops the vectoriser)
        held = SK[w, i] > 0.5
        q_roll = rolling_moment_fast(P[K.PRK0 + w, i], P[K.PRF0 + w, i], v, sgn)
        q = 0.0 if held else q_roll
        a0 -= P[K.BR0 + w, i] * q
        a1 -= P[K.BR0 + 4 + w, i] * q
        a2 -= P[K.BR0 + 8 + w, i] * q
        vmin = vmin if held else min(vmin, abs(v))
        code += bit if (fwd & (not held)) else 0.0
        rest += bit if abs(v) <= K.VZERO else 0.0
        bit *= 2.0
    return a0, a1, a2, vmin, code, rest


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True, fastmath=True)
def _project(PM, i, a0, a1, a2):
    """The held mode's body acceleration P_S a_free (PM (9, n): P_S row-major per vehicle)."""
    return (
        PM[0, i] * a0 + PM[1, i] * a1 + PM[2, i] * a2,
        PM[3, i] * a0 + PM[4, i] * a1 + PM[5, i] * a2,
        PM[6, i] * a0 + PM[7, i] * a1 + PM[8, i] * a2,
    )


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True, fastmath=True)
def _margin(P, HM, SK, i, a0, a1, a2):
    """Holding margin min over the stuck set of b_w - |h_w|, h = H_S a_free (+1e300 for an
    empty set) [N m]; kernel._margin_simple."""
    mg = 1e300
    for w in range(4):
        h = HM[3 * w, i] * a0 + HM[3 * w + 1, i] * a1 + HM[3 * w + 2, i] * a2
        m_w = P[K.PRF0 + w, i] - abs(h)  # loaded unconditionally (vectoriser)
        mg = min(mg, m_w) if SK[w, i] > 0.5 else mg
    return mg


@nb.njit(cache=True, error_model="numpy", nogil=True, fastmath=True)
def _vector_step_held(n, dt, P, S, C, Sn, MA, MB, MC, flag, SK, PM, HM, MODE):
    """:func:`_vector_step` for a block in which some vehicles have wheels held at rest:
    each vehicle steps in its mode (stuck set MODE[i], tables SK, PM, HM loaded by the
    caller), and is flagged for the scalar kernel unless that mode holds through the step
    exactly as :func:`.kernel._step_one_mode` requires: the wheels at rest at the start are
    the stuck set, its holding margin is met at the start and the end, and the other wheels
    keep rolling with one sign."""
    h = 0.5 * dt
    w6 = dt / 6.0
    for i in range(n):
        vx = S[3, i]
        vy = S[4, i]
        om = S[5, i]
        c0 = C[i]
        s0 = Sn[i]
        g0, g1, g2 = _g(P, i, MA[0, i], MA[1, i], MA[2, i], MA[3, i])
        f0, f1, f2, ua, ka, ra = _acc_held(P, i, vx, vy, om, g0, g1, g2, SK)
        ma = _margin(P, HM, SK, i, f0, f1, f2)
        a3, a4, a5 = _project(PM, i, f0, f1, f2)
        a0 = vx * c0 - vy * s0
        a1 = vx * s0 + vy * c0
        g0, g1, g2 = _g(P, i, MB[0, i], MB[1, i], MB[2, i], MB[3, i])
        bvx = vx + h * a3
        bvy = vy + h * a4
        bom = om + h * a5
        cb, sb = K.rotate_taylor(c0, s0, h * om)
        f0, f1, f2, ub, kb, _ = _acc_held(P, i, bvx, bvy, bom, g0, g1, g2, SK)
        b3, b4, b5 = _project(PM, i, f0, f1, f2)
        b0 = bvx * cb - bvy * sb
        b1 = bvx * sb + bvy * cb
        cvx = vx + h * b3
        cvy = vy + h * b4
        com = om + h * b5
        cc, sc = K.rotate_taylor(c0, s0, h * bom)
        f0, f1, f2, uc, kc, _ = _acc_held(P, i, cvx, cvy, com, g0, g1, g2, SK)
        c3, c4, c5 = _project(PM, i, f0, f1, f2)
        cx0 = cvx * cc - cvy * sc
        cx1 = cvx * sc + cvy * cc
        g0, g1, g2 = _g(P, i, MC[0, i], MC[1, i], MC[2, i], MC[3, i])
        dvx = vx + dt * c3
        dvy = vy + dt * c4
        dom = om + dt * c5
        cd, sd = K.rotate_taylor(c0, s0, dt * com)
        f0, f1, f2, ud, kd, _ = _acc_held(P, i, dvx, dvy, dom, g0, g1, g2, SK)
        d3, d4, d5 = _project(PM, i, f0, f1, f2)
        e0 = dvx * cd - dvy * sd
        e1 = dvx * sd + dvy * cd
        dpsi = w6 * (om + 2.0 * bom + 2.0 * com + dom)
        S[0, i] += w6 * (a0 + 2.0 * b0 + 2.0 * cx0 + e0)
        S[1, i] += w6 * (a1 + 2.0 * b1 + 2.0 * cx1 + e1)
        S[2, i] += dpsi
        S[3, i] = vx + w6 * (a3 + 2.0 * b3 + 2.0 * c3 + d3)
        S[4, i] = vy + w6 * (a4 + 2.0 * b4 + 2.0 * c4 + d4)
        S[5, i] = om + w6 * (a5 + 2.0 * b5 + 2.0 * c5 + d5)
        cn, sn = K.rotate_taylor(c0, s0, dpsi)
        r = 1.5 - 0.5 * (cn * cn + sn * sn)
        C[i] = cn * r
        Sn[i] = sn * r
        # the end: the rolling wheels' speeds and the margin under the end torques (MC)
        f0, f1, f2, ue, ke, _ = _acc_held(P, i, S[3, i], S[4, i], S[5, i], g0, g1, g2, SK)
        me = _margin(P, HM, SK, i, f0, f1, f2)
        turn = max(abs(h * om), abs(h * bom), abs(dt * com), abs(dpsi))
        slow = min(min(min(ua, ub), min(uc, ud)), ue) <= K.VZERO
        turned = ka != kb or ka != kc or ka != kd or ka != ke
        other = ra != MODE[i] or min(ma, me) < 0.0
        flag[i] = slow or turned or other or turn > MAX_TURN_RAD


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _load_mode(row, S, i, SK, PM, HM, MODE):
    """Set vehicle i's mode tables from its state: the wheels at rest (|v| <= VZERO) as
    the stuck set when G_SS has full rank (SK, PM = P_S, HM = H_S from the row), MODE = -1
    (always the scalar kernel) for a redundant set."""
    m = 0
    for w in range(4):
        v = row[K.JR0 + 3 * w] * S[3, i] + row[K.JR0 + 3 * w + 1] * S[4, i]
        v += row[K.JR0 + 3 * w + 2] * S[5, i]
        if abs(v) <= K.VZERO:
            m |= 1 << w
    if m != 0 and row[K.SM0 + m] < 0.5:
        MODE[i] = -1.0
        return
    MODE[i] = m
    for w in range(4):
        SK[w, i] = 1.0 if (m >> w) & 1 else 0.0
    for j in range(9):
        PM[j, i] = row[K.PM0 + 9 * m + j] if m else (1.0 if j % 4 == 0 else 0.0)
    for j in range(12):
        HM[j, i] = row[K.HM0 + 12 * m + j] if m else 0.0


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _torques_block(t, knot_t, knot_m, lo, n, left, M):
    for i in range(n):
        M[0, i], M[1, i], M[2, i], M[3, i] = K._torques4_side(t, knot_t, knot_m, lo + i, left)


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _run_block(lo, hi, state0, t0, dt, n_steps, record_every, knot_t, knot_m, params, out, stuck):
    n = hi - lo
    P = np.ascontiguousarray(params[lo:hi, :VECTOR_FIELDS].T)
    S = np.ascontiguousarray(state0[lo:hi].T)
    C = np.cos(S[2])
    Sn = np.sin(S[2])
    S0 = np.empty((6, n))
    MA = np.empty((4, n))
    MB = np.empty((4, n))
    MC = np.empty((4, n))
    flag = np.zeros(n, dtype=np.bool_)
    held = np.zeros(n, dtype=np.bool_)
    SK = np.zeros((4, n))
    PM = np.zeros((9, n))
    HM = np.zeros((12, n))
    MODE = np.zeros(n)
    for i in range(n):
        _load_mode(params[lo + i], S, i, SK, PM, HM, MODE)
    s_one = np.empty(6)
    nxt = np.empty(6)
    varying = knot_t.shape[0] > 1
    _torques_block(t0, knot_t, knot_m, lo, n, False, MA)
    MB[:] = MA
    MC[:] = MA
    for i in range(n):
        for j in range(6):
            out[0, lo + i, j] = S[j, i]
    rec = 1
    count = 0
    for step in range(n_steps):
        t = t0 + step * dt
        if varying:
            _torques_block(t, knot_t, knot_m, lo, n, False, MA)
            _torques_block(t + 0.5 * dt, knot_t, knot_m, lo, n, False, MB)
            _torques_block(t + dt, knot_t, knot_m, lo, n, True, MC)
        S0[:] = S
        if np.any(MODE != 0.0):  # a vehicle with a wheel at rest: the held modes' loop
            _vector_step_held(n, dt, P, S, C, Sn, MA, MB, MC, flag, SK, PM, HM, MODE)
        else:
            _vector_step(n, dt, P, S, C, Sn, MA, MB, MC, flag)
        for i in range(n):
            held[i] = False
            if flag[i]:  # redo with the scalar kernel (events, redundant sets, fast turns)
                for j in range(6):
                    s_one[j] = S0[j, i]
                held[i] = K.rk4_step_events(
                    s_one, t, dt, knot_t, knot_m, lo + i, params[lo + i], nxt
                )[1]
                for j in range(6):
                    S[j, i] = nxt[j]
                C[i] = math.cos(nxt[2])
                Sn[i] = math.sin(nxt[2])
                _load_mode(params[lo + i], S, i, SK, PM, HM, MODE)
        count += 1
        if count == record_every:
            count = 0
            for i in range(n):
                for j in range(6):
                    out[rec, lo + i, j] = S[j, i]
                stuck[rec - 1, lo + i] = held[i]
            rec += 1


@nb.njit(cache=True, parallel=True, error_model="numpy", nogil=True)
def rk4_batch_blocked(state0, t0, dt, n_steps, record_every, knot_t, knot_m, params, out, stuck):
    """As :func:`.kernel.rk4_batch_parallel` (same arguments and outputs), for large
    batches: threads over blocks of :data:`BLOCK` vehicles, SIMD within a block."""
    n = state0.shape[0]
    nb_ = (n + BLOCK - 1) // BLOCK
    for b in nb.prange(nb_):
        lo = b * BLOCK
        hi = min(n, lo + BLOCK)
        _run_block(
            lo, hi, state0, t0, dt, n_steps, record_every, knot_t, knot_m, params, out, stuck
        )
