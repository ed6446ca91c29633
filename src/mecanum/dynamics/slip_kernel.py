"""Compiled hot path of the model ``slip``: right-hand side, implicit step, batch integrator.

State of a vehicle (10): z = (X, Y, psi, vx, vy, omega, w_1..w_4), w_i = phi_dot_i [rad/s].
Parameters: one row per vehicle, laid out in :mod:`.slip_params`.

Contact kinematics (body frame B, README "Conventions"). Wheel i at (x_i, y_i), radius R_i,
roller axis gamma_i = (c_i, s'_i) = (cos delta_i, s_i sin delta_i) and the direction across
it n_i = (-s'_i, c_i). The wheel centre moves at u_i = (vx - omega y_i, vy + omega x_i); the
contact point of a wheel spinning at w_i, relative to the floor, at

    u_i - R_i w_i e_x = (vx - omega y_i - R_i w_i, vy + omega x_i)

plus the roller's own spin, which is along n_i. Hence

    v_s,i = gamma_i . (u_i - R_i w_i e_x)     slip velocity along the roller axis,
    v_r,i = n_i     . (u_i - R_i w_i e_x)     rolling speed of the roller on the floor.

Floor forces on wheel i: the roller losses F_n,i = -(b_i v_r,i + f_i tanh(v_r,i / v_rc))
along n_i, and F_g,i = -G_i tanh(v_s,i / v_c) along gamma_i (regularised Coulomb, see
:mod:`.slip`), with G_i the adhesion ellipse's room along gamma_i beside F_n,i (F_max,i for
lossless rollers), so that the total force stays inside the ellipse. In B:
F_x = c F_g - s' F_n, F_y = s' F_g + c F_n.

Equations of motion (Newton-Euler in B, massless rollers, the motor torque's reaction acts
about the axle and so not in the plane):

    m (vx' - omega vy) = sum F_x,i
    m (vy' + omega vx) = sum F_y,i
    I_C omega'         = sum (x_i F_y,i - y_i F_x,i)
    J1_i w_i'          = M_i - M_res,i - R_i F_x,i
    M_res,i = K P_i R_i^2 w_i + F0 P_i R_i sgn(w_i)           (project's law, v = R w)

with the set-valued sign: a wheel at w_i = 0 stays there while |M_i - R_i F_x,i| <= F0 P_i R_i.
Equivalently, with G, H the rows of d v_s / dz and d v_r / dz, the generalised floor force on
the velocities is G^T F_g + H^T F_n (its power F_g v_s + F_n v_r <= 0 is the slip and roller
dissipation).

Scheme (:func:`slip_step`): the friction law is stiff (dF/dv_s = F_max / v_c ~ 6e3 N s/m;
with J1 / R^2 the wheel's slip mode has a rate ~ 1.4e4 1/s, 14 / dt at 1 ms), so the step is
implicit in the velocities z = (vx, vy, omega, w_1..4): BDF2,

    (3/2 M + dt A) z+ = M (2 z_n - z_(n-1) / 2) + dt (M_motor - E F0 P R sigma)

after a backward-Euler step (M + dt A) z+ = M z_n + ... at the start and after every event
(a wheel stopping or breaking away, a contact changing its force model): BDF2 is L-stable
and second order, backward Euler L-stable and first order. Here

    A = G^T D_g G + H^T D_n H + diag(K P R^2) - Coriolis skew at omega*

with D_g = F_g(v_s) / v_s and D_n = F_n(v_r) / v_r the secant (frozen-coefficient) slopes
at the extrapolated state z* = 2 z_n - z_(n-1) (z_n for backward Euler): each force is a
linear damper evaluated at the end of the step (a Picard linearisation, exact to the order
of the method at the extrapolated point). The secant, unlike the tangent, never falls
below the force's own ratio, so a wheel sliding at the saturated force cannot overshoot
through the steep part of the law (the tangent is ~0 there and would chatter between
+F_max and -F_max). The Coulomb rolling resistance is exact: sigma_i in Sgn(w_i+) solved
per step as a 4-variable complementarity problem by an active-set iteration (a wheel stuck
at w = 0 is held while its holding moment lies inside F0 P R, released when it reaches it;
a rolling wheel that would cross zero stops at zero). The linear algebra uses the block
structure (the wheel block of A is diagonal): a 3 x 3 Schur complement. The pose follows
by the trapezoid rule on the world-frame velocity. Errors: see tests/test_slip.py and
docs/slip.md.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .integrate import THREADED_MIN_BATCH, announce_compile, call_batch_kernel
from .kernel import _torques4_side, rotate_small, schedule
from .pointers import data_pointer
from .slip_params import (
    PB,
    PC,
    PEA,
    PEB,
    PED,
    PEIA,
    PFM,
    PIC,
    PJ,
    PKW,
    PMASS,
    PR,
    PRC,
    PRV,
    PS,
    PVC,
    PVR,
    PX,
    PY,
    SLIP_STATE_DIM,
)

#: Number of per-wheel quantities of :func:`wheel_terms`.
WHEEL_TERMS = 11

#: Active-set iterations allowed per step for the wheels' Coulomb law (our choice; the
#: iteration typically ends after one or two: at most one change per wheel and step).
MAX_ACTIVE_SET_ITERATIONS = 24

# workspace layout of :func:`slip_step` (floats)
_CB = 0  # coupling column A_bw[:, i], 4 x 3
_D = 12  # wheel diagonal of A (4)
_RW = 16  # wheel right-hand side J1 w + dt M (4)
_Q = 20  # S^-1 cb_i / d_i, 4 x 3
_A = 32  # unconstrained end rates (4)
_WB = 36  # Wb = W diag(dt F0 P R), 4 x 4
_SG = 52  # sigma (4)
_ST = 56  # stuck flags (4)
_HB = 60  # dt F0 P R (4)
_SM = 64  # small system 4 x 5
_IX = 84  # indices of stuck wheels (4)
_HG = 88  # dt x secant slope of the contact force (4)
_FG = 92  # constant contact force of a sliding wheel (4)
_HN = 96  # dt x slope of the roller loss force (4)
_HC = 100  # dt x secant slope of its Coulomb part (4)
_FN = 104  # constant roller loss force (4)
_VS = 108  # v_s at the start of the step (4)
_VR = 112  # v_r at the start of the step (4)
_GM = 116  # bound of the contact force along the roller axis for the step (4)
_HOK = 120  # 1.0 once _HPSI, _HCOS, _HSIN hold the heading and its cos, sin
_HPSI = 121
_HCOS = 122
_HSIN = 123
_ID = 124  # 1 / d_i (4)
_ALPHA = 128  # 1 (backward Euler) or 3/2 (BDF2)
_ZOK = 129  # 1.0 if _ZP holds the previous step's start velocities and BDF2 may use them
_ZP = 130  # velocities at the start of the previous step (7)
_MEM = 137  # memory term of the step (7)
_LIN = 144  # linearisation point of the step (7)
WORKSPACE_SIZE = 151

#: A contact sliding faster than this many velocity scales (tanh(5) = 1 - 9e-5) is treated
#: as sliding for the step: its force is the law's (flat) value at the start, no damper
#: (our choice; a constant force cannot chatter, and the law is flat there).
SLIDING_SCALES = 5.0


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _secant_tanh(fmax, v, inv_scale):
    """F(v) / v >= 0 for F = fmax tanh(v / scale); fmax / scale at v = 0."""
    x = v * inv_scale
    if abs(x) < 1e-4:
        return fmax * inv_scale * (1.0 - x * x * (1.0 / 3.0))
    return fmax * math.tanh(x) / v


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _contact(vx, vy, om, w, p, i):
    """(v_s, v_r) of wheel i: contact velocity along and across the roller axis [m/s]."""
    c = p[PC + i]
    sp = p[PS + i]
    rx = vx - om * p[PY + i] - p[PR + i] * w
    uy = vy + om * p[PX + i]
    return c * rx + sp * uy, -sp * rx + c * uy


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _roller_force(vr, p, i):
    """F_n: roller-loss force on wheel i across its roller axis [N] at roller speed vr."""
    fn = -p[PRV + i] * vr
    if p[PRC + i] > 0.0:
        fn -= p[PRC + i] * math.tanh(vr / p[PVR])
    return fn


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _bound(p, i, fn, vs):
    """Bound G of the contact force along the roller axis [N] while the force F_n acts
    across it: F_g gamma + F_n n on the adhesion ellipse (a G^2 + 2 b s G F_n + d F_n^2 = 1
    in the roller frame, s = sign(F_g) = -sign(v_s): the friction opposes the slip).
    G = F_max for F_n = 0; 0 if F_n alone fills the ellipse."""
    if fn == 0.0:
        return p[PFM + i]
    b = p[PEB + i]
    q = b * b * fn * fn - p[PEA + i] * (p[PED + i] * fn * fn - 1.0)
    if q <= 0.0:
        return 0.0
    bs = b * fn if vs > 0.0 else -b * fn
    return max(0.0, (bs + math.sqrt(q)) * p[PEIA + i])


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _floor_forces(vs, vr, p, i):
    """(F_g, F_n): floor force on wheel i along and across its roller axis [N]."""
    fn = _roller_force(vr, p, i)
    fg = -_bound(p, i, fn, vs) * math.tanh(vs / p[PVC])
    return fg, fn


@nb.njit(cache=True, error_model="numpy", nogil=True)
def wheel_terms(s, m, p, out):
    """Per-wheel quantities of one vehicle at state s (10,) under torques m (4,), written to
    ``out`` (4, WHEEL_TERMS): v_s, v_r, F_g, F_n, F_x, F_y [m/s, N], M_res [N m],
    w' [rad/s^2], stuck (1.0 / 0.0), the moment M - R F_x that holding the wheel needs
    [N m], the bound G of |F_g| beside F_n [N].

    M_res of a stuck wheel is that holding moment (it keeps w' = 0); of a rolling one the
    project's law K P R^2 w + F0 P R sgn(w); a wheel at w = 0 that its breakaway cannot hold
    gets sgn = sign(M - R F_x)."""
    vx = s[3]
    vy = s[4]
    om = s[5]
    for i in range(4):
        w = s[6 + i]
        vs, vr = _contact(vx, vy, om, w, p, i)
        fn = _roller_force(vr, p, i)
        g = _bound(p, i, fn, vs)
        fg = -g * math.tanh(vs / p[PVC])
        c = p[PC + i]
        sp = p[PS + i]
        fx = c * fg - sp * fn
        fy = sp * fg + c * fn
        hold = m[i] - p[PR + i] * fx
        b = p[PB + i]
        stuck = 0.0
        if w == 0.0:
            if abs(hold) <= b:
                mres = hold
                stuck = 1.0
            else:
                mres = b if hold > 0.0 else -b
        else:
            mres = p[PKW + i] * w + (b if w > 0.0 else -b)
        out[i, 0] = vs
        out[i, 1] = vr
        out[i, 2] = fg
        out[i, 3] = fn
        out[i, 4] = fx
        out[i, 5] = fy
        out[i, 6] = mres
        out[i, 7] = 0.0 if stuck > 0.0 else (m[i] - mres - p[PR + i] * fx) / p[PJ + i]
        out[i, 8] = stuck
        out[i, 9] = hold
        out[i, 10] = g


@nb.njit(cache=True, error_model="numpy", nogil=True)
def slip_deriv(s, m, p, ds, wt):
    """State derivative of one vehicle, ds = f(s, M) (10,), in place; ``wt`` is scratch
    (4, WHEEL_TERMS) that receives :func:`wheel_terms`."""
    wheel_terms(s, m, p, wt)
    fxs = 0.0
    fys = 0.0
    mz = 0.0
    for i in range(4):
        fxs += wt[i, 4]
        fys += wt[i, 5]
        mz += p[PX + i] * wt[i, 5] - p[PY + i] * wt[i, 4]
    vx = s[3]
    vy = s[4]
    om = s[5]
    c = math.cos(s[2])
    sn = math.sin(s[2])
    ds[0] = vx * c - vy * sn
    ds[1] = vx * sn + vy * c
    ds[2] = om
    ds[3] = om * vy + fxs / p[PMASS]
    ds[4] = -om * vx + fys / p[PMASS]
    ds[5] = mz / p[PIC]
    for i in range(4):
        ds[6 + i] = wt[i, 7]


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _solve_small(ws, n):
    """Solve the n x n system stored row-major with its right-hand side as column n in
    ws[_SM:_SM + 20] (rows of 5); Gaussian elimination with partial pivoting; the solution
    overwrites column n."""
    for col in range(n):
        piv = col
        big = abs(ws[_SM + 5 * col + col])
        for r in range(col + 1, n):
            v = abs(ws[_SM + 5 * r + col])
            if v > big:
                big = v
                piv = r
        if piv != col:
            for j in range(5):
                tmp = ws[_SM + 5 * col + j]
                ws[_SM + 5 * col + j] = ws[_SM + 5 * piv + j]
                ws[_SM + 5 * piv + j] = tmp
        d = ws[_SM + 5 * col + col]
        for r in range(col + 1, n):
            f = ws[_SM + 5 * r + col] / d
            if f != 0.0:
                for j in range(col, 5):
                    ws[_SM + 5 * r + j] -= f * ws[_SM + 5 * col + j]
    for col in range(n - 1, -1, -1):
        acc = ws[_SM + 5 * col + 4]
        for j in range(col + 1, n):
            acc -= ws[_SM + 5 * col + j] * ws[_SM + 5 * j + 4]
        ws[_SM + 5 * col + 4] = acc / ws[_SM + 5 * col + col]


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _active_set(s, ws):
    """Exact Coulomb rolling resistance of one step: sigma_i in Sgn(w_i+) with
    w+ = a - Wb sigma (a 4-variable complementarity problem), by an active-set iteration
    over the wheels held at zero. Reads a, Q, cb, d, dt F0 P R from ws; writes sigma and the
    stuck flags; returns the iterations used."""
    # end rates w+ = a - Wb sigma, Wb_ij = (delta_ij / d_i + cb_i . Q_j / d_i) dt F0 P_j R_j
    for i in range(4):
        inv = ws[_ID + i]
        c0 = ws[_CB + 3 * i]
        c1 = ws[_CB + 3 * i + 1]
        c2 = ws[_CB + 3 * i + 2]
        for j in range(4):
            wij = (c0 * ws[_Q + 3 * j] + c1 * ws[_Q + 3 * j + 1] + c2 * ws[_Q + 3 * j + 2]) * inv
            if i == j:
                wij += inv
            ws[_WB + 4 * i + j] = wij * ws[_HB + j]
    # active set over the stuck wheels
    for i in range(4):
        w = s[6 + i]
        ws[_ST + i] = 1.0 if (w == 0.0 and ws[_HB + i] > 0.0) else 0.0
        ws[_SG + i] = 0.0 if w == 0.0 else (1.0 if w > 0.0 else -1.0)
    iters = 0
    for _ in range(MAX_ACTIVE_SET_ITERATIONS):
        iters += 1
        ns = 0
        for i in range(4):
            if ws[_ST + i] > 0.0:
                ws[_IX + ns] = i
                ns += 1
        if ns > 0:
            for a in range(ns):
                ia = int(ws[_IX + a])
                rhs = ws[_A + ia]
                for j in range(4):
                    if ws[_ST + j] == 0.0:
                        rhs -= ws[_WB + 4 * ia + j] * ws[_SG + j]
                for b in range(ns):
                    ws[_SM + 5 * a + b] = ws[_WB + 4 * ia + int(ws[_IX + b])]
                ws[_SM + 5 * a + 4] = rhs
            _solve_small(ws, ns)
            for a in range(ns):
                ws[_SG + int(ws[_IX + a])] = ws[_SM + 5 * a + 4]
        changed = False
        for i in range(4):
            if ws[_ST + i] > 0.0:
                if abs(ws[_SG + i]) > 1.0 + 1e-12:  # cannot be held: it breaks away
                    ws[_ST + i] = 0.0
                    ws[_SG + i] = 1.0 if ws[_SG + i] > 0.0 else -1.0
                    changed = True
            elif ws[_HB + i] > 0.0:
                wp = ws[_A + i]
                for j in range(4):
                    wp -= ws[_WB + 4 * i + j] * ws[_SG + j]
                if wp * ws[_SG + i] < 0.0:  # would roll through zero: stops there
                    ws[_ST + i] = 1.0
                    changed = True
        if not changed:
            break
    return iters


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _solve_step(s, h, m0, m1, m2, m3, p, out, held, ws):
    """End velocities of one step (backward Euler, or BDF2: ws[_ALPHA] = 1 or 3/2 and the
    memory term ws[_MEM] = z_n or 2 z_n - z_(n-1) / 2) from the per-wheel force models in ws
    (_HG, _HN: dt times the damper slopes of the contact and roller forces; _FG, _FN: their
    constant parts, used for a wheel that slides out of the law's steep part during the
    step), with the exact Coulomb rolling resistance; writes out and held. Returns the
    number of active-set iterations."""
    mass = p[PMASS]
    ic = p[PIC]
    al = ws[_ALPHA]
    om = ws[_LIN + 2]
    # body block A_bb, with the Coriolis terms implicit in (vx, vy) at the step's omega
    a00 = al * mass
    a01 = -h * mass * om
    a02 = 0.0
    a10 = h * mass * om
    a11 = al * mass
    a12 = 0.0
    a20 = 0.0
    a21 = 0.0
    a22 = al * ic
    y0 = mass * ws[_MEM]
    y1 = mass * ws[_MEM + 1]
    y2 = ic * ws[_MEM + 2]
    for i in range(4):
        c = p[PC + i]
        sp = p[PS + i]
        x = p[PX + i]
        y = p[PY + i]
        rad = p[PR + i]
        j1 = p[PJ + i]
        hg = ws[_HG + i]
        hn = ws[_HN + i]
        g2 = sp * x - c * y
        gw = -rad * c
        e2 = sp * y + c * x
        ew = rad * sp
        a00 += hg * c * c + hn * sp * sp
        a01 += hg * c * sp - hn * sp * c
        a02 += hg * c * g2 - hn * sp * e2
        a10 += hg * sp * c - hn * c * sp
        a11 += hg * sp * sp + hn * c * c
        a12 += hg * sp * g2 + hn * c * e2
        a20 += hg * g2 * c - hn * e2 * sp
        a21 += hg * g2 * sp + hn * e2 * c
        a22 += hg * g2 * g2 + hn * e2 * e2
        ws[_CB + 3 * i] = hg * c * gw - hn * sp * ew
        ws[_CB + 3 * i + 1] = hg * sp * gw + hn * c * ew
        ws[_CB + 3 * i + 2] = hg * g2 * gw + hn * e2 * ew
        ws[_D + i] = al * j1 + hg * gw * gw + hn * ew * ew + h * p[PKW + i]
        ws[_ID + i] = 1.0 / ws[_D + i]
        mi = m0 if i == 0 else (m1 if i == 1 else (m2 if i == 2 else m3))
        fg = h * ws[_FG + i]
        fn = h * ws[_FN + i]
        ws[_RW + i] = j1 * ws[_MEM + 3 + i] + h * mi + fg * gw + fn * ew
        y0 += fg * c - fn * sp
        y1 += fg * sp + fn * c
        y2 += fg * g2 + fn * e2
        ws[_HB + i] = h * p[PB + i]
    # Schur complement on the body: S = A_bb - A_bw D^-1 A_wb, y = r_b - A_bw D^-1 r_w
    for i in range(4):
        inv = ws[_ID + i]
        c0 = ws[_CB + 3 * i]
        c1 = ws[_CB + 3 * i + 1]
        c2 = ws[_CB + 3 * i + 2]
        a00 -= c0 * c0 * inv
        a01 -= c0 * c1 * inv
        a02 -= c0 * c2 * inv
        a10 -= c1 * c0 * inv
        a11 -= c1 * c1 * inv
        a12 -= c1 * c2 * inv
        a20 -= c2 * c0 * inv
        a21 -= c2 * c1 * inv
        a22 -= c2 * c2 * inv
        rw = ws[_RW + i] * inv
        y0 -= c0 * rw
        y1 -= c1 * rw
        y2 -= c2 * rw
    # S^-1 by the adjugate (S = symmetric positive definite + a small skew part)
    i00 = a11 * a22 - a12 * a21
    i01 = a02 * a21 - a01 * a22
    i02 = a01 * a12 - a02 * a11
    i10 = a12 * a20 - a10 * a22
    i11 = a00 * a22 - a02 * a20
    i12 = a02 * a10 - a00 * a12
    i20 = a10 * a21 - a11 * a20
    i21 = a01 * a20 - a00 * a21
    i22 = a00 * a11 - a01 * a10
    idet = 1.0 / (a00 * i00 + a01 * i10 + a02 * i20)
    i00 *= idet
    i01 *= idet
    i02 *= idet
    i10 *= idet
    i11 *= idet
    i12 *= idet
    i20 *= idet
    i21 *= idet
    i22 *= idet
    xb0 = i00 * y0 + i01 * y1 + i02 * y2
    xb1 = i10 * y0 + i11 * y1 + i12 * y2
    xb2 = i20 * y0 + i21 * y1 + i22 * y2
    for i in range(4):
        inv = ws[_ID + i]
        c0 = ws[_CB + 3 * i]
        c1 = ws[_CB + 3 * i + 1]
        c2 = ws[_CB + 3 * i + 2]
        ws[_Q + 3 * i] = (i00 * c0 + i01 * c1 + i02 * c2) * inv
        ws[_Q + 3 * i + 1] = (i10 * c0 + i11 * c1 + i12 * c2) * inv
        ws[_Q + 3 * i + 2] = (i20 * c0 + i21 * c1 + i22 * c2) * inv
        ws[_A + i] = (ws[_RW + i] - c0 * xb0 - c1 * xb1 - c2 * xb2) * inv
    # Coulomb rolling resistance, sigma_i in Sgn(w_i+). Fast path: no wheel at zero rate
    # and none would cross zero with sigma = sign(w): the signs are the solution.
    fast = True
    for i in range(4):
        w = s[6 + i]
        if w == 0.0 and ws[_HB + i] > 0.0:
            fast = False
        ws[_ST + i] = 0.0
        ws[_SG + i] = 0.0 if w == 0.0 else (1.0 if w > 0.0 else -1.0)
    iters = 0
    if fast:
        z0 = xb0
        z1 = xb1
        z2 = xb2
        for j in range(4):
            f = ws[_HB + j] * ws[_SG + j]
            z0 += ws[_Q + 3 * j] * f
            z1 += ws[_Q + 3 * j + 1] * f
            z2 += ws[_Q + 3 * j + 2] * f
        for i in range(4):
            wp = (
                ws[_RW + i]
                - ws[_HB + i] * ws[_SG + i]
                - ws[_CB + 3 * i] * z0
                - ws[_CB + 3 * i + 1] * z1
                - ws[_CB + 3 * i + 2] * z2
            )
            if ws[_HB + i] > 0.0 and wp * ws[_SG + i] < 0.0:
                fast = False
    if not fast:
        iters = _active_set(s, ws)
    # end state (velocities; the pose is the caller's)
    for j in range(4):
        f = ws[_HB + j] * ws[_SG + j]
        xb0 += ws[_Q + 3 * j] * f
        xb1 += ws[_Q + 3 * j + 1] * f
        xb2 += ws[_Q + 3 * j + 2] * f
    for i in range(4):
        if ws[_ST + i] > 0.0:
            out[6 + i] = 0.0
            held[i] = 1
        else:
            out[6 + i] = (
                ws[_RW + i]
                - ws[_HB + i] * ws[_SG + i]
                - ws[_CB + 3 * i] * xb0
                - ws[_CB + 3 * i + 1] * xb1
                - ws[_CB + 3 * i + 2] * xb2
            ) * ws[_ID + i]
            held[i] = 0
    out[3] = xb0
    out[4] = xb1
    out[5] = xb2
    return iters


@nb.njit(cache=True, error_model="numpy", nogil=True)
def slip_step(s, t, dt, knot_t, knot_m, k, p, out, held, ws):
    """One implicit step (module docstring) of vehicle k from s (10,) at time t [s];
    torques from the schedule at the step's midpoint (backward Euler) or its end (BDF2).
    Writes the new state to ``out`` and the per-wheel stuck flags of the step to ``held``
    (4,); ``ws`` has WORKSPACE_SIZE floats and carries the previous step's velocities
    between calls (zeros: start afresh with backward Euler).
    Returns the number of solves used (1, or 2 when a contact slid out of the law's steep
    part during the step).

    Each contact force (along and across the roller axis) is, for the step, either a
    damper with the secant slope D = F(v) / v of the start of the step (|v| <= 5 v_c: in or
    near the law's steep part) or, for a contact sliding faster, the law's constant value
    at the start. Two corrections, each followed by a re-solve: a damper contact whose end
    force D |v+| would exceed the law's bound (a wheel breaking loose: the steep part is
    crossed within the step) becomes sliding at -bound sign(v+); a sliding contact whose
    velocity would change sign (regaining grip) becomes a damper."""
    # the step's leaves take its arrays as pointers: no reference counts
    q = data_pointer(p)
    wq = data_pointer(ws)
    sq = data_pointer(s)
    oq = data_pointer(out)
    hq = data_pointer(held)  # bytes, 0 or 1
    h = dt
    vx = sq[3]
    vy = sq[4]
    om = sq[5]
    bdf = wq[_ZOK] > 0.0
    for j in range(7):
        zn = sq[3 + j]
        if bdf:
            zp = wq[_ZP + j]
            wq[_MEM + j] = 2.0 * zn - 0.5 * zp
            wq[_LIN + j] = 2.0 * zn - zp
        else:
            wq[_MEM + j] = zn
            wq[_LIN + j] = zn
    if bdf:  # BDF2: forces at the end of the step, linearised at the extrapolated state
        wq[_ALPHA] = 1.5
        m0, m1, m2, m3 = _torques4_side(t + dt, schedule(knot_t, knot_m), k, True)
    else:
        wq[_ALPHA] = 1.0
        m0, m1, m2, m3 = _torques4_side(t + 0.5 * dt, schedule(knot_t, knot_m), k, False)
    ivc = 1.0 / q[PVC]
    ivr = 1.0 / q[PVR]
    for i in range(4):
        vs, vr = _contact(wq[_LIN], wq[_LIN + 1], wq[_LIN + 2], wq[_LIN + 3 + i], q, i)
        wq[_VS + i] = vs
        wq[_VR + i] = vr
        fc = q[PRC + i]
        fn0 = -q[PRV + i] * vr
        wq[_HN + i] = h * q[PRV + i]
        wq[_HC + i] = 0.0
        wq[_FN + i] = 0.0
        if fc > 0.0:
            x = vr * ivr
            th = math.tanh(x)
            fn0 -= fc * th
            if abs(x) > SLIDING_SCALES:
                wq[_FN + i] = -fc * th
            else:
                hc = (
                    h * fc * ivr * (1.0 - x * x * (1.0 / 3.0))
                    if abs(x) < 1e-4
                    else h * fc * th / vr
                )
                wq[_HC + i] = hc
                wq[_HN + i] += hc
        fm = _bound(q, i, fn0, vs)
        wq[_GM + i] = fm
        if abs(vs) > SLIDING_SCALES * q[PVC]:  # sliding: the law is flat, a constant force
            wq[_HG + i] = 0.0
            wq[_FG + i] = -fm * math.tanh(vs * ivc)
        else:
            wq[_HG + i] = h * _secant_tanh(fm, vs, ivc)
            wq[_FG + i] = 0.0
    solves = 1
    iters = _solve_step(sq, h, m0, m1, m2, m3, q, oq, hq, wq)
    for _ in range(2):
        redo = False
        for i in range(4):
            vs, vr = _contact(oq[3], oq[4], oq[5], oq[6 + i], q, i)
            fm = wq[_GM + i]
            fc = q[PRC + i]
            if wq[_HG + i] > 0.0:
                if wq[_HG + i] * abs(vs) > h * fm * (1.0 + 1e-6):  # broke loose in the step
                    wq[_HG + i] = 0.0
                    wq[_FG + i] = -fm if vs > 0.0 else fm
                    redo = True
            elif abs(wq[_VS + i]) > SLIDING_SCALES * q[PVC] and vs * wq[_VS + i] <= 0.0:
                # was sliding at the start and would slide back through grip
                wq[_HG + i] = h * _secant_tanh(fm, wq[_VS + i], ivc)
                wq[_FG + i] = 0.0
                redo = True
            if fc > 0.0:
                if wq[_HC + i] > 0.0:
                    if wq[_HC + i] * abs(vr) > h * fc * (1.0 + 1e-6):
                        wq[_HN + i] -= wq[_HC + i]
                        wq[_HC + i] = 0.0
                        wq[_FN + i] = -fc if vr > 0.0 else fc
                        redo = True
                elif abs(wq[_VR + i]) > SLIDING_SCALES * q[PVR] and vr * wq[_VR + i] <= 0.0:
                    wq[_HC + i] = h * _secant_tanh(fc, wq[_VR + i], ivr)
                    wq[_HN + i] += wq[_HC + i]
                    wq[_FN + i] = 0.0
                    redo = True
        if not redo:
            break
        solves += 1
        iters = _solve_step(sq, h, m0, m1, m2, m3, q, oq, hq, wq)
    # the next step may use BDF2 if this one was smooth: no contact changed its force
    # model and no wheel stopped or broke away (after such an event: backward Euler)
    wq[_ZOK] = 1.0 if (solves == 1 and iters <= 1) else 0.0
    for j in range(7):
        wq[_ZP + j] = sq[3 + j]
    ps = sq[2]
    if wq[_HOK] > 0.0 and wq[_HPSI] == ps:  # cos, sin of the heading from the last step
        c0 = wq[_HCOS]
        s0 = wq[_HSIN]
    else:
        c0 = math.cos(ps)
        s0 = math.sin(ps)
    dpsi = 0.5 * h * (om + oq[5])
    c1, s1 = rotate_small(c0, s0, dpsi)
    wq[_HOK] = 1.0
    wq[_HPSI] = ps + dpsi
    wq[_HCOS] = c1
    wq[_HSIN] = s1
    oq[0] = sq[0] + 0.5 * h * (vx * c0 - vy * s0 + oq[3] * c1 - oq[4] * s1)
    oq[1] = sq[1] + 0.5 * h * (vx * s0 + vy * c0 + oq[3] * s1 + oq[4] * c1)
    oq[2] = ps + dpsi
    return solves


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _run_one(k, state0, t0, dt, n_steps, record_every, knot_t, knot_m, params, out, stuck):
    k = np.int64(k)
    s = state0[k].copy()
    nxt = np.empty(SLIP_STATE_DIM)
    held = np.zeros(4, dtype=np.bool_)
    ws = np.zeros(WORKSPACE_SIZE)
    p = params[k]
    for j in range(SLIP_STATE_DIM):
        out[0, k, j] = s[j]
    rec = 1
    count = 0
    for n in range(n_steps):
        slip_step(s, t0 + n * dt, dt, knot_t, knot_m, k, p, nxt, held, ws)
        for j in range(SLIP_STATE_DIM):
            s[j] = nxt[j]
        count += 1
        if count == record_every:
            count = 0
            for j in range(SLIP_STATE_DIM):
                out[rec, k, j] = s[j]
            for i in range(4):
                stuck[rec - 1, k, i] = held[i]
            rec += 1


@nb.njit(cache=True, parallel=True, error_model="numpy", nogil=True)
def slip_batch_parallel(state0, t0, dt, n_steps, record_every, knot_t, knot_m, params, out, stuck):
    """Integrate N vehicles, threads over vehicles (see :func:`run_slip_batch`)."""
    for k in nb.prange(state0.shape[0]):
        _run_one(k, state0, t0, dt, n_steps, record_every, knot_t, knot_m, params, out, stuck)


@nb.njit(cache=True, error_model="numpy", nogil=True)
def slip_batch_serial(state0, t0, dt, n_steps, record_every, knot_t, knot_m, params, out, stuck):
    """As :func:`slip_batch_parallel` on one thread."""
    for k in range(state0.shape[0]):
        _run_one(k, state0, t0, dt, n_steps, record_every, knot_t, knot_m, params, out, stuck)


@nb.njit(cache=True, error_model="numpy", nogil=True)
def outputs_kernel(states, torques, p, wheel, accel):
    """:func:`wheel_terms` (into wheel (n, 4, WHEEL_TERMS)) and body accelerations (into
    accel (n, 3)) along a recorded trajectory of one vehicle (states (n, 10), torques
    (n, 4))."""
    ds = np.empty(SLIP_STATE_DIM)
    wt = np.empty((4, WHEEL_TERMS))
    for n in range(states.shape[0]):
        slip_deriv(states[n], torques[n], p, ds, wt)
        for i in range(4):
            for j in range(WHEEL_TERMS):
                wheel[n, i, j] = wt[i, j]
        accel[n, 0] = ds[3]
        accel[n, 1] = ds[4]
        accel[n, 2] = ds[5]


def run_slip_batch(
    state0: np.ndarray,
    t0: float,
    dt: float,
    n_steps: int,
    record_every: int,
    knot_t: np.ndarray,
    knot_m: np.ndarray,
    params: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Integrate a batch of vehicles with the model ``slip``.

    Args: state0 (N, 10); start time t0 and step dt [s]; n_steps; record_every (keep every
    k-th step); the torque schedule knot_t (K,), knot_m (1 or N, K, 4) as in
    :class:`mecanum.drive.TorqueSchedule`; params (N, SLIP_N_PARAMS) from
    :func:`.slip_params.pack_slip`.

    Returns (states (n_rec, N, 10), stuck (n_rec - 1, N, 4) bool), n_rec = n_steps //
    record_every + 1; stuck[r, k, i]: wheel i of vehicle k was held at w = 0 by its
    breakaway resistance in the step that ended at record r + 1. Serial below
    :data:`.integrate.THREADED_MIN_BATCH` vehicles (thread start-up costs more than it
    saves), threads over vehicles above.
    """
    state0 = np.asarray(state0)
    if state0.ndim != 2 or state0.shape[1] != SLIP_STATE_DIM:
        raise ValueError(f"state0 must have shape (N, {SLIP_STATE_DIM}), got {state0.shape}")
    fn = slip_batch_parallel if state0.shape[0] >= THREADED_MIN_BATCH else slip_batch_serial
    announce_compile("slip", fn)
    return call_batch_kernel(
        fn, state0, t0, dt, n_steps, record_every, knot_t, knot_m, params, (4,)
    )


__all__ = [
    "MAX_ACTIVE_SET_ITERATIONS",
    "WHEEL_TERMS",
    "outputs_kernel",
    "run_slip_batch",
    "slip_deriv",
    "slip_step",
    "wheel_terms",
]
