"""Compiled drive-train loop: the wheel torque command, the motor's limits and one model step,
per kernel step dt, for one vehicle.

Per kernel step from t to t + dt the loop

1. computes the torque command M_cmd:
   * ``MODE_TORQUE``: the torque schedule at the step's midpoint t + dt / 2 (for a
     piecewise-linear schedule the held midpoint value is second-order accurate, like the
     schedule the plain kernel integrates; an unclipped run differs from the plain one by
     O(dt^2));
   * ``MODE_WHEEL_VELOCITY`` and ``MODE_TWIST``: at the start of every control period the
     per-wheel PI law of :mod:`mecanum.drive_modes` on the measured wheel rates (the twist
     first mapped to wheel speeds by the inverse kinematics and scaled together at the
     wheel speed limit); held over the period;
2. clips M_cmd to the motor's torque-speed and current limits at the wheel rate at the
   start of the step (:meth:`mecanum.motor.Motor.torque_limits`) and **holds the clipped
   torque over the step** (zero-order hold). Our choice, for speed and because it is what a
   digital drive does: the limit moves with the wheel speed inside the step, so a clipped
   torque is off by |dT/dw| |dw| = O(dt) within the step, and the trajectory by O(dt)
   while a limit binds (the back-EMF slope k_t k_e G^2 / R times the wheel's speed change
   over one step; 1 ms steps: below 1e-3 of the torque for the motors of the examples);
3. advances the model one step with its own single-step function: no-slip models
   :func:`.kernel.rk4_step_events` with a one-knot constant schedule, the model ``slip``
   :func:`.slip_kernel.slip_step`.

Energy bookkeeping per wheel and step, with the step's constant torque T, current
i = T_m / k_t (T_m the motor torque of :meth:`~mecanum.motor.Motor.motor_torque` at the
start rate) and the wheel's angle increment d_phi = dt (w_n + w_n+1) / 2 (trapezoid):
mechanical work T d_phi, copper loss R i^2 dt, gear loss (T_m G - T) d_phi and electrical
energy R i^2 dt + k_e G i d_phi; for k_e = k_t the last is the sum of the other three.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numba as nb
import numpy as np

from .kernel import _torques4_side, _v, rk4_step_events, schedule
from .pointers import data_pointer
from .slip_kernel import WORKSPACE_SIZE, slip_step

MODE_TORQUE = 0
MODE_WHEEL_VELOCITY = 1
MODE_TWIST = 2

# ---- control row layout (floats) --------------------------------------------------------
C_MODE = 0
C_NSUB = 1  # kernel steps per control period
C_KP = 2
C_KI = 3
C_FF = 4  # 1.0: feed-forward of the rolling resistance at the commanded speed
C_FFK = 5  # feed-forward K R P R per wheel (4)
C_FF0 = 9  # feed-forward F0 P R per wheel (4)
C_JAC = 13  # inverse kinematics J, 4 x 3 row-major (wheel rates from the twist)
C_WMAX = 25  # wheel speed limit of the twist mode [rad/s] (inf: none)
C_MOTOR = 26  # 1.0 if a motor limits the torques
C_KT = 27
C_KE = 28
C_RES = 29
C_GEAR = 30
C_ETA = 31
C_TMAX = 32  # k_t i_max [N m], motor side (inf: no current limit)
C_TU = 33  # k_t U / R [N m], motor side: the supply's limit at rest
C_TW = 34  # k_t k_e G / R [N m s/rad]: its drop per wheel rad/s
C_GD = 35  # G eta: wheel torque per motor torque, driving
C_GB = 36  # G / eta: braking
C_INVR = 37  # 1 / R per wheel (4) [1/m]
CONTROL_SIZE = 41

# ---- energies per wheel at the end of the run (4, 4) -------------------------------------
E_ELEC = 0  # electrical energy [J]
E_MECH = 1  # mechanical work at the wheel [J]
E_CU = 2  # copper loss [J]
E_GEAR = 3  # gear loss [J]


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _to_wheel(tm, w, c):
    return tm * (c[C_GB] if tm * w < 0.0 else c[C_GD])


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def clip_torque(m, w, c):
    """Wheel torque m [N m] clipped to the motor's limits at wheel rate w [rad/s]
    (:meth:`mecanum.motor.Motor.torque_limits`, its constants from the control row: no
    division on the path from the wheel rate to the torque); returns (clipped torque,
    True if clipped). No motor (c[C_MOTOR] = 0): unchanged."""
    if c[C_MOTOR] < 0.5:
        return m, False
    tmax = c[C_TMAX]
    drop = c[C_TW] * w
    tm_hi = min(tmax, c[C_TU] - drop)
    tm_lo = max(-tmax, -c[C_TU] - drop)
    lo = _to_wheel(tm_lo, w, c)
    hi = max(lo, _to_wheel(tm_hi, w, c))
    if m < lo:
        return lo, True
    if m > hi:
        return hi, True
    return m, False


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _current(m, w, c):
    """Motor current [A] for wheel torque m at wheel rate w (0 without a motor)."""
    if c[C_MOTOR] < 0.5:
        return 0.0
    g = c[C_GEAR]
    eta = c[C_ETA]
    tm = m * eta / g if m * w < 0.0 else m / (g * eta)
    return tm / c[C_KT]


# ---- the loop's working row (floats; offsets of 4 values, one per wheel) ------------------
W_RATES = 0  # wheel rates at the step's start [rad/s]
W_RATES1 = 4  # wheel rates at the step's end [rad/s] (energy accounting)
W_INTEGRAL = 8  # PI integrals [rad]
W_MCMD = 12  # torque command [N m]
W_WCMD = 16  # commanded wheel speeds [rad/s]
W_M = 20  # torques held over the step [N m]
W_CUR = 24  # motor currents of the step [A]
W_SAT = 28  # 1.0: the step's torque is clipped
W_CSAT = 32  # 1.0: the PI output was clipped at its control instant
W_SMIN = 36  # out: the smallest twist scale of the samples (1.0: none scaled)
W_SFIRST = 37  # out: the first sample whose twist scale is below 1 (-1: none)
WORK_SIZE = 38


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _control(t, dt, w, c, csched, scale, eval_cmd):
    """The torque command of one control instant (PI modes) or one step (torque mode),
    written to the working row w (W_MCMD); commanded wheel speeds to W_WCMD; W_CSAT: the PI
    output was clipped at this instant. ``csched``: the command schedule
    (:func:`.kernel.schedule`). Returns the twist scale. ``eval_cmd`` False (PI modes): the
    command is constant and W_WCMD, ``scale`` already hold it (no schedule lookup or
    inverse kinematics per control instant; the same numbers)."""
    mode = c[C_MODE]
    if mode == MODE_TORQUE:
        a0, a1, a2, a3 = _torques4_side(t + 0.5 * dt, csched, 0, False)
        w[W_MCMD], w[W_MCMD + 1], w[W_MCMD + 2], w[W_MCMD + 3] = a0, a1, a2, a3
        for i in range(4):
            w[W_WCMD + i] = np.nan
            w[W_CSAT + i] = 0.0  # clipped per step in the loop (the command itself is kept)
        return 1.0
    if eval_cmd:
        scale = _command_speeds(t, c, csched, w)
    return _pi(dt, w, c, scale)


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _command_speeds(t, c, csched, w):
    """The commanded wheel speeds at t (twist mode: inverse kinematics, scaled together at
    the wheel limit) written to W_WCMD; returns the twist scale."""
    mode = c[C_MODE]
    a0, a1, a2, a3 = _torques4_side(t, csched, 0, False)
    scale = 1.0
    if mode == MODE_TWIST:
        top = 0.0
        for i in range(4):
            j = C_JAC + 3 * i
            w[W_WCMD + i] = c[j] * a0 + c[j + 1] * a1 + c[j + 2] * a2
            top = max(top, abs(w[W_WCMD + i]))
        if top > c[C_WMAX]:
            scale = c[C_WMAX] / top
            for i in range(4):
                w[W_WCMD + i] *= scale
    else:
        w[W_WCMD], w[W_WCMD + 1], w[W_WCMD + 2], w[W_WCMD + 3] = a0, a1, a2, a3
    return scale


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _pi(dt, w, c, scale):
    """The four PI wheel-speed loops of one control instant (anti-windup: conditional
    integration), their outputs clipped by the motor; returns ``scale`` unchanged."""
    period = c[C_NSUB] * dt
    for i in range(4):
        wc = w[W_WCMD + i]
        e = wc - w[W_RATES + i]
        m = c[C_KP] * e + c[C_KI] * (w[W_INTEGRAL + i] + e * period)
        if c[C_FF] > 0.5:
            sg = 1.0 if wc > 0.0 else (-1.0 if wc < 0.0 else 0.0)
            m += c[C_FFK + i] * wc + c[C_FF0 + i] * sg
        clipped, sat = clip_torque(m, w[W_RATES + i], c)
        # conditional integration (anti-windup): a clipped wheel keeps its integral
        if not sat:
            w[W_INTEGRAL + i] += e * period
        w[W_MCMD + i] = clipped
        w[W_CSAT + i] = 1.0 if sat else 0.0
    return scale


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _step_energy(m, w0, w1, dt, c):
    """One step's current [A] and energies [J] of one wheel (module docstring): returns
    (current, electrical, mechanical, copper, gear); without a motor only the mechanical
    work is not zero."""
    dphi = 0.5 * dt * (w0 + w1)
    mech = m * dphi
    if c[C_MOTOR] < 0.5:
        return 0.0, 0.0, mech, 0.0, 0.0
    cur = _current(m, w0, c)
    g = c[C_GEAR]
    cu = c[C_RES] * cur * cur * dt
    return cur, cu + c[C_KE] * g * cur * dphi, mech, cu, c[C_KT] * cur * g * dphi - mech


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _account(m, w0, w1, dt, c, acc, i):
    """Add one step's energies of wheel i to acc (the 4 x 4 energies, row-major: E_*
    columns); returns its current [A]."""
    cur, elec, mech, cu, gear = _step_energy(m, w0, w1, dt, c)
    acc[4 * i + E_ELEC] += elec
    acc[4 * i + E_MECH] += mech
    acc[4 * i + E_CU] += cu
    acc[4 * i + E_GEAR] += gear
    return cur


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _record(rec, w, scale, smin, first, torques, saturated):
    """The drive signals the loop itself records at sample rec (the rest, the commanded
    wheel speeds and the twist scale among them: :func:`derive`, :func:`derive_command`);
    the records (n_rec, 4) row-major as pointers (``saturated``: its bytes, 0 or 1).
    Returns the smallest twist scale of the samples so far and the first sample scaled
    (-1: none yet), for the run's note."""
    for i in range(4):
        torques[4 * rec + i] = w[W_M + i]
        saturated[4 * rec + i] = 1 if w[W_SAT + i] > 0.5 else 0
    if scale < smin:
        smin = scale
        if first < 0:
            first = rec
    return smin, first


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _record_energy(rec, w, acc, current, e_elec):
    """Current and cumulative electrical energy at sample rec (runs that record sparser
    than every step account in the loop; see :func:`derive`)."""
    e = 0.0
    for i in range(4):
        current[4 * rec + i] = w[W_CUR + i]
        e += acc[4 * i + E_ELEC]
    e_elec[rec] = e


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _noslip_rate(p, c, i, vx, vy, om):
    """Rate of wheel i [rad/s] of a no-slip model from the body twist: its rolling speed
    (the kernel's JR row) times its inverse radius (the control row's C_INVR)."""
    return _v(p, i, vx, vy, om) * c[C_INVR + i]


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _noslip_rates(s, p, c, rates, at):
    """The four wheel rates [rad/s] at state s (6,) into rates[at : at + 4]."""
    for i in range(4):
        rates[at + i] = _noslip_rate(p, c, i, s[3], s[4], s[5])


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _step_torques(fresh, n, t, dt, w, c, csched, scale, knot_m):
    """The torques W_M held over step n (also into the one-knot schedule knot_m (4,)) and
    their clip flags W_SAT: the command is (re)computed when the step is ``fresh``
    (:func:`_fresh`), then clipped by the motor at the step's starting rates (a PI output
    already was, at these very rates). Without a motor a command held from an earlier step
    is left as it is (the clip would not change it), so the loops call this only when the
    step is fresh or a motor clips (measured: calling it every step cost a constant torque
    run without a motor ~50 ns per step, a quarter of the model step). Returns the twist
    scale."""
    if fresh:
        scale = _control(t, dt, w, c, csched, scale, n == 0 or csched[2] > 1)
    if c[C_MOTOR] > 0.5 and not (fresh and c[C_MODE] != MODE_TORQUE):
        for i in range(4):
            m, sat = clip_torque(w[W_MCMD + i], w[W_RATES + i], c)
            w[W_M + i] = m
            # a PI output clipped at its instant stays flagged
            w[W_SAT + i] = 1.0 if sat or w[W_CSAT + i] > 0.5 else 0.0
            knot_m[i] = m
    elif fresh:
        for i in range(4):
            w[W_M + i] = w[W_MCMD + i]
            w[W_SAT + i] = w[W_CSAT + i]
            knot_m[i] = w[W_M + i]
    return scale


