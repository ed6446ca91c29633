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

from .drive import TrackingDrive
from .loop import control_step, run_compiled
from .metrics import (
    COMPARISON_KEYS,
    TrackingResult,
    TrackingWarning,
    comparison_table,
    expected_progress_m,
    stall_check,
    tracking_metrics,
)
from .output import write_tracking_outputs
from .robust_tuning import TuneResult, controller_toml, tune
from .run import CompiledRun, run_tracking, track
from .schema import (
    ControllerTable,
    DisturbanceTable,
    PIDTable,
    ReferenceTable,
    TrackingScenario,
    load_tracking_scenario,
    reference_keys,
)
from .spec import (
    CONTROLLERS,
    ENGINES,
    HEADING_MODES,
    N_CP,
    YAW_PATTERN,
    PIDGains,
    TorqueDisturbance,
    TrackingController,
    TrackingLaw,
)
from .tuning import itertools_product, linear_gains, tune_pid

__all__ = [
    "COMPARISON_KEYS",
    "CONTROLLERS",
    "CompiledRun",
    "ControllerTable",
    "DisturbanceTable",
    "ENGINES",
    "HEADING_MODES",
    "N_CP",
    "PIDGains",
    "PIDTable",
    "ReferenceTable",
    "TorqueDisturbance",
    "TrackingController",
    "TrackingDrive",
    "TrackingLaw",
    "TrackingResult",
    "TrackingScenario",
    "TrackingWarning",
    "TuneResult",
    "YAW_PATTERN",
    "comparison_table",
    "control_step",
    "controller_toml",
    "expected_progress_m",
    "itertools_product",
    "linear_gains",
    "load_tracking_scenario",
    "reference_keys",
    "run_compiled",
    "run_tracking",
    "stall_check",
    "track",
    "tracking_metrics",
    "tune",
    "tune_pid",
    "write_tracking_outputs",
]
