"""The compiled tracking law and closed loop (numba): :func:`control_step` (one control
update), :func:`run_compiled` (the whole run in one call) and :func:`run_compiled_ready`
(whether calling it would compile)."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..control import trajectories as tr
from ..control.fuzzy_kernel import evaluate_flat
from ..control.pid import pid_law
from ..dynamics import kernel as K
from ..dynamics.integrate import compiled_for
from .spec import (
    CP_BASE,
    CP_DIST,
    CP_DIST_T0,
    CP_DIST_T1,
    CP_FILIM,
    CP_FKI,
    CP_GDE,
    CP_GE,
    CP_GU,
    CP_HFIX,
    CP_HMODE,
    CP_ILIM,
    CP_KD,
    CP_KI,
    CP_KOM,
    CP_KP,
    CP_KPSI,
    CP_PAT,
    CP_PERIOD,
    CP_TMAX,
    CP_TMIN,
    CP_UMAX,
)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@nb.njit(cache=True, error_model="numpy")
def control_step(
    kind, fa, fws, counts, cp, table, closed, window, cstate, t, s, m, xin, fout, proj
):
    """One control update at time ``t`` [s] from state ``s`` (X, Y, psi, vx, vy, omega):
    wheel torques ``m`` [N m] (in place), the disturbance torques of ``cp`` added after the
    limits while it is active. ``cstate`` = (projection index, integral of e [m s]) is
    updated. kind 0 = fuzzy (``fa`` a FuzzyArrays), 1 = PID. Returns (e [m], de/dt [m/s]).

    Fuzzy PD + I (``cp[CP_FKI]`` = k_i > 0): the wheel corrections are the fuzzy outputs
    minus p_i k_i I (p the pattern, I the integral up to the start of this period, as the
    PID's), then I += e T unless a wheel torque was clipped at a limit and the step would
    push it further (conditional integration), and |k_i I| <= ``cp[CP_FILIM]``."""
    idx = np.int64(cstate[0])
    idx = tr.project(table, closed, s[0], s[1], idx, window, proj)
    cstate[0] = idx
    e = proj[0]
    psi_ref = proj[1]
    kap = proj[2]
    tx = proj[4]
    ty = proj[5]
    c = math.cos(s[2])
    sn = math.sin(s[2])
    vxw = s[3] * c - s[4] * sn
    vyw = s[3] * sn + s[4] * c
    de = -vxw * ty + vyw * tx
    vt = vxw * tx + vyw * ty
    if kind == 0:
        xin[0] = cp[CP_GE] * e
        xin[1] = cp[CP_GDE] * de
        # evaluate_flat, not the evaluate_compiled wrapper: the same inference without one
        # more compiled function (and one more copy of its machine code) at cold start
        evaluate_flat(fa.f, fa.i, xin, fout, counts, fws)
        for i in range(4):
            m[i] = cp[CP_GU] * fout[i]
        if cp[CP_FKI] != 0.0:  # k_i = 0: the paper's law, bit for bit
            u_i = cp[CP_FKI] * cstate[1]
            for i in range(4):
                m[i] -= cp[CP_PAT + i] * u_i
    else:
        u, integ = pid_law(
            e,
            de,
            cstate[1],
            cp[CP_PERIOD],
            cp[CP_KP],
            cp[CP_KI],
            cp[CP_KD],
            cp[CP_UMAX],
            cp[CP_ILIM],
        )
        cstate[1] = integ
        for i in range(4):
            m[i] = -cp[CP_PAT + i] * u
    mode = cp[CP_HMODE]
    if mode == 0.0:
        u_psi = cp[CP_KPSI] * _wrap(psi_ref - s[2]) + cp[CP_KOM] * (kap * vt - s[5])
    elif mode == 1.0:
        u_psi = cp[CP_KPSI] * _wrap(cp[CP_HFIX] - s[2]) - cp[CP_KOM] * s[5]
    else:
        u_psi = 0.0
    sgn = (-1.0, 1.0, -1.0, 1.0)
    hold = False  # conditional integration: a clipped wheel the integral would push further
    for i in range(4):
        v = cp[CP_BASE + i] + m[i] + sgn[i] * u_psi
        push = -cp[CP_PAT + i] * e  # sign of the integral's next change on this wheel
        if v < cp[CP_TMIN]:
            v = cp[CP_TMIN]
            hold = hold or push < 0.0
        elif v > cp[CP_TMAX]:
            v = cp[CP_TMAX]
            hold = hold or push > 0.0
        m[i] = v
    if kind == 0 and cp[CP_FKI] != 0.0:
        integ = cstate[1] if hold else cstate[1] + e * cp[CP_PERIOD]
        lim = cp[CP_FILIM] / cp[CP_FKI]
        if integ > lim:
            integ = lim
        elif integ < -lim:
            integ = -lim
        cstate[1] = integ
    if cp[CP_DIST_T0] <= t < cp[CP_DIST_T1]:
        for i in range(4):
            m[i] += cp[CP_DIST + i]
    return e, de


@nb.njit(cache=True, error_model="numpy")
def run_compiled(
    s0,
    p,
    dt,
    n_sub,
    n_steps,
    record_every,
    kind,
    fa,
    cp,
    table,
    closed,
    window,
    states,
    torques,
    stuck,
    counts,
):
    """The whole closed loop in one compiled call (same arithmetic as the simulate()-callable
    path): control update every ``n_sub`` steps, RK4 steps of ``dt`` in between. Fills
    ``states`` (n_rec, 6), ``torques`` (n_rec, 4) (torque held over the step ending at each
    record), ``stuck`` (n_rec,); ``counts`` accumulates clipped fuzzy inputs."""
    fws = np.empty(fa.ws_size)
    xin = np.empty(2)
    fout = np.empty(fa.n_out)
    proj = np.empty(tr.N_PROJ)
    cstate = np.array([-1.0, 0.0])
    s = s0.copy()
    nxt = np.empty(6)
    ws = K.workspace()
    knot_t = np.zeros(1)
    knot_m = np.zeros((1, 1, 4))
    # the knot row as an int64 variable, not the literal 0: a literal would be typed
    # Literal[int](0) and compile a second copy of the whole RK4/event kernel beside the
    # int64 one the batch runs already compiled (seconds of cold start for nothing)
    k0 = np.int64(0)
    m = np.empty(4)
    # element loops, not slice assignments (states[0, :] = s): a slice assignment compiles
    # numba's shape-mismatch error path with its string formatting (seconds, cold)
    for i in range(6):
        states[0, i] = s[i]
    stuck[0] = False
    step = 0
    while step < n_steps:
        control_step(
            kind,
            fa,
            fws,
            counts,
            cp,
            table,
            closed,
            window,
            cstate,
            step * dt,
            s,
            m,
            xin,
            fout,
            proj,
        )
        for i in range(4):
            knot_m[0, 0, i] = m[i]
        if step == 0:
            for i in range(4):
                torques[0, i] = m[i]
        steps = min(n_sub, n_steps - step)
        for j in range(steps):
            held = K.rk4_step(s, (step + j) * dt, dt, knot_t, knot_m, k0, p, nxt, ws)
            for i in range(6):
                s[i] = nxt[i]
            g = step + j + 1
            if g % record_every == 0:
                r = g // record_every
                for i in range(6):
                    states[r, i] = s[i]
                for i in range(4):
                    torques[r, i] = m[i]
                stuck[r] = held
        step += steps


def run_compiled_ready(*args) -> bool:
    """True if calling :func:`run_compiled` with ``args`` would not compile (in this
    process or from numba's on-disk cache: :func:`~mecanum.dynamics.integrate.compiled_for`);
    False when unsure (the caller then takes a path that compiles nothing new,
    :func:`mecanum.tracking.track` with ``engine="auto"``)."""
    return compiled_for(run_compiled, *args)
