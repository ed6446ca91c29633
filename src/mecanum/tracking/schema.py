"""The TOML schema of a tracking scenario: ``[reference]`` and ``[controller]`` tables,
:class:`TrackingScenario` and :func:`load_tracking_scenario`."""

from __future__ import annotations

import inspect
import math
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import ConfigDict, Field, ValidationError, field_validator, model_validator

from ..config import Scenario, _Table, load_scenario, parse_scenario
from ..control import trajectories as tr
from ..control.derived import DerivedController, derive_controller
from ..control.paper_controller import PaperControllerDesign
from ..control.pid import PIDGains
from ..errors import UserInputError
from .spec import CONTROLLERS, TorqueDisturbance, TrackingController


def reference_keys(kind: str) -> set[str]:
    """The ``[reference]`` keys of path type ``kind``, read from its builder's signature in
    :data:`mecanum.control.trajectories.REFERENCE_PATHS` (the one place of the parameters and
    their defaults): ``*_rad`` parameters appear in degrees as ``*_deg``; ``points_m`` is read
    from a CSV file given as ``file`` (its name becomes ``source``)."""
    keys = {"type"}
    for name, prm in inspect.signature(tr.REFERENCE_PATHS[kind]).parameters.items():
        if prm.kind in (prm.VAR_POSITIONAL, prm.VAR_KEYWORD) or name == "source":
            continue
        if name == "points_m":
            keys.add("file")
        elif name.endswith("_rad"):
            keys.add(name[: -len("_rad")] + "_deg")
        else:
            keys.add(name)
    return keys


Pos = Annotated[float, Field(gt=0, allow_inf_nan=False)]
Fin = Annotated[float, Field(allow_inf_nan=False)]


class ReferenceTable(_Table):
    """[reference]: the path to follow (SI units; angles in degrees). ``type`` is a
    registered path type (:data:`mecanum.control.trajectories.REFERENCE_PATHS`); its keys are
    the parameters of its builder (:func:`reference_keys`), which also gives their defaults.
    The built-in ones: sinusoid (amplitude_m, wavelength_m, length_m, x0_m, y0_m,
    heading_deg), line (length_m, x0_m, y0_m, heading_deg, settle_arc_length_m), circle
    (radius_m, clockwise, x0_m, y0_m, heading_deg, settle_arc_length_m), figure_eight
    (half_width_m, half_height_m, x0_m, y0_m, heading_deg, settle_arc_length_m), waypoints
    (file: CSV ``x_m,y_m`` relative to the scenario file, smooth, settle_arc_length_m); all:
    spacing_m. The keys typed below are checked here; keys of other registered types are
    passed to their builder, which checks them."""

    # keys of path types registered later are not fields: accepted here, checked against
    # the builder's signature below and by the builder itself
    model_config = ConfigDict(extra="allow", frozen=True)

    type: str = "sinusoid"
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

    @field_validator("type")
    @classmethod
    def _registered(cls, v: str) -> str:
        if v not in tr.REFERENCE_PATHS:
            raise ValueError(f"a registered path type: one of {list(tr.REFERENCE_PATHS)}")
        return v

    def given(self) -> dict[str, Any]:
        """The keys set in the file (not None), without ``type``."""
        out = {k: getattr(self, k) for k in self.model_fields_set if k != "type"}
        out.update(self.model_extra or {})
        return {k: v for k, v in out.items() if v is not None}

    @model_validator(mode="after")
    def _keys_for_type(self) -> ReferenceTable:
        given = set(self.given())
        allowed = reference_keys(self.type)
        bad = sorted(given - allowed)
        if bad:
            raise ValueError(
                f"only keys of type {self.type!r} ({', '.join(sorted(allowed))}), not {bad[0]!r}"
            )
        if "file" in allowed and not self.file:
            raise ValueError(f"type {self.type!r} needs file = 'path/to/waypoints.csv' (x_m,y_m)")
        return self


