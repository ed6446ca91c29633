"""Computing one chunk of a sweep: its cases built, validated, simulated, summarised.

Open-loop cases are batched into the compiled kernel through
:func:`mecanum.simulate.simulate_batch` (cases that share model, step, duration and drive
shape go into one call, :attr:`SweepPlan.kernel_batch` vehicles at a time); tracking cases
run one compiled closed loop per case (:func:`mecanum.tracking.track`; the tracking loop has
no batch path). Each case gives one row: its varied values and every summary quantity
(:data:`OPEN_LOOP_OUTPUTS` or :data:`TRACKING_OUTPUTS`, SI units in the names).
"""

from __future__ import annotations

import math
import threading
from typing import Any

import numpy as np

from ..config import Scenario
from .derived import extra_columns, extra_row
from .design import case_values, chunk_values
from .schema import SweepPlan

#: Summary columns of an open-loop case (``Trajectory.summary()`` flattened, plus the
#: steady body speeds, energy per metre and the stiction flags).
OPEN_LOOP_OUTPUTS = (
    "steady_speed_m_s",
    "steady_vx_m_s",
    "steady_vy_m_s",
    "steady_yaw_rate_rad_s",
    "steady_speed_reached",
    "final_speed_m_s",
    "max_speed_m_s",
    "time_to_two_thirds_steady_s",
    "distance_m",
    "final_X_m",
    "final_Y_m",
    "final_psi_rad",
    "final_vx_m_s",
    "final_vy_m_s",
    "final_omega_rad_s",
    "motor_energy_J",
    "resistance_energy_J",
    "kinetic_energy_change_J",
    "resistance_share_of_motor_energy",
    "energy_per_metre_J_per_m",
    "max_adhesion_use",
    "slip_predicted",
    "first_slip_time_s",
    "stuck_at_end",
    "stuck_fraction",
)

#: Summary columns of a tracking case (:func:`mecanum.tracking.tracking_metrics`).
TRACKING_OUTPUTS = (
    "rms_cross_track_m",
    "max_cross_track_m",
    "settle_time_s",
    "rms_cross_track_after_settle_m",
    "max_cross_track_after_settle_m",
    "rms_heading_error_rad",
    "max_heading_error_rad",
    "final_cross_track_m",
    "motor_energy_J",
    "resistance_energy_J",
    "energy_per_metre_J_per_m",
    "rms_torque_increment_Nm",
    "max_torque_increment_Nm",
    "saturated_fraction",
    "distance_along_path_m",
    "mean_speed_m_s",
    "final_speed_m_s",
    "max_adhesion_use",
    "slip_predicted",
    "fuzzy_inputs_clipped",
)

#: Boolean outputs (flags); all others are floats (NaN where a quantity does not exist,
#: e.g. the steady speed of a run that does not settle).
FLAGS = ("steady_speed_reached", "slip_predicted", "stuck_at_end")

#: numba's default threading layer is not re-entrant: the threaded and blocked kernels are
#: entered by one thread of a process at a time (a Dask worker with several threads, or a
#: LocalCluster of threads, serialises here; each call uses all cores anyway).
_KERNEL_LOCK = threading.Lock()


def outputs_of(plan: SweepPlan) -> tuple[str, ...]:
    """The summary columns of the plan's cases, then those of its ``extra_outputs``
    groups (:mod:`.derived`)."""
    base = TRACKING_OUTPUTS if plan.tracking else OPEN_LOOP_OUTPUTS
    return (*base, *extra_columns(plan.settings.extra_outputs))


def columns_of(plan: SweepPlan) -> tuple[str, ...]:
    """Every column of a chunk: ``case``, the varied keys, the outputs."""
    return ("case", *plan.columns, *outputs_of(plan))


def _float(v: Any) -> float:
    return math.nan if v is None else float(v)


def _per_metre(energy: float, distance: float) -> float:
    return energy / distance if distance > 1e-9 else math.nan