@nb.njit(cache=True, inline="always", error_model="numpy", nogil=True)
def _record_pointers(acc, states, stuck, torques, saturated, current, e_elec):
    """Pointers (:mod:`.pointers`) of the energy accumulator and the records, in this order
    (the loops' arguments: the caller keeps them alive)."""
    return (
        data_pointer(acc),
        data_pointer(states),
        data_pointer(stuck),
        data_pointer(torques),
        data_pointer(saturated),
        data_pointer(current),
        data_pointer(e_elec),
    )


@nb.njit(cache=True, error_model="numpy", nogil=True)
def drive_loop_noslip(
    s0, dt, n_steps, record_every, p, c, cmd_t, cmd_v, states, stuck, torques, saturated,
    current, e_elec, acc, work,
):  # fmt: skip
    """Run a no-slip model (state 6) under the drive train for n_steps steps of dt from s0;
    records every ``record_every`` steps into states (n_rec, 6), stuck (n_rec,), torques
    (n_rec, 4) [N m] and saturated (n_rec, 4) (boolean flags). Record 0 holds the initial
    state with the first step's torques. With ``record_every`` > 1 the loop also accounts
    the energy of every step (acc (4, 4), E_* columns) and records current (n_rec, 4) [A]
    and e_elec (n_rec,) [J]; with 1 :func:`derive` does it after the run from the samples
    (the same arithmetic in the same order: the same numbers, and the loop keeps to what
    the next step needs). The commanded wheel speeds and the twist scale of the samples are
    functions of the command alone (:func:`derive_command`); the loop leaves in ``work``
    (WORK_SIZE zeros, its working row, W_* offsets) the smallest scale recorded and its
    first sample (W_SMIN, W_SFIRST). Storing them per step cost ~40 bytes a step of fresh
    memory, the page faults of a long run.

    Every array is used through a pointer (:mod:`.pointers`; all C-contiguous): handed to
    the inlined leaves, an array costs a reference count each time (~5 ns a call), a
    pointer nothing. The arrays themselves are arguments (the caller keeps them alive) or
    are passed to the model step in the loop (alive to its end)."""
    s = s0.copy()
    nxt = np.empty(6)
    knot_t = np.zeros(1)
    knot_m = np.zeros((1, 1, 4))
    pq = data_pointer(p)
    cq = data_pointer(c)
    csched = schedule(cmd_t, cmd_v)
    sq = data_pointer(s)
    nq = data_pointer(nxt)
    kq = data_pointer(knot_m)
    w = data_pointer(work)
    aq, st, stk, tq, sat, cur, eel = _record_pointers(
        acc, states, stuck, torques, saturated, current, e_elec
    )
    n_sub = int(cq[C_NSUB])
    scale = 1.0
    smin = 1.0  # the smallest twist scale recorded, and its first sample (the run's note)
    first = -1
    # the next step that (re)computes the command: a counter, not n % n_sub (an integer
    # division per step on the path to the torques); torque mode: the first step only
    next_ctl = 0
    for j in range(6):
        st[j] = sq[j]
    stk[0] = 0
    rec = 1
    count = 0
    # a constant torque command is evaluated once (the schedule is held outside its knot)
    every_step = cq[C_MODE] == MODE_TORQUE and csched[2] > 1
    account = record_every > 1
    motor = cq[C_MOTOR] > 0.5
    pi = cq[C_MODE] != MODE_TORQUE
    # the wheel rates at a step's start: for the motor's clip, the PI loops, the energies
    need_rates = account or motor or pi
    if need_rates:
        _noslip_rates(sq, pq, cq, w, W_RATES)
    # the vehicle row as an int64 variable, not the literal 0: a literal would make numba
    # compile the whole model step a second time beside the int64 copy the plain runs use
    k0 = np.int64(0)
    for n in range(n_steps):
        t = n * dt
        # the first step, every step of a torque schedule, every control instant (PI)
        fresh = n == next_ctl or every_step
        if fresh and pi:
            next_ctl = n + n_sub
        if fresh or motor:
            scale = _step_torques(fresh, n, t, dt, w, cq, csched, scale, kq)
        held = rk4_step_events(s, t, dt, knot_t, knot_m, k0, p, nxt)[1]
        if n == 0:
            smin, first = _record(0, w, scale, smin, first, tq, sat)
        if account:
            _noslip_rates(nq, pq, cq, w, W_RATES1)
            for i in range(4):
                w[W_CUR + i] = _account(w[W_M + i], w[W_RATES + i], w[W_RATES1 + i], dt, cq, aq, i)
                w[W_RATES + i] = w[W_RATES1 + i]  # the next step starts where this one ended
            if n == 0:
                _record_energy(0, w, aq, cur, eel)
        elif need_rates:
            _noslip_rates(nq, pq, cq, w, W_RATES)
        for j in range(6):
            sq[j] = nq[j]
        count += 1
        if count == record_every:
            count = 0
            for j in range(6):
                st[6 * rec + j] = sq[j]
            stk[rec] = 1 if held else 0
            smin, first = _record(rec, w, scale, smin, first, tq, sat)
            if account:
                _record_energy(rec, w, aq, cur, eel)
            rec += 1
    w[W_SMIN] = smin
    w[W_SFIRST] = first


