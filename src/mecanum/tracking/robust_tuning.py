"""Robust tuning of the tracking controllers with CMA-ES: :func:`tune`.

What is tuned (the scenario's controller is the start, x = 0):

* ``pid``: kp, kd, ki, each as log(gain / start gain) in [-3, 3];
* ``fuzzy``: the paper's two-input controller keeps its 15 rules and term names; tuned are
  log(error universe / start), log(d_error universe / start), log(output_scale / start), the
  peak of the inner error terms LPI/LTI as a share a of the universe (start 0.5), and the
  peaks of the output terms NS/PS and NM/PM as shares b1 < b2 of the output universe (start
  1/3, 2/3), and log(k_i / start) of the integral action (fuzzy PD + I, see
  :class:`mecanum.tracking.TrackingController`; when the start has none, k_i starts at the
  PID's derived integral gain); bounds in :data:`FUZZY_BOUNDS` (universes 1/20..20 x and
  1/20..7 x, output scale 1/4.5..12 x the start, a in 0.005..0.95, k_i 1/400..20 x the
  start: its lower end is practically the PD-type law). Terms stay triangles forming a partition
  of unity and symmetric about zero, so the surfaces stay odd and monotone (the paper's
  principle, section 4).

Objective (robust, not one run; our choice): every candidate runs the compiled closed loop
(:class:`mecanum.tracking.CompiledRun`) on

* three cases: the scenario itself (RMS cross-track error after the settle length), an
  offset start (:data:`OFFSET_M` to the left of the path's start; RMS over the whole run,
  which measures the approach) and a torque disturbance (a sideways push on the crab pattern,
  :data:`DISTURBANCE_SHARE` of the output universe per wheel from 40 % of the run; RMS
  after its start);
* ``n_plants`` plants: the nominal vehicle and floor, and perturbed ones drawn with the seed:
  mass (and wheel loads, yaw inertia) x U(0.85, 1.15), F0 and K x U(0.8, 1.2), theta x
  U(0.9, 1.1) (drawn again when the breakaway torque would exceed 85 % of the base torque:
  such a plant crawls whatever the controller does), on a floor drawn among the presets on
  which the scenario's base torque moves the vehicle and its torque limits stay below
  adhesion (for the paper's case: concrete, brick).

Score = 0.5 (mean + max over plants) of the sum over cases of RMS / RMS of the scenario's
fuzzy controller on the nominal plant (so that each case counts alike) plus CHATTER_WEIGHT x
the chatter (RMS torque change per control period over the limit); a stalled or diverging run
scores 100 per case. CMA-ES (the ``cma`` package) with the given evaluation budget and seed
is deterministic; the result is the best candidate seen.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..control.paper_controller import (
    D_ERROR_TERMS,
    ERROR_TERMS,
    OUTPUT_TERMS,
    PATTERNS,
)
from ..control.pid import PIDGains
from ..errors import UserInputError
from ..surface import SURFACE_PRESETS, Surface
from ..vehicle import Vehicle
from .run import CompiledRun
from .schema import TrackingScenario, load_tracking_scenario
from .spec import TorqueDisturbance, TrackingController

#: Offset of the offset-start case [m] (our choice: as examples/track_line.toml).
OFFSET_M = 0.3
#: Disturbance per wheel as a share of the output universe (our choice).
DISTURBANCE_SHARE = 0.3
#: Start of the disturbance as a share of the run (our choice).
DISTURBANCE_START_SHARE = 0.4
#: Durations of the offset and disturbance cases [s] (our choice: enough to settle).
OFFSET_DURATION_S = 10.0
DISTURBANCE_DURATION_S = 12.0
#: Recorded sample spacing of the tuning runs [s] (our choice: the control period).
RECORD_DT_S = 0.01
#: Weight of the chatter (:func:`chatter`) in a case's score (our choice: a command that
#: moves 1 % of the limit per control period costs a tenth of the start controller's error;
#: without it the optimum is a bang-bang controller, exact only in a noise-free model).
CHATTER_WEIGHT = 10.0
#: Perturbed plants whose breakaway torque exceeds this share of the base torque are drawn
#: again (our choice: they would crawl whatever the controller does).
MAX_BREAKAWAY_SHARE = 0.85
#: Score of a stalled or diverging case (relative RMS; our choice: far above any run).
FAIL_SCORE = 100.0
CASES = ("sinusoid", "offset", "disturbance")
KINDS = ("fuzzy", "pid")

PID_NAMES = ("log_kp", "log_kd", "log_ki")
PID_BOUNDS = ((-3.0, -3.0, -3.0), (3.0, 3.0, 3.0))
FUZZY_NAMES = (
    "log_error_universe",
    "log_d_error_universe",
    "log_output_scale",
    "error_inner_peak",
    "output_outer_peak",
    "output_inner_ratio",
    "log_integral_gain",
)
FUZZY_BOUNDS = (
    (-3.0, -3.0, -1.5, 0.005, 0.1, 0.05, -6.0),
    (3.0, 2.0, 2.5, 0.95, 0.95, 0.99, 3.0),
)
FUZZY_START = (0.0, 0.0, 0.0, 0.5, 2.0 / 3.0, 0.5, 0.0)


def peak_terms(names: Sequence[str], peaks: Sequence[float]) -> dict[str, tuple]:
    """Triangles with the given increasing peaks, each reaching zero at its neighbours'
    peaks (a partition of unity; shoulders at both ends), as spec tuples."""
    p = [float(v) for v in peaks]
    out = {}
    for k, name in enumerate(names):
        a = p[0] if k == 0 else p[k - 1]
        c = p[-1] if k == len(p) - 1 else p[k + 1]
        out[name] = ("triangular", a, p[k], c)
    return out


def fuzzy_from_params(start: TrackingController, x: Sequence[float]) -> TrackingController:
    """The fuzzy controller of parameter vector ``x`` (:data:`FUZZY_NAMES`) around ``start``."""
    d = start.design
    e_hi = d.error_universe_m[1] * math.exp(x[0])
    de_hi = d.d_error_universe_m_s[1] * math.exp(x[1])
    u_lo, u_hi = d.output_universe_Nm
    a = float(x[3])
    b2 = float(x[4])
    b1 = b2 * float(x[5])
    design = replace(
        d,
        error_universe_m=(-e_hi, e_hi),
        d_error_universe_m_s=(-de_hi, de_hi),
        error_terms=peak_terms(ERROR_TERMS, np.array([-1, -a, 0, a, 1]) * e_hi),
        d_error_terms=peak_terms(D_ERROR_TERMS, np.array([-1, 0, 1]) * de_hi),
        output_terms=peak_terms(OUTPUT_TERMS, np.array([-1, -b2, -b1, 0, b1, b2, 1]) * u_hi),
    )
    ki = start.integral_gain_Nm_per_m_s * (math.exp(x[6]) if len(x) > 6 else 1.0)
    ctrl = replace(
        start,
        kind="fuzzy",
        design=design,
        output_scale=start.output_scale * math.exp(x[2]),
        integral_gain_Nm_per_m_s=ki,
    )
    return replace(ctrl, system=design.system())


def pid_from_params(start: TrackingController, x: Sequence[float]) -> TrackingController:
    """The PID of parameter vector ``x`` (:data:`PID_NAMES`) around ``start``'s gains."""
    g = start.pid
    gains = PIDGains(
        kp=g.kp * math.exp(x[0]),
        kd=g.kd * math.exp(x[1]),
        ki=g.ki * math.exp(x[2]),
        u_max=g.u_max,
        i_limit=g.i_limit,
    )
    return replace(start, kind="pid", pid=gains, system=None)


