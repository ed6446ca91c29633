"""Blocked, SIMD-friendly RK4 for large batches (same equations as :mod:`.kernel`).

The scalar kernel integrates one vehicle at a time; its step is bound by latency (one long
chain of dependent floating-point operations). Here a block of vehicles advances one step
together: the loop over the block's vehicles has no branches and no calls, so the compiler
vectorises it (AVX: 4 vehicles per instruction), and the block's parameters, stored
transposed (parameter-major), stay in cache for all steps.

Wheels held at rest stay in the vector loop: each vehicle's current stuck set S (the
wheels at rest) has its tables P_S, H_S (:mod:`.kernel`) copied into the block when S
changes, and such vehicles run :func:`_vector_step_held`, the scalar kernel's fixed-mode
step with the holding margin tested at the start and the end. A block keeps its vehicles
with every wheel rolling in its first slots and the others after them (reordered when a
mode changes), so that each loop runs over its own vehicles only. What the vector loops
leave out they hand back to the scalar :func:`.kernel.rk4_step_events`:

* a vehicle whose mode changes in the step: a rolling wheel at or through zero speed
  (|v| <= VZERO at a stage or at the end, or a sign change between them), a stuck wheel
  whose holding margin is not met, a wheel at rest that is not in the loaded stuck set;
* a redundant stuck set (G_SS singular, e.g. all four wheels: the vehicle held at rest);
* a vehicle turning faster than the small-angle rotation covers (|omega dt| > 0.3 rad).

cos/sin of the heading are carried as state and advanced by the step's rotation (the same
Taylor series, :func:`.kernel.rotate_taylor`), renormalised every step, so that no
library call sits in the vector loop. Results agree with the scalar kernel to rounding,
not bitwise: ~1e-12 relative over 10^4 steps on the tested cases, and 7e-16 m/s in twist
on the benchmark's 1,024 vehicles from rest (2 s; stuck flags identical). That case used
to differ by up to 2e-7 m/s on vehicles breaking loose: the rounding-level difference of
the vector path had made some event steps of the scalar kernel chatter through their
event limit and not others (:func:`.kernel._past_event`).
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

# What makes the loop over a block's vehicles vectorise (checked in the assembly: packed
# ymm arithmetic, vectorisation width 4): each block keeps three flat buffers of rows of
# BLOCK values (row r, vehicle i at r * BLOCK + i): the parameters Q and the working set W,
# which the step only reads, and its results O, which it only writes; indices are unsigned
# (_at: no negative-index wraparound select, which made the access pattern opaque to the
# vectoriser); the per-wheel terms are four calls, not a nested loop; min/max are selects
# (the builtins are calls when the vectoriser runs). With one 2-D array per quantity,
# updated in place, the loop compiled to scalar code (too many run-time alias checks).
_RS = 0  # state, 6 rows
_RC = _RS + 6  # cos of the heading
_RSN = _RC + 1  # sin of the heading
_RMA = _RSN + 1  # torques at t, t + dt/2, t + dt: 4 rows each
_RMB = _RMA + 4
_RMC = _RMB + 4
_RSK = _RMC + 4  # stuck-set indicator, 4 rows
_RPM = _RSK + 4  # P_S, 9 rows
_RHM = _RPM + 9  # H_S, 12 rows
_RMODE = _RHM + 12  # stuck-set code (-1: always the scalar kernel)
_ROWS = _RMODE + 1
# Rows of O: the new state, its cos/sin, the flag.
_OS = 0
_OC = 6
_OSN = 7
_OFLAG = 8  # 1.0: the scalar kernel redoes the vehicle's step
_OROWS = 9
#: Rows of G, the drive terms B M + a_ext at t, t + dt/2, t + dt (3 rows each).
_GROWS = 9


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True, fastmath=True)
def _at(row, i):
    """Index of vehicle i (unsigned) in a row of a block buffer. Unsigned, so that numba
    emits no negative-index wraparound select: that select hides the access pattern from
    the compiler's vectoriser ("unsafe indirect dependence")."""
    return nb.uint64(row * BLOCK) + i


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True, fastmath=True)
def _fmin(a, b):
    """min(a, b) as a select, inlined in numba's IR (the builtin is a call when the
    vectoriser runs, and a call stops it)."""
    return a if a < b else b


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True, fastmath=True)
def _fmax(a, b):
    """max(a, b) as a select (see :func:`_fmin`)."""
    return a if a > b else b


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True, fastmath=True)
def _wheel_speed(Q, W, i, w, vx, vy, om):
    """Rolling speed of wheel w of vehicle i of the block at the body twist [m/s]."""
    return (
        Q[_at((K.JR0 + 3 * w), i)] * vx
        + Q[_at((K.JR0 + 3 * w + 1), i)] * vy
        + Q[_at((K.JR0 + 3 * w + 2), i)] * om
    )