@nb.njit(cache=True, error_model="numpy", nogil=True)
def drive_loop_slip(
    s0, dt, n_steps, record_every, p, c, cmd_t, cmd_v, states, stuck, torques, saturated,
    current, e_elec, acc, work,
):  # fmt: skip
    """As :func:`drive_loop_noslip` for the model ``slip`` (state 10: the wheel rates are
    states; stuck: all four wheels held at zero rate in the step)."""
    s = s0.copy()
    nxt = np.empty(10)
    held4 = np.zeros(4, dtype=np.bool_)
    ws = np.zeros(WORKSPACE_SIZE)
    knot_t = np.zeros(1)
    knot_m = np.zeros((1, 1, 4))
    cq = data_pointer(c)
    csched = schedule(cmd_t, cmd_v)
    sq = data_pointer(s)
    nq = data_pointer(nxt)
    kq = data_pointer(knot_m)
    w = data_pointer(work)
    aq, st, stk, tq, sat, cur, eel = _record_pointers(
        acc, states, stuck, torques, saturated, current, e_elec
    )
    n_sub = int(cq[C_NSUB])
    scale = 1.0
    smin = 1.0  # the smallest twist scale recorded, and its first sample (the run's note)
    first = -1
    # the next step that (re)computes the command: a counter, not n % n_sub (an integer
    # division per step on the path to the torques); torque mode: the first step only
    next_ctl = 0
    for j in range(10):
        st[j] = sq[j]
    stk[0] = 0
    rec = 1
    count = 0
    every_step = cq[C_MODE] == MODE_TORQUE and csched[2] > 1
    account = record_every > 1
    motor = cq[C_MOTOR] > 0.5
    pi = cq[C_MODE] != MODE_TORQUE
    # the vehicle row as an int64 variable, not the literal 0: a literal would make numba
    # compile the whole model step a second time beside the int64 copy the plain runs use
    k0 = np.int64(0)
    for n in range(n_steps):
        t = n * dt
        for i in range(4):
            w[W_RATES + i] = sq[6 + i]
        # the first step, every step of a torque schedule, every control instant (PI)
        fresh = n == next_ctl or every_step
        if fresh and pi:
            next_ctl = n + n_sub
        if fresh or motor:
            scale = _step_torques(fresh, n, t, dt, w, cq, csched, scale, kq)
        slip_step(s, t, dt, knot_t, knot_m, k0, p, nxt, held4, ws)
        if n == 0:
            smin, first = _record(0, w, scale, smin, first, tq, sat)
        if account:
            for i in range(4):
                w[W_CUR + i] = _account(w[W_M + i], w[W_RATES + i], nq[6 + i], dt, cq, aq, i)
            if n == 0:
                _record_energy(0, w, aq, cur, eel)
        for j in range(10):
            sq[j] = nq[j]
        count += 1
        if count == record_every:
            count = 0
            for j in range(10):
                st[10 * rec + j] = sq[j]
            stk[rec] = 1 if held4[0] and held4[1] and held4[2] and held4[3] else 0
            smin, first = _record(rec, w, scale, smin, first, tq, sat)
            if account:
                _record_energy(rec, w, aq, cur, eel)
            rec += 1
    w[W_SMIN] = smin
    w[W_SFIRST] = first


