"""Closed-loop trajectory tracking (paper section 4, Fig. 13): controller + exact model.

The loop (one control period T, default 10 ms, zero-order hold, our choice of a typical
AGV controller rate):

1. project the centre of mass onto the reference path (:mod:`mecanum.control.trajectories`):
   cross-track error e [m] (left positive), tangent heading psi_ref, curvature kappa, and the
   exact error rate de/dt = v . n [m/s];
2. the tracking law gives four torque increments: the paper's fuzzy controller
   (:mod:`mecanum.control.paper_controller`, 2 inputs e, de -> d_FL, d_FR, d_RL, d_RR) or the
   PID baseline (:mod:`mecanum.control.pid`) on the same inputs and wheel pattern;
3. an inner heading term, *separate from the paper's two-input controller* (our addition,
   documented in docs/controller.md): u_psi = k_psi wrap(psi_ref - psi) + k_omega (kappa v_t
   - omega) [N m] on the yaw pattern (-1, +1, -1, +1). It keeps the body (and therefore the
   base torque, which pushes along x_B) aligned with the path tangent; the crab correction
   of the paper's controller then pushes the vehicle sideways onto the path. ``heading =
   "fixed"`` holds a constant heading instead, ``"off"`` removes the term;
4. M_i = base_i + dM_i + yaw_i u_psi, clipped to the torque limits, held for the period while
   RK4 (``mecanum.dynamics.kernel.rk4_step``) integrates the exact model at dt.

Two implementations of the same loop: :func:`run_tracking` with ``engine="compiled"`` (the
whole loop in one numba function, the fast path) or ``engine="simulate"`` (the controller as
a callable drive of :func:`mecanum.simulate.simulate`); the tests check they agree.

Base torque 0.1 N m per wheel: paper section 3 and the Fig. 13 case. Torque limits +-0.25 N m
(our choice, below the adhesion-limited torque 0.27 N m of the paper's vehicle on concrete).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Annotated, Any, Literal

import numba as nb
import numpy as np
from pydantic import Field, field_validator, model_validator

from .config import Scenario, _Table, load_scenario
from .control import trajectories as tr
from .control.fuzzy_kernel import evaluate_compiled
from .control.paper_controller import (
    DEFAULT_D_ERROR_UNIVERSE_M_S,
    DEFAULT_ERROR_UNIVERSE_M,
    DEFAULT_OUTPUT_UNIVERSE_NM,
    PaperControllerDesign,
)
from .control.pid import PIDGains, pid_law
from .dynamics import kernel as K
from .errors import UserInputError
from .simulate import Trajectory, build_trajectory, prepare, simulate
from .surface import Surface
from .vehicle import Vehicle

__all__ = [
    "CompiledRun",
    "ControllerTable",
    "PIDGains",
    "ReferenceTable",
    "TrackingController",
    "TrackingDrive",
    "TrackingResult",
    "TrackingScenario",
    "comparison_table",
    "linear_gains",
    "load_tracking_scenario",
    "run_tracking",
    "track",
    "tracking_metrics",
    "tune_pid",
    "write_tracking_outputs",
]

CONTROLLERS = ("fuzzy", "pid")
ENGINES = ("compiled", "simulate")
HEADING_MODES = ("tangent", "fixed", "off")

#: Yaw pattern (FL, FR, RL, RR): turns the vehicle left (DESIGN.md 2, omega column of J).
YAW_PATTERN = np.array([-1.0, 1.0, -1.0, 1.0])

# controller parameter vector layout (float64)
CP_BASE = 0  # 4 base torques [N m]
CP_TMIN = 4
CP_TMAX = 5
CP_PAT = 6  # 4: pattern that moves the vehicle left (used by the PID)
CP_HMODE = 10  # 0 tangent, 1 fixed, 2 off
CP_HFIX = 11  # fixed heading [rad]
CP_KPSI = 12  # [N m / rad]
CP_KOM = 13  # [N m s / rad]
CP_KP = 14
CP_KI = 15
CP_KD = 16
CP_UMAX = 17
CP_ILIM = 18
CP_PERIOD = 19
CP_GE = 20  # fuzzy input scale of e [-]
CP_GDE = 21  # fuzzy input scale of de [-]
CP_GU = 22  # fuzzy output scale [-]
N_CP = 23


@dataclass(frozen=True)
class TrackingController:
    """Everything the closed loop needs besides the vehicle (SI units).

    Attributes:
        kind: "fuzzy" (the paper's controller) or "pid" (the baseline).
        design: the fuzzy controller (universes, terms, rules, pattern).
        pid: the PID gains.
        base_torques_Nm: base torque per wheel (paper Fig. 13 case: 0.1 N m each).
        torque_limits_Nm: (min, max) per wheel torque after adding the corrections.
        control_period_s: zero-order-hold period (our choice: 10 ms).
        heading: "tangent" (follow the path tangent), "fixed" or "off" (inner heading term).
        heading_fixed_rad: heading held with ``heading = "fixed"``.
        k_heading_Nm_per_rad, k_yaw_rate_Nm_s_per_rad: gains of the inner heading term (our
            choice: closed-loop yaw natural frequency ~6 rad/s with damping ~0.8 for the
            paper's vehicle, I_eff = 0.96 kg m^2, yaw lever 4 L / R = 46.4).
        window_m: projection search window (see :mod:`mecanum.control.trajectories`).
        error_scale, d_error_scale, output_scale: scale factors of the fuzzy controller
            (the classical fuzzy-PD scaling gains): it sees (error_scale e, d_error_scale de)
            and its outputs are multiplied by output_scale [-]; 1 by default (the universes
            already carry the units).
    """

    kind: str = "fuzzy"
    design: PaperControllerDesign = field(default_factory=PaperControllerDesign)
    pid: PIDGains = field(default_factory=PIDGains)
    base_torques_Nm: tuple[float, float, float, float] = (0.1, 0.1, 0.1, 0.1)
    torque_limits_Nm: tuple[float, float] = (-0.25, 0.25)
    control_period_s: float = 0.01
    heading: str = "tangent"
    heading_fixed_rad: float = 0.0
    k_heading_Nm_per_rad: float = 0.75
    k_yaw_rate_Nm_s_per_rad: float = 0.2
    window_m: float = tr.DEFAULT_WINDOW_M
    error_scale: float = 1.0
    d_error_scale: float = 1.0
    output_scale: float = 1.0

    def __post_init__(self) -> None:
        if self.kind not in CONTROLLERS:
            raise UserInputError("controller.kind", self.kind, f"one of {CONTROLLERS}")
        if self.heading not in HEADING_MODES:
            raise UserInputError("controller.heading", self.heading, f"one of {HEADING_MODES}")
        lo, hi = self.torque_limits_Nm
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise UserInputError(
                "controller.torque_limits_Nm", [lo, hi], "two finite numbers min < max"
            )
        if not (self.control_period_s > 0 and math.isfinite(self.control_period_s)):
            raise UserInputError(
                "controller.control_period_s", self.control_period_s, "a number > 0"
            )

    def with_kind(self, kind: str) -> TrackingController:
        """The same loop with another tracking law ("fuzzy" or "pid")."""
        return replace(self, kind=kind)

    def param_vector(self) -> np.ndarray:
        """The float64 parameter vector of the compiled law (layout CP_*)."""
        cp = np.zeros(N_CP)
        cp[CP_BASE : CP_BASE + 4] = self.base_torques_Nm
        cp[CP_TMIN], cp[CP_TMAX] = self.torque_limits_Nm
        cp[CP_PAT : CP_PAT + 4] = self.design.pattern_array
        cp[CP_HMODE] = HEADING_MODES.index(self.heading)
        cp[CP_HFIX] = self.heading_fixed_rad
        cp[CP_KPSI] = self.k_heading_Nm_per_rad
        cp[CP_KOM] = self.k_yaw_rate_Nm_s_per_rad
        g = self.pid
        cp[CP_KP], cp[CP_KI], cp[CP_KD] = g.kp, g.ki, g.kd
        cp[CP_UMAX], cp[CP_ILIM] = g.u_max, g.i_limit
        cp[CP_PERIOD] = self.control_period_s
        cp[CP_GE] = self.error_scale
        cp[CP_GDE] = self.d_error_scale
        cp[CP_GU] = self.output_scale
        return cp


# ---------------------------------------------------------------------------------------
# the compiled law and loop


@nb.njit(cache=True, inline="always", error_model="numpy")
def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@nb.njit(cache=True, error_model="numpy")
def control_step(kind, fa, fws, counts, cp, table, closed, window, cstate, s, m, xin, fout, proj):
    """One control update from state ``s`` (X, Y, psi, vx, vy, omega): wheel torques ``m``
    [N m] (in place). ``cstate`` = (projection index, PID integral) is updated. kind 0 =
    fuzzy (``fa`` a FuzzyArrays), 1 = PID. Returns (e [m], de/dt [m/s])."""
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
        evaluate_compiled(fa, xin, fout, counts, fws)
        for i in range(4):
            m[i] = cp[CP_GU] * fout[i]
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
    for i in range(4):
        v = cp[CP_BASE + i] + m[i] + sgn[i] * u_psi
        if v < cp[CP_TMIN]:
            v = cp[CP_TMIN]
        elif v > cp[CP_TMAX]:
            v = cp[CP_TMAX]
        m[i] = v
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
    m = np.empty(4)
    states[0, :] = s
    stuck[0] = False
    step = 0
    while step < n_steps:
        control_step(
            kind, fa, fws, counts, cp, table, closed, window, cstate, s, m, xin, fout, proj
        )
        for i in range(4):
            knot_m[0, 0, i] = m[i]
        if step == 0:
            torques[0, :] = m
        steps = min(n_sub, n_steps - step)
        for j in range(steps):
            held = K.rk4_step(s, (step + j) * dt, dt, knot_t, knot_m, 0, p, nxt, ws)
            s[:] = nxt
            g = step + j + 1
            if g % record_every == 0:
                r = g // record_every
                states[r, :] = s
                torques[r, :] = m
                stuck[r] = held
        step += steps


class TrackingDrive:
    """The tracking law as a drive callable ``(t, state) -> torques`` for
    :func:`mecanum.simulate.simulate` (stateful: projection index, PID integral; call
    :meth:`reset` before reusing it for another run)."""

    def __init__(self, controller: TrackingController, path: tr.ReferencePath):
        self.controller = controller
        self.path = path
        self.system = controller.design.system()
        self.fa = self.system.compile()
        self.kind = CONTROLLERS.index(controller.kind)
        self.cp = controller.param_vector()
        self.window = path.window_segments(controller.window_m)
        self.fws = np.empty(self.fa.ws_size)
        self.xin = np.empty(2)
        self.fout = np.empty(self.fa.n_out)
        self.proj = np.empty(tr.N_PROJ)
        self.counts = np.zeros(self.fa.n_in, dtype=np.int64)
        self.cstate = np.array([-1.0, 0.0])
        self.log: list[tuple[float, float, float]] = []

    def reset(self) -> None:
        """Forget the run's state (projection index, integral, clip counts, log)."""
        self.cstate[:] = (-1.0, 0.0)
        self.counts[:] = 0
        self.log.clear()

    def __call__(self, t: float, state: np.ndarray) -> np.ndarray:
        m = np.empty(4)
        s = np.ascontiguousarray(state, dtype=float)
        e, de = control_step(
            self.kind,
            self.fa,
            self.fws,
            self.counts,
            self.cp,
            self.path.table,
            self.path.closed,
            self.window,
            self.cstate,
            s,
            m,
            self.xin,
            self.fout,
            self.proj,
        )
        self.log.append((float(t), float(e), float(de)))
        return m


# ---------------------------------------------------------------------------------------
# results and metrics


@dataclass(frozen=True)
class TrackingResult:
    """One closed-loop run: the trajectory, the path, the errors along it and the metrics.

    Attributes (SI): trajectory (a :class:`mecanum.simulate.Trajectory`); path;
    controller; cross_track (n,) [m] (left positive); d_cross_track (n,) [m/s];
    heading_error (n,) psi - psi_ref wrapped [rad]; arc_length (n,) [m]; ref_point (n, 2)
    nearest path point [m]; metrics (dict, see :func:`tracking_metrics`);
    clip_counts {input: number of control updates with the input outside its universe}.
    """

    trajectory: Trajectory
    path: tr.ReferencePath
    controller: TrackingController
    cross_track: np.ndarray
    d_cross_track: np.ndarray
    heading_error: np.ndarray
    arc_length: np.ndarray
    ref_point: np.ndarray
    metrics: dict[str, Any]
    clip_counts: dict[str, int]
    engine: str
    wall_time_s: float
    scenario: Any = None

    def to_dataframe(self):
        """Trajectory columns plus e, de, heading error, arc length, reference point."""
        df = self.trajectory.to_dataframe()
        df["cross_track_m"] = self.cross_track
        df["d_cross_track_m_s"] = self.d_cross_track
        df["heading_error_rad"] = self.heading_error
        df["arc_length_m"] = self.arc_length
        df["X_ref"] = self.ref_point[:, 0]
        df["Y_ref"] = self.ref_point[:, 1]
        return df


def _errors_along(traj: Trajectory, path: tr.ReferencePath, window_m: float) -> dict:
    pr = path.project(traj.X, traj.Y, window_m)
    c, s = np.cos(traj.psi), np.sin(traj.psi)
    vxw = traj.vx * c - traj.vy * s
    vyw = traj.vx * s + traj.vy * c
    de = -vxw * pr["ty"] + vyw * pr["tx"]
    herr = (traj.psi - pr["psi_ref"] + math.pi) % (2 * math.pi) - math.pi
    return {
        "e": pr["e"],
        "de": de,
        "herr": herr,
        "s": pr["s"],
        "ref": np.column_stack([pr["cx"], pr["cy"]]),
    }


def _rms(x: np.ndarray) -> float | None:
    return float(np.sqrt(np.mean(x**2))) if x.size else None


def _max_abs(x: np.ndarray) -> float | None:
    return float(np.max(np.abs(x))) if x.size else None


def tracking_metrics(
    traj: Trajectory,
    path: tr.ReferencePath,
    controller: TrackingController,
    err: dict,
) -> dict[str, Any]:
    """Metrics of a tracking run (SI units).

    * ``rms_cross_track_m``, ``max_cross_track_m``: over the whole run;
    * ``*_after_settle_m``: over the samples whose foot point lies beyond
      ``settle_arc_length_m`` of arc (sinusoid: one wavelength, also given as
      ``*_after_first_wavelength_m``);
    * ``rms_heading_error_rad``/``max_...``: psi - path tangent heading (after settling);
    * ``motor_energy_J``: integral of sum M_i phi_dot_i dt; ``resistance_energy_J``;
    * ``rms_torque_increment_Nm``/``max_...``: M - base over all wheels and samples (the
      control effort), ``saturated_fraction``: share of samples with a wheel at a limit;
    * ``distance_along_path_m``, ``mean_speed_m_s``, ``max_adhesion_use``.
    """
    e, herr, s = err["e"], err["herr"], err["s"]
    settle = path.settle_arc_length_m
    after = s >= settle
    inc = traj.torques - np.asarray(controller.base_torques_Nm)
    lo, hi = controller.torque_limits_Nm
    sat = np.any((traj.torques <= lo + 1e-12) | (traj.torques >= hi - 1e-12), axis=1)
    out: dict[str, Any] = {
        "controller": controller.kind,
        "reference": path.kind,
        "rms_cross_track_m": _rms(e),
        "max_cross_track_m": _max_abs(e),
        "settle_arc_length_m": settle,
        "settle_time_s": float(traj.t[np.argmax(after)]) if np.any(after) else None,
        "rms_cross_track_after_settle_m": _rms(e[after]),
        "max_cross_track_after_settle_m": _max_abs(e[after]),
        "rms_heading_error_rad": _rms(herr[after]),
        "max_heading_error_rad": _max_abs(herr[after]),
        "final_cross_track_m": float(e[-1]),
        "motor_energy_J": float(traj.cumulative(traj.motor_power)[-1]),
        "resistance_energy_J": float(traj.cumulative(traj.resistance_power)[-1]),
        "rms_torque_increment_Nm": _rms(inc),
        "max_torque_increment_Nm": _max_abs(inc),
        "saturated_fraction": float(np.mean(sat)),
        "distance_along_path_m": float(s[-1] - s[0]),
        "mean_speed_m_s": float(np.mean(traj.speed)),
        "final_speed_m_s": float(traj.speed[-1]),
        "max_adhesion_use": float(np.max(traj.adhesion_use)),
        "slip_predicted": bool(np.any(traj.slip)),
        "duration_s": float(traj.t[-1]),
        "dt_s": traj.dt_s,
        "control_period_s": controller.control_period_s,
    }
    if path.kind == "sinusoid":
        out["rms_cross_track_after_first_wavelength_m"] = out["rms_cross_track_after_settle_m"]
        out["max_cross_track_after_first_wavelength_m"] = out["max_cross_track_after_settle_m"]
        amp = path.params["amplitude_m"]
        if amp > 0 and out["rms_cross_track_after_settle_m"] is not None:
            out["rms_after_first_wavelength_over_amplitude"] = (
                out["rms_cross_track_after_settle_m"] / amp
            )
    return out


def track(
    vehicle: Vehicle,
    surface: Surface,
    path: tr.ReferencePath,
    controller: TrackingController,
    duration_s: float,
    dt_s: float = 1e-3,
    *,
    initial: Sequence[float] | np.ndarray | None = None,
    model: str = "exact",
    engine: str = "compiled",
    record_every: int = 1,
    **model_options: Any,
) -> TrackingResult:
    """Closed-loop run of ``controller`` on ``path`` (see the module docstring).

    Args:
        vehicle, surface: parameters; model: "exact" (default) or "paper".
        path: the reference (:mod:`mecanum.control.trajectories`).
        duration_s, dt_s: run length and integration step [s].
        initial: (X, Y, psi, vx, vy, omega); default: at rest at the path's start, heading
            along its tangent.
        engine: "compiled" (one numba loop, fast) or "simulate" (the law as a callable
            drive of :func:`mecanum.simulate.simulate`).
        record_every: keep every k-th step.
    """
    if engine not in ENGINES:
        raise UserInputError("engine", engine, f"one of {ENGINES}")
    if initial is None:
        x0, y0, p0 = path.start_pose()
        initial = (x0, y0, p0, 0.0, 0.0, 0.0)
    s0 = np.asarray(initial, dtype=float)
    period = controller.control_period_s
    n_sub = int(round(period / dt_s))
    if n_sub < 1 or abs(n_sub * dt_s - period) > 1e-9:
        raise UserInputError("controller.control_period_s", period, f"a multiple of dt_s = {dt_s}")
    t_wall = time.perf_counter()
    if engine == "simulate":
        drive = TrackingDrive(controller, path)
        traj = simulate(
            vehicle,
            surface,
            drive,
            duration_s,
            dt_s,
            model=model,
            initial=s0,
            control_period_s=period,
            record_every=record_every,
            **model_options,
        )
        counts = drive.counts.copy()
        system = drive.system
    else:
        traj, counts, system = _run_compiled_traj(
            vehicle,
            surface,
            path,
            controller,
            duration_s,
            dt_s,
            s0,
            model,
            record_every,
            model_options,
        )
    wall = time.perf_counter() - t_wall
    err = _errors_along(traj, path, controller.window_m)
    metrics = tracking_metrics(traj, path, controller, err)
    clip = (
        {n: int(c) for n, c in zip(system.input_names, counts)}
        if controller.kind == "fuzzy"
        else {}
    )
    metrics["fuzzy_inputs_clipped"] = clip
    return TrackingResult(
        trajectory=traj,
        path=path,
        controller=controller,
        cross_track=err["e"],
        d_cross_track=err["de"],
        heading_error=err["herr"],
        arc_length=err["s"],
        ref_point=err["ref"],
        metrics=metrics,
        clip_counts=clip,
        engine=engine,
        wall_time_s=wall,
    )


class CompiledRun:
    """A prepared compiled closed loop (arrays allocated once) for repeated runs: the
    benchmark and the tuner call :meth:`run` many times. ``run()`` returns the recorded
    states (n_rec, 6)."""

    def __init__(
        self,
        vehicle: Vehicle,
        surface: Surface,
        path: tr.ReferencePath,
        controller: TrackingController,
        duration_s: float,
        dt_s: float = 1e-3,
        initial: Sequence[float] | np.ndarray | None = None,
        model: str = "exact",
        record_every: int = 1,
        **model_options: Any,
    ):
        from .simulate import validate_run

        self.n_steps = validate_run(duration_s, dt_s, record_every)
        self.dt_s = dt_s
        self.record_every = record_every
        self.form, self.params, self.vehicle = prepare(
            vehicle, surface, model, dt_s, **model_options
        )
        self.surface = surface
        self.model = model
        self.model_options = model_options
        self.path = path
        if initial is None:
            x0, y0, p0 = path.start_pose()
            initial = (x0, y0, p0, 0.0, 0.0, 0.0)
        self.s0 = np.asarray(initial, dtype=float).copy()
        if self.s0.shape != (6,) or not np.all(np.isfinite(self.s0)):
            raise UserInputError("initial", self.s0.tolist(), "six finite numbers")
        self.set_controller(controller)
        n_rec = self.n_steps // record_every + 1
        self.states = np.empty((n_rec, 6))
        self.torques = np.empty((n_rec, 4))
        self.stuck = np.zeros(n_rec, dtype=np.bool_)
        self.t = np.arange(n_rec) * dt_s * record_every

    def set_controller(self, controller: TrackingController) -> None:
        """Swap the controller (e.g. new gains) without re-preparing the vehicle."""
        period = controller.control_period_s
        n_sub = int(round(period / self.dt_s))
        if n_sub < 1 or abs(n_sub * self.dt_s - period) > 1e-9:
            raise UserInputError(
                "controller.control_period_s", period, f"a multiple of dt_s = {self.dt_s}"
            )
        self.n_sub = n_sub
        self.controller = controller
        self.system = _fuzzy_system_for(controller)
        self.fa = self.system.compile()
        self.cp = controller.param_vector()
        self.kind = CONTROLLERS.index(controller.kind)
        self.window = self.path.window_segments(controller.window_m)
        self.counts = np.zeros(self.fa.n_in, dtype=np.int64)

    def run(self) -> np.ndarray:
        """Integrate the closed loop; returns the states (n_rec, 6) (also kept)."""
        self.counts[:] = 0
        run_compiled(
            self.s0,
            self.params,
            float(self.dt_s),
            int(self.n_sub),
            int(self.n_steps),
            int(self.record_every),
            int(self.kind),
            self.fa,
            self.cp,
            self.path.table,
            bool(self.path.closed),
            int(self.window),
            self.states,
            self.torques,
            self.stuck,
            self.counts,
        )
        return self.states

    def trajectory(self) -> Trajectory:
        """The last run as a :class:`mecanum.simulate.Trajectory` (all derived signals)."""
        return build_trajectory(
            self.t,
            self.states.copy(),
            self.torques.copy(),
            self.stuck.copy(),
            self.params,
            self.vehicle,
            self.surface,
            self.model,
            self.dt_s,
            "rk4",
            {"slope_angle_rad": 0.0, **self.model_options},
        )


_DEFAULT_SYSTEM: dict[str, Any] = {}


def _fuzzy_system_for(controller: TrackingController):
    """The fuzzy system of the controller (for a PID the default one, only to type the
    compiled loop's argument; it is not evaluated)."""
    if controller.kind == "fuzzy":
        return controller.design.system()
    if "sys" not in _DEFAULT_SYSTEM:
        _DEFAULT_SYSTEM["sys"] = PaperControllerDesign().system()
    return _DEFAULT_SYSTEM["sys"]


def _run_compiled_traj(
    vehicle, surface, path, controller, duration_s, dt_s, s0, model, record_every, model_options
):
    run = CompiledRun(
        vehicle,
        surface,
        path,
        controller,
        duration_s,
        dt_s,
        s0,
        model,
        record_every,
        **model_options,
    )
    run.run()
    return run.trajectory(), run.counts.copy(), run.system


# ---------------------------------------------------------------------------------------
# tuning of the baseline


def linear_gains(system, e_step: float | None = None, de_step: float | None = None):
    """Small-signal slopes of output ``d_FL`` of a fuzzy system at the origin:
    (d u / d e [N m / m], d u / d de [N m s / m]), by central differences (1 % of each input
    universe's half-width, our choice)."""
    ev = system.evaluator()
    e_var, de_var = system.inputs
    he = e_step or 0.01 * 0.5 * (e_var.hi - e_var.lo)
    hd = de_step or 0.01 * 0.5 * (de_var.hi - de_var.lo)

    def f(e, d):
        return ev.evaluate_array(np.array([e, d]))[0]

    return (f(he, 0.0) - f(-he, 0.0)) / (2 * he), (f(0.0, hd) - f(0.0, -hd)) / (2 * hd)


def _settled_rms(run: CompiledRun) -> float:
    st = run.run()
    if not np.all(np.isfinite(st)):
        return 1e3
    pr = run.path.project(st[:, 0], st[:, 1], run.controller.window_m)
    after = pr["s"] >= run.path.settle_arc_length_m
    e = pr["e"][after] if np.any(after) else pr["e"]
    return float(np.sqrt(np.mean(e**2)))


def tune_pid(
    run: CompiledRun,
    kp_max: float,
    kd_max: float = 5.0,
    ki_max: float = 50.0,
    u_max: float | None = None,
    n_nelder_mead: int = 60,
) -> tuple[PIDGains, list[dict[str, float]]]:
    """Tune the PID baseline on ``run``'s scenario: minimise the RMS cross-track error after
    the settle length (sinusoid: the first wavelength).

    Procedure (our choice, documented in docs/controller.md): a 4 x 5 x 4 grid over
    kp in (0.25 .. 1) kp_max, kd in (0 .. kd_max), ki in (0 .. ki_max), then scipy's
    Nelder-Mead from the best grid point with the gains clipped to [0, max]. ``kp_max`` is
    the fuzzy controller's small-signal slope (:func:`linear_gains`), so that both
    controllers have the same stiffness near the path: with no cap the error simply falls as
    1/kp. Returns the gains and the list of evaluations.
    """
    from scipy.optimize import minimize

    base = run.controller
    umax = base.pid.u_max if u_max is None else u_max
    log: list[dict[str, float]] = []

    def cost(x: np.ndarray) -> float:
        kp, kd, ki = np.clip(x, 0.0, [kp_max, kd_max, ki_max])
        g = PIDGains(kp=float(kp), ki=float(ki), kd=float(kd), u_max=umax, i_limit=base.pid.i_limit)
        run.set_controller(replace(base, kind="pid", pid=g))
        j = _settled_rms(run)
        log.append({"kp": float(kp), "kd": float(kd), "ki": float(ki), "rms_m": j})
        return j

    grid = itertools_product(
        np.linspace(0.25, 1.0, 4) * kp_max,
        np.linspace(0.0, kd_max, 5),
        np.linspace(0.0, ki_max, 4),
    )
    best = min(grid, key=lambda x: cost(np.array(x)))
    res = minimize(
        cost,
        np.array(best),
        method="Nelder-Mead",
        options={"maxfev": n_nelder_mead, "xatol": 1e-3, "fatol": 1e-7},
    )
    kp, kd, ki = np.clip(res.x, 0.0, [kp_max, kd_max, ki_max])
    gains = PIDGains(kp=float(kp), ki=float(ki), kd=float(kd), u_max=umax, i_limit=base.pid.i_limit)
    run.set_controller(base)
    return gains, log


def itertools_product(*axes):
    """Cartesian product of 1-D arrays as a list of tuples of floats."""
    import itertools

    return [tuple(float(v) for v in x) for x in itertools.product(*axes)]


# ---------------------------------------------------------------------------------------
# scenario schema: [reference] and [controller]

_REF_KEYS: dict[str, set[str]] = {
    "sinusoid": {"amplitude_m", "wavelength_m", "length_m", "x0_m", "y0_m", "heading_deg"},
    "line": {"length_m", "x0_m", "y0_m", "heading_deg", "settle_arc_length_m"},
    "circle": {"radius_m", "x0_m", "y0_m", "heading_deg", "clockwise", "settle_arc_length_m"},
    "figure_eight": {
        "half_width_m",
        "half_height_m",
        "x0_m",
        "y0_m",
        "heading_deg",
        "settle_arc_length_m",
    },
    "waypoints": {"file", "smooth", "settle_arc_length_m"},
}
_REF_COMMON = {"type", "spacing_m"}

Pos = Annotated[float, Field(gt=0, allow_inf_nan=False)]
Fin = Annotated[float, Field(allow_inf_nan=False)]


class ReferenceTable(_Table):
    """[reference]: the path to follow (SI units; angles in degrees). Keys by ``type``:
    sinusoid (amplitude_m, wavelength_m, length_m, x0_m, y0_m, heading_deg), line
    (length_m, x0_m, y0_m, heading_deg, settle_arc_length_m), circle (radius_m, clockwise,
    x0_m, y0_m, heading_deg, settle_arc_length_m), figure_eight (half_width_m,
    half_height_m, x0_m, y0_m, heading_deg, settle_arc_length_m), waypoints (file: CSV
    ``x_m,y_m`` relative to the scenario file, smooth, settle_arc_length_m); all: spacing_m."""

    type: Literal["sinusoid", "line", "circle", "figure_eight", "waypoints"] = "sinusoid"
    amplitude_m: Annotated[float, Field(ge=0, allow_inf_nan=False)] | None = None
    wavelength_m: Pos | None = None
    length_m: Pos | None = None
    x0_m: Fin | None = None
    y0_m: Fin | None = None
    heading_deg: Fin | None = None
    radius_m: Pos | None = None
    clockwise: bool | None = None
    half_width_m: Pos | None = None
    half_height_m: Pos | None = None
    file: str | None = None
    smooth: bool | None = None
    settle_arc_length_m: Annotated[float, Field(ge=0, allow_inf_nan=False)] | None = None
    spacing_m: Annotated[float, Field(gt=0, le=0.1, allow_inf_nan=False)] | None = None

    @model_validator(mode="after")
    def _keys_for_type(self) -> ReferenceTable:
        given = {k for k in self.model_fields_set if getattr(self, k) is not None}
        allowed = _REF_KEYS[self.type] | _REF_COMMON
        bad = sorted(given - allowed)
        if bad:
            raise ValueError(
                f"key {bad[0]!r} is not used by type {self.type!r}; allowed: {sorted(allowed)}"
            )
        if self.type == "waypoints" and not self.file:
            raise ValueError("type 'waypoints' needs file = 'path/to/waypoints.csv' (x_m,y_m)")
        return self


Pair = list[Fin]


def _pair(v: Any, name: str) -> Any:
    if v is not None and (len(v) != 2 or not v[0] < v[1]):
        raise ValueError(f"{name}: two numbers [lo, hi] with lo < hi")
    return v


class PIDTable(_Table):
    """[controller.pid]: PID baseline gains (see :class:`mecanum.control.pid.PIDGains`)."""

    kp: Annotated[float, Field(ge=0, allow_inf_nan=False)] | None = None
    ki: Annotated[float, Field(ge=0, allow_inf_nan=False)] | None = None
    kd: Annotated[float, Field(ge=0, allow_inf_nan=False)] | None = None
    u_max: Pos | None = None
    i_limit: Annotated[float, Field(ge=0, allow_inf_nan=False)] | None = None


TermSpec = list[str | float]


class ControllerTable(_Table):
    """[controller]: the tracking law (see :class:`TrackingController` and
    :class:`mecanum.control.paper_controller.PaperControllerDesign`)."""

    kind: Literal["fuzzy", "pid"] = "fuzzy"
    control_period_s: Annotated[float, Field(gt=0, le=1.0, allow_inf_nan=False)] = 0.01
    base_torque_Nm: float | list[Fin] = 0.1
    torque_limits_Nm: Pair = [-0.25, 0.25]
    pattern: Literal["crab", "yaw"] | list[Fin] = "crab"
    heading: Literal["tangent", "fixed", "off"] = "tangent"
    heading_fixed_deg: Fin = 0.0
    k_heading_Nm_per_rad: Annotated[float, Field(ge=0, allow_inf_nan=False)] = 0.75
    k_yaw_rate_Nm_s_per_rad: Annotated[float, Field(ge=0, allow_inf_nan=False)] = 0.2
    window_m: Pos = tr.DEFAULT_WINDOW_M
    error_scale: Fin = 1.0
    d_error_scale: Fin = 1.0
    output_scale: Fin = 1.0
    error_universe_m: Pair = list(DEFAULT_ERROR_UNIVERSE_M)
    d_error_universe_m_s: Pair = list(DEFAULT_D_ERROR_UNIVERSE_M_S)
    output_universe_Nm: Pair = list(DEFAULT_OUTPUT_UNIVERSE_NM)
    error_terms: dict[str, TermSpec] | None = None
    d_error_terms: dict[str, TermSpec] | None = None
    output_terms: dict[str, TermSpec] | None = None
    rules: list[str] | None = None
    defuzz: Literal["centroid", "centroid_sampled", "bisector", "mom", "som", "lom"] = "centroid"
    pid: PIDTable = PIDTable()

    @field_validator(
        "torque_limits_Nm", "error_universe_m", "d_error_universe_m_s", "output_universe_Nm"
    )
    @classmethod
    def _pairs(cls, v: Any, info: Any) -> Any:
        return _pair(v, info.field_name)

    @field_validator("base_torque_Nm")
    @classmethod
    def _base(cls, v: Any) -> Any:
        vals = v if isinstance(v, list) else [v]
        if len(vals) not in (1, 4) or not all(math.isfinite(x) for x in vals):
            raise ValueError("one finite number or four (wheels 1..4)")
        return v

    @field_validator("pattern")
    @classmethod
    def _pattern(cls, v: Any) -> Any:
        if isinstance(v, list) and (len(v) != 4 or not any(v)):
            raise ValueError("'crab', 'yaw' or four numbers (wheels 1..4), not all zero")
        return v


class TrackingScenario(Scenario):
    """A tracking scenario: the simulation scenario plus ``[reference]`` and
    ``[controller]``. The wheel torques come from the controller (base torque plus
    corrections), so a ``[drive]`` table is refused."""

    duration_s: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 20.0
    reference: ReferenceTable = ReferenceTable()
    controller: ControllerTable = ControllerTable()
    initial_at_path_start: bool = True

    @model_validator(mode="after")
    def _no_drive(self) -> TrackingScenario:
        if "drive" in self.model_fields_set:
            raise ValueError(
                "[drive] is not used by tracking; set [controller] base_torque_Nm instead"
            )
        return self

    # ---- builders ---------------------------------------------------------------------
    def build_reference(self) -> tr.ReferencePath:
        """The reference path (:mod:`mecanum.control.trajectories`)."""
        r = self.reference
        kw: dict[str, Any] = {}
        for k in ("x0_m", "y0_m", "settle_arc_length_m", "spacing_m"):
            if getattr(r, k) is not None:
                kw[k] = getattr(r, k)
        if r.heading_deg is not None:
            kw["heading_rad"] = math.radians(r.heading_deg)
        if r.type == "sinusoid":
            kw.pop("settle_arc_length_m", None)
            return tr.sinusoid(
                amplitude_m=0.5 if r.amplitude_m is None else r.amplitude_m,
                wavelength_m=r.wavelength_m or 5.0,
                length_m=r.length_m or 40.0,
                **kw,
            )
        if r.type == "line":
            return tr.line(length_m=r.length_m or 40.0, **kw)
        if r.type == "circle":
            return tr.circle(radius_m=r.radius_m or 2.0, clockwise=bool(r.clockwise), **kw)
        if r.type == "figure_eight":
            return tr.figure_eight(
                half_width_m=r.half_width_m or 3.0, half_height_m=r.half_height_m or 1.5, **kw
            )
        path = Path(r.file)
        if not path.is_absolute():
            path = Path(self.base_dir) / path
        pts = tr.read_waypoints_csv(path)
        kw.pop("x0_m", None)
        kw.pop("y0_m", None)
        return tr.waypoints(
            pts, smooth=True if r.smooth is None else r.smooth, source=path.name, **kw
        )

    def build_controller(self, kind: str | None = None) -> TrackingController:
        """The :class:`TrackingController` (its fuzzy system is built and validated here:
        unknown terms or bad rules raise UserInputError)."""
        c = self.controller
        base = c.base_torque_Nm if isinstance(c.base_torque_Nm, list) else [c.base_torque_Nm] * 4
        pid_kw = c.pid.model_dump(exclude_none=True)
        pid_kw.setdefault("u_max", float(max(abs(v) for v in c.output_universe_Nm)))
        design = PaperControllerDesign(
            error_universe_m=tuple(c.error_universe_m),
            d_error_universe_m_s=tuple(c.d_error_universe_m_s),
            output_universe_Nm=tuple(c.output_universe_Nm),
            error_terms=c.error_terms,
            d_error_terms=c.d_error_terms,
            output_terms=c.output_terms,
            rules=tuple(c.rules) if c.rules is not None else None,
            pattern=c.pattern,
            defuzz=c.defuzz,
        )
        ctrl = TrackingController(
            kind=kind or c.kind,
            design=design,
            pid=PIDGains(**pid_kw),
            base_torques_Nm=tuple(float(v) for v in base),
            torque_limits_Nm=(float(c.torque_limits_Nm[0]), float(c.torque_limits_Nm[1])),
            control_period_s=c.control_period_s,
            heading=c.heading,
            heading_fixed_rad=math.radians(c.heading_fixed_deg),
            k_heading_Nm_per_rad=c.k_heading_Nm_per_rad,
            k_yaw_rate_Nm_s_per_rad=c.k_yaw_rate_Nm_s_per_rad,
            window_m=c.window_m,
            error_scale=c.error_scale,
            d_error_scale=c.d_error_scale,
            output_scale=c.output_scale,
        )
        design.system()  # validate terms and rules now
        return ctrl

    def tracking_initial_state(self, path: tr.ReferencePath) -> np.ndarray:
        """Initial state: the path's start pose (heading along its tangent) plus the
        ``[initial]`` values as offsets when ``initial_at_path_start`` (default), else the
        ``[initial]`` values as given."""
        s = self.initial_state()
        if not self.initial_at_path_start:
            return s
        x0, y0, p0 = path.start_pose()
        return s + np.array([x0, y0, p0, 0.0, 0.0, 0.0])


def load_tracking_scenario(path: str | Path) -> TrackingScenario:
    """Read and validate a tracking scenario (reference and controller built once so that
    every user mistake surfaces here, before any output is written)."""
    sc = load_scenario(path, TrackingScenario)
    where = Path(path).name
    for table, build in (
        ("[reference]", sc.build_reference),
        ("[controller]", sc.build_controller),
    ):
        try:
            build()
        except UserInputError as e:
            inner = f"{where}: {table} {e.where}" if e.where else where
            raise UserInputError(e.field, e.value, e.allowed, where=inner) from None
    return sc


def run_tracking(
    scenario: TrackingScenario | str | Path,
    controller: str | None = None,
    engine: str = "compiled",
) -> TrackingResult:
    """Run a tracking scenario (a :class:`TrackingScenario` or a TOML path) with the
    controller kind given ("fuzzy" or "pid"; default: the scenario's)."""
    sc = scenario if isinstance(scenario, TrackingScenario) else load_tracking_scenario(scenario)
    if controller is not None and controller not in CONTROLLERS:
        raise UserInputError("--controller", controller, f"one of {CONTROLLERS}")
    path = sc.build_reference()
    ctrl = sc.build_controller(controller)
    res = track(
        sc.build_vehicle(),
        sc.build_surface(),
        path,
        ctrl,
        sc.duration_s,
        sc.dt_s,
        initial=sc.tracking_initial_state(path),
        model=sc.model,
        engine=engine,
        record_every=sc.record_every,
        **sc.model_options(),
    )
    return replace(res, scenario=sc)


COMPARISON_KEYS = (
    "rms_cross_track_m",
    "max_cross_track_m",
    "rms_cross_track_after_settle_m",
    "max_cross_track_after_settle_m",
    "rms_heading_error_rad",
    "max_heading_error_rad",
    "motor_energy_J",
    "rms_torque_increment_Nm",
    "max_torque_increment_Nm",
    "saturated_fraction",
    "distance_along_path_m",
    "max_adhesion_use",
)


def comparison_table(results: Sequence[TrackingResult]):
    """A pandas DataFrame, one row per controller, columns :data:`COMPARISON_KEYS`."""
    import pandas as pd

    rows = []
    for r in results:
        row = {"controller": r.controller.kind}
        row.update({k: r.metrics.get(k) for k in COMPARISON_KEYS})
        rows.append(row)
    return pd.DataFrame(rows)


def write_tracking_outputs(
    result: TrackingResult,
    out_dir: str | Path,
    others: Sequence[TrackingResult] = (),
    title: str | None = None,
) -> Path:
    """Write a tracking run into ``out_dir`` (staged: nothing is left on failure):
    trajectory.csv, metrics.json (metrics, comparison with ``others``, scenario, software),
    comparison.csv, and the plots path.png ("Fig. 13"), errors.png, memberships.png
    (Figs. 9-11), control_surface.png (Fig. 12)."""
    from . import __version__
    from .io import atomic_write_json, atomic_write_text, staged_output_dir
    from .plots import save
    from .plots import tracking as P

    allres = [result, *others]
    sc = result.scenario
    label = title or (sc.title if sc is not None and sc.title else result.path.kind)
    metrics = dict(result.metrics)
    metrics["comparison"] = {
        r.controller.kind: {k: r.metrics.get(k) for k in COMPARISON_KEYS} for r in allres
    }
    metrics["engine"] = result.engine
    metrics["wall_time_s"] = result.wall_time_s
    metrics["reference_params"] = result.path.params
    metrics["rules"] = list(result.controller.design.rule_texts())
    metrics["pid_gains"] = dict(vars(result.controller.pid))
    if sc is not None:
        metrics["scenario"] = sc.model_dump(mode="json")
    metrics["vehicle"] = result.trajectory.vehicle.describe()
    metrics["surface"] = result.trajectory.surface.describe()
    metrics["software"] = {"mecanum": __version__}
    system = result.controller.design.system()
    with staged_output_dir(out_dir) as stage:
        df = result.to_dataframe()
        atomic_write_text(stage / "trajectory.csv", df.to_csv(index=False, float_format="%.10g"))
        atomic_write_json(stage / "metrics.json", metrics)
        atomic_write_text(
            stage / "comparison.csv",
            comparison_table(allres).to_csv(index=False, float_format="%.6g"),
        )
        save(
            P.plot_tracking_path(allres, f"Fig. 13 - Motion trajectory control results: {label}"),
            stage / "path.png",
        )
        save(
            P.plot_tracking_errors(allres, f"Tracking errors vs time: {label}"),
            stage / "errors.png",
        )
        save(P.plot_controller_memberships(system), stage / "memberships.png")
        save(P.plot_controller_surfaces(system), stage / "control_surface.png")
    return Path(out_dir)