# The per-wheel terms are written as one function called four times with the wheel index
# a constant, not as a `for w in range(4)` loop: a loop nested in the loop over vehicles
# keeps the compiler's vectoriser off that loop (it vectorises innermost loops only, and
# the wheel loop is unrolled only later).


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True, fastmath=True)
def _acc_wheel(Q, W, i, w, bit, vx, vy, om, a0, a1, a2, vmin, code):
    """Wheel w's rolling resistance taken from the body acceleration; vmin and the sign
    code updated (bit = 2**w)."""
    v = _wheel_speed(Q, W, i, w, vx, vy, om)
    fwd = v > 0.0
    sgn = 1.0 if fwd else -1.0
    q = rolling_moment_fast(Q[_at((K.PRK0 + w), i)], Q[_at((K.PRF0 + w), i)], v, sgn)
    return (
        a0 - Q[_at((K.BR0 + w), i)] * q,
        a1 - Q[_at((K.BR0 + 4 + w), i)] * q,
        a2 - Q[_at((K.BR0 + 8 + w), i)] * q,
        _fmin(vmin, abs(v)),
        code + (bit if fwd else 0.0),
    )


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True, fastmath=True)
def _code_wheel(Q, W, i, w, bit, vx, vy, om, vmin, code):
    """vmin and the sign code updated with wheel w (as :func:`_acc_wheel`)."""
    v = _wheel_speed(Q, W, i, w, vx, vy, om)
    return _fmin(vmin, abs(v)), code + (bit if v > 0.0 else 0.0)


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True, fastmath=True)
def _held_wheel(Q, W, i, w, bit, vx, vy, om, a0, a1, a2, vmin, code, rest):
    """:func:`_acc_wheel` for a block with stuck sets: a held wheel (row SK) carries no
    resistance and leaves vmin and the sign code alone; rest gets bit if |v| <= VZERO."""
    v = _wheel_speed(Q, W, i, w, vx, vy, om)
    fwd = v > 0.0
    sgn = 1.0 if fwd else -1.0
    # selects, not arithmetic masks (fastmath may reassociate x + 0 * 1e300), with
    # every load outside them (a load under a condition stops the vectoriser)
    held = W[_at((_RSK + w), i)] > 0.5
    q_roll = rolling_moment_fast(Q[_at((K.PRK0 + w), i)], Q[_at((K.PRF0 + w), i)], v, sgn)
    q = 0.0 if held else q_roll
    return (
        a0 - Q[_at((K.BR0 + w), i)] * q,
        a1 - Q[_at((K.BR0 + 4 + w), i)] * q,
        a2 - Q[_at((K.BR0 + 8 + w), i)] * q,
        vmin if held else _fmin(vmin, abs(v)),
        code + (bit if (fwd & (not held)) else 0.0),
        rest + (bit if abs(v) <= K.VZERO else 0.0),
    )


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True, fastmath=True)
def _margin_wheel(Q, W, i, w, a0, a1, a2, mg):
    """mg updated with wheel w's holding margin b_w - |h_w| if w is in the stuck set."""
    h = (
        W[_at((_RHM + 3 * w), i)] * a0
        + W[_at((_RHM + 3 * w + 1), i)] * a1
        + W[_at((_RHM + 3 * w + 2), i)] * a2
    )
    m_w = Q[_at((K.PRF0 + w), i)] - abs(h)  # loaded unconditionally (vectoriser)
    return _fmin(mg, m_w) if W[_at((_RSK + w), i)] > 0.5 else mg


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True, fastmath=True)
def _acc(Q, W, i, vx, vy, om, g0, g1, g2):
    """Body acceleration of vehicle i of the block while every wheel rolls (Coulomb sign
    sign(v)), the smallest rolling speed |v| and a code of the four signs (bit i: wheel
    i + 1 rolls forward). Same equation as kernel._acc_mode with no stuck wheel."""
    a0 = om * (vy * Q[_at((K.CX0), i)] - vx * Q[_at((K.CY0), i)]) + g0
    a1 = om * (vy * Q[_at((K.CX0 + 1), i)] - vx * Q[_at((K.CY0 + 1), i)]) + g1
    a2 = om * (vy * Q[_at((K.CX0 + 2), i)] - vx * Q[_at((K.CY0 + 2), i)]) + g2
    a0, a1, a2, vmin, code = _acc_wheel(Q, W, i, 0, 1.0, vx, vy, om, a0, a1, a2, 1e300, 0.0)
    a0, a1, a2, vmin, code = _acc_wheel(Q, W, i, 1, 2.0, vx, vy, om, a0, a1, a2, vmin, code)
    a0, a1, a2, vmin, code = _acc_wheel(Q, W, i, 2, 4.0, vx, vy, om, a0, a1, a2, vmin, code)
    a0, a1, a2, vmin, code = _acc_wheel(Q, W, i, 3, 8.0, vx, vy, om, a0, a1, a2, vmin, code)
    return a0, a1, a2, vmin, code


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True, fastmath=True)
def _code(Q, W, i, vx, vy, om):
    """Smallest rolling speed and sign code (as :func:`_acc`) at a twist."""
    vmin, code = _code_wheel(Q, W, i, 0, 1.0, vx, vy, om, 1e300, 0.0)
    vmin, code = _code_wheel(Q, W, i, 1, 2.0, vx, vy, om, vmin, code)
    vmin, code = _code_wheel(Q, W, i, 2, 4.0, vx, vy, om, vmin, code)
    vmin, code = _code_wheel(Q, W, i, 3, 8.0, vx, vy, om, vmin, code)
    return vmin, code


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True, fastmath=True)
def _g(Q, W, i, row):
    """B M + a_ext of vehicle i of the block, M the four torques in rows row .. row + 3 of
    the working buffer (_RMA, _RMB, _RMC: at t, t + dt/2, t + dt); :func:`_drive_terms`
    stores it for the steps."""
    m0 = W[_at(row, i)]
    m1 = W[_at(row + 1, i)]
    m2 = W[_at(row + 2, i)]
    m3 = W[_at(row + 3, i)]
    g0 = (
        Q[_at((K.B0), i)] * m0
        + Q[_at((K.B0 + 1), i)] * m1
        + Q[_at((K.B0 + 2), i)] * m2
        + Q[_at((K.B0 + 3), i)] * m3
    )
    g1 = (
        Q[_at((K.B0 + 4), i)] * m0
        + Q[_at((K.B0 + 5), i)] * m1
        + Q[_at((K.B0 + 6), i)] * m2
        + Q[_at((K.B0 + 7), i)] * m3
    )
    g2 = (
        Q[_at((K.B0 + 8), i)] * m0
        + Q[_at((K.B0 + 9), i)] * m1
        + Q[_at((K.B0 + 10), i)] * m2
        + Q[_at((K.B0 + 11), i)] * m3
    )
    return (
        g0 + Q[_at((K.AE0), i)],
        g1 + Q[_at((K.AE0 + 1), i)],
        g2 + Q[_at((K.AE0 + 2), i)],
    )