@nb.njit(cache=True, error_model="numpy", nogil=True)
def derive(states, torques, record_every, dt, p, c, rates, current, e_elec, acc):
    """The drive signals that are functions of the recorded samples, after the run: the
    wheel rates (n_rec, 4) [rad/s] at the samples (no-slip: JR nu / R from the twist; slip:
    the rate states) and, with ``record_every`` 1, the energies of every step (from the
    rates at its two ends and its torque, the torque of the sample that ends it) into acc,
    the current (n_rec, 4) [A] and the cumulative electrical energy e_elec (n_rec,) [J]
    (sample 0 holds the first step's, as the loop records its torques)."""
    n_rec = states.shape[0]
    slip = states.shape[1] > 6
    p = data_pointer(p)  # the inlined leaves take pointers (no reference counts)
    c = data_pointer(c)
    # indexed, not through row views (a view per row costs a reference count update)
    for k in range(n_rec):
        for i in range(4):
            if slip:
                rates[k, i] = states[k, 6 + i]
            else:
                rates[k, i] = _noslip_rate(p, c, i, states[k, 3], states[k, 4], states[k, 5])
    if record_every != 1:
        return
    # wheel by wheel with the sums in registers (through acc, every row waited for the
    # last row's stores); the same additions in the same order as the loop's _account
    cum = np.empty((n_rec, 4))  # cumulative electrical energy per wheel
    for i in range(4):
        e_el = 0.0
        e_me = 0.0
        e_cu = 0.0
        e_ge = 0.0
        for k in range(1, n_rec):
            cur, elec, mech, cu, gear = _step_energy(
                torques[k, i], rates[k - 1, i], rates[k, i], dt, c
            )
            current[k, i] = cur
            e_el += elec
            e_me += mech
            e_cu += cu
            e_ge += gear
            cum[k, i] = e_el
        current[0, i] = current[1, i]
        acc[i, E_ELEC] += e_el
        acc[i, E_MECH] += e_me
        acc[i, E_CU] += e_cu
        acc[i, E_GEAR] += e_ge
    for k in range(1, n_rec):
        e = 0.0
        for i in range(4):
            e += cum[k, i]
        e_elec[k] = e
    e_elec[0] = e_elec[1]