def open_loop_row(traj) -> dict[str, Any]:
    """The :data:`OPEN_LOOP_OUTPUTS` of one :class:`~mecanum.trajectory.Trajectory`."""
    from ..trajectory import steady_value

    s = traj.summary()
    fp, ft = s["final_pose"], s["final_twist"]
    return {
        "steady_speed_m_s": _float(s["steady_speed_m_s"]),
        "steady_vx_m_s": _float(steady_value(traj.t, traj.vx)),
        "steady_vy_m_s": _float(steady_value(traj.t, traj.vy)),
        "steady_yaw_rate_rad_s": _float(s["steady_yaw_rate_rad_s"]),
        "steady_speed_reached": bool(s["steady_speed_reached"]),
        "final_speed_m_s": s["final_speed_m_s"],
        "max_speed_m_s": s["max_speed_m_s"],
        "time_to_two_thirds_steady_s": _float(s["time_to_two_thirds_steady_s"]),
        "distance_m": s["distance_m"],
        "final_X_m": fp["X_m"],
        "final_Y_m": fp["Y_m"],
        "final_psi_rad": fp["psi_rad"],
        "final_vx_m_s": ft["vx_m_s"],
        "final_vy_m_s": ft["vy_m_s"],
        "final_omega_rad_s": ft["omega_rad_s"],
        "motor_energy_J": s["motor_energy_J"],
        "resistance_energy_J": s["resistance_energy_J"],
        "kinetic_energy_change_J": s["kinetic_energy_change_J"],
        "resistance_share_of_motor_energy": _float(s["resistance_share_of_motor_energy"]),
        "energy_per_metre_J_per_m": _per_metre(s["motor_energy_J"], s["distance_m"]),
        "max_adhesion_use": s["max_adhesion_use"],
        "slip_predicted": bool(s["slip_predicted"]),
        "first_slip_time_s": _float(s["first_slip_time_s"]),
        "stuck_at_end": bool(traj.stuck[-1]),
        "stuck_fraction": float(np.mean(traj.stuck)),
    }


def tracking_row(metrics: dict[str, Any]) -> dict[str, Any]:
    """The :data:`TRACKING_OUTPUTS` of one tracking run's metrics."""
    skip = ("slip_predicted", "fuzzy_inputs_clipped")
    row = {k: _float(metrics.get(k)) for k in TRACKING_OUTPUTS if k not in skip}
    row["slip_predicted"] = bool(metrics["slip_predicted"])
    row["fuzzy_inputs_clipped"] = float(sum(metrics.get("fuzzy_inputs_clipped", {}).values()))
    row["energy_per_metre_J_per_m"] = _per_metre(
        metrics["motor_energy_J"], metrics["distance_along_path_m"]
    )
    return row


def _states_row(traj) -> np.ndarray:
    return np.concatenate([traj.pose, traj.twist], axis=1)


def _drive_signature(sc: Scenario) -> tuple:
    if sc.drive.schedule is not None:
        return ("schedule", tuple(k.t_s for k in sc.drive.schedule))
    return ("constant",)


def _batch_key(sc: Scenario) -> tuple:
    opts = tuple(sorted(sc.model_options().items()))
    return (sc.model, opts, sc.duration_s, sc.dt_s, sc.record_every, _drive_signature(sc))