@nb.njit(cache=True, error_model="numpy", nogil=True, fastmath=True)
def _drive_terms(n, Q, W, G):
    """The drive terms g = B M + a_ext of the block's first n slots at t, t + dt/2 and
    t + dt (torque rows _RMA, _RMB, _RMC of W) into rows 0-2, 3-5, 6-8 of G. Computed once
    per change of the torques (every step for a time-varying schedule, once for constant
    torques), not in each of the step's stages: the steps read them (about 10 % of the
    plain step's instructions were this product)."""
    for i in range(nb.uint64(n)):  # unsigned: see _at
        g0, g1, g2 = _g(Q, W, i, _RMA)
        G[_at(0, i)] = g0
        G[_at(1, i)] = g1
        G[_at(2, i)] = g2
        g0, g1, g2 = _g(Q, W, i, _RMB)
        G[_at(3, i)] = g0
        G[_at(4, i)] = g1
        G[_at(5, i)] = g2
        g0, g1, g2 = _g(Q, W, i, _RMC)
        G[_at(6, i)] = g0
        G[_at(7, i)] = g1
        G[_at(8, i)] = g2


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True, fastmath=True)
def _g_at(G, i, k):
    """The stored drive term of slot i at the step's time k (0: t, 1: t + dt/2, 2: t + dt)."""
    return G[_at(3 * k, i)], G[_at(3 * k + 1, i)], G[_at(3 * k + 2, i)]