@nb.njit(cache=True, error_model="numpy", nogil=True)
def derive_command(record_every, dt, c, cmd_t, cmd_v, command, scales):
    """The commanded wheel speeds (n_rec, 4) [rad/s] (NaN in torque mode) and the twist
    scale (n_rec,) at the samples, after the run: the command of the control instant that
    started the period of the step ending at each sample (sample 0: the first step's), by
    the loop's own :func:`_command_speeds` at the same time n dt (the same numbers). A
    constant command (one knot) is evaluated once, as the loop does."""
    n_rec = scales.shape[0]
    c = data_pointer(c)
    if c[C_MODE] == MODE_TORQUE:
        for k in range(n_rec):
            for i in range(4):
                command[k, i] = np.nan
            scales[k] = 1.0
        return
    work = np.zeros(WORK_SIZE)
    w = data_pointer(work)
    csched = schedule(cmd_t, cmd_v)
    n_sub = int(c[C_NSUB])
    scale = 1.0
    for k in range(n_rec):
        if k == 0 or csched[2] > 1:
            n = 0 if k == 0 else k * record_every - 1  # the step that ends at sample k
            scale = _command_speeds((n - n % n_sub) * dt, c, csched, w)
        for i in range(4):
            command[k, i] = w[W_WCMD + i]
        scales[k] = scale


