"""Dynamic models. Each module exposes ``form(vehicle, external_force_body=None, ...)``
returning a :class:`~mecanum.dynamics.model.ModelForm`; :mod:`.kernel` integrates any of them.

* :mod:`.exact` - the exact planar model (default), DESIGN.md section 3;
* :mod:`.paper` - eqs. (27)-(28) of the paper, as printed.
"""

from __future__ import annotations

from ..errors import UserInputError
from . import exact, paper
from .model import ModelForm, slope_force

MODELS = ("exact", "paper")


def model_form(name: str, vehicle, external_force_body=None, **options) -> ModelForm:
    """The :class:`ModelForm` of model ``name`` ("exact" or "paper") for ``vehicle``."""
    if name == "exact":
        if options:
            key = sorted(options)[0]
            raise UserInputError(key, options[key], "no option with model = 'exact'")
        return exact.form(vehicle, external_force_body)
    if name == "paper":
        return paper.form(vehicle, external_force_body, **options)
    raise UserInputError("model", name, f"one of {MODELS}")


__all__ = ["MODELS", "ModelForm", "exact", "model_form", "paper", "slope_force"]
