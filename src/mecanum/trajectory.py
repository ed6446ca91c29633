"""The result of a simulation: :class:`Trajectory` (one vehicle) and
:class:`BatchTrajectory` (N vehicles), self-describing, SI units, with derived signals,
tables, files, a summary and plots."""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import columns as C
from .dynamics import exact
from .dynamics.layout import PackedRow
from .dynamics.registry import Model, get_model
from .errors import UserInputError
from .io import atomic_write_bytes
from .surface import Surface
from .vehicle import Vehicle

if TYPE_CHECKING:  # pandas is imported where a DataFrame is made (the CLI needs none)
    import pandas as pd

#: The registered model with wheel slip, named where a no-slip run exceeds adhesion.
SLIP_MODEL = "slip"

#: The first columns of ``trajectory.csv`` (names and units: :mod:`mecanum.columns`).
BASE_COLUMNS = C.BASE_COLUMNS


@dataclass(frozen=True)
class Trajectory:
    """Result of one simulated vehicle; every array has the sample axis first.

    Attributes (SI): t (n,) [s]; pose (n, 3) (X [m], Y [m], psi [rad]); twist (n, 3)
    (vx, vy [m/s], omega [rad/s]); torques (n, 4) [N m]; stuck (n,) whether the vehicle was
    held at rest by static resistance (all four wheels stuck). Derived on first use (and
    cached): accel (n, 3) body-frame d(twist)/dt; wheel_rates (n, 4) [rad/s]; resistance
    (n, 4) rolling-resistance moments [N m] (for a stuck wheel the holding moment, within
    its breakaway F0 P R); stuck_wheels (n, 4) which wheels are stuck (set-valued Coulomb
    law, :mod:`mecanum.dynamics.kernel`); contact_force (n, 4, 2) the floor force each
    wheel demands, along and across its rolling direction [N]; adhesion_use (n, 4) that
    demand over the adhesion limit theta N (elliptic:
    (Fx / theta_lon N)^2 + (Fy / theta_lat N)^2 = use^2).

    The arrays are the run's record, not to be written to: pose, twist and extra states
    of a :func:`mecanum.simulate` run are views of one array of the recorded states (the
    one the derived signals are computed from); :attr:`states` hands out a copy.
    """

    t: np.ndarray
    pose: np.ndarray
    twist: np.ndarray
    torques: np.ndarray
    stuck: np.ndarray
    params: PackedRow
    model: str
    vehicle: Vehicle
    surface: Surface
    dt_s: float
    method: str
    meta: dict[str, Any] = field(default_factory=dict)
    #: States beyond pose and twist (n, k) of a model with more (``model_spec.state_names``
    #: [6:], e.g. the wheel spin rates of ``slip``), else None.
    extra_states: np.ndarray | None = None

    @property
    def states(self) -> np.ndarray:
        """The full recorded state (n, n_state) of the model (a new array at every read)."""
        return self._states.copy()

    @functools.cached_property
    def _states(self) -> np.ndarray:
        """The full recorded state (n, n_state), C-contiguous, made once and never handed
        out (the derived signals and the validity check read it): the integrator's own
        array when :func:`with_states` gave it, else pose, twist and extra states side by
        side (a concatenation of a long run costs more than the validity check itself)."""
        parts = [self.pose, self.twist]
        if self.extra_states is not None:
            parts.append(self.extra_states)
        return np.ascontiguousarray(np.concatenate(parts, axis=1))

    @property
    def model_spec(self) -> Model:
        """The registered :class:`~mecanum.dynamics.registry.Model` of this run."""
        return get_model(self.model)

    @property
    def stiction_band_m_s(self) -> float:
        """0.0: the stick-slip law is the exact set-valued Coulomb law, with no
        regularisation band (the regularised law this replaced had one) [m/s]."""
        return 0.0

    @functools.cached_property
    def _derived(self) -> dict[str, np.ndarray]:
        return self.model_spec.derived(
            self._states, self.torques, self.stuck, self.params, self.vehicle, self.surface
        )

    @functools.cached_property
    def _adhesion_extent(self) -> tuple[float, int | None]:
        """(max adhesion use, first sample above 1 or None): from the derived signals when
        they exist, else by the model's pass that makes none of their arrays (a run's
        validity check, :func:`mecanum.simulate`, then costs no derived signals)."""
        fn = self.model_spec.adhesion_extent
        if fn is None or "_derived" in self.__dict__:
            return self._signals_extent()
        return fn(self._states, self.torques, self.stuck, self.params, self.vehicle, self.surface)

    def _signals_extent(self) -> tuple[float, int | None]:
        """(max adhesion use, first sample above 1 or None) from the derived signals
        (computed now if they were not)."""
        use = self.adhesion_use
        over = np.any(use > 1.0, axis=1)
        return float(np.max(use)), (int(np.argmax(over)) if np.any(over) else None)

    @property
    def accel(self) -> np.ndarray:
        return self._derived["accel"]

    @property
    def wheel_rates(self) -> np.ndarray:
        return self._derived["wheel_rates"]

    @property
    def resistance(self) -> np.ndarray:
        return self._derived["resistance"]

    @property
    def stuck_wheels(self) -> np.ndarray:
        """(n, 4) True where a wheel does not roll and its breakaway moment holds it."""
        return self._derived["stuck_wheels"]

    @property
    def holding_moment(self) -> np.ndarray:
        """(n, 4) the moment holding each stuck wheel [N m], NaN where the wheel rolls."""
        return np.where(self.stuck_wheels, self.resistance, np.nan)

    @property
    def breakaway_moment(self) -> np.ndarray:
        """(4,) F0 P R of each wheel [N m]: the largest moment that can hold it."""
        return self.surface.rolling_F0 * self.vehicle.loads_N * self.vehicle.radii_m

    @property
    def contact_force(self) -> np.ndarray:
        return self._derived["contact_force"]

    @property
    def adhesion_use(self) -> np.ndarray:
        return self._derived["adhesion_use"]

    # ---- named signals ------------------------------------------------------------
    @property
    def X(self) -> np.ndarray:  # noqa: N802 - paper notation
        return self.pose[:, 0]

    @property
    def Y(self) -> np.ndarray:  # noqa: N802
        return self.pose[:, 1]

    @property
    def psi(self) -> np.ndarray:
        return self.pose[:, 2]

    @property
    def vx(self) -> np.ndarray:
        return self.twist[:, 0]

    @property
    def vy(self) -> np.ndarray:
        return self.twist[:, 1]

    @property
    def omega(self) -> np.ndarray:
        return self.twist[:, 2]

    @property
    def speed(self) -> np.ndarray:
        """Speed of the centre of mass, hypot(vx, vy) [m/s]."""
        return np.hypot(self.twist[:, 0], self.twist[:, 1])

    @property
    def slip(self) -> np.ndarray:
        """(n, 4) True where a wheel demands more than its adhesion (no-slip model invalid)."""
        return self.adhesion_use > 1.0

    @property
    def motor_power(self) -> np.ndarray:
        """Total motor power sum_i M_i phi_dot_i [W]."""
        return np.sum(self.torques * self.wheel_rates, axis=1)

    @property
    def resistance_power(self) -> np.ndarray:
        """Power lost to rolling resistance sum_i M_res_i phi_dot_i [W] (>= 0)."""
        return np.sum(self.resistance * self.wheel_rates, axis=1)

    def cumulative(self, signal: np.ndarray) -> np.ndarray:
        """Trapezoid integral of a sampled signal over time, same length (starts at 0)."""
        out = np.zeros_like(self.t)
        out[1:] = np.cumsum(0.5 * (signal[1:] + signal[:-1]) * np.diff(self.t))
        return out

    @property
    def kinetic_energy(self) -> np.ndarray:
        """Kinetic energy of body and wheels, 1/2 nu^T M nu with the exact inertia [J]."""
        if "kinetic_energy" in self._derived:  # a model with its own (e.g. wheel spins)
            return self._derived["kinetic_energy"]
        mm = exact.mass_matrix(self.vehicle)
        return 0.5 * np.einsum("ni,ij,nj->n", self.twist, mm, self.twist)

    # ---- notebook conveniences -----------------------------------------------------
    def plot(self, kind: str = "speeds", title: str | None = None, *, ax=None, fig=None):
        """Draw this run: ``"speeds"`` (vx, vy, yaw rate vs time, as the paper's Fig. 5) or
        ``"path"`` (X-Y plane) on ``ax`` (default: a new figure), returning the Axes; or
        ``"wheels"`` (rates, torques, resistance, adhesion use; several panels) on ``fig``
        (a Figure or SubFigure; default: a new one), returning it. Never changes the
        matplotlib backend."""
        from .plots import core

        if kind in ("speeds", "path"):
            if fig is not None:
                raise UserInputError("fig", "a figure", f"ax= for kind {kind!r} (one Axes)")
            maker = core.plot_speeds if kind == "speeds" else core.plot_path
            return maker(self, title, ax=ax)
        if kind == "wheels":
            if ax is not None:
                raise UserInputError("ax", "an Axes", "fig= for kind 'wheels' (four panels)")
            return core.plot_wheels(self, title, fig=fig)
        raise UserInputError("kind", kind, "one of ['path', 'speeds', 'wheels']")

    def __repr__(self) -> str:
        return (
            f"Trajectory(model={self.model!r}, method={self.method!r}, "
            f"{self.t.size} samples over {self.t[-1] - self.t[0]:g} s, "
            f"final pose X={self.X[-1]:.4g} m Y={self.Y[-1]:.4g} m psi={self.psi[-1]:.4g} rad, "
            f"speed {self.speed[-1]:.4g} m/s)"
        )

    # ---- tables and files -----------------------------------------------------------
    def to_columns(self) -> dict[str, np.ndarray]:
        """All signals as named 1-D arrays, in the order of ``trajectory.csv`` (names with
        their SI unit as suffix, :mod:`mecanum.columns`); flags as 0/1 integers."""
        cols: dict[str, np.ndarray] = {C.T: self.t}
        for j, n in enumerate(C.POSE):
            cols[n] = self.pose[:, j]
        for j, n in enumerate(C.TWIST):
            cols[n] = self.twist[:, j]
        for i, n in enumerate(C.WHEEL_RATES):
            cols[n] = self.wheel_rates[:, i]
        for i, n in enumerate(C.TORQUES):
            cols[n] = self.torques[:, i]
        for j, n in enumerate(C.ACCEL):
            cols[n] = self.accel[:, j]
        for i, n in enumerate(C.RESISTANCE):
            cols[n] = self.resistance[:, i]
        for i in range(4):
            cols[C.F_LONG[i]] = self.contact_force[:, i, 0]
            cols[C.F_LAT[i]] = self.contact_force[:, i, 1]
        for i, n in enumerate(C.ADHESION_USE):
            cols[n] = self.adhesion_use[:, i]
        cols[C.STUCK] = self.stuck.astype(np.int64)
        for i, n in enumerate(C.STUCK_WHEELS):
            cols[n] = self.stuck_wheels[:, i].astype(np.int64)
        return cols

    def to_dataframe(self) -> pd.DataFrame:
        """All signals as columns (:meth:`to_columns`; names as in ``trajectory.csv``)."""
        import pandas as pd

        return pd.DataFrame(self.to_columns())

    def to_csv(self, path: str | Path) -> Path:
        """Write :meth:`to_columns` as CSV (``%.11g``: within 5e-11 relative,
        :mod:`mecanum.tablefile`), atomically."""
        from .tablefile import csv_bytes

        return atomic_write_bytes(path, csv_bytes(self.to_columns()))

    def to_parquet(self, path: str | Path) -> Path:
        """Write :meth:`to_columns` as Parquet (pyarrow), atomically."""
        from .tablefile import parquet_bytes

        return atomic_write_bytes(path, parquet_bytes(self.to_columns()))

    def summary(self) -> dict[str, Any]:
        """Headline numbers: steady speed (if reached), time to 2/3 of it, distance, final
        pose, motor energy, energy lost to rolling resistance, kinetic energy, slip."""
        speed = self.speed
        t = self.t
        steady = steady_value(t, speed)
        reached = steady is not None and abs(speed[-1] - steady) <= 0.01 * steady
        t23 = time_to_fraction(t, speed, steady, 2.0 / 3.0) if steady is not None else None
        om_steady = steady_value(t, np.abs(self.omega))
        e_motor = float(self.cumulative(self.motor_power)[-1])
        e_res = float(self.cumulative(self.resistance_power)[-1])
        ke = self.kinetic_energy
        return {
            "model": self.model,
            "method": self.method,
            "duration_s": float(t[-1] - t[0]),
            "dt_s": self.dt_s,
            "steady_speed_m_s": steady,
            "steady_speed_reached": reached,
            "final_speed_m_s": float(speed[-1]),
            "time_to_two_thirds_steady_s": t23,
            "steady_yaw_rate_rad_s": om_steady,
            "max_speed_m_s": float(np.max(speed)),
            "distance_m": float(self.cumulative(speed)[-1]),
            "final_pose": {
                "X_m": float(self.X[-1]),
                "Y_m": float(self.Y[-1]),
                "psi_rad": float(self.psi[-1]),
            },
            "final_twist": {
                "vx_m_s": float(self.vx[-1]),
                "vy_m_s": float(self.vy[-1]),
                "omega_rad_s": float(self.omega[-1]),
            },
            "motor_energy_J": e_motor,
            "resistance_energy_J": e_res,
            "kinetic_energy_change_J": float(ke[-1] - ke[0]),
            "resistance_share_of_motor_energy": (e_res / e_motor) if e_motor > 0 else None,
            "max_adhesion_use": float(np.max(self.adhesion_use)),
            "slip_predicted": bool(np.any(self.slip)),
            "first_slip_time_s": (
                float(t[np.argmax(np.any(self.slip, axis=1))]) if np.any(self.slip) else None
            ),
            **{
                f"{k}_energy_J": float(self.cumulative(self._derived[f"{k}_power"])[-1])
                for k in ("slip", "roller")
                if f"{k}_power" in self._derived
            },
            "wheel_stick_slip": self.stick_slip_events(),
            **{k: v for k, v in self.validity().items() if k not in ("model", "max_adhesion_use")},
        }

    def stick_slip_events(self) -> dict[str, dict[str, Any]]:
        """Per wheel ("wheel_1".."wheel_4"): the times it stuck and was released [s] and
        the largest holding moment it needed, as a fraction of its breakaway F0 P R.

        Times are interpolated between samples (a stick where the rolling speed, linear
        through the two samples before, reaches zero; a release where |holding moment| /
        breakaway, linear through the two samples before, reaches 1), so they are good to
        O(dt^2), not only to the sample spacing. A run that starts stuck has no stick time
        for it."""
        v = self.wheel_rates * self.vehicle.radii_m
        b = self.breakaway_moment
        out: dict[str, dict[str, Any]] = {}
        for i in range(4):
            s = self.stuck_wheels[:, i]
            use = np.abs(self.resistance[:, i]) / b[i] if b[i] > 0 else np.zeros(self.t.size)
            sticks, releases = stick_slip_transitions(self.t, s, v[:, i], use)
            out[f"wheel_{i + 1}"] = {
                "stick_times_s": sticks,
                "release_times_s": releases,
                "stuck_at_end": bool(s[-1]),
                "max_holding_use": float(np.max(use[s])) if np.any(s) else None,
            }
        return out

    def validity(self, adhesion: bool = True, from_signals: bool = False) -> dict[str, Any]:
        """Where the run's physics holds (issue warnings with :func:`warn_validity`).

        * ``adhesion_exceeded_from_s``: the first time a wheel demands more than its
          adhesion (use > 1): from there a no-slip model is invalid and ``--model slip``
          is the model for the run; None if never.
        * ``stalled_from_s``: the start of a final stretch in which the vehicle is held at
          rest (all wheels stuck) while torques are applied: the torques cannot break it
          loose; None if it is not stalled at the end.

        ``adhesion=False`` leaves out ``max_adhesion_use`` for a model with wheel slip
        (whose law bounds the force itself), so that the check needs no derived signals:
        what :func:`mecanum.simulate` uses for its warnings (the contact forces of a slip
        run cost more than integrating it; they are computed when first read). A no-slip
        model's adhesion figures come from its ``adhesion_extent`` pass, which makes none
        of the derived arrays either (the same numbers, bitwise). ``from_signals``: take
        them from the derived signals instead (computing those if they were not), for a
        caller that needs the signals anyway or has not compiled that pass.
        """
        t = self.t
        no_slip = self.model_spec.no_slip
        exceeded = None
        extent = None
        if no_slip:  # a model with wheel slip bounds the force itself
            extent = self._signals_extent() if from_signals else self._adhesion_extent
            first = extent[1]
            exceeded = None if first is None else float(t[first])
        stalled = None
        held = self.stuck
        if held[-1] and np.any(np.abs(self.torques[-1]) > 0.0) and not self._commanded_to_rest():
            moving = np.nonzero(~held)[0]
            stalled = float(t[moving[-1] + 1]) if moving.size else float(t[0])
        out: dict[str, Any] = {"model": self.model}
        if no_slip or adhesion:
            out["max_adhesion_use"] = extent[0] if no_slip else float(np.max(self.adhesion_use))
        return {
            **out,
            "adhesion_exceeded_from_s": exceeded,
            "valid_model_for_run": None if exceeded is None else SLIP_MODEL,
            "stalled": stalled is not None,
            "stalled_from_s": stalled,
        }

    def _commanded_to_rest(self) -> bool:
        """A drive train in a velocity mode commanded every wheel to zero speed at the end:
        its loop's residual torques holding the vehicle are not a stall."""
        record = self.meta.get("drive")
        command = getattr(record, "command", None)
        if command is None or command.shape[0] == 0 or np.any(np.isnan(command[-1])):
            return False  # torque mode (NaN commands) or no drive train
        return bool(np.all(command[-1] == 0.0))

    def _repr_html_(self) -> str:  # Jupyter's rich display (mecanum.display)
        from .display import html

        return html(self)