def control_row(
    mode: int,
    n_sub: int,
    kp: float = 0.0,
    ki: float = 0.0,
    feedforward: bool = False,
    ff_k: np.ndarray | None = None,
    ff_f0: np.ndarray | None = None,
    jac: np.ndarray | None = None,
    max_wheel_speed_rad_s: float | None = None,
    motor=None,
    radii_m: np.ndarray | None = None,
) -> np.ndarray:
    """The control row the loops read (layout: the C_* offsets of this module).
    ``radii_m``: the wheel radii of the no-slip model's row (its rates from the twist)."""
    c = np.zeros(CONTROL_SIZE)
    c[C_MODE] = mode
    c[C_NSUB] = n_sub
    c[C_KP] = kp
    c[C_KI] = ki
    c[C_FF] = 1.0 if feedforward else 0.0
    c[C_FFK : C_FFK + 4] = 0.0 if ff_k is None else ff_k
    c[C_FF0 : C_FF0 + 4] = 0.0 if ff_f0 is None else ff_f0
    c[C_JAC : C_JAC + 12] = 0.0 if jac is None else np.asarray(jac, dtype=float).ravel()
    c[C_WMAX] = math.inf if max_wheel_speed_rad_s is None else max_wheel_speed_rad_s
    c[C_GEAR] = 1.0
    c[C_ETA] = 1.0
    if motor is not None:
        c[C_MOTOR] = 1.0
        c[C_KT] = motor.torque_constant_Nm_per_A
        c[C_KE] = motor.back_emf_V_s_per_rad
        c[C_RES] = motor.resistance_ohm
        c[C_GEAR] = motor.gear_ratio
        c[C_ETA] = motor.gear_efficiency
        c[C_TMAX], c[C_TU], c[C_TW], c[C_GD], c[C_GB] = motor.limit_constants
    if radii_m is not None:
        c[C_INVR : C_INVR + 4] = 1.0 / np.asarray(radii_m, dtype=float)
    return c


