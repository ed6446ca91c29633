"""The model extension point: :data:`MODELS`, one registry of dynamic models.

A model is a state layout plus what integrates it:

* ``state_names`` - the state of one vehicle (the first six are always the world pose
  X, Y, psi and the body twist vx, vy, omega; a model may add more, e.g. wheel spin rates);
* ``prepare(vehicle, surface, dt_s, slope_angle_rad, **options) -> Prepared`` - the
  per-vehicle parameter row (a :class:`~.layout.PackedRow` of the model's own
  :class:`~.layout.Layout`) from a Vehicle and a Surface;
* ``run_batch(state0, t0, dt, n_steps, record_every, knot_t, knot_m, params)`` - the
  compiled fixed-step integrator for N vehicles (rows stacked), returning the recorded
  states (n_rec, N, n_state) and the per-wheel stuck flags (n_rec - 1, N, 4);
* ``reference(s0, t_eval, schedule, row, rtol, atol)`` - the adaptive high-accuracy
  integrator of one vehicle, sampled at ``t_eval``, returning (states, stuck (n, 4));
* ``initially_stuck(s0, torques0, row)`` - the stuck flags (4,) of the initial state;
* ``derived(states, torques, stuck, params, vehicle, surface)`` - the recorded outputs
  (wheel rates, resistance, accelerations, contact forces, adhesion use, ...);
* ``adhesion_extent`` (optional) - the maximum adhesion use and its first excess from the
  same arguments, without the arrays (the validity check of a run);
* ``effective_mass_kg(vehicle)`` - the inertia of straight motion (:mod:`.straight`);
* ``check_vehicle(vehicle)`` - raises :class:`~mecanum.errors.UserInputError` for a vehicle
  the model cannot describe;
* ``options`` - the model's keyword options and the scenario fields that set them.

:func:`mecanum.simulate.simulate`, :func:`~mecanum.simulate.simulate_batch`, the
:class:`~mecanum.trajectory.Trajectory`, the CLI ``--model`` choice, the scenario schema
and the studies read the names from here. Adding a model is one module that builds a
:class:`Model` and one :func:`register` call in :mod:`mecanum.dynamics` (docs/models.md).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from ..errors import UserInputError
from ..surface import Surface
from ..vehicle import Vehicle
from .layout import Layout, PackedRow

#: The pose and twist every model's state begins with (SI: m, m, rad, m/s, m/s, rad/s).
POSE_TWIST = ("X", "Y", "psi", "vx", "vy", "omega")


@dataclass(frozen=True)
class Prepared:
    """One vehicle made ready for a model: its parameter row and what it was made from.

    ``vehicle`` carries the normal loads actually used (on a slope: P cos alpha);
    ``form`` is the model's own description (e.g. the :class:`~.model.ModelForm` matrices),
    or None.
    """

    model: str
    params: PackedRow
    vehicle: Vehicle
    surface: Surface
    dt_s: float
    form: Any = None


@dataclass(frozen=True)
class Model:
    """A registered dynamic model (see the module docstring for each member)."""

    name: str
    description: str
    state_names: tuple[str, ...]
    layout: Layout
    prepare: Callable[..., Prepared]
    run_batch: Callable[..., tuple[Any, Any]]
    reference: Callable[..., tuple[Any, Any]]
    initially_stuck: Callable[..., Any]
    derived: Callable[..., dict[str, Any]]
    effective_mass_kg: Callable[[Vehicle], float]
    check_vehicle: Callable[[Vehicle], None]
    options: Mapping[str, str] = field(default_factory=dict)
    #: The compiled single-vehicle step ``step(s, t, dt, knot_t, knot_m, k, p, out, ws)``
    #: for compiled closed loops, or None.
    step: Callable[..., Any] | None = None
    #: For the no-slip family: ``form(vehicle, external_force_body, **options)`` -> the
    #: model's :class:`~.model.ModelForm`; None for other models.
    form: Callable[..., Any] | None = None
    #: True for a model whose wheels cannot slip on the floor: its runs are invalid where
    #: a wheel's adhesion use exceeds 1 (the run's summary and a warning say so).
    no_slip: bool = True
    #: ``initial_state(vehicle, state6)`` -> the model's full initial state from a pose
    #: and twist (e.g. wheels rolling without slip); None when the state is pose + twist.
    initial_state: Callable[..., Any] | None = None
    #: ``prepare_batch(vehicles, surfaces, dt_s, slope_angle_rad, **options)`` ->
    #: (parameter rows (N, layout size), vehicles with the loads used): :attr:`prepare`
    #: for many vehicles at once, vectorised; None: ``prepare`` per vehicle.
    prepare_batch: Callable[..., Any] | None = None
    #: ``adhesion_extent(states, torques, stuck, params, vehicle, surface)`` -> (max
    #: adhesion use, index of the first sample above 1 or None): what a no-slip run's
    #: validity check needs, without the arrays of :attr:`derived`; None: from those.
    adhesion_extent: Callable[..., tuple[float, int | None]] | None = None

    @property
    def state_dim(self) -> int:
        return len(self.state_names)

    def supports(self, vehicle: Vehicle) -> bool:
        """True if :meth:`check_vehicle` accepts the vehicle."""
        try:
            self.check_vehicle(vehicle)
        except UserInputError:
            return False
        return True

    def wrap(self, row) -> PackedRow:
        """A raw row of this model's layout as a :class:`PackedRow` (a PackedRow passes)."""
        return row if isinstance(row, PackedRow) else PackedRow(self.layout, row)


#: Every registered model by name; the first registered is the default.
MODELS: dict[str, Model] = {}


def register(model: Model) -> Model:
    """Add a model to :data:`MODELS` (a name registered twice is an error)."""
    if model.state_names[:6] != POSE_TWIST:
        raise ValueError(f"model {model.name}: the state must begin with {POSE_TWIST}")
    if model.name in MODELS:
        raise ValueError(f"model {model.name!r} is already registered")
    MODELS[model.name] = model
    return model


def model_names() -> tuple[str, ...]:
    """The registered model names, default first."""
    return tuple(MODELS)


def get_model(name: str, what: str = "model") -> Model:
    """The registered model ``name``; a :class:`UserInputError` naming ``what`` otherwise."""
    try:
        return MODELS[name]
    except (KeyError, TypeError):
        raise UserInputError(what, name, f"one of {', '.join(MODELS)}") from None