def with_states(traj: Trajectory, states: np.ndarray) -> Trajectory:
    """``traj`` with its internal full-state array set to ``states`` (n, n_state): the array
    its pose, twist and extra states were taken from (as views or copies), which the caller
    owns and no longer changes (a fresh integrator result). Saves the concatenation when
    the validity check or a derived signal reads the states; ``traj.states`` still hands
    out copies."""
    # what functools.cached_property itself does on this frozen dataclass
    traj.__dict__["_states"] = np.ascontiguousarray(states, dtype=float)
    return traj


def stick_slip_transitions(
    t: np.ndarray, s: np.ndarray, v: np.ndarray, use: np.ndarray, first_new: int = 0
) -> tuple[list[float], list[float]]:
    """Stick and release times of one wheel (see :meth:`Trajectory.stick_slip_events`) from
    its stuck flags ``s``, rolling speed ``v`` [m/s] and holding use |M_hold| / (F0 P R).

    ``first_new``: count only transitions into samples from this index on (the samples
    before it are context for the interpolation, as when a streamed run is summarised chunk
    by chunk)."""
    on = np.nonzero(s[1:] & ~s[:-1])[0] + 1
    off = np.nonzero(~s[1:] & s[:-1])[0]
    sticks = []
    for k in on[on >= first_new]:
        tk = float(t[k])
        if k >= 2 and v[k - 1] != v[k - 2]:
            h = t[k - 1] - t[k - 2]
            tk = float(t[k - 1] - v[k - 1] * h / (v[k - 1] - v[k - 2]))
            tk = min(max(tk, float(t[k - 1])), float(t[k]))
        sticks.append(tk)
    releases = []
    for k in off[off + 1 >= first_new]:
        tk = float(t[k])
        if k >= 1 and s[k - 1] and use[k] != use[k - 1]:
            h = t[k] - t[k - 1]
            tk = float(t[k] + (1.0 - use[k]) * h / (use[k] - use[k - 1]))
            tk = min(max(tk, float(t[k])), float(t[k + 1]))
        releases.append(tk)
    return sticks, releases


