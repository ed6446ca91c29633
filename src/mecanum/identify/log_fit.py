"""Rolling-resistance coefficients (K, F0; optionally the wheel spin inertia J1) from a drive
log, by simulating the logged manoeuvre with the logged torques and least squares on the
logged wheel speeds (and odometry twist, if logged).

Model of the measurements (our choices, each stated in docs/identify.md):

* The logged torques drive :func:`mecanum.simulate` (exact model, RK4 at a fixed step
  ``dt_s``) as a piecewise-linear :class:`mecanum.TorqueSchedule` through the samples. The
  floor is flat; the initial twist is the log's first odometry twist, or else the
  least-squares twist of the first samples' wheel speeds (zero if they are within noise of
  rest).
* Measured wheel speed of wheel i: y_i(t) = (J nu(t))_i + b_i + noise, with nu the simulated
  body twist, J the kinematic Jacobian (:func:`mecanum.kinematics.jacobian`) and b_i a
  constant offset of that wheel's speed estimate (fitted; a wheel-speed residual is linear in
  b, so these columns of the Jacobian cost no simulation). Odometry twist, if logged:
  nu_odo(t) = nu(t) + noise.
* Each channel is weighted by 1/sigma_c, sigma_c the noise of that channel estimated from its
  own first differences (1.4826 MAD(diff y) / sqrt(2): robust to the signal's steps).
* Fitted by ``scipy.optimize.least_squares`` (trust-region reflective, bounds K >= 0,
  F0 >= 0, J1 > 0); Jacobian by differences of the simulation for the physical
  coefficients (forward while iterating, central at the optimum).
* Uncertainty: the residuals of an open-loop simulation are correlated in time (an error in
  a logged torque persists for the time constant of the vehicle), so the covariance is the
  sandwich (J^T J)^-1 S (J^T J)^-1 with S the Newey-West (Bartlett) long-run covariance of
  the per-sample scores, bandwidth by Andrews' AR(1) plug-in rule (Andrews 1991,
  Econometrica 59, 817-858, eq. 6.4) but at least three time constants of straight motion,
  with the equivalent degrees of freedom of the Bartlett window, 3 n / L (Priestley 1981,
  section 6.2.4). The noise of the logged torques, which also drives the replay, is
  propagated by a linearised parametric bootstrap (:data:`TORQUE_DRAWS` replays with fresh
  noise of the level estimated from the torques' own differences, each mapped to the
  estimates by one Gauss-Newton step). A Type-B part covers the timing of torques against
  speeds, which the log
  resolves to one sample interval (uniform, interval / sqrt(12)), propagated by the
  implicit-function theorem; the two are combined as in :mod:`.uncertainty` (GUM,
  Welch-Satterthwaite, Student t).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..drive import TorqueSchedule
from ..errors import UserInputError
from ..kinematics import jacobian
from ..simulate import simulate
from ..surface import SURFACE_PRESETS, Surface
from ..vehicle import Vehicle, paper_table_1
from .drive_log import DriveLog, load_drive_log
from .identifiability import ONE_SPEED_CV, emit
from .result import Estimate
from .uncertainty import t_interval, welch_satterthwaite

METHOD = "drive-log"
#: Fixed simulation step by default [s] (our choice: the simulator's stiction band is then
#: 1.4 mm/s, as in every other command; it widens with the step, and at 2 ms it biased K by
#: 0.2 % on a curved run where one wheel rests in the band).
DEFAULT_DT_S = 1e-3
#: Longest replay (our choice: 5e6 steps, 83 min at 1 ms, keeps one recorded run near 1 GB).
MAX_STEPS = 5_000_000
#: Width of the centred moving average applied to the logged torques [s] (our choice: white
#: effort noise passed through the nonlinear yaw-lateral coupling biased K by 0.6 % on a
#: curved run with 1 % noise; averaging over 0.1 s divides the noise variance by the samples
#: in the window and blurs a torque step over 0.1 s, far below the vehicle's time constants).
DEFAULT_TORQUE_SMOOTHING_S = 0.1
#: Start of the fit (our choice: mid-range of the paper's floors).
START = {"rolling_K_s_per_m": 0.02, "rolling_F0": 0.05}
#: Relative difference step of the simulation Jacobian (our choice: large enough
#: that the step-wise stop/hold decisions of the integrator do not dominate the quotient).
REL_STEP = 1e-3
#: Replays with fresh torque noise for the errors-in-variables part of the interval, and
#: their seed (our choice: 16 draws estimate a standard deviation to about 18 %, which the
#: Welch-Satterthwaite degrees of freedom account for; a fixed seed keeps the intervals
#: reproducible).
TORQUE_DRAWS = 16
TORQUE_DRAWS_SEED = 20241
#: Smallest step per coefficient (K [s/m], F0 [-], J1 [kg m^2]).
MIN_STEP = {"rolling_K_s_per_m": 1e-5, "rolling_F0": 1e-5, "wheel_spin_inertia_kgm2": 1e-7}


@dataclass(frozen=True)
class LogFit:
    """Details of a drive-log fit (SI), kept in each estimate's ``extra["fit"]``.

    Attributes:
        names: fitted coefficients, in order of ``values``.
        values, cov: estimates and their covariance (HAC sandwich).
        speed_offsets_rad_s: fitted offsets b_i of the four wheel-speed channels.
        noise_sd: per-channel noise sigma_c used as weight (4 wheel channels [rad/s], then
            vx, vy [m/s], omega [rad/s] if odometry was used).
        residual_rms: per-channel RMS of the residuals at the optimum (same units).
        t: log times (from 0) [s]; measured and fitted wheel speeds (n, 4) [rad/s].
        bandwidth: Newey-West lag L [samples]; dof: equivalent degrees of freedom 3 n / L.
        dt_s: simulation step; n_simulations: runs of :func:`mecanum.simulate`; wall_s: time.
        converged, message: the optimiser's status.
    """

    names: tuple[str, ...]
    values: np.ndarray
    cov: np.ndarray
    speed_offsets_rad_s: np.ndarray
    noise_sd: np.ndarray
    residual_rms: np.ndarray
    t: np.ndarray
    measured_rates: np.ndarray
    fitted_rates: np.ndarray
    bandwidth: int
    dof: float
    dt_s: float
    n_simulations: int
    wall_s: float
    converged: bool
    message: str

    def _repr_html_(self) -> str:  # Jupyter's rich display (mecanum.display)
        from ..display import html

        return html(self)

    def __repr__(self) -> str:  # one line, no arrays (mecanum.display)
        from ..display import text

        return text(self)


#: Smallest noise we assume per channel: wheel speed [rad/s], odometry vx, vy [m/s], yaw
#: rate [rad/s] (our choice: about the resolution of an encoder-based estimate at 100 Hz; a
#: noise-free channel, e.g. simulated odometry, would otherwise get an unbounded weight).
NOISE_FLOOR = np.array([5e-3] * 4 + [5e-4, 5e-4, 5e-3])


def _noise_sd(y: np.ndarray) -> np.ndarray:
    """Per-column noise from first differences: 1.4826 MAD(diff) / sqrt(2), at least
    :data:`NOISE_FLOOR`."""
    d = np.diff(y, axis=0)
    mad = np.median(np.abs(d - np.median(d, axis=0)), axis=0)
    sd = 1.4826 * mad / math.sqrt(2.0)
    return np.maximum(sd, NOISE_FLOOR[: y.shape[1]])


def smooth_torques(t: np.ndarray, m: np.ndarray, width_s: float) -> np.ndarray:
    """Centred moving average of the torques m (n, 4) over ``width_s`` [s], for any sampling:
    (I(t + w/2) - I(t - w/2)) / w with I the trapezoid integral, the window clipped at the
    ends of the log. ``width_s = 0`` returns m."""
    if width_s <= 0:
        return m
    cum = np.zeros_like(m)
    cum[1:] = np.cumsum(0.5 * (m[1:] + m[:-1]) * np.diff(t)[:, None], axis=0)
    lo = np.clip(t - width_s / 2, t[0], t[-1])
    hi = np.clip(t + width_s / 2, t[0], t[-1])
    out = np.empty_like(m)
    for j in range(m.shape[1]):
        out[:, j] = (np.interp(hi, t, cum[:, j]) - np.interp(lo, t, cum[:, j])) / (hi - lo)
    return out


def _with_spin_inertia(vehicle: Vehicle, j1: float) -> Vehicle:
    wheels = tuple(replace(w, spin_inertia_kgm2=float(j1)) for w in vehicle.wheels)
    return replace(vehicle, wheels=wheels)  # type: ignore[arg-type]


def _bartlett_bandwidth(g: np.ndarray) -> int:
    """Andrews (1991) AR(1) plug-in bandwidth of the Bartlett kernel for the scores g (n, p):
    L = 1.1447 (alpha n)^(1/3), alpha = sum 4 rho^2 s^4 / ((1-rho)^6 (1+rho)^2) over
    sum s^4 / (1-rho)^4 (rho, s^2: AR(1) coefficient and innovation variance per column)."""
    n = g.shape[0]
    num = den = 0.0
    for col in g.T:
        x = col - col.mean()
        v = float(x @ x)
        if v <= 0:
            continue
        rho = float(np.clip((x[1:] @ x[:-1]) / v, -0.999, 0.999))
        s2 = v / n * (1 - rho * rho)
        num += 4 * rho * rho * s2 * s2 / ((1 - rho) ** 6 * (1 + rho) ** 2)
        den += s2 * s2 / (1 - rho) ** 4
    alpha = num / den if den > 0 else 0.0
    return int(min(max(math.ceil(1.1447 * (alpha * n) ** (1 / 3)), 1), n // 2))


def _physical_bandwidth(vehicle: Vehicle, k_s_per_m: float, interval_s: float, n: int) -> int:
    """Bartlett lag covering three time constants of straight motion, tau = m_eff / (4 K P)
    (our choice: an error in a logged torque persists for about tau; the plug-in rule sees
    it poorly under white sensor noise)."""
    k = max(k_s_per_m, 1e-6)
    tau = vehicle.longitudinal_effective_mass_kg / (k * float(np.sum(vehicle.loads_N)))
    return int(min(max(math.ceil(3.0 * tau / interval_s), 1), n // 2))


def _hac(g: np.ndarray, lag: int) -> np.ndarray:
    """Newey-West long-run covariance sum_l (1 - l/(L+1)) (G_l + G_l^T) of scores g (n, p)."""
    s = g.T @ g
    for l in range(1, lag + 1):
        gl = g[l:].T @ g[:-l]
        s += (1.0 - l / (lag + 1.0)) * (gl + gl.T)
    return s


def identify_log(
    log: DriveLog | str | Path,
    vehicle: Vehicle | None = None,
    surface: str = "floor",
    *,
    fit_spin_inertia: bool = False,
    use_odometry: bool = True,
    dt_s: float | None = None,
    torque_smoothing_s: float = DEFAULT_TORQUE_SMOOTHING_S,
    adhesion_from: str = "concrete",
    **bag_options: Any,
) -> list[Estimate]:
    """K and F0 (and with ``fit_spin_inertia`` the wheel spin inertia J1, equal on the four
    wheels) of the floor a drive log was recorded on (module doc for the method).

    Args:
        log: a :class:`~.drive_log.DriveLog`, or the path of a CSV log or a ROS 2 bag
            directory (``bag_options``: ``joint_topic``, ``joints``, ``odom_topic``,
            ``signs`` of :func:`~.drive_log.read_ros2_bag`).
        vehicle: the logging vehicle (default paper Table 1).
        surface: the floor's name in the results.
        use_odometry: fit the odometry twist too, where the log has it.
        dt_s: simulation step [s] (default :data:`DEFAULT_DT_S`, or the log's median sample
            interval if finer).
        torque_smoothing_s: width of the moving average of the logged torques
            (:func:`smooth_torques`; default :data:`DEFAULT_TORQUE_SMOOTHING_S`, 0: none).
        adhesion_from: preset whose adhesion the simulated floor carries (adhesion does not
            change the motion of the no-slip model; it is only carried along).

    Returns:
        Estimates (method ``drive-log``) of ``rolling_K_s_per_m``, ``rolling_F0`` [and
        ``wheel_spin_inertia_kgm2``], with 95 % intervals; ``extra["fit"]`` is the
        :class:`LogFit`. Warns :class:`~.identifiability.NotIdentifiableWarning` for a
        coefficient the log does not determine (e.g. a log at one speed).
    """
    from scipy.optimize import least_squares

    t_start = time.perf_counter()
    if not isinstance(log, DriveLog):
        log = load_drive_log(log, **bag_options)
    veh = paper_table_1() if vehicle is None else vehicle
    if adhesion_from not in SURFACE_PRESETS:
        raise UserInputError("--adhesion-from", adhesion_from, f"one of {sorted(SURFACE_PRESETS)}")
    base = SURFACE_PRESETS[adhesion_from]
    if not (math.isfinite(torque_smoothing_s) and torque_smoothing_s >= 0):
        raise UserInputError("torque_smoothing_s", torque_smoothing_s, "a number >= 0 [s]")
    t = log.t - log.t[0]
    dt = DEFAULT_DT_S if dt_s is None else float(dt_s)
    dt = min(dt, max(log.median_interval_s, 1e-4))
    if not (0 < dt <= 0.05):
        raise UserInputError("dt_s", dt, "0 < dt_s <= 0.05")
    n_steps = math.ceil(t[-1] / dt - 1e-9)
    if n_steps > MAX_STEPS:
        raise UserInputError(
            "log duration", f"{t[-1]:.6g} s ({n_steps} steps of {dt:g} s)",
            f"at most {MAX_STEPS} simulation steps (a coarser --dt, or a shorter log)",
            where=log.source,
        )  # fmt: skip
    duration = n_steps * dt
    smoothed = smooth_torques(t, log.torques, torque_smoothing_s)
    schedules = {0.0: TorqueSchedule(t, smoothed)}
    jac_k = jacobian(veh)
    y_rates = log.wheel_rates
    odo = log.twist if (use_odometry and log.twist is not None) else None
    y = y_rates if odo is None else np.concatenate([y_rates, odo], axis=1)
    sigma = _noise_sd(y)
    n, n_ch = y.shape

    # initial twist: odometry, else the wheel speeds of the first samples (zero if at rest)
    if log.twist is not None:
        nu0 = log.twist[0]
    else:
        first = y_rates[0]
        at_rest = np.all(np.abs(first) < 3.0 * sigma[:4] + 1e-12)
        nu0 = np.zeros(3) if at_rest else np.linalg.lstsq(jac_k, first, rcond=None)[0]
    s0 = np.concatenate([log.pose[0] if log.pose is not None else np.zeros(3), nu0])

    names = ["rolling_K_s_per_m", "rolling_F0"] + (
        ["wheel_spin_inertia_kgm2"] if fit_spin_inertia else []
    )
    p = len(names)
    counter = {"sims": 0}
    cache: dict[bytes, np.ndarray] = {}

    def replay(theta: np.ndarray, schedule: TorqueSchedule) -> np.ndarray:
        """Simulated body twist at the log times (n, 3) with coefficients theta."""
        v = _with_spin_inertia(veh, theta[2]) if fit_spin_inertia else veh
        floor = Surface(
            surface, float(theta[0]), float(theta[1]),
            base.adhesion_longitudinal, base.adhesion_lateral,
        )  # fmt: skip
        # trial coefficients of the fit: their validity is not the user's run, and the
        # adhesion is a preset's carried along, not the logged floor's (no warnings)
        tr = simulate(v, floor, schedule, duration, dt, initial=s0, check_validity=False)
        counter["sims"] += 1
        return np.stack([np.interp(t, tr.t, tr.twist[:, j]) for j in range(3)], axis=1)

    def whitened(d_nu: np.ndarray) -> np.ndarray:
        """A change of the simulated twist (n, 3) as a change of the weighted residuals."""
        d_r = d_nu @ jac_k.T if odo is None else np.concatenate([d_nu @ jac_k.T, d_nu], axis=1)
        return (d_r / sigma).ravel()

    def twist_at_log(theta: np.ndarray, shift_s: float = 0.0) -> np.ndarray:
        key = theta.tobytes() + np.float64(shift_s).tobytes()
        if key in cache:
            return cache[key]
        if shift_s not in schedules:  # torques delayed by shift_s against the speeds
            schedules[shift_s] = TorqueSchedule(t + shift_s, smoothed)
        nu = replay(theta, schedules[shift_s])
        if len(cache) > 8:
            cache.clear()
        cache[key] = nu
        return nu

    def model(theta: np.ndarray, offsets: np.ndarray) -> np.ndarray:
        nu = twist_at_log(theta)
        rates = nu @ jac_k.T + offsets
        return rates if odo is None else np.concatenate([rates, nu], axis=1)

    def fun(x: np.ndarray) -> np.ndarray:
        return ((model(x[:p], x[p:]) - y) / sigma).ravel()

    def jac(x: np.ndarray, central: bool = False) -> np.ndarray:
        # forward differences while iterating (p simulations), central ones for the
        # covariance at the optimum (2 p simulations)
        theta = x[:p]
        cols = []
        for k in range(p):
            h = max(REL_STEP * abs(theta[k]), MIN_STEP[names[k]])
            up, dn = theta.copy(), theta.copy()
            up[k] += h
            if central:
                dn[k] = max(dn[k] - h, 0.0 if k < 2 else 0.5 * theta[k])
            d = (twist_at_log(up) - twist_at_log(dn)) / (up[k] - dn[k])
            dr = d @ jac_k.T
            full = dr if odo is None else np.concatenate([dr, d], axis=1)
            cols.append((full / sigma).ravel())
        for i in range(4):
            c = np.zeros((n, n_ch))
            c[:, i] = 1.0 / sigma[i]
            cols.append(c.ravel())
        return np.stack(cols, axis=1)

    x0 = np.array(
        [START["rolling_K_s_per_m"], START["rolling_F0"]]
        + ([float(veh.spin_inertias_kgm2.mean())] if fit_spin_inertia else [])
        + [0.0] * 4
    )
    lo = np.array([0.0, 0.0] + ([1e-9] if fit_spin_inertia else []) + [-np.inf] * 4)
    hi = np.full(x0.size, np.inf)
    scale = np.array([0.01, 0.01] + ([1e-4] if fit_spin_inertia else []) + [0.1] * 4)
    res = least_squares(
        fun, x0, jac=jac, bounds=(lo, hi), method="trf", x_scale=scale,
        xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=60,
    )  # fmt: skip
    x = res.x
    r = fun(x).reshape(n, n_ch)
    jw = jac(x, central=True).reshape(n, n_ch, x.size)
    g = np.einsum("kcp,kc->kp", jw, r)  # per-sample scores
    bread = np.linalg.pinv(np.einsum("kcp,kcq->pq", jw, jw))
    lag = max(_bartlett_bandwidth(g), _physical_bandwidth(veh, x[0], log.median_interval_s, n))
    cov = bread @ _hac(g, lag) @ bread
    dof_a = max(3.0 * n / lag - x.size, 1.0)
    # Type B: the log's time stamps resolve the timing of torques against speeds to one
    # sample interval (uniform, sd interval / sqrt(12)); its effect on the estimates by the
    # implicit-function theorem, -(J^T J)^-1 J^T dr/dshift (as the coast-down fit does)
    jw2 = jw.reshape(n * n_ch, -1)
    h = log.median_interval_s
    d_x = -bread @ (jw2.T @ whitened((twist_at_log(x[:p], h) - twist_at_log(x[:p], -h)) / (2 * h)))
    u_b = np.abs(d_x[:p]) * h / math.sqrt(12.0)
    # Errors in the logged torques: their noise (estimated like the speeds') drives the
    # replay too. Its effect on the estimates by a linearised parametric bootstrap: replays
    # with fresh noise of that level added to the torques, each mapped to a change of the
    # estimates by one Gauss-Newton step, -(J^T J)^-1 J^T dr (no refit).
    sigma_m = 1.4826 * np.median(np.abs(np.diff(log.torques, axis=0)), axis=0) / math.sqrt(2.0)
    base_nu = twist_at_log(x[:p])
    rng = np.random.default_rng(TORQUE_DRAWS_SEED)
    draws = []
    if np.any(sigma_m > 0):
        for _ in range(TORQUE_DRAWS):
            noise = smooth_torques(t, rng.normal(0.0, 1.0, (n, 4)) * sigma_m, torque_smoothing_s)
            nu_b = replay(x[:p], TorqueSchedule(t, smoothed + noise))
            draws.append(-bread @ (jw2.T @ whitened(nu_b - base_nu)))
    u_m = np.sqrt(np.mean(np.square(draws), axis=0))[:p] if draws else np.zeros(p)
    fitted = model(x[:p], x[p:])
    fit = LogFit(
        names=tuple(names),
        values=x[:p].copy(),
        cov=cov[:p, :p],
        speed_offsets_rad_s=x[p:].copy(),
        noise_sd=sigma,
        residual_rms=np.sqrt(np.mean((fitted - y) ** 2, axis=0)),
        t=t,
        measured_rates=y_rates,
        fitted_rates=fitted[:, :4],
        bandwidth=lag,
        dof=dof_a,
        dt_s=dt,
        n_simulations=counter["sims"],
        wall_s=time.perf_counter() - t_start,
        converged=bool(res.status > 0),
        message=str(res.message),
    )
    estimates = []
    for k, name in enumerate(names):
        u_hac = float(math.sqrt(max(cov[k, k], 0.0)))
        # statistical part: sensor noise and drift (HAC) plus torque-noise draws, combined
        # with Welch-Satterthwaite degrees of freedom; Type B: time stamps
        u_a = math.hypot(u_hac, float(u_m[k]))
        nu_den = u_hac**4 / dof_a + (float(u_m[k]) ** 4 / len(draws) if draws else 0.0)
        nu_stat = u_a**4 / nu_den if nu_den > 0 else dof_a
        se, dof = welch_satterthwaite(u_a, nu_stat, float(u_b[k]))
        lo_k, hi_k = (float(v) for v in t_interval(float(x[k]), se, dof))
        note = (
            f"fit of the exact model to {n} samples of {log.source} "
            f"(wheel speeds{' + odometry' if odo is not None else ''}); HAC lag {lag}"
        )
        if not fit.converged:
            note += f"; optimiser: {fit.message}"
        estimates.append(
            Estimate(
                surface=surface,
                method=METHOD,
                direction="",
                coefficient=name,
                estimate=float(x[k]),
                std_error=se,
                ci_low=lo_k,
                ci_high=hi_k,
                n=n,
                dof=dof,
                std_error_stat=u_a,
                std_error_resolution=float(u_b[k]),
                residuals=(fitted - y)[:, :4].ravel(),
                note=note,
                extra={
                    "fit": fit,
                    "converged": fit.converged,
                    "message": fit.message,
                    "at_bound": bool(x[k] <= lo[k] + 1e-12),
                },
            )  # fmt: skip
        )
    return emit(estimates, log_findings(estimates, log, veh))


def log_findings(estimates: list[Estimate], log: DriveLog, vehicle: Vehicle) -> list[tuple]:
    """(estimate, reason, fix) for what a drive log does not determine: a vehicle that never
    moved, a log at one speed (K and F0), and the practical rule of
    :mod:`.identifiability` for every coefficient."""
    from .identifiability import _unresolved

    fit: LogFit = estimates[0].extra["fit"]
    v = np.abs(log.wheel_rates - fit.speed_offsets_rad_s) * vehicle.radii_m  # rolling speeds
    noise = fit.noise_sd[:4] * vehicle.radii_m
    moving = v > np.maximum(5.0 * noise, 1e-3)
    speed_fix = (
        "log a drive at two or more speeds (e.g. a step in the torques) or one that coasts "
        "to rest, so that F0 and K v can be told apart"
    )
    out = []
    if not np.any(moving):
        for e in estimates:
            out.append((e, "the vehicle never moved in the log", "log a drive that moves"))
        return out
    cv = float(np.std(v[moving]) / np.mean(v[moving]))
    for e in estimates:
        if e.coefficient in ("rolling_K_s_per_m", "rolling_F0") and cv < ONE_SPEED_CV:
            reason = (
                f"the log holds one speed ({np.mean(v[moving]):.3g} m/s +- {100 * cv:.2g} %), "
                "which fixes F0 + K v there, not F0 and K"
            )
            out.append((e, reason, speed_fix))
            continue
        why = _unresolved(e)
        if why is not None:
            fix = (
                "log faster speed changes (starts and stops): the spin inertia shows only "
                "in accelerations"
                if e.coefficient == "wheel_spin_inertia_kgm2"
                else speed_fix
            )
            out.append((e, why, fix))
    return out
