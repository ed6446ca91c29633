"""The tracking controller's specification: :class:`TrackingController` (everything the
closed loop needs besides the vehicle) and the packed parameter vector (``CP_*`` layout) that
the compiled law reads."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..control import trajectories as tr
from ..control.fuzzy_system import FuzzySystem
from ..control.paper_controller import PaperControllerDesign
from ..control.pid import PIDGains
from ..errors import UserInputError
from ..registry import Registry


@dataclass(frozen=True)
class TrackingLaw:
    """A registered tracking law (an entry of :data:`CONTROLLERS`).

    Attributes:
        name: the ``controller.kind`` that selects it (TOML, ``--controller``).
        code: its number in the compiled control step (:func:`mecanum.tracking.loop.
            control_step` branches on it; the loop is compiled, so a new law also needs its
            branch there).
        summary: one line for help texts and docs.
        module: where the law is defined.
    """

    name: str
    code: int
    summary: str
    module: str


#: The tracking laws: ``controller.kind`` -> :class:`TrackingLaw`.
CONTROLLERS: Registry[TrackingLaw] = Registry("tracking controller", "controller.kind")
CONTROLLERS.register(
    "fuzzy",
    TrackingLaw(
        "fuzzy",
        0,
        "the paper's 2-input/4-output fuzzy controller (section 4)",
        "mecanum.control.paper_controller",
    ),
)
CONTROLLERS.register(
    "pid",
    TrackingLaw(
        "pid", 1, "PID baseline on the same inputs and wheel pattern", "mecanum.control.pid"
    ),
)

#: How :func:`mecanum.tracking.track` integrates a closed loop (same results; see there),
#: as the command line offers them; ``track`` also takes :data:`AUTO_ENGINE`.
ENGINES = ("compiled", "simulate")
#: ``track(engine=...)``: whichever of :data:`ENGINES` compiles nothing new (see there).
AUTO_ENGINE = "auto"
HEADING_MODES = ("tangent", "fixed", "off")

#: Yaw pattern (FL, FR, RL, RR): turns the vehicle left (docs/design.md 2, omega column of J).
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
CP_DIST = 23  # 4 disturbance torques added to the wheels [N m]
CP_DIST_T0 = 27  # disturbance active from [s]
CP_DIST_T1 = 28  # ... until [s]
CP_FKI = 29  # fuzzy PD + I: integral gain [N m / (m s)] (0 = the paper's PD-type law)
CP_FILIM = 30  # fuzzy PD + I: limit of the integral term [N m]
N_CP = 31


@dataclass(frozen=True)
class TorqueDisturbance:
    """A torque disturbance: ``wheel_torques_Nm`` (wheels 1..4) added to the wheel torques
    after the controller's limits (an external load the controller must reject) from
    ``start_s`` until ``end_s`` [s]. E.g. (-d, +d, +d, -d) pushes the vehicle sideways to the
    left with the force 4 d tan(delta) / R (docs/design.md 2)."""

    wheel_torques_Nm: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    start_s: float = 0.0
    end_s: float = math.inf

    def __post_init__(self) -> None:
        m = np.asarray(self.wheel_torques_Nm, dtype=float)
        if m.shape != (4,) or not np.all(np.isfinite(m)):
            raise UserInputError(
                "disturbance.wheel_torques_Nm", list(np.ravel(m)), "four finite numbers [N m]"
            )
        if not (math.isfinite(self.start_s) and self.end_s > self.start_s):
            raise UserInputError(
                "disturbance.end_s", self.end_s, f"a time > start_s = {self.start_s} [s]"
            )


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
        integral_gain_Nm_per_m_s: integral gain k_i of the fuzzy controller [N m / (m s)]
            (the "fuzzy PD + I" structure, Mann, Hu & Gosine 1999, IEEE Trans. SMC-B 29(3)):
            the law becomes u = fuzzy(e, de/dt) + k_i integral(e dt) on the fuzzy pattern
            (our addition; 0, the default, is the paper's PD-type controller, unchanged).
        integral_limit_Nm: anti-windup clamp |k_i integral| <= this [N m] (default: the
            PID's, a third of the output universe); besides, the integral is held while a
            wheel torque sits at a torque limit and the error would drive it further
            (conditional integration).
        system: a fuzzy system that replaces the one ``design`` builds (e.g. read from a
            MATLAB ``.fis`` file by :func:`mecanum.control.load_controller_file`): inputs
            (e [m], de/dt [m/s]), outputs the four wheel-torque increments [N m].
        disturbance: a :class:`TorqueDisturbance` acting on the loop (a test condition,
            not part of the law; None = none).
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
    integral_gain_Nm_per_m_s: float = 0.0
    integral_limit_Nm: float = 0.05
    system: FuzzySystem | None = None
    disturbance: TorqueDisturbance | None = None

    def __post_init__(self) -> None:
        if self.kind not in CONTROLLERS:
            raise UserInputError("controller.kind", self.kind, f"one of {CONTROLLERS.names}")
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
        for name in ("integral_gain_Nm_per_m_s", "integral_limit_Nm"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise UserInputError(f"controller.{name}", v, "a finite number >= 0")

    def fuzzy_system(self) -> FuzzySystem:
        """The fuzzy system the loop evaluates: ``system`` if given, else the design's."""
        return self.system if self.system is not None else self.design.system()

    def rule_texts(self) -> list[str]:
        """The rules of :meth:`fuzzy_system` as text (the design's own wording when no
        ``system`` replaces it)."""
        if self.system is None:
            return list(self.design.rule_texts())
        return [r.text for r in self.system.rules]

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
        cp[CP_FKI] = self.integral_gain_Nm_per_m_s
        cp[CP_FILIM] = self.integral_limit_Nm
        d = self.disturbance
        if d is not None:
            cp[CP_DIST : CP_DIST + 4] = d.wheel_torques_Nm
            cp[CP_DIST_T0], cp[CP_DIST_T1] = d.start_s, min(d.end_s, 1e300)
        return cp
