"""Results and metrics of a tracking run: :class:`TrackingResult`, the errors along the
path, :func:`tracking_metrics` and the controller comparison table."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..control import trajectories as tr
from ..control.derived import open_loop_speed, vehicle_scales
from ..simulate import Trajectory
from .spec import TrackingController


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

    @property
    def valid(self) -> bool:
        """False when the error metrics mean nothing (the vehicle stalled: they are NaN)."""
        return bool(self.metrics.get("valid", True))

    @property
    def stalled(self) -> bool:
        """True when the vehicle did not follow the path (see :func:`stall_check`)."""
        return bool(self.metrics.get("stalled", False))

    @property
    def warnings(self) -> list[str]:
        """Stall and saturation warnings of the run (also issued as TrackingWarning)."""
        return list(self.metrics.get("warnings", []))

    def to_dataframe(self):
        """Trajectory columns plus e, de, heading error, arc length, reference point."""
        from .. import columns as C

        df = self.trajectory.to_dataframe()
        df[C.CROSS_TRACK] = self.cross_track
        df[C.D_CROSS_TRACK] = self.d_cross_track
        df[C.HEADING_ERROR] = self.heading_error
        df[C.ARC_LENGTH] = self.arc_length
        df[C.X_REF] = self.ref_point[:, 0]
        df[C.Y_REF] = self.ref_point[:, 1]
        return df

    def _repr_html_(self) -> str:  # Jupyter's rich display (mecanum.display)
        from ..display import html

        return html(self)

    def __repr__(self) -> str:  # one line, no arrays (mecanum.display)
        from ..display import text

        return text(self)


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


class TrackingWarning(UserWarning):
    """A tracking run that stalled or whose controller saturated."""


#: A run is stalled when it covers less than this share of the path progress its base
#: torque should give (our choice), or less than STALL_MIN_DISTANCE_M when that progress is
#: nil (base torque at or below breakaway).
STALL_FRACTION = 0.1
STALL_MIN_DISTANCE_M = 0.05
#: Share of the control updates (inputs outside their universes) or of the samples (a wheel
#: at its torque limit) above which saturation is reported (our choice).
SATURATION_WARN_FRACTION = 0.2
#: The metrics that a stalled run turns into NaN.
ERROR_METRICS = (
    "rms_cross_track_m",
    "max_cross_track_m",
    "rms_cross_track_after_settle_m",
    "max_cross_track_after_settle_m",
    "rms_heading_error_rad",
    "max_heading_error_rad",
    "final_cross_track_m",
    "rms_cross_track_after_first_wavelength_m",
    "max_cross_track_after_first_wavelength_m",
    "rms_after_first_wavelength_over_amplitude",
)


def expected_progress_m(traj: Trajectory, controller: TrackingController) -> float:
    """Distance the base torques alone would drive the vehicle in the run [m]: from rest,
    first-order approach to the open-loop speed v (paper eq. 34) with the floor's time
    constant tau = m_x / (K m g): v (T - tau (1 - exp(-T / tau))); 0 at or below breakaway."""
    veh, surf = traj.vehicle, traj.surface
    v = open_loop_speed(veh, surf, controller.base_torques_Nm)
    big_t = float(traj.t[-1] - traj.t[0])
    if v == 0.0:
        return 0.0
    sc = vehicle_scales(veh, surf)
    tau = sc.time_constant_s
    if math.isinf(v) or math.isinf(tau):  # no viscous part: constant acceleration
        drive = float(np.sum(np.asarray(controller.base_torques_Nm) / veh.radii_m))
        acc = (drive - surf.rolling_F0 * float(np.sum(veh.loads_N))) / sc.mass_forward_kg
        return 0.5 * acc * big_t**2
    return v * (big_t - tau * (1.0 - math.exp(-big_t / tau)))


def stall_check(
    traj: Trajectory, path: tr.ReferencePath, controller: TrackingController, distance_m: float
) -> tuple[bool, float, str]:
    """(stalled, expected progress [m], reason). Stalled: the distance covered along the
    path is below STALL_FRACTION of :func:`expected_progress_m` (capped at the length of an
    open path),
    or below STALL_MIN_DISTANCE_M when the base torque cannot move the vehicle."""
    expected = expected_progress_m(traj, controller)
    if not path.closed:  # a closed path's arc length keeps counting laps
        expected = min(expected, path.length_m)
    limit = STALL_FRACTION * expected if expected > 0 else STALL_MIN_DISTANCE_M
    if distance_m >= limit:
        return False, expected, ""
    sc = vehicle_scales(traj.vehicle, traj.surface)
    base, brk = max(controller.base_torques_Nm), max(sc.breakaway_torque_Nm)
    why = (
        f"the vehicle stalled: it covered {distance_m:.3g} m of path in "
        f"{traj.t[-1]:.3g} s (expected ~{expected:.3g} m from the base torque)"
    )
    if base <= brk:
        why += (
            f"; the base torque {base:.3g} N m is not above the breakaway torque "
            f"{brk:.3g} N m (F0 P R) on {traj.surface.name}: derive the controller from the "
            "vehicle (leave base_torque_Nm out of the scenario) or raise it"
        )
    return True, expected, why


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
    * ``distance_along_path_m``, ``mean_speed_m_s``, ``max_adhesion_use``;
    * ``stalled``, ``valid``, ``invalid_reason``, ``expected_progress_m`` (:func:`stall_check`):
      a stalled run has NaN error metrics (:data:`ERROR_METRICS`), never a small error;
      ``warnings``: the stall and saturation messages; ``saturated_samples``,
      ``stopped_fraction`` (share of samples slower than 1 mm/s).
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
        "saturated_samples": int(np.sum(sat)),
        "stopped_fraction": float(np.mean(traj.speed < 1e-3)),
    }
    if path.kind == "sinusoid":
        out["rms_cross_track_after_first_wavelength_m"] = out["rms_cross_track_after_settle_m"]
        out["max_cross_track_after_first_wavelength_m"] = out["max_cross_track_after_settle_m"]
        amp = path.params["amplitude_m"]
        if amp > 0 and out["rms_cross_track_after_settle_m"] is not None:
            out["rms_after_first_wavelength_over_amplitude"] = (
                out["rms_cross_track_after_settle_m"] / amp
            )
    stalled, expected, why = stall_check(traj, path, controller, out["distance_along_path_m"])
    out["expected_progress_m"] = expected
    out["stalled"] = stalled
    out["valid"] = not stalled
    out["invalid_reason"] = why or None
    out["warnings"] = [why] if stalled else []
    if stalled:
        for k in ERROR_METRICS:
            if k in out:
                out[k] = math.nan
    if out["saturated_fraction"] > SATURATION_WARN_FRACTION:
        out["warnings"].append(
            f"wheel torques at their limits {out['saturated_fraction']:.0%} of the time "
            f"({out['saturated_samples']} samples; limits {lo:g}..{hi:g} N m)"
        )
    return out


def input_saturation(counts: dict[str, int], n_updates: int) -> dict[str, dict[str, float]]:
    """{input: {"count": control updates with the input outside its universe, "fraction":
    count / n_updates}} of a fuzzy controller."""
    n = max(int(n_updates), 1)
    return {k: {"count": int(c), "fraction": int(c) / n} for k, c in counts.items()}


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