@dataclass(frozen=True)
class Plant:
    """One vehicle and floor of the robust objective (label says how it was perturbed)."""

    label: str
    vehicle: Vehicle
    surface: Surface


def perturbed_plants(
    vehicle: Vehicle, surface: Surface, controller: TrackingController, n: int, seed: int
) -> list[Plant]:
    """The nominal plant and ``n - 1`` perturbed ones (module docstring), reproducible."""
    from ..control.derived import vehicle_scales

    rng = np.random.default_rng(seed)
    lo, hi = controller.torque_limits_Nm
    floors = [surface]
    for name in SURFACE_PRESETS.names:
        s = SURFACE_PRESETS[name]
        if s.name == surface.name:
            continue
        sc = vehicle_scales(vehicle, s)
        if max(sc.breakaway_torque_Nm) < 0.8 * min(controller.base_torques_Nm) and min(
            sc.adhesion_torque_Nm
        ) > max(abs(lo), abs(hi)):
            floors.append(s)
    plants = [Plant(f"nominal ({surface.name})", vehicle, surface)]
    while len(plants) < n:
        fm, ff0, fk, fth = rng.uniform([0.85, 0.8, 0.8, 0.9], [1.15, 1.2, 1.2, 1.1])
        floor = floors[int(rng.integers(len(floors)))]
        brk = fm * ff0 * max(vehicle_scales(vehicle, floor).breakaway_torque_Nm)
        if brk > MAX_BREAKAWAY_SHARE * min(controller.base_torques_Nm):
            continue  # the base torque would barely move it: not a test of the controller
        veh = replace(
            vehicle.with_loads(vehicle.loads_N * fm),
            mass_kg=vehicle.mass_kg * fm,
            yaw_inertia_kgm2=vehicle.yaw_inertia_kgm2 * fm,
        )
        surf = replace(
            floor,
            rolling_F0=floor.rolling_F0 * ff0,
            rolling_K_s_per_m=floor.rolling_K_s_per_m * fk,
            adhesion_longitudinal=floor.adhesion_longitudinal * fth,
            adhesion_lateral=floor.adhesion_lateral * fth,
        )
        plants.append(
            Plant(
                f"{floor.name}, mass x{fm:.3f}, F0 x{ff0:.3f}, K x{fk:.3f}, theta x{fth:.3f}",
                veh,
                surf,
            )
        )
    return plants