def steady_value(t: np.ndarray, y: np.ndarray, window: float = 0.1, tol: float = 5e-3):
    """Steady value of a signal that settles exponentially, or None if it does not settle.

    Aitken's delta-squared extrapolation through three samples a ``window`` fraction of the
    run apart at its end, v* = (y1 y3 - y2^2) / (y1 + y3 - 2 y2): exact for
    y = v* - A exp(-t / tau), so the steady speed is found even when the run stops short of
    it (the paper's 25 s case reaches 99.7 %). Used when the tail is monotone and
    contracting; a tail that changes by less than ``tol`` (relative, our choice 0.5 %) is
    steady as it is. Otherwise None.
    """
    if t.size < 5 or not np.isfinite(y[-1]) or abs(y[-1]) <= 1e-9:
        return None
    idx = [int(np.searchsorted(t, x)) for x in steady_sample_times(t[0], t[-1], window)]
    y1, y2, y3 = (float(y[min(i, y.size - 1)]) for i in idx)
    return steady_from_samples(y1, y2, y3, tol)


def steady_sample_times(t0: float, t1: float, window: float = 0.1) -> list[float]:
    """The three times :func:`steady_value` reads the signal at (the first samples at or
    after them): the end and ``window`` and twice ``window`` of the run before it."""
    span = t1 - t0
    return [t1 - k * window * span for k in (2, 1, 0)]