def reference_from_table(r: ReferenceTable, base_dir: str | Path = ".") -> tr.ReferencePath:
    """The path a ``[reference]`` table describes: its registered builder called with the
    keys given (degrees turned into radians, ``file``, relative to ``base_dir``, read into
    ``points_m``); the others keep the builder's defaults."""
    kw: dict[str, Any] = {}
    for key, value in r.given().items():
        if key == "file":
            path = Path(value)
            if not path.is_absolute():
                path = Path(base_dir) / path
            kw["points_m"] = tr.read_waypoints_csv(path)
            kw["source"] = path.name
        elif key.endswith("_deg"):
            kw[key[: -len("_deg")] + "_rad"] = math.radians(value)
        else:
            kw[key] = value
    return tr.reference_path(r.type, **kw)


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
    :class:`mecanum.control.paper_controller.PaperControllerDesign`). The keys left out
    among base_torque_Nm, torque_limits_Nm, the three universes, the heading gains and the
    PID gains are derived from the vehicle, the floor and the path
    (:func:`mecanum.control.derived.derive_controller`; for the paper's vehicle on concrete
    they are the paper's 0.1 N m base torque and our earlier numbers).
    ``integral_gain_Nm_per_m_s`` > 0 adds integral action to the fuzzy controller (fuzzy
    PD + I, our addition; default 0, the paper's law), clamped at ``integral_limit_Nm``
    (default: the PID's integral limit)."""

    kind: str = "fuzzy"
    control_period_s: Annotated[float, Field(gt=0, le=1.0, allow_inf_nan=False)] = 0.01
    base_torque_Nm: float | list[Fin] | None = None
    torque_limits_Nm: Pair | None = None
    pattern: Literal["crab", "yaw"] | list[Fin] = "crab"
    heading: Literal["tangent", "fixed", "off"] = "tangent"
    heading_fixed_deg: Fin = 0.0
    k_heading_Nm_per_rad: Annotated[float, Field(ge=0, allow_inf_nan=False)] | None = None
    k_yaw_rate_Nm_s_per_rad: Annotated[float, Field(ge=0, allow_inf_nan=False)] | None = None
    window_m: Pos = tr.DEFAULT_WINDOW_M
    error_scale: Fin = 1.0
    d_error_scale: Fin = 1.0
    output_scale: Fin = 1.0
    integral_gain_Nm_per_m_s: Annotated[float, Field(ge=0, allow_inf_nan=False)] = 0.0
    integral_limit_Nm: Annotated[float, Field(ge=0, allow_inf_nan=False)] | None = None
    error_universe_m: Pair | None = None
    d_error_universe_m_s: Pair | None = None
    output_universe_Nm: Pair | None = None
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

    @field_validator("kind")
    @classmethod
    def _registered(cls, v: str) -> str:
        if v not in CONTROLLERS:
            raise ValueError(f"a registered tracking controller: one of {list(CONTROLLERS)}")
        return v

    @field_validator("base_torque_Nm")
    @classmethod
    def _base(cls, v: Any) -> Any:
        if v is None:
            return v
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


class DisturbanceTable(_Table):
    """[disturbance]: torques added to the wheels (after the controller's limits) from
    start_s to end_s (see :class:`mecanum.tracking.spec.TorqueDisturbance`)."""

    wheel_torques_Nm: list[Fin] = [0.0, 0.0, 0.0, 0.0]
    start_s: Annotated[float, Field(ge=0, allow_inf_nan=False)] = 0.0
    end_s: Annotated[float, Field(gt=0)] = math.inf

    @field_validator("wheel_torques_Nm")
    @classmethod
    def _four(cls, v: Any) -> Any:
        if len(v) != 4:
            raise ValueError("four numbers (wheels 1..4) [N m]")
        return v

    def build(self) -> TorqueDisturbance:
        """The :class:`TorqueDisturbance`."""
        return TorqueDisturbance(
            tuple(float(x) for x in self.wheel_torques_Nm),  # type: ignore[arg-type]
            self.start_s,
            self.end_s,
        )


class TrackingScenario(Scenario):
    """A tracking scenario: the simulation scenario plus ``[reference]`` and
    ``[controller]``. The wheel torques come from the controller (base torque plus
    corrections), so a ``[drive]`` table is refused."""

    duration_s: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 20.0
    reference: ReferenceTable = ReferenceTable()
    controller: ControllerTable = ControllerTable()
    disturbance: DisturbanceTable | None = None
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
        """The reference path (:mod:`mecanum.control.trajectories`): its registered builder
        called with the keys given (degrees turned into radians, ``file`` read into
        ``points_m``); the others keep the builder's defaults."""
        return reference_from_table(self.reference, self.base_dir)

    def derived_controller(self) -> DerivedController:
        """The settings derived from the scenario's vehicle, floor and path (used for the
        ``[controller]`` keys left out)."""
        return derive_controller(
            self.build_vehicle(),
            self.build_surface(),
            self.build_reference(),
            defuzz=self.controller.defuzz,
        )

    def build_controller(self, kind: str | None = None) -> TrackingController:
        """The :class:`TrackingController` (its fuzzy system is built and validated here:
        unknown terms or bad rules raise UserInputError). Keys left out of ``[controller]``
        come from :meth:`derived_controller`."""
        c = self.controller
        d = self.derived_controller()

        def pick(value: Any, derived: Any) -> tuple[float, ...]:
            return tuple(float(v) for v in (derived if value is None else value))

        if c.base_torque_Nm is None:
            base = d.base_torques_Nm
        elif isinstance(c.base_torque_Nm, list):
            base = tuple(float(v) for v in c.base_torque_Nm)
        else:
            base = (float(c.base_torque_Nm),) * 4
        out_u = pick(c.output_universe_Nm, d.output_universe_Nm)
        pid_kw = dict(vars(d.pid))
        if c.output_universe_Nm is not None:  # a given universe is also the PID's limit
            pid_kw["u_max"] = float(max(abs(v) for v in out_u))
        pid_kw.update(c.pid.model_dump(exclude_none=True))
        design = PaperControllerDesign(
            error_universe_m=pick(c.error_universe_m, d.error_universe_m),
            d_error_universe_m_s=pick(c.d_error_universe_m_s, d.d_error_universe_m_s),
            output_universe_Nm=out_u,
            error_terms=c.error_terms,
            d_error_terms=c.d_error_terms,
            output_terms=c.output_terms,
            rules=tuple(c.rules) if c.rules is not None else None,
            pattern=c.pattern,
            defuzz=c.defuzz,
        )
        lim = pick(c.torque_limits_Nm, d.torque_limits_Nm)
        ctrl = TrackingController(
            kind=kind or c.kind,
            design=design,
            pid=PIDGains(**pid_kw),
            base_torques_Nm=base,  # type: ignore[arg-type]
            torque_limits_Nm=(lim[0], lim[1]),
            control_period_s=c.control_period_s,
            heading=c.heading,
            heading_fixed_rad=math.radians(c.heading_fixed_deg),
            k_heading_Nm_per_rad=(
                d.k_heading_Nm_per_rad if c.k_heading_Nm_per_rad is None else c.k_heading_Nm_per_rad
            ),
            k_yaw_rate_Nm_s_per_rad=(
                d.k_yaw_rate_Nm_s_per_rad
                if c.k_yaw_rate_Nm_s_per_rad is None
                else c.k_yaw_rate_Nm_s_per_rad
            ),
            window_m=c.window_m,
            error_scale=c.error_scale,
            d_error_scale=c.d_error_scale,
            output_scale=c.output_scale,
            integral_gain_Nm_per_m_s=c.integral_gain_Nm_per_m_s,
            integral_limit_Nm=(
                pid_kw["i_limit"] if c.integral_limit_Nm is None else c.integral_limit_Nm
            ),
            disturbance=self.disturbance.build() if self.disturbance is not None else None,
        )
        design.system()  # validate terms and rules now
        return ctrl

    def with_controller_file(self, path: str | Path) -> TrackingScenario:
        """The scenario with the ``[controller]`` keys of a controller TOML file (e.g. one
        written by ``mecanum tune``) replacing its own (:func:`read_controller_toml`); the
        keys the file leaves out stay the scenario's."""
        table = read_controller_toml(path)
        data = self.model_dump(exclude_unset=True, mode="python")
        ctrl = dict(data.get("controller", {}))
        pid = {**ctrl.get("pid", {}), **table.pop("pid", {})}
        ctrl.update(table)
        if pid:
            ctrl["pid"] = pid
        data["controller"] = ctrl
        base = data.pop("base_dir", self.base_dir)
        return parse_scenario(data, TrackingScenario, where=Path(path).name, base_dir=base)

    def tracking_initial_state(self, path: tr.ReferencePath) -> np.ndarray:
        """Initial state: the path's start pose (heading along its tangent) plus the
        ``[initial]`` values as offsets when ``initial_at_path_start`` (default), else the
        ``[initial]`` values as given."""
        s = self.initial_state()
        if not self.initial_at_path_start:
            return s
        x0, y0, p0 = path.start_pose()
        return s + np.array([x0, y0, p0, 0.0, 0.0, 0.0])


#: Top-level tables a controller TOML file may have besides [controller] (informative).
CONTROLLER_FILE_INFO_TABLES = ("tuning",)


def read_controller_toml(path: str | Path) -> dict[str, Any]:
    """The ``[controller]`` table of a controller TOML file, validated against
    :class:`ControllerTable` (the same keys as a scenario's ``[controller]``); a
    ``[tuning]`` table (what produced the file) is allowed and ignored."""
    import tomllib

    from ..config import validation_to_user_error
    from ..io import read_text_input

    path = Path(path)
    text = read_text_input(path, "--controller-file")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise UserInputError("--controller-file", path.name, f"valid TOML ({e})") from None
    extra = sorted(set(data) - {"controller", *CONTROLLER_FILE_INFO_TABLES})
    if "controller" not in data or extra:
        raise UserInputError(
            f"{path.name}: table",
            extra[0] if extra else "(none)",
            "a [controller] table (and optionally [tuning])",
        )
    try:
        ControllerTable.model_validate(data["controller"])
    except ValidationError as err:
        raise validation_to_user_error(err, path.name, ControllerTable) from None
    return dict(data["controller"])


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