def disturbance_for(controller: TrackingController, duration_s: float) -> TorqueDisturbance:
    """The disturbance case's push: the crab pattern (moves the vehicle left) times
    DISTURBANCE_SHARE of the output universe, from DISTURBANCE_START_SHARE of the run."""
    d = DISTURBANCE_SHARE * controller.design.output_universe_Nm[1]
    p = np.array(PATTERNS["crab"]) * d
    return TorqueDisturbance(tuple(float(v) for v in p), DISTURBANCE_START_SHARE * duration_s)


class _Case:
    """One (plant, case) compiled run and its score."""

    def __init__(self, sc: TrackingScenario, plant: Plant, case: str, start: TrackingController):
        path = sc.build_reference()
        init = sc.tracking_initial_state(path)
        duration = sc.duration_s
        self.dist = None
        if case == "offset":
            x0, y0, p0 = path.start_pose()
            init = init.copy()
            init[0] -= OFFSET_M * math.sin(p0)
            init[1] += OFFSET_M * math.cos(p0)
            duration = OFFSET_DURATION_S
        elif case == "disturbance":
            duration = DISTURBANCE_DURATION_S
            self.dist = disturbance_for(start, duration)
        rec = max(1, int(round(RECORD_DT_S / sc.dt_s)))
        duration = round(duration / (sc.dt_s * rec)) * sc.dt_s * rec
        self.case = case
        self.plant = plant
        self.run = CompiledRun(
            plant.vehicle,
            plant.surface,
            path,
            replace(start, disturbance=self.dist),
            duration,
            sc.dt_s,
            initial=init,
            model=sc.model,
            record_every=rec,
            **sc.model_options(),
        )
        self.min_distance = 0.0

    def rms(self, controller: TrackingController) -> float:
        """The case's RMS cross-track error [m] (inf when stalled or diverging); the
        chatter of the run is kept in ``self.chatter``."""
        self.chatter = math.inf
        run = self.run
        run.set_controller(replace(controller, disturbance=self.dist))
        st = run.run()
        if not np.all(np.isfinite(st)):
            return math.inf
        pr = run.path.project(st[:, 0], st[:, 1], controller.window_m)
        e, s = pr["e"], pr["s"]
        if s[-1] - s[0] < self.min_distance:
            return math.inf
        if self.case == "sinusoid":
            keep = s >= run.path.settle_arc_length_m
        elif self.case == "disturbance":
            keep = run.t >= self.dist.start_s
        else:
            keep = np.ones(e.size, dtype=bool)
        e = e[keep] if np.any(keep) else e
        self.chatter = chatter(run.torques, controller)
        return float(np.sqrt(np.mean(e**2)))