def _run_open_loop(plan: SweepPlan, scenarios: list[Scenario], keep: bool):
    """Rows (and kept trajectories) of open-loop cases, batched into the kernel."""
    from ..drive import TorqueSchedule
    from ..dynamics.integrate import THREADED_MIN_BATCH
    from ..simulate import simulate_batch

    n = len(scenarios)
    rows: list[dict[str, Any] | None] = [None] * n
    trajs: list[np.ndarray | None] = [None] * n
    groups: dict[tuple, list[int]] = {}
    for k, sc in enumerate(scenarios):
        groups.setdefault(_batch_key(sc), []).append(k)
    step = plan.kernel_batch
    for members in groups.values():
        first = scenarios[members[0]]
        for lo in range(0, len(members), step):
            idx = members[lo : lo + step]
            scs = [scenarios[k] for k in idx]
            vehicles = [sc.build_vehicle() for sc in scs]
            surfaces = [sc.build_surface() for sc in scs]
            initial = np.stack([sc.initial_state() for sc in scs])
            if first.drive.schedule is not None:
                drives = [sc.build_drive() for sc in scs]
                drive: Any = TorqueSchedule(
                    drives[0].times_s, np.concatenate([d.torques_Nm for d in drives])
                )
            else:
                drive = np.array([sc.drive.torques_Nm for sc in scs], dtype=float)
            args = (vehicles, surfaces, drive, first.duration_s, first.dt_s)
            kw = dict(
                model=first.model,
                initial=initial,
                record_every=first.record_every,
                **first.model_options(),
            )
            if len(idx) >= THREADED_MIN_BATCH:
                with _KERNEL_LOCK:
                    batch = simulate_batch(*args, **kw)
            else:
                batch = simulate_batch(*args, **kw)
            extra = plan.settings.extra_outputs
            for j, k in enumerate(idx):
                traj = batch.build(j)  # not batch[j]: that keeps every case in memory
                rows[k] = {**open_loop_row(traj), **extra_row(extra, scenarios[k], traj)}
                if keep:
                    trajs[k] = _states_row(traj)[:: plan.settings.downsample]
    return rows, trajs


def _run_tracking(plan: SweepPlan, scenarios: list[Scenario], keep: bool):
    """Rows (and kept trajectories) of tracking cases: one compiled closed loop each."""
    from ..tracking import track

    rows, trajs = [], []
    for sc in scenarios:
        path = sc.build_reference()  # type: ignore[attr-defined]
        res = track(
            sc.build_vehicle(),
            sc.build_surface(),
            path,
            sc.build_controller(),  # type: ignore[attr-defined]
            sc.duration_s,
            sc.dt_s,
            initial=sc.tracking_initial_state(path),  # type: ignore[attr-defined]
            model=sc.model,
            engine="compiled",
            record_every=sc.record_every,
            **sc.model_options(),
        )
        rows.append(tracking_row(res.metrics))
        trajs.append(_states_row(res.trajectory)[:: plan.settings.downsample] if keep else None)
    return rows, trajs


def chunk_scenarios(plan: SweepPlan, index: int) -> tuple[dict[str, np.ndarray], list[Scenario]]:
    """The varied values and the validated scenarios of the cases of chunk ``index``."""
    values = chunk_values(plan, index)
    cases = values["case"]
    scenarios = [
        plan.scenario_for(case_values(values, j, plan), int(cases[j])) for j in range(cases.size)
    ]
    return values, scenarios


def compute_chunk(
    plan: SweepPlan, index: int, kernel_threads: int | None = None
) -> dict[str, np.ndarray]:
    """Run the cases of chunk ``index``: one array per column (:func:`columns_of`), plus
    ``trajectory_t`` and ``trajectory_states`` (n, n_t, 6) when trajectories are kept.
    A pure function of the plan and the index. ``kernel_threads`` caps the threads of the
    compiled kernel in this process (the vehicles are independent, so the numbers do not
    depend on it): several local workers would otherwise each start a thread per core."""
    if kernel_threads is not None:
        import numba

        numba.set_num_threads(max(1, min(int(kernel_threads), numba.config.NUMBA_NUM_THREADS)))
    values, scenarios = chunk_scenarios(plan, index)
    keep = plan.settings.keep_trajectories
    run = _run_tracking if plan.tracking else _run_open_loop
    rows, trajs = run(plan, scenarios, keep)
    out: dict[str, np.ndarray] = dict(values)
    for name in outputs_of(plan):
        dtype = bool if name in FLAGS else float
        out[name] = np.array([r[name] for r in rows], dtype=dtype)  # type: ignore[index]
    if keep:
        sc = scenarios[0]
        n_rec = int(round(sc.duration_s / sc.dt_s)) // sc.record_every + 1
        t = np.arange(n_rec) * sc.dt_s * sc.record_every
        out["trajectory_t"] = t[:: plan.settings.downsample]
        out["trajectory_states"] = np.stack(trajs)  # type: ignore[arg-type]
    return out
