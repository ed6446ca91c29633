"""The no-slip model family: wheels roll without slipping on the floor, rollers are free.

State: the world pose and the body twist (X, Y, psi, vx, vy, omega). Each member (the exact
model, the printed one) is a linear form :class:`~.model.ModelForm` of one vehicle; they
share the compiled 6-state kernel (:mod:`.kernel`), its parameter row
(:data:`.layout.KERNEL_PARAMS`), both integrators (:mod:`.integrate`) and the contact
physics (:mod:`.contact`). :func:`no_slip_model` turns a form builder into a registered
:class:`~.registry.Model`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping

import numpy as np

from ..surface import Surface
from ..vehicle import Vehicle, stack_vehicles
from . import contact, integrate
from . import kernel as K
from .layout import KERNEL_PARAMS, PackedRow
from .model import ModelForm, form_tables, pack, pack_many, slope_force
from .registry import POSE_TWIST, Model, Prepared

FormBuilder = Callable[..., ModelForm]


def loaded(vehicle: Vehicle, slope_angle_rad: float) -> tuple[Vehicle, np.ndarray | None]:
    """The vehicle with its normal loads on the slope, and the gravity force along it."""
    if not slope_angle_rad:
        return vehicle, None
    out = vehicle.with_loads(vehicle.loads_N * math.cos(slope_angle_rad))
    return out, slope_force(vehicle, slope_angle_rad)


@functools.lru_cache(maxsize=4096)
def _vehicle_model(
    builder: FormBuilder, vehicle: Vehicle, slope_angle_rad: float, options: tuple
) -> tuple[ModelForm, tuple]:
    """Model form and its stick-slip tables for one vehicle, computed once per distinct
    vehicle (a sweep over floors or torques reuses them; vehicles and options are immutable
    values)."""
    veh, f_ext = loaded(vehicle, slope_angle_rad)
    form = builder(veh, f_ext, **dict(options))
    return form, form_tables(form, veh)


@functools.lru_cache(maxsize=256)
def _packed_row(
    builder: FormBuilder, vehicle: Vehicle, slope_angle_rad: float, options: tuple, surface: Surface
) -> tuple[ModelForm, Vehicle, np.ndarray]:
    """Model form, the vehicle with the loads used, and the packed parameter row of one
    vehicle on one floor, computed once per distinct pair (packing is most of a short
    run's set-up; vehicles, surfaces and options are immutable values, the key). The row
    is read-only: every :class:`Prepared` gets its own copy (our choice of size: the
    repeated pairs of a study; thousands of pairs are :func:`no_slip_model`'s
    ``prepare_batch``)."""
    form, tables = _vehicle_model(builder, vehicle, slope_angle_rad, options)
    veh, _ = loaded(vehicle, slope_angle_rad)
    row = pack(form, veh, surface, tables)
    row.flags.writeable = False
    return form, veh, row


@functools.lru_cache(maxsize=4096)
def _vehicle_form(
    builder: FormBuilder, vehicle: Vehicle, slope_angle_rad: float, options: tuple
) -> tuple[ModelForm, Vehicle]:
    """Model form of one vehicle and the vehicle with the loads used (no tables)."""
    veh, f_ext = loaded(vehicle, slope_angle_rad)
    return builder(veh, f_ext, **dict(options)), veh


def no_slip_model(
    name: str,
    description: str,
    builder: FormBuilder,
    effective_mass_kg: Callable[[Vehicle], float],
    check_vehicle: Callable[[Vehicle], None],
    options: Mapping[str, str] | None = None,
    form_many: Callable[..., ModelForm] | None = None,
) -> Model:
    """A :class:`Model` of the no-slip family from its form builder
    ``builder(vehicle, external_force_body, **options) -> ModelForm`` and, optionally, its
    vectorised twin ``form_many(vehicles, external_forces (N, 3) | None, **options)``
    (``vehicles`` a :class:`~mecanum.vehicle.VehicleArrays`)
    returning one stacked form (which the batch set-up then uses; it must give bitwise the
    builder's numbers)."""

    def prepare(
        vehicle: Vehicle,
        surface: Surface,
        dt_s: float,
        slope_angle_rad: float = 0.0,
        **model_options,
    ) -> Prepared:
        opts = tuple(sorted(model_options.items()))
        form, veh, row = _packed_row(builder, vehicle, float(slope_angle_rad), opts, surface)
        # a writeable copy: the kernels see one array type (:class:`.layout.PackedRow`)
        return Prepared(name, PackedRow(KERNEL_PARAMS, row.copy()), veh, surface, dt_s, form)

    def prepare_batch(
        vehicles: list[Vehicle],
        surfaces: list[Surface],
        dt_s: float,
        slope_angle_rad: float = 0.0,
        **model_options,
    ) -> tuple[np.ndarray, list[Vehicle]]:
        """Parameter rows (N, layout size) and loaded vehicles of N vehicles at once: the
        model form per vehicle (cached per distinct vehicle), the stick-slip tables and
        the packing for the whole stack (:func:`.model.pack_many`)."""
        slope = float(slope_angle_rad)
        opts = tuple(sorted(model_options.items()))
        if form_many is not None:
            pairs = [loaded(v, slope) for v in vehicles]
            vehs = [p[0] for p in pairs]
            f_ext = None if not slope else np.stack([p[1] for p in pairs])
            arrays = stack_vehicles(vehs)  # gathered once, for the form and the packing
            stacked = form_many(arrays, f_ext, **dict(opts))
            return pack_many(stacked, arrays, list(surfaces)), vehs
        made = [_vehicle_form(builder, v, slope, opts) for v in vehicles]
        vehs = [m[1] for m in made]
        return pack_many([m[0] for m in made], vehs, list(surfaces)), vehs

    return Model(
        name=name,
        description=description,
        state_names=POSE_TWIST,
        layout=KERNEL_PARAMS,
        prepare=prepare,
        run_batch=integrate.run_batch,
        reference=integrate.reference,
        initially_stuck=integrate.initially_stuck,
        derived=contact.derived_signals,
        adhesion_extent=contact.adhesion_extent,
        effective_mass_kg=effective_mass_kg,
        check_vehicle=check_vehicle,
        options=dict(options or {}),
        step=K.rk4_step,
        form=builder,
        prepare_batch=prepare_batch,
    )