def chatter(torques: np.ndarray, controller: TrackingController) -> float:
    """RMS change of the wheel torques between recorded samples (one control period apart in
    the tuning runs) over the torque limit [-]: 0 for a smooth command, ~1 for bang-bang."""
    lim = max(abs(v) for v in controller.torque_limits_Nm)
    return float(np.sqrt(np.mean(np.diff(torques, axis=0) ** 2)) / lim)


@dataclass
class TuneResult:
    """The outcome of :func:`tune`.

    Attributes:
        kind: "fuzzy" or "pid". controller: the best :class:`TrackingController`.
        start: the controller tuning started from. params: best parameter vector by name.
        score, start_score: robust objective of the best and of the start controller [-].
        scores: {case: {plant label: RMS [m]}} of the best controller.
        start_scores: the same for the start controller. references: the normalising RMS
            per case [m]. history: one dict per evaluation (evaluation, score, best so far,
            parameters). evaluations, budget, seed, wall_time_s, plants (labels).
    """

    kind: str
    controller: TrackingController
    start: TrackingController
    params: dict[str, float]
    score: float
    start_score: float
    scores: dict[str, dict[str, float]]
    start_scores: dict[str, dict[str, float]]
    references: dict[str, float]
    history: list[dict[str, Any]]
    evaluations: int
    budget: int
    seed: int
    wall_time_s: float
    plants: list[str]
    scenario: Any = field(default=None, repr=False)

    def summary(self) -> dict[str, Any]:
        """Everything but the controller objects (the content of ``tuning.json``)."""
        return {
            "kind": self.kind,
            "method": "CMA-ES (cma package)",
            "params": self.params,
            "best_score": self.score,
            "start_score": self.start_score,
            "per_scenario_rms_m": self.scores,
            "start_per_scenario_rms_m": self.start_scores,
            "normalising_rms_m": self.references,
            "evaluations": self.evaluations,
            "budget": self.budget,
            "seed": self.seed,
            "wall_time_s": self.wall_time_s,
            "plants": self.plants,
            "cases": {
                "sinusoid": "the scenario: RMS after the settle length",
                "offset": f"start {OFFSET_M} m left of the path, {OFFSET_DURATION_S} s: RMS",
                "disturbance": (
                    f"crab push {DISTURBANCE_SHARE} x the output universe per wheel from "
                    f"{DISTURBANCE_START_SHARE:.0%} of {DISTURBANCE_DURATION_S} s: RMS after"
                ),
            },
            "history": self.history,
        }

    def to_toml(self) -> str:
        """The controller as a TOML file that ``mecanum track --controller-file`` reads."""
        return controller_toml(
            self.controller,
            {
                "kind": self.kind,
                "score": self.score,
                "start_score": self.start_score,
                "evaluations": self.evaluations,
                "seed": self.seed,
            },
        )

    def write(self, out: str | Path) -> Path:
        """Write OUT/controller.toml, OUT/tuning.json and OUT/convergence.png (staged)."""
        from ..io import atomic_write_json, atomic_write_text, staged_output_dir
        from ..plots import save

        with staged_output_dir(out) as stage:
            atomic_write_text(stage / "controller.toml", self.to_toml())
            atomic_write_json(stage / "tuning.json", self.summary())
            save(plot_convergence(self), stage / "convergence.png")
        return Path(out)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    x = float(v)
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(x)