@nb.njit(cache=True, error_model="numpy", nogil=True, fastmath=True)
def _vector_step(i0, n, dt, Q, W, G, O):
    """One RK4 step of the vehicles in slots i0..n-1 of a block: parameters Q, state and
    heading cos/sin in W (rows _RS.., see there), the drive terms at t, t + dt/2, t + dt in
    G (:func:`_drive_terms`); the new state, cos/sin and the flag (1.0 where the vector
    path does not apply: the caller redoes those vehicles with the scalar kernel) to O
    (rows _OS..). Q, W and G are only read, O only written."""
    h = 0.5 * dt
    w6 = dt / 6.0
    for i in range(nb.uint64(i0), nb.uint64(n)):  # unsigned: see _at
        vx = W[_at((_RS + 3), i)]
        vy = W[_at((_RS + 4), i)]
        om = W[_at((_RS + 5), i)]
        c0 = W[_at(_RC, i)]
        s0 = W[_at(_RSN, i)]
        g0, g1, g2 = _g_at(G, i, 0)
        a3, a4, a5, ua, ka = _acc(Q, W, i, vx, vy, om, g0, g1, g2)
        a0 = vx * c0 - vy * s0
        a1 = vx * s0 + vy * c0
        g0, g1, g2 = _g_at(G, i, 1)
        bvx = vx + h * a3
        bvy = vy + h * a4
        bom = om + h * a5
        cb, sb = K.rotate_taylor(c0, s0, h * om)
        b3, b4, b5, ub, kb = _acc(Q, W, i, bvx, bvy, bom, g0, g1, g2)
        b0 = bvx * cb - bvy * sb
        b1 = bvx * sb + bvy * cb
        cvx = vx + h * b3
        cvy = vy + h * b4
        com = om + h * b5
        cc, sc = K.rotate_taylor(c0, s0, h * bom)
        c3, c4, c5, uc, kc = _acc(Q, W, i, cvx, cvy, com, g0, g1, g2)
        cx0 = cvx * cc - cvy * sc
        cx1 = cvx * sc + cvy * cc
        g0, g1, g2 = _g_at(G, i, 2)
        dvx = vx + dt * c3
        dvy = vy + dt * c4
        dom = om + dt * c5
        cd, sd = K.rotate_taylor(c0, s0, dt * com)
        d3, d4, d5, ud, kd = _acc(Q, W, i, dvx, dvy, dom, g0, g1, g2)
        e0 = dvx * cd - dvy * sd
        e1 = dvx * sd + dvy * cd
        dpsi = w6 * (om + 2.0 * bom + 2.0 * com + dom)
        O[_at((_OS + 0), i)] = W[_at((_RS + 0), i)] + w6 * (a0 + 2.0 * b0 + 2.0 * cx0 + e0)
        O[_at((_OS + 1), i)] = W[_at((_RS + 1), i)] + w6 * (a1 + 2.0 * b1 + 2.0 * cx1 + e1)
        O[_at((_OS + 2), i)] = W[_at((_RS + 2), i)] + dpsi
        nvx = vx + w6 * (a3 + 2.0 * b3 + 2.0 * c3 + d3)
        nvy = vy + w6 * (a4 + 2.0 * b4 + 2.0 * c4 + d4)
        nom = om + w6 * (a5 + 2.0 * b5 + 2.0 * c5 + d5)
        O[_at((_OS + 3), i)] = nvx
        O[_at((_OS + 4), i)] = nvy
        O[_at((_OS + 5), i)] = nom
        cn, sn = K.rotate_taylor(c0, s0, dpsi)
        r = 1.5 - 0.5 * (cn * cn + sn * sn)  # one Newton step of 1/sqrt: keeps c^2 + s^2 = 1
        O[_at(_OC, i)] = cn * r
        O[_at(_OSN, i)] = sn * r
        ue, ke = _code(Q, W, i, nvx, nvy, nom)
        turn = _fmax(_fmax(abs(h * om), abs(h * bom)), _fmax(abs(dt * com), abs(dpsi)))
        # a wheel at or through zero speed: the scalar kernel's stick-slip events apply
        slow = _fmin(_fmin(_fmin(ua, ub), _fmin(uc, ud)), ue) <= K.VZERO
        # bitwise | on the comparisons, not `or`: no branch in the loop body
        turned = (ka != kb) | (ka != kc) | (ka != kd) | (ka != ke)
        O[_at(_OFLAG, i)] = 1.0 if (slow | turned | (turn > MAX_TURN_RAD)) else 0.0


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True, fastmath=True)
def _acc_held(Q, W, i, vx, vy, om, g0, g1, g2):
    """Free body acceleration of vehicle i of the block with the wheels of its stuck set
    (row SK of the block, 1.0 for a held wheel) carrying no resistance (kernel._afree), the
    smallest rolling speed of the other wheels, their sign code (as :func:`_acc`) and the
    code of the wheels at rest (bit w: |v_w| <= VZERO)."""
    a0 = om * (vy * Q[_at((K.CX0), i)] - vx * Q[_at((K.CY0), i)]) + g0
    a1 = om * (vy * Q[_at((K.CX0 + 1), i)] - vx * Q[_at((K.CY0 + 1), i)]) + g1
    a2 = om * (vy * Q[_at((K.CX0 + 2), i)] - vx * Q[_at((K.CY0 + 2), i)]) + g2
    a0, a1, a2, vmin, code, rest = _held_wheel(
        Q, W, i, 0, 1.0, vx, vy, om, a0, a1, a2, 1e300, 0.0, 0.0
    )
    a0, a1, a2, vmin, code, rest = _held_wheel(
        Q, W, i, 1, 2.0, vx, vy, om, a0, a1, a2, vmin, code, rest
    )
    a0, a1, a2, vmin, code, rest = _held_wheel(
        Q, W, i, 2, 4.0, vx, vy, om, a0, a1, a2, vmin, code, rest
    )
    a0, a1, a2, vmin, code, rest = _held_wheel(
        Q, W, i, 3, 8.0, vx, vy, om, a0, a1, a2, vmin, code, rest
    )
    return a0, a1, a2, vmin, code, rest


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True, fastmath=True)
def _project(Q, W, i, a0, a1, a2):
    """The held mode's body acceleration P_S a_free (rows PM: P_S row-major per vehicle)."""
    return (
        W[_at((_RPM + 0), i)] * a0 + W[_at((_RPM + 1), i)] * a1 + W[_at((_RPM + 2), i)] * a2,
        W[_at((_RPM + 3), i)] * a0 + W[_at((_RPM + 4), i)] * a1 + W[_at((_RPM + 5), i)] * a2,
        W[_at((_RPM + 6), i)] * a0 + W[_at((_RPM + 7), i)] * a1 + W[_at((_RPM + 8), i)] * a2,
    )


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True, fastmath=True)
def _margin(Q, W, i, a0, a1, a2):
    """Holding margin min over the stuck set of b_w - |h_w|, h = H_S a_free (+1e300 for an
    empty set) [N m]; kernel._margin_simple."""
    mg = _margin_wheel(Q, W, i, 0, a0, a1, a2, 1e300)
    mg = _margin_wheel(Q, W, i, 1, a0, a1, a2, mg)
    mg = _margin_wheel(Q, W, i, 2, a0, a1, a2, mg)
    mg = _margin_wheel(Q, W, i, 3, a0, a1, a2, mg)
    return mg