def run_drive_loop(
    slip: bool,
    s0: np.ndarray,
    dt: float,
    n_steps: int,
    record_every: int,
    params: np.ndarray,
    control: np.ndarray,
    cmd_t: np.ndarray,
    cmd_v: np.ndarray,
) -> tuple[dict[str, Any], Callable[[], dict[str, np.ndarray]]]:
    """Allocate the records and run the compiled loop of one vehicle; returns the records
    and a function that derives, when called, the signals that follow from the samples
    and the command (:func:`derive`: rates, current, electrical_energy, energies;
    :func:`derive_command`: command, scale; a run whose caller never reads them does not
    pay for them, as a trajectory's derived signals). ``cmd_v`` (K, 4): torques [N m],
    wheel speeds [rad/s] or twists (vx, vy, omega, 0) at the knot times ``cmd_t`` (K,) [s],
    piecewise linear, held outside. The records by name: states, stuck, torques,
    saturated, the smallest twist scale of the samples (``smallest_scale``, a float) and
    the first sample scaled below 1 (``first_scaled``, an int, -1: none), and (filled by
    the function) command, scale, rates, current, electrical_energy (per sample, see
    :func:`drive_loop_noslip`, :func:`derive`) and energies (4, 4; E_* columns)."""
    n_rec = n_steps // record_every + 1
    dim = s0.shape[0]
    out: dict[str, Any] = {
        "states": np.empty((n_rec, dim)),
        "stuck": np.zeros(n_rec, dtype=np.bool_),
        "torques": np.empty((n_rec, 4)),
        "saturated": np.empty((n_rec, 4), dtype=np.bool_),
        "command": np.empty((n_rec, 4)),
        "scale": np.empty(n_rec),
        "rates": np.empty((n_rec, 4)),
        "current": np.empty((n_rec, 4)),
        "electrical_energy": np.empty(n_rec),
        "energies": np.zeros((4, 4)),
    }
    params = np.ascontiguousarray(params, dtype=np.float64)
    control = np.ascontiguousarray(control, dtype=np.float64)
    cmd_t = np.ascontiguousarray(cmd_t, dtype=np.float64)
    cmd_v = np.ascontiguousarray(np.asarray(cmd_v, dtype=np.float64).reshape(1, -1, 4))
    dt = float(dt)
    record_every = int(record_every)
    work = np.zeros(WORK_SIZE)
    fn = drive_loop_slip if slip else drive_loop_noslip
    fn(
        np.ascontiguousarray(s0, dtype=np.float64),
        dt,
        int(n_steps),
        record_every,
        params,
        control,
        cmd_t,
        cmd_v,
        out["states"],
        out["stuck"],
        out["torques"],
        out["saturated"],
        out["current"],
        out["electrical_energy"],
        out["energies"],
        work,
    )
    out["smallest_scale"] = float(work[W_SMIN])
    out["first_scaled"] = int(work[W_SFIRST])

    def finish() -> dict[str, np.ndarray]:
        derive(
            out["states"],
            out["torques"],
            record_every,
            dt,
            params,
            control,
            out["rates"],
            out["current"],
            out["electrical_energy"],
            out["energies"],
        )
        derive_command(record_every, dt, control, cmd_t, cmd_v, out["command"], out["scale"])
        names = ("command", "scale", "rates", "current", "electrical_energy", "energies")
        return {k: out[k] for k in names}

    return out, finish