def controller_toml(controller: TrackingController, tuning: dict[str, Any] | None = None) -> str:
    """A ``[controller]`` table (every key of the scenario schema, absolute values) for
    ``mecanum track --controller-file`` (and optionally an informative ``[tuning]`` table)."""
    c, d, g = controller, controller.design, controller.pid
    keys: dict[str, Any] = {
        "kind": c.kind,
        "control_period_s": c.control_period_s,
        "base_torque_Nm": list(c.base_torques_Nm),
        "torque_limits_Nm": list(c.torque_limits_Nm),
        "pattern": d.pattern if isinstance(d.pattern, str) else list(d.pattern),
        "heading": c.heading,
        "heading_fixed_deg": math.degrees(c.heading_fixed_rad),
        "k_heading_Nm_per_rad": c.k_heading_Nm_per_rad,
        "k_yaw_rate_Nm_s_per_rad": c.k_yaw_rate_Nm_s_per_rad,
        "window_m": c.window_m,
        "error_scale": c.error_scale,
        "d_error_scale": c.d_error_scale,
        "output_scale": c.output_scale,
        "integral_gain_Nm_per_m_s": c.integral_gain_Nm_per_m_s,
        "integral_limit_Nm": c.integral_limit_Nm,
        "error_universe_m": list(d.error_universe_m),
        "d_error_universe_m_s": list(d.d_error_universe_m_s),
        "output_universe_Nm": list(d.output_universe_Nm),
        "defuzz": d.defuzz,
    }
    if d.rules is not None:
        keys["rules"] = list(d.rules)
    lines = ["# Tracking controller (mecanum track SCENARIO --controller-file THIS_FILE)."]
    lines.append("# SI units; the keys of a scenario's [controller] table (docs/controller.md).")
    lines.append("[controller]")
    lines += [f"{k} = {_toml_value(v)}" for k, v in keys.items()]
    for table, terms in (
        ("error_terms", d.error_terms),
        ("d_error_terms", d.d_error_terms),
        ("output_terms", d.output_terms),
    ):
        if terms is not None:
            lines.append(f"\n[controller.{table}]")
            lines += [f"{n} = {_toml_value(list(t))}" for n, t in terms.items()]
    lines.append("\n[controller.pid]")
    lines += [f"{k} = {_toml_value(v)}" for k, v in vars(g).items()]
    if tuning:
        lines.append("\n[tuning]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in tuning.items()]
    return "\n".join(lines) + "\n"


def plot_convergence(result: TuneResult):
    """Score of every evaluation and the best so far against the evaluation number."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.add_subplot()
    n = [h["evaluation"] for h in result.history]
    ax.semilogy(n, [h["score"] for h in result.history], ".", ms=3, alpha=0.5, label="candidate")
    ax.semilogy(n, [h["best"] for h in result.history], "-", lw=2, label="best so far")
    ax.axhline(result.start_score, color="k", ls=":", label="start controller")
    ax.set_xlabel("evaluation [-]")
    ax.set_ylabel("robust score [-] (RMS / start RMS, summed over cases)")
    ax.set_title(f"CMA-ES tuning of the {result.kind} controller (seed {result.seed})")
    ax.legend(loc="upper right")
    return fig


def _scenario(scenario: TrackingScenario | str | Path) -> TrackingScenario:
    if isinstance(scenario, TrackingScenario):
        return scenario
    return load_tracking_scenario(scenario)


def tune(
    scenario: TrackingScenario | str | Path,
    controller: str = "fuzzy",
    *,
    budget: int = 300,
    seed: int = 0,
    n_plants: int = 4,
    sigma0: float = 0.5,
    start: TrackingController | None = None,
    out: str | Path | None = None,
) -> TuneResult:
    """Tune the ``controller`` ("fuzzy" or "pid") of a tracking scenario (a
    :class:`TrackingScenario` or a TOML path) with CMA-ES on the robust objective of the
    module docstring.

    Args:
        budget: number of candidate evaluations (each = 3 cases x ``n_plants`` runs).
        seed: seeds the plant perturbations and CMA-ES (same seed, same result).
        sigma0: CMA-ES initial step (in the parameters' units, see the module docstring).
        start: controller to start from (default: the scenario's, its keys left out derived
            from the vehicle).
        out: if given, :meth:`TuneResult.write` into this folder.
    """
    try:
        import cma
    except ImportError:  # pragma: no cover - declared in the 'tune' extra
        raise UserInputError(
            "tune", "cma", "the cma package: pip install 'mecanum[tune]'"
        ) from None
    if controller not in KINDS:
        raise UserInputError("--controller", controller, f"one of {KINDS}")
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 2:
        raise UserInputError("--budget", budget, "an integer >= 2 (candidate evaluations)")
    if isinstance(n_plants, bool) or not isinstance(n_plants, int) or not 1 <= n_plants <= 20:
        raise UserInputError("n_plants", n_plants, "an integer in 1..20")
    if not (isinstance(seed, int) and seed >= 0):
        raise UserInputError("--seed", seed, "an integer >= 0")
    t0 = time.perf_counter()
    sc = _scenario(scenario)
    start = (start or sc.build_controller(controller)).with_kind(controller)
    if controller == "fuzzy":
        names, bounds, x0 = FUZZY_NAMES, FUZZY_BOUNDS, FUZZY_START
        build = fuzzy_from_params
        if start.integral_gain_Nm_per_m_s <= 0:  # the PID's integral scale as the start
            start = replace(start, integral_gain_Nm_per_m_s=sc.derived_controller().pid.ki)
    else:
        names, bounds, x0 = PID_NAMES, PID_BOUNDS, (0.0, 0.0, 0.0)
        build = pid_from_params
        if start.pid.ki <= 0 or start.pid.kd <= 0 or start.pid.kp <= 0:
            d = sc.derived_controller().pid
            start = replace(
                start,
                pid=replace(
                    start.pid,
                    kp=start.pid.kp or d.kp,
                    kd=start.pid.kd or d.kd,
                    ki=start.pid.ki or d.ki,
                ),
            )
    plants = perturbed_plants(sc.build_vehicle(), sc.build_surface(), start, n_plants, seed)
    cases = [_Case(sc, p, c, start) for p in plants for c in CASES]
    # normalisation: the scenario's own fuzzy controller on the nominal plant (the same for
    # both kinds, so that their scores compare)
    ref_ctrl = sc.build_controller("fuzzy")
    refs: dict[str, float] = {}
    for c in cases[: len(CASES)]:
        r = c.rms(replace(ref_ctrl, system=ref_ctrl.fuzzy_system()))
        refs[c.case] = r if math.isfinite(r) and r > 0 else 1.0
    nominal_distance = {}
    for c in cases[: len(CASES)]:
        st = c.run.states
        pr = c.run.path.project(st[:, 0], st[:, 1], start.window_m)
        nominal_distance[c.case] = float(pr["s"][-1] - pr["s"][0])
    for c in cases:
        c.min_distance = 0.25 * nominal_distance[c.case]

    def evaluate(ctrl: TrackingController) -> tuple[float, dict[str, dict[str, float]]]:
        per: dict[str, dict[str, float]] = {k: {} for k in CASES}
        by_plant = np.zeros(len(plants))
        for i, c in enumerate(cases):
            r = c.rms(ctrl)
            per[c.case][c.plant.label] = r
            rel = r / refs[c.case] + CHATTER_WEIGHT * c.chatter if math.isfinite(r) else FAIL_SCORE
            by_plant[i // len(CASES)] += min(rel, FAIL_SCORE)
        return float(0.5 * (by_plant.mean() + by_plant.max())), per

    start_ctrl = build(start, x0)
    start_score, start_per = evaluate(start_ctrl)
    history: list[dict[str, Any]] = []
    best = (start_score, np.array(x0, dtype=float), start_ctrl, start_per)
    es = cma.CMAEvolutionStrategy(
        list(x0),
        sigma0,
        {
            "bounds": [list(bounds[0]), list(bounds[1])],
            "seed": seed + 1,  # cma: seed 0 would mean "random"
            "maxfevals": budget,
            "verbose": -9,
            "popsize": max(4, min(10, budget // 4)),
        },
    )
    n_eval = 0
    while not es.stop() and n_eval < budget:
        xs = es.ask()
        xs = xs[: budget - n_eval]
        fs = []
        for x in xs:
            ctrl = build(start, x)
            f, per = evaluate(ctrl)
            n_eval += 1
            if f < best[0]:
                best = (f, np.array(x, dtype=float), ctrl, per)
            history.append(
                {
                    "evaluation": n_eval,
                    "score": f,
                    "best": best[0],
                    "params": dict(zip(names, map(float, x))),
                }
            )
            fs.append(f)
        if len(xs) < es.popsize:
            break
        es.tell(xs, fs)
    score, x_best, ctrl_best, per_best = best
    result = TuneResult(
        kind=controller,
        controller=replace(ctrl_best, system=None),
        start=replace(start_ctrl, system=None),
        params=dict(zip(names, map(float, x_best))),
        score=score,
        start_score=start_score,
        scores=per_best,
        start_scores=start_per,
        references=refs,
        history=history,
        evaluations=n_eval,
        budget=budget,
        seed=seed,
        wall_time_s=time.perf_counter() - t0,
        plants=[p.label for p in plants],
        scenario=sc,
    )
    if out is not None:
        result.write(out)
    return result