@nb.njit(cache=True, error_model="numpy", nogil=True, fastmath=True)
def _vector_step_held(i0, n, dt, Q, W, G, O):
    """:func:`_vector_step` for the vehicles of a block that have wheels held at rest (or
    take the scalar kernel always: MODE -1; the caller keeps them in the block's last
    slots, i0..n-1): each vehicle steps in its mode (stuck set W[_at(_RMODE, i)], tables
    SK, PM, HM loaded by the caller), and is flagged for the scalar kernel unless that mode
    holds through the step exactly as :func:`.kernel._step_one_mode` requires: the wheels
    at rest at the start are the stuck set, its holding margin is met at the start and the
    end, and the other wheels keep rolling with one sign."""
    h = 0.5 * dt
    w6 = dt / 6.0
    for i in range(nb.uint64(i0), nb.uint64(n)):  # unsigned: see _at
        vx = W[_at((_RS + 3), i)]
        vy = W[_at((_RS + 4), i)]
        om = W[_at((_RS + 5), i)]
        c0 = W[_at(_RC, i)]
        s0 = W[_at(_RSN, i)]
        g0, g1, g2 = _g_at(G, i, 0)
        f0, f1, f2, ua, ka, ra = _acc_held(Q, W, i, vx, vy, om, g0, g1, g2)
        ma = _margin(Q, W, i, f0, f1, f2)
        a3, a4, a5 = _project(Q, W, i, f0, f1, f2)
        a0 = vx * c0 - vy * s0
        a1 = vx * s0 + vy * c0
        g0, g1, g2 = _g_at(G, i, 1)
        bvx = vx + h * a3
        bvy = vy + h * a4
        bom = om + h * a5
        cb, sb = K.rotate_taylor(c0, s0, h * om)
        f0, f1, f2, ub, kb, _ = _acc_held(Q, W, i, bvx, bvy, bom, g0, g1, g2)
        b3, b4, b5 = _project(Q, W, i, f0, f1, f2)
        b0 = bvx * cb - bvy * sb
        b1 = bvx * sb + bvy * cb
        cvx = vx + h * b3
        cvy = vy + h * b4
        com = om + h * b5
        cc, sc = K.rotate_taylor(c0, s0, h * bom)
        f0, f1, f2, uc, kc, _ = _acc_held(Q, W, i, cvx, cvy, com, g0, g1, g2)
        c3, c4, c5 = _project(Q, W, i, f0, f1, f2)
        cx0 = cvx * cc - cvy * sc
        cx1 = cvx * sc + cvy * cc
        g0, g1, g2 = _g_at(G, i, 2)
        dvx = vx + dt * c3
        dvy = vy + dt * c4
        dom = om + dt * c5
        cd, sd = K.rotate_taylor(c0, s0, dt * com)
        f0, f1, f2, ud, kd, _ = _acc_held(Q, W, i, dvx, dvy, dom, g0, g1, g2)
        d3, d4, d5 = _project(Q, W, i, f0, f1, f2)
        e0 = dvx * cd - dvy * sd
        e1 = dvx * sd + dvy * cd
        dpsi = w6 * (om + 2.0 * bom + 2.0 * com + dom)
        O[_at((_OS + 0), i)] = W[_at((_RS + 0), i)] + w6 * (a0 + 2.0 * b0 + 2.0 * cx0 + e0)
        O[_at((_OS + 1), i)] = W[_at((_RS + 1), i)] + w6 * (a1 + 2.0 * b1 + 2.0 * cx1 + e1)
        O[_at((_OS + 2), i)] = W[_at((_RS + 2), i)] + dpsi
        nvx = vx + w6 * (a3 + 2.0 * b3 + 2.0 * c3 + d3)
        nvy = vy + w6 * (a4 + 2.0 * b4 + 2.0 * c4 + d4)
        nom = om + w6 * (a5 + 2.0 * b5 + 2.0 * c5 + d5)
        O[_at((_OS + 3), i)] = nvx
        O[_at((_OS + 4), i)] = nvy
        O[_at((_OS + 5), i)] = nom
        cn, sn = K.rotate_taylor(c0, s0, dpsi)
        r = 1.5 - 0.5 * (cn * cn + sn * sn)
        O[_at(_OC, i)] = cn * r
        O[_at(_OSN, i)] = sn * r
        # the end: the rolling wheels' speeds and the margin under the end torques (MC)
        f0, f1, f2, ue, ke, _ = _acc_held(
            Q,
            W,
            i,
            nvx,
            nvy,
            nom,
            g0,
            g1,
            g2,
        )
        me = _margin(Q, W, i, f0, f1, f2)
        turn = _fmax(_fmax(abs(h * om), abs(h * bom)), _fmax(abs(dt * com), abs(dpsi)))
        slow = _fmin(_fmin(_fmin(ua, ub), _fmin(uc, ud)), ue) <= K.VZERO
        turned = (ka != kb) | (ka != kc) | (ka != kd) | (ka != ke)
        other = (ra != W[_at(_RMODE, i)]) | (_fmin(ma, me) < 0.0)
        O[_at(_OFLAG, i)] = 1.0 if (slow | turned | other | (turn > MAX_TURN_RAD)) else 0.0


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
def _torques_block(t, knot_t, knot_m, lo, perm, n, left, M):
    """The torques at t of the block's slots (slot i: vehicle lo + perm[i]) into M (4, n)."""
    sched = K.schedule(knot_t, knot_m)
    for i in range(n):
        M[0, i], M[1, i], M[2, i], M[3, i] = K._torques4_side(t, sched, lo + perm[i], left)


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _swap(a, b, W2, G2, P, perm, held):
    """Exchange the vehicles of slots a and b of a block: their working set, drive terms,
    parameters, vehicle offset and held flag."""
    for r in range(W2.shape[0]):
        W2[r, a], W2[r, b] = W2[r, b], W2[r, a]
    for r in range(G2.shape[0]):
        G2[r, a], G2[r, b] = G2[r, b], G2[r, a]
    for r in range(P.shape[0]):
        P[r, a], P[r, b] = P[r, b], P[r, a]
    perm[a], perm[b] = perm[b], perm[a]
    held[a], held[b] = held[b], held[a]


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _partition(MODE, n, W2, G2, P, perm, held):
    """Reorder the block's slots so that the vehicles with every wheel rolling (MODE 0)
    come first; returns their number. The rest (a stuck set loaded, or MODE -1) step with
    :func:`_vector_step_held`, which costs about twice the plain loop: in a block of 64
    vehicles one with a wheel at rest used to put the whole block through it. MODE changes
    only where the scalar kernel redid a step, so this runs only then."""
    a = 0
    b = n - 1
    while True:
        while a <= b and MODE[a] == 0.0:
            a += 1
        while a <= b and MODE[b] != 0.0:
            b -= 1
        if a >= b:
            return a
        _swap(a, b, W2, G2, P, perm, held)


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _run_block(lo, hi, state0, t0, dt, n_steps, record_every, knot_t, knot_m, params, out, stuck):
    """Vehicles lo..hi-1 as one block (module docstring). Slot i of the block's buffers
    holds vehicle lo + perm[i]: the vehicles with every wheel rolling take the first
    n_roll slots (the plain vector loop), the others the rest (:func:`_partition`)."""
    n = hi - lo
    W = np.zeros(_ROWS * BLOCK)  # the block's working set (see _RS..)
    W2 = W.reshape((_ROWS, BLOCK))  # the same memory as rows; views of it below
    Q = np.zeros(VECTOR_FIELDS * BLOCK)  # the block's parameters, parameter-major
    P = Q.reshape((VECTOR_FIELDS, BLOCK))
    S = W2[_RS:_RC]
    C = W2[_RC]
    Sn = W2[_RSN]
    MA = W2[_RMA:_RMB]
    MB = W2[_RMB:_RMC]
    MC = W2[_RMC:_RSK]
    G = np.zeros(_GROWS * BLOCK)  # the drive terms (_drive_terms)
    G2 = G.reshape((_GROWS, BLOCK))
    O = np.zeros(_OROWS * BLOCK)  # the step's results (see _OS..)
    O2 = O.reshape((_OROWS, BLOCK))
    flag = O2[_OFLAG]
    SK = W2[_RSK:_RPM]
    PM = W2[_RPM:_RHM]
    HM = W2[_RHM:_RMODE]
    MODE = W2[_RMODE]
    perm = np.arange(n)  # slot -> vehicle offset in the block
    for i in range(n):
        for j in range(VECTOR_FIELDS):
            P[j, i] = params[lo + i, j]
        for j in range(6):
            S[j, i] = state0[lo + i, j]
        C[i] = math.cos(S[2, i])
        Sn[i] = math.sin(S[2, i])
    held = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        _load_mode(params[lo + i], S, i, SK, PM, HM, MODE)
    s_one = np.empty(6)
    nxt = np.empty(6)
    varying = knot_t.shape[0] > 1
    # the side as bool variables, not literals: one specialisation of _torques_block
    right = np.bool_(False)
    left = np.bool_(True)
    _torques_block(t0, knot_t, knot_m, lo, perm, n, right, MA)
    MB[:] = MA
    MC[:] = MA
    _drive_terms(n, Q, W, G)
    for i in range(n):
        for j in range(6):
            out[0, lo + i, j] = S[j, i]
    n_roll = _partition(MODE, n, W2, G2, P, perm, held)
    rec = 1
    count = 0
    redo = np.empty(n, dtype=np.int64)  # this step's slots for the scalar kernel
    for step in range(n_steps):
        t = t0 + step * dt
        if varying:
            _torques_block(t, knot_t, knot_m, lo, perm, n, right, MA)
            _torques_block(t + 0.5 * dt, knot_t, knot_m, lo, perm, n, right, MB)
            _torques_block(t + dt, knot_t, knot_m, lo, perm, n, left, MC)
            _drive_terms(n, Q, W, G)
        # the plain loop over whole vectors of 4 only: its up to 3 last vehicles join the
        # held loop, which steps a vehicle with no wheel at rest exactly as the plain one
        # does (MODE 0: no stuck wheel, P_S = I, H_S = 0), so that neither loop ends in a
        # scalar remainder (a vehicle there costs about 3 in the vector loop)
        n_plain = n_roll - n_roll % 4 if n_roll < n else n_roll
        if n_plain > 0:
            _vector_step(0, n_plain, dt, Q, W, G, O)
        if n_plain < n:  # vehicles with a wheel at rest: the held modes' loop
            _vector_step_held(n_plain, n, dt, Q, W, G, O)
        n_redo = 0
        for i in range(n):
            if flag[i] > 0.5:
                redo[n_redo] = i
                n_redo += 1
        # the flagged vehicles redone by the scalar kernel (events, redundant sets, fast
        # turns) from the step's start, their results written over the vector loop's in O
        for r in range(n_redo):
            i = redo[r]
            k = lo + perm[i]
            for j in range(6):
                s_one[j] = S[j, i]
            res = K.rk4_step_events(s_one, t, dt, knot_t, knot_m, k, params[k], nxt)
            held[i] = res[1]
            for j in range(6):
                O2[_OS + j, i] = nxt[j]
            O2[_OC, i] = math.cos(nxt[2])
            O2[_OSN, i] = math.sin(nxt[2])
        # every vehicle's new state in one copy of whole rows (a vectorised loop: no test
        # per vehicle); element loops, not slice assignments, which would compile numba's
        # shape-mismatch error path as well (as in the tracking loop)
        for j in range(6):
            for i in range(n):
                S[j, i] = O2[_OS + j, i]
        for i in range(n):
            C[i] = O2[_OC, i]
            Sn[i] = O2[_OSN, i]
        for r in range(n_redo):
            _load_mode(params[lo + perm[redo[r]]], S, redo[r], SK, PM, HM, MODE)
        count += 1
        if count == record_every:
            count = 0
            for i in range(n):
                k = lo + perm[i]
                for j in range(6):
                    out[rec, k, j] = S[j, i]
                stuck[rec - 1, k] = held[i]
            rec += 1
        for r in range(n_redo):
            held[redo[r]] = False
        if n_redo:  # a mode changed only here: the slots reordered after the records
            n_roll = _partition(MODE, n, W2, G2, P, perm, held)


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
