"""Running a closed loop: :func:`track` (one run, compiled or simulate()-callable),
:class:`CompiledRun` (a prepared compiled loop for repeated runs) and :func:`run_tracking`
(a tracking scenario)."""

from __future__ import annotations

import time
import warnings
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..control import trajectories as tr
from ..control.fuzzy_system import FuzzySystem
from ..control.paper_controller import PaperControllerDesign
from ..dynamics.integrate import sample_times
from ..errors import UserInputError
from ..simulate import Trajectory, build_trajectory, prepare, simulate, validate_run
from ..surface import Surface
from ..validity import warn_validity
from ..vehicle import Vehicle
from .drive import TrackingDrive
from .loop import run_compiled, run_compiled_ready
from .metrics import (
    SATURATION_WARN_FRACTION,
    TrackingResult,
    TrackingWarning,
    _errors_along,
    input_saturation,
    tracking_metrics,
)
from .schema import TrackingScenario, load_tracking_scenario
from .spec import AUTO_ENGINE, CONTROLLERS, ENGINES, TrackingController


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
    """Closed-loop run of ``controller`` on ``path`` (the loop: see :mod:`mecanum.tracking`).

    Args:
        vehicle, surface: parameters; model: "exact" (default) or "paper".
        path: the reference (:mod:`mecanum.control.trajectories`).
        duration_s, dt_s: run length and integration step [s].
        initial: (X, Y, psi, vx, vy, omega); default: at rest at the path's start, heading
            along its tangent.
        engine: "compiled" (one numba loop, fast) or "simulate" (the law as a callable
            drive of :func:`mecanum.simulate.simulate`); the two give bitwise the same
            run. "auto": "compiled" if the loop is compiled already (in this process or in
            numba's on-disk cache, :meth:`CompiledRun.ready`), else "simulate", which
            compiles no closed loop (a short run that would otherwise wait seconds for its
            first compilation); the result's ``engine`` says which one ran.
        record_every: keep every k-th step.
    """
    if engine not in (*ENGINES, AUTO_ENGINE):
        raise UserInputError("engine", engine, f"one of {(*ENGINES, AUTO_ENGINE)}")
    if initial is None:
        x0, y0, p0 = path.start_pose()
        initial = (x0, y0, p0, 0.0, 0.0, 0.0)
    s0 = np.asarray(initial, dtype=float)
    period = controller.control_period_s
    n_sub = int(round(period / dt_s))
    if n_sub < 1 or abs(n_sub * dt_s - period) > 1e-9:
        raise UserInputError("controller.control_period_s", period, f"a multiple of dt_s = {dt_s}")
    t_wall = time.perf_counter()
    run = None
    if engine != "simulate":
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
        if engine == AUTO_ENGINE:
            engine = "compiled" if run.ready() else "simulate"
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
            check_validity=False,  # below, from the derived signals the metrics compute
            **model_options,
        )
        counts = drive.counts.copy()
        system = drive.system
    else:
        run.run()
        traj, counts, system = run.trajectory(), run.counts.copy(), run.system
    wall = time.perf_counter() - t_wall
    err = _errors_along(traj, path, controller.window_m)
    metrics = tracking_metrics(traj, path, controller, err)
    if engine == "simulate":
        # simulate()'s validity warnings, checked after the metrics have computed the
        # derived signals: the same numbers (bitwise) as the adhesion-extent pass that
        # simulate() would run, a compiled kernel of its own (about 13 CPU-s to compile)
        # that a quick report then needs nowhere
        warn_validity(traj.validity(adhesion=False, from_signals=True), stacklevel=2)
    clip = (
        {n: int(c) for n, c in zip(system.input_names, counts)}
        if controller.kind == "fuzzy"
        else {}
    )
    metrics["fuzzy_inputs_clipped"] = clip
    n_updates = int(np.ceil(traj.t[-1] / period - 1e-9))
    metrics["control_updates"] = n_updates
    metrics["input_saturation"] = input_saturation(clip, n_updates)
    for name, sat in metrics["input_saturation"].items():
        if sat["fraction"] > SATURATION_WARN_FRACTION:
            metrics["warnings"].append(
                f"fuzzy input {name!r} outside its universe in {sat['count']} of {n_updates} "
                f"control updates ({sat['fraction']:.0%}): widen the universe or derive it "
                "from the vehicle"
            )
    for w in metrics["warnings"]:
        warnings.warn(f"{controller.kind}: {w}", TrackingWarning, stacklevel=2)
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
        self.t = sample_times(self.n_steps, dt_s, record_every)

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
        self.kind = CONTROLLERS[controller.kind].code
        self.window = self.path.window_segments(controller.window_m)
        self.counts = np.zeros(self.fa.n_in, dtype=np.int64)

    def _args(self) -> tuple:
        """The arguments of :func:`run_compiled` for this run (its outputs included)."""
        return (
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

    def ready(self) -> bool:
        """True if :meth:`run` would not compile (the loop is compiled in this process or
        in numba's on-disk cache for these argument types: :func:`run_compiled_ready`)."""
        return run_compiled_ready(*self._args())

    def run(self) -> np.ndarray:
        """Integrate the closed loop; returns the states (n_rec, 6) (also kept)."""
        self.counts[:] = 0
        run_compiled(*self._args())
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
            owned=True,  # the fresh copy above: pose and twist are views of it, no second copy
        )


_DEFAULT_SYSTEM: dict[str, Any] = {}


def _fuzzy_system_for(controller: TrackingController):
    """The fuzzy system of the controller (for a PID the default one, only to type the
    compiled loop's argument; it is not evaluated)."""
    if controller.kind == "fuzzy":
        return controller.fuzzy_system()
    if "sys" not in _DEFAULT_SYSTEM:
        _DEFAULT_SYSTEM["sys"] = PaperControllerDesign().system()
    return _DEFAULT_SYSTEM["sys"]


def run_tracking(
    scenario: TrackingScenario | str | Path,
    controller: str | None = None,
    engine: str = "compiled",
    fuzzy_system: FuzzySystem | None = None,
) -> TrackingResult:
    """Run a tracking scenario (a :class:`TrackingScenario` or a TOML path) with the
    controller kind given ("fuzzy" or "pid"; default: the scenario's). ``fuzzy_system``
    replaces the scenario's fuzzy rule base (e.g. from a MATLAB ``.fis`` file,
    :func:`mecanum.control.load_controller_file`); the loop around it stays the scenario's."""
    sc = scenario if isinstance(scenario, TrackingScenario) else load_tracking_scenario(scenario)
    if controller is not None and controller not in CONTROLLERS:
        raise UserInputError("--controller", controller, f"one of {CONTROLLERS.names}")
    path = sc.build_reference()
    ctrl = sc.build_controller(controller)
    if fuzzy_system is not None:
        ctrl = replace(ctrl, system=fuzzy_system)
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