def steady_from_samples(y1: float, y2: float, y3: float, tol: float = 5e-3) -> float | None:
    """:func:`steady_value` from its three samples (oldest first)."""
    d1, d2 = y2 - y1, y3 - y2
    if abs(d2) <= 1e-12 * abs(y3):
        return y3
    ratio = d2 / d1 if d1 != 0 else np.inf
    if 0.0 < ratio < 0.9:  # monotone, contracting tail: extrapolate
        return float(y3 + d2 * ratio / (1.0 - ratio))
    if abs(d2) <= tol * abs(y3) and abs(d1) <= tol * abs(y3):
        return y3
    return None


def time_to_fraction(t: np.ndarray, y: np.ndarray, target: float, fraction: float):
    """First time (linear interpolation) at which y reaches fraction * target, or None."""
    level = fraction * target
    idx = np.nonzero(y >= level)[0]
    if idx.size == 0:
        return None
    k = int(idx[0])
    if k == 0:
        return float(t[0])
    y0, y1 = y[k - 1], y[k]
    return float(t[k - 1] + (level - y0) / (y1 - y0) * (t[k] - t[k - 1]))


@dataclass(frozen=True)
class BatchTrajectory:
    """Result of :func:`mecanum.simulate.simulate_batch`: N vehicles on one time grid.

    ``t`` (n,) [s]; ``states`` (n, N, n_state) the raw recorded states (pose, twist, and
    any further states of the model) - cheap, available at once; per vehicle a
    :class:`Trajectory` (``batch[k]``, built on first use, with all derived signals) and
    ``stack(name)`` of a signal of every vehicle, shape (N, n, ...).
    """

    t: np.ndarray
    states: np.ndarray
    build: Any = field(repr=False, compare=False)  # k -> Trajectory
    #: Trajectories built so far, by vehicle index (each is built on first use only).
    _built: dict[int, Trajectory] = field(
        default_factory=dict, init=False, repr=False, compare=False
    )

    def __len__(self) -> int:
        return int(self.states.shape[1])

    @property
    def trajectories(self) -> tuple[Trajectory, ...]:
        """Every vehicle's :class:`Trajectory` (builds those not built yet)."""
        return tuple(self[k] for k in range(len(self)))

    def __getitem__(self, i: int) -> Trajectory:
        n = len(self)
        k = int(i)
        if not -n <= k < n:
            raise IndexError(f"vehicle {i} of a batch of {n}")
        k %= n
        tr = self._built.get(k)
        if tr is None:
            tr = self._built[k] = self.build(k)
        return tr

    def __iter__(self):
        return (self[k] for k in range(len(self)))

    def stack(self, name: str) -> np.ndarray:
        """A signal of every vehicle stacked: e.g. ``stack("twist")`` -> (N, n, 3)."""
        return np.stack([getattr(tr, name) for tr in self.trajectories])

    def to_dataframe(self) -> pd.DataFrame:
        """Every vehicle's :meth:`Trajectory.to_dataframe` in long format: a ``vehicle``
        column (0..N-1) before the same columns, one row per vehicle and sample."""
        import pandas as pd

        frames = [tr.to_dataframe() for tr in self.trajectories]
        for k, df in enumerate(frames):
            df.insert(0, "vehicle", k)
        return pd.concat(frames, ignore_index=True)

    def summary(self) -> pd.DataFrame:
        """One row per vehicle with the scalar quantities of :meth:`Trajectory.summary`
        (nested entries such as the final pose are left out; see each ``batch[k]``)."""
        import pandas as pd

        rows = []
        for tr in self.trajectories:
            s = tr.summary()
            rows.append({k: v for k, v in s.items() if isinstance(v, (int, float, str, bool))})
        return pd.DataFrame(rows).rename_axis("vehicle")

    def _repr_html_(self) -> str:  # Jupyter's rich display (mecanum.display)
        from .display import html

        return html(self)

    def __repr__(self) -> str:  # one line, no arrays (mecanum.display)
        from .display import text

        return text(self)
