"""Compiled hot path: right-hand side, RK4 step and the batch integrator.

Both dynamic models reduce to the same per-vehicle form (see :mod:`.exact`, :mod:`.paper`):

    nu_dot = B M - B_res M_res(v) + omega (vy c_x - vx c_y) + a_ext
    v_i    = R_i (Jw nu)_i          (rolling speed of wheel i)
    M_res_i = P_i R_i (K v_i + F0 s_i)

so one kernel serves both, for any batch of vehicles (arrays N x state). The state of a
vehicle is (X, Y, psi, vx, vy, omega): world pose and body twist, SI units.

Stiction (DESIGN.md 3, "it must behave at v = 0"): we use a regularised Karnopp model.
* s_i = clip(v_i / v_eps, -1, 1) for a rolling wheel (Coulomb part F0 exact outside the
  band |v| < v_eps);
* inside the band, a wheel that is being driven (its frictionless rolling acceleration is
  non-zero) gets the full breakaway resistance against that drive, s_i = sign(a_free_i),
  so that a start from rest is not under-resisted;
* a vehicle whose every wheel centre moves slower than v_eps, and whose torques the static
  resistances |r_i| <= F0 P_i R_i can balance, is *stuck*: the integrator sets its twist to
  zero for the step (an at-rest vehicle under less than breakaway torque stays at rest; a
  coasting vehicle stops and stays stopped). The balance test is exact for full-rank models
  (a one-dimensional interval test along the null vector of B) and conservative (each wheel
  on its own) otherwise.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

# ---- parameter row layout (one row per vehicle) -------------------------------------------
B0 = 0  # B, 3 x 4 row-major
BR0 = 12  # B_res, 3 x 4
JW0 = 24  # Jw, 4 x 3
R0 = 36  # radii (4)
P0 = 40  # loads (4)
X0 = 44  # wheel x (4)
Y0 = 48  # wheel y (4)
CX0 = 52  # c_x (3)
CY0 = 55  # c_y (3)
AE0 = 58  # a_ext (3)
NV0 = 61  # null vector of B (4)
Q0 = 65  # B^+ a_ext (4)
IK = 69  # K
IF0 = 70  # F0
IEPS = 71  # v_eps
IRANK = 72  # 1.0 if B has rank 3
J10 = 73  # spin inertias J1 (4)
CD0 = 77  # cos(delta) (4)
SD0 = 81  # s_i sin(delta) (4)
N_PARAMS = 85

STATE_DIM = 6


@nb.njit(cache=True, inline="always", error_model="numpy")
def _torque_at(t, knot_t, knot_m, k, out):
    """Piecewise-linear torque schedule of vehicle k at time t (held outside the knots)."""
    n = knot_t.shape[0]
    kk = k if knot_m.shape[0] > 1 else 0
    if n == 1 or t <= knot_t[0]:
        for i in range(4):
            out[i] = knot_m[kk, 0, i]
        return
    if t >= knot_t[n - 1]:
        for i in range(4):
            out[i] = knot_m[kk, n - 1, i]
        return
    j = np.searchsorted(knot_t, t, side="right") - 1
    t0 = knot_t[j]
    t1 = knot_t[j + 1]
    w = (t - t0) / (t1 - t0) if t1 > t0 else 1.0
    for i in range(4):
        out[i] = (1.0 - w) * knot_m[kk, j, i] + w * knot_m[kk, j + 1, i]


@nb.njit(cache=True, inline="always", error_model="numpy")
def _free_accel(m, p, i, bm0, bm1, bm2):
    return p[R0 + i] * (p[JW0 + 3 * i] * bm0 + p[JW0 + 3 * i + 1] * bm1 + p[JW0 + 3 * i + 2] * bm2)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _resistance(p, i, vx, vy, om, afree_i, atol):
    """(wheel rate [rad/s], resistance moment [N m]) of wheel i."""
    r = p[R0 + i]
    rate = p[JW0 + 3 * i] * vx + p[JW0 + 3 * i + 1] * vy + p[JW0 + 3 * i + 2] * om
    v = r * rate
    eps = p[IEPS]
    if abs(v) < eps and abs(afree_i) > atol:
        sgn = 1.0 if afree_i > 0.0 else -1.0
    else:
        sgn = min(1.0, max(-1.0, v / eps))
    return rate, p[P0 + i] * r * (p[IK] * v + p[IF0] * sgn)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _bm(m, p):
    bm0 = 0.0
    bm1 = 0.0
    bm2 = 0.0
    for i in range(4):
        bm0 += p[B0 + i] * m[i]
        bm1 += p[B0 + 4 + i] * m[i]
        bm2 += p[B0 + 8 + i] * m[i]
    amax = 0.0
    for i in range(4):
        amax = max(amax, abs(_free_accel(m, p, i, bm0, bm1, bm2)))
    return bm0, bm1, bm2, 1e-9 * amax + 1e-300


@nb.njit(cache=True, error_model="numpy")
def wheel_terms(s, m, p, rates, mres):
    """Wheel rates [rad/s] and resistance moments [N m] of one vehicle (in place)."""
    bm0, bm1, bm2, atol = _bm(m, p)
    for i in range(4):
        af = _free_accel(m, p, i, bm0, bm1, bm2)
        rates[i], mres[i] = _resistance(p, i, s[3], s[4], s[5], af, atol)


@nb.njit(cache=True, error_model="numpy")
def deriv(s, m, p, ds):
    """State derivative of one vehicle: ds = f(s, M) (in place), no allocation."""
    vx = s[3]
    vy = s[4]
    om = s[5]
    bm0, bm1, bm2, atol = _bm(m, p)
    a0 = p[AE0] + om * (vy * p[CX0] - vx * p[CY0]) + bm0
    a1 = p[AE0 + 1] + om * (vy * p[CX0 + 1] - vx * p[CY0 + 1]) + bm1
    a2 = p[AE0 + 2] + om * (vy * p[CX0 + 2] - vx * p[CY0 + 2]) + bm2
    for i in range(4):
        af = _free_accel(m, p, i, bm0, bm1, bm2)
        _, q = _resistance(p, i, vx, vy, om, af, atol)
        a0 -= p[BR0 + i] * q
        a1 -= p[BR0 + 4 + i] * q
        a2 -= p[BR0 + 8 + i] * q
    c = math.cos(s[2])
    sn = math.sin(s[2])
    ds[0] = vx * c - vy * sn
    ds[1] = vx * sn + vy * c
    ds[2] = om
    ds[3] = a0
    ds[4] = a1
    ds[5] = a2


@nb.njit(cache=True, error_model="numpy")
def workspace():
    """Scratch arrays for :func:`rk4_step`: (k1, k2, k3, k4, stage state, torques)."""
    return (np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(4))


@nb.njit(cache=True, error_model="numpy")
def is_stuck(s, m, p):
    """True if the vehicle is at rest (every wheel centre slower than v_eps) and the static
    resistances can hold it against the torques ``m`` (and the external force)."""
    eps = p[IEPS]
    vx = s[3]
    vy = s[4]
    om = s[5]
    for i in range(4):
        ux = vx - om * p[Y0 + i]
        uy = vy + om * p[X0 + i]
        if ux * ux + uy * uy >= eps * eps:
            return False
    lo = -1e300
    hi = 1e300
    full = p[IRANK] > 0.5
    for i in range(4):
        b = p[IF0] * p[P0 + i] * p[R0 + i]
        r0 = m[i] + p[Q0 + i]
        n = p[NV0 + i] if full else 0.0
        if abs(n) < 1e-12:
            if abs(r0) > b:
                return False
        else:
            a1 = (r0 - b) / n
            a2 = (r0 + b) / n
            lo = max(lo, min(a1, a2))
            hi = min(hi, max(a1, a2))
    return lo <= hi


@nb.njit(cache=True, error_model="numpy")
def rk4_step(s, t, dt, knot_t, knot_m, k, p, out, ws):
    """One RK4 step of vehicle k from state s at time t (torques from the schedule at the
    stage times); writes the new state to ``out`` and returns True if the vehicle was held
    at rest (stuck) for this step. ``ws`` is a :func:`workspace`."""
    k1, k2, k3, k4, tmp, m = ws
    _torque_at(t, knot_t, knot_m, k, m)
    if is_stuck(s, m, p):
        out[0] = s[0]
        out[1] = s[1]
        out[2] = s[2]
        out[3] = 0.0
        out[4] = 0.0
        out[5] = 0.0
        return True
    deriv(s, m, p, k1)
    _torque_at(t + 0.5 * dt, knot_t, knot_m, k, m)
    for j in range(6):
        tmp[j] = s[j] + 0.5 * dt * k1[j]
    deriv(tmp, m, p, k2)
    for j in range(6):
        tmp[j] = s[j] + 0.5 * dt * k2[j]
    deriv(tmp, m, p, k3)
    _torque_at(t + dt, knot_t, knot_m, k, m)
    for j in range(6):
        tmp[j] = s[j] + dt * k3[j]
    deriv(tmp, m, p, k4)
    for j in range(6):
        out[j] = s[j] + dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
    return False


@nb.njit(cache=True, error_model="numpy")
def _run_one(k, state0, t0, dt, n_steps, record_every, knot_t, knot_m, params, out, stuck):
    k = np.int64(k)
    s = state0[k].copy()
    nxt = np.empty(6)
    ws = workspace()
    p = params[k]
    out[0, k, :] = s
    held = False
    rec = 1
    for n in range(n_steps):
        held = rk4_step(s, t0 + n * dt, dt, knot_t, knot_m, k, p, nxt, ws)
        s[:] = nxt
        if (n + 1) % record_every == 0:
            out[rec, k, :] = s
            stuck[rec - 1, k] = held
            rec += 1


@nb.njit(cache=True, parallel=True, error_model="numpy")
def rk4_batch_parallel(state0, t0, dt, n_steps, record_every, knot_t, knot_m, params, out, stuck):
    """Integrate N vehicles (threads over vehicles). ``out`` has shape
    (n_steps // record_every + 1, N, 6); ``stuck[r, k]`` says whether the step that ended at
    record r + 1 held vehicle k at rest."""
    for k in nb.prange(state0.shape[0]):
        _run_one(k, state0, t0, dt, n_steps, record_every, knot_t, knot_m, params, out, stuck)


@nb.njit(cache=True, error_model="numpy")
def rk4_batch_serial(state0, t0, dt, n_steps, record_every, knot_t, knot_m, params, out, stuck):
    """As :func:`rk4_batch_parallel`, on one thread (lower call overhead for small N)."""
    for k in range(state0.shape[0]):
        _run_one(k, state0, t0, dt, n_steps, record_every, knot_t, knot_m, params, out, stuck)


@nb.njit(cache=True, error_model="numpy")
def outputs(states, torques, params_row, rates, mres, accel):
    """Wheel rates, resistance moments and body accelerations along a recorded trajectory
    of one vehicle (states (n, 6), torques (n, 4)); arrays written in place."""
    ds = np.empty(6)
    r = np.empty(4)
    q = np.empty(4)
    for n in range(states.shape[0]):
        wheel_terms(states[n], torques[n], params_row, r, q)
        deriv(states[n], torques[n], params_row, ds)
        for i in range(4):
            rates[n, i] = r[i]
            mres[n, i] = q[i]
        for j in range(3):
            accel[n, j] = ds[3 + j]


def run_batch(
    state0: np.ndarray,
    t0: float,
    dt: float,
    n_steps: int,
    record_every: int,
    knot_t: np.ndarray,
    knot_m: np.ndarray,
    params: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Integrate a batch; returns (states (n_rec, N, 6), stuck (n_rec - 1, N) bool).

    Picks the threaded kernel for large batches and the serial one for small ones (thread
    start-up costs more than it saves below a few dozen vehicles; our measurement).
    """
    state0 = np.ascontiguousarray(state0, dtype=np.float64)
    n = state0.shape[0]
    n_rec = n_steps // record_every + 1
    out = np.empty((n_rec, n, STATE_DIM))
    stuck = np.zeros((max(n_rec - 1, 0), n), dtype=np.bool_)
    fn = rk4_batch_parallel if n >= 32 else rk4_batch_serial
    fn(
        state0,
        float(t0),
        float(dt),
        int(n_steps),
        int(record_every),
        np.ascontiguousarray(knot_t, dtype=np.float64),
        np.ascontiguousarray(knot_m, dtype=np.float64),
        np.ascontiguousarray(params, dtype=np.float64),
        out,
        stuck,
    )
    return out, stuck
