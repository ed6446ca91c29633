"""The two integrators of the 6-state no-slip models: compiled fixed-step RK4 for a batch
(:func:`run_batch`) and the adaptive high-accuracy reference for one vehicle
(:func:`reference`, scipy ``solve_ivp`` DOP853), which the tests hold the RK4 kernel to.

Both integrate the right-hand side of :mod:`.kernel` with the same stick-slip law, and
both locate its events (a wheel reaching zero speed, a stuck wheel breaking loose).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..drive import TorqueSchedule
from . import kernel as K
from .layout import KERNEL_PARAMS

#: From this batch size on, :func:`run_batch` uses the blocked kernel (two blocks of 64 per
#: thread at least; our choice).
BLOCKED_MIN_BATCH = 256

#: Below this batch size :func:`run_batch` uses the serial kernel (thread start-up costs
#: more than it saves; our measurement).
THREADED_MIN_BATCH = 32

#: Bound on mode changes per reference run: a guard that turns a stalled reference into an
#: error instead of a hang (our choice).
MAX_EVENT_HOPS = 10_000


#: What each family of compiled functions is called in the progress line, and its compile
#: time from a cold cache on a 2-core machine [s] (our measurement, for the progress line
#: only; each family measured first in a fresh cache).
COMPILE_NOTICE = {
    "serial": ("the dynamics kernels", 20),
    "threaded": ("the dynamics kernels", 25),
    "blocked": ("the dynamics kernels", 85),
    "slip": ("the dynamics kernels", 15),
    "validity": ("the adhesion validity check", 20),
}

_announced: set[str] = set()


def _is_cold(dispatcher) -> bool:
    """True if a numba ``cache=True`` dispatcher has nothing compiled in this process and
    no valid cache index on disk (its first call will compile). Reads numba's cache
    index the way numba does (same source stamp and version); False if numba's internals
    differ from what this expects (the notice is then skipped, nothing else changes)."""
    try:
        if dispatcher.overloads:
            return False
        return not dispatcher._cache._cache_file._load_index()
    except Exception:  # noqa: BLE001 - a progress line must never break a run
        return False


def compiled_for(dispatcher, *args) -> bool:
    """True if calling a numba ``cache=True`` dispatcher with ``args`` would not compile:
    this process has compiled or loaded it for their types, or numba's on-disk cache holds
    it for them (the index entry numba itself looks up, for the same argument types, source
    stamp, machine and numba version, and the data file it names: numba writes the index
    before the data, both by atomic renames, so a half-written entry counts as absent).
    False if numba's internals differ from what this expects (as :func:`_is_cold`, the
    one other reader of them)."""
    try:
        sig = tuple(dispatcher.typeof_pyval(a) for a in args)
        if sig in dispatcher.overloads:
            return True
        cache = dispatcher._cache
        index = cache._cache_file
        name = index._load_index().get(cache._index_key(sig, dispatcher.targetctx.codegen()))
        return name is not None and Path(index._data_path(name)).is_file()
    except Exception:  # noqa: BLE001 - only a choice between paths of equal results
        return False


def announce_compile(family: str, *dispatchers) -> None:
    """Print one progress line to stderr before the first call of compiled kernels whose
    numba cache is cold (first use in a fresh environment); silent when the cache holds
    them (every later process) and after the first notice of a process."""
    if family in _announced or not any(_is_cold(d) for d in dispatchers):
        return
    _announced.add(family)
    what, est = COMPILE_NOTICE.get(family, ("the dynamics kernels", 20))
    print(
        f"mecanum: compiling {what} (first use only, ~{est} s)...",
        file=sys.stderr,
        flush=True,
    )


def sample_times(n_steps: int, dt_s: float, record_every: int) -> np.ndarray:
    """The recorded sample times [s] of a fixed-step run of ``n_steps`` steps of ``dt_s``
    keeping every ``record_every``-th: (j dt) k for j = 0 .. n_steps // k, in one array
    (the products in place: a long run's temporaries cost more than the arithmetic),
    bitwise ``np.arange(n) * dt * k``. Every fixed-step run's times (:func:`run_batch`'s
    callers, the drive-train and tracking loops, the slip model)."""
    t = np.arange(n_steps // record_every + 1, dtype=float)
    t *= dt_s
    if record_every != 1:  # x * 1 is x: no pass
        t *= record_every
    return t


def call_batch_kernel(
    fn: Callable[..., None],
    state0: np.ndarray,
    t0: float,
    dt: float,
    n_steps: int,
    record_every: int,
    knot_t: np.ndarray,
    knot_m: np.ndarray,
    params: np.ndarray,
    stuck_shape_tail: tuple[int, ...] = (),
) -> tuple[np.ndarray, np.ndarray]:
    """Marshal the arguments of a compiled batch integrator (every model's kernels share
    the signature ``fn(state0, t0, dt, n_steps, record_every, knot_t, knot_m, params, out,
    stuck)``), allocate its outputs and call it once: one compiled specialisation per
    kernel (float64 C arrays, Python scalars as float / int).

    Returns (states (n_rec, N, n_state), stuck (n_rec - 1, N, *stuck_shape_tail) bool),
    n_rec = n_steps // record_every + 1."""
    state0 = np.ascontiguousarray(state0, dtype=np.float64)
    n = state0.shape[0]
    n_rec = n_steps // record_every + 1
    out = np.empty((n_rec, n, state0.shape[1]))
    stuck = np.zeros((max(n_rec - 1, 0), n, *stuck_shape_tail), dtype=np.bool_)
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

    Picks the serial kernel below :data:`THREADED_MIN_BATCH` vehicles, the threaded one up
    to :data:`BLOCKED_MIN_BATCH`, and the blocked kernel of :mod:`.kernel_blocked` (SIMD
    over vehicles, wheels held at rest included; agrees to rounding) above.
    """
    n = len(state0)
    if n >= BLOCKED_MIN_BATCH:
        # imported here: creating its compiled functions took ~25 ms of every process that
        # imports mecanum (the command line's start), most of which run single vehicles
        from .kernel_blocked import rk4_batch_blocked

        fn, family = rk4_batch_blocked, "blocked"
    elif n >= THREADED_MIN_BATCH:
        fn, family = K.rk4_batch_parallel, "threaded"
    else:
        fn, family = K.rk4_batch_serial, "serial"
    # only the kernel, which every caller compiles here: the derived outputs and the
    # initial-stuck test are compiled when first needed, which a batch may never do (listing
    # them made a warm batch run announce a compile it did not do)
    announce_compile(family, fn)
    return call_batch_kernel(fn, state0, t0, dt, n_steps, record_every, knot_t, knot_m, params)


def initially_stuck(s0: np.ndarray, torques0: np.ndarray, params: np.ndarray) -> bool:
    """Whether the initial state is held at rest under the initial torques."""
    return bool(
        K.is_stuck(np.ascontiguousarray(s0, float), np.ascontiguousarray(torques0, float), params)
    )


def reference(
    s0: np.ndarray,
    t_eval: np.ndarray,
    schedule: TorqueSchedule,
    params: np.ndarray,
    rtol: float,
    atol: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Adaptive DOP853 reference, event-driven: one ``solve_ivp`` per mode.

    Integrates between schedule knots (so kinks in the input fall on segment ends); within
    a segment, each mode (stuck set and Coulomb signs, :func:`.kernel.mode_of`) runs until a
    terminal event: a rolling wheel reaches zero speed (event function sign(v_i) v_i), a
    wheel leaving rest turns back (sign(v_i) v_i + VZERO), or the stuck wheels' holding
    margin (:func:`.kernel.margin_of`) reaches zero; there the mode is solved again.
    Returns the states at ``t_eval`` and whether all four wheels were stuck there.
    """
    from scipy.integrate import solve_ivp

    knots = schedule.times_s
    m_knots = schedule.torques_Nm
    jr = KERNEL_PARAMS.get(params, "JR")

    seg_end = [np.inf]  # end of the current segment: torques there are its left limit

    def torque(t: float) -> np.ndarray:
        m = np.empty(4)
        K.torque_at_side(t, knots, m_knots, 0, t >= seg_end[0], m)
        return m

    t_end = float(t_eval[-1])
    bounds = sorted({float(t_eval[0]), t_end, *[float(k) for k in knots if t_eval[0] < k < t_end]})
    out = np.empty((t_eval.size, 6))
    stuck = np.zeros(t_eval.size, dtype=bool)
    y = np.asarray(s0, dtype=float).copy()
    hops = 0
    out[0] = y
    last: tuple | None = None  # the mode that ended at the last event, and its signs
    for a, b in zip(bounds[:-1], bounds[1:]):
        t = a
        seg_end[0] = b
        while t < b:
            sig = np.empty(4)
            smask, cand = K.mode_of(y, torque(t), params, sig)
            smask, cand = int(smask), int(cand)
            if last is not None and (smask, cand) == last[:2] and np.array_equal(sig, last[2]):
                # the event's root landed a hair before the switch: step over it with the
                # old mode (our choice: 1e-12 of the remaining time, at least 1e-13 s)
                hop = min(b - t, max(1e-13, 1e-12 * (b - t)))
                ds = np.empty(6)
                K.deriv_mode(y, torque(t), params, smask, sig, ds)
                y = y + hop * ds
                t += hop
                last = None
                continue
            at_rest = smask == 15 and KERNEL_PARAMS.get(params, "JR_rank3") > 0.5
            if at_rest:
                y[3:] = 0.0

            def rhs(tt, yy, smask=smask, sig=sig):
                ds = np.empty(6)
                K.deriv_mode(yy, torque(tt), params, smask, sig, ds)
                return ds

            events = []
            for i in range(4):
                if smask >> i & 1:
                    continue
                off = K.VZERO if cand >> i & 1 else 0.0

                def crossing(tt, yy, i=i, off=off, sg=float(sig[i])):
                    return sg * float(jr[i] @ yy[3:]) + off

                events.append(crossing)
            if smask:

                def release(tt, yy, smask=smask, sig=sig):
                    return float(K.margin_of(yy, torque(tt), params, smask, sig))

                events.append(release)
            for ev in events:
                ev.terminal = True  # type: ignore[attr-defined]
                ev.direction = -1  # type: ignore[attr-defined]
            sol = solve_ivp(
                rhs,
                (t, b),
                y,
                method="DOP853",
                rtol=rtol,
                atol=atol,
                dense_output=True,
                events=events or None,
            )
            t_stop = float(sol.t[-1])
            sel = (t_eval > t) & (t_eval <= t_stop)
            if np.any(sel):
                out[sel] = sol.sol(t_eval[sel]).T
                stuck[sel] = at_rest
            if t == t_eval[0]:
                stuck[0] = at_rest
            y = sol.y[:, -1].copy()
            last = (smask, cand, sig) if sol.status == 1 else None
            if sol.status == 1:
                hops += 1
                if hops > MAX_EVENT_HOPS:
                    raise RuntimeError(
                        f"reference integrator stalled at t = {t_stop:.6g} s ({hops} events)"
                    )
            t = t_stop if sol.status == 1 else b
    return out, stuck
