"""What the commands share: choices shown as choices, the output folder, option checks that
run before any computation, the optional Dask extra, and the parsing of option values (text
-> numbers). Each raises :class:`~mecanum.errors.UserInputError` naming the option, what the
user typed and what is allowed; range checks are the library's (``check_roller_angle_deg``)."""

from __future__ import annotations

import math
import re
import socket
from collections.abc import Sequence
from pathlib import Path

from ..dynamics.registry import model_names as model_names  # re-exported for the commands
from ..errors import UserInputError

#: Help text of every --out option.
OUT_HELP = (
    "Output folder: new, empty, or an earlier output of mecanum (replaced as a whole when "
    "the run succeeds; left as it was when it fails)."
)

DASK_HINT = "install the Dask extra: pip install 'mecanum[dask]'"
DASK_NEEDS = "the Dask extra, which is not installed: pip install 'mecanum[dask]'"


def choices(names: Sequence[str]) -> str:
    """Help placeholder that lists the choices: ``[exact|paper]``."""
    return "[" + "|".join(names) + "]"


def check_choice(option: str, value: str | None, names: Sequence[str]) -> None:
    """Raise :class:`UserInputError` unless ``value`` (if given) is one of ``names``."""
    if value is not None and value not in names:
        raise UserInputError(option, value, "one of " + ", ".join(names))


def output_dir(out: str, option: str = "--out") -> Path:
    """Check ``--out`` before computing (see :func:`mecanum.io.check_output_dir`)."""
    from ..io import check_output_dir

    check_output_dir(out, option)
    return Path(out)


def check_positive(option: str, value: float) -> float:
    """A finite number > 0 given on the command line."""
    if not (math.isfinite(value) and value > 0):
        raise UserInputError(option, value, "a finite number > 0")
    return value


def check_run(duration: float, dt: float, max_dt: float = 0.05) -> int:
    """--duration and --dt of a study: finite, positive, dt <= max_dt, whole steps."""
    check_positive("--duration", duration)
    check_positive("--dt", dt)
    if dt > max_dt:
        raise UserInputError("--dt", dt, f"0 < dt <= {max_dt} s (RK4 accuracy; our bound)")
    n = round(duration / dt)
    if n < 1 or abs(n * dt - duration) > 1e-9 * max(1.0, duration):
        raise UserInputError("--duration", duration, f"a whole multiple of --dt = {dt:g} s")
    return int(n)


def dask_available() -> bool:
    """Whether the optional ``dask[distributed]`` extra is installed."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


def check_parallel(workers: int | None, scheduler: str | None) -> None:
    """Validate --workers / --scheduler before any work: an integer >= 1, a reachable
    scheduler address, and the Dask extra installed when either is used."""
    if workers is not None and (isinstance(workers, bool) or workers < 1):
        raise UserInputError("--workers", workers, "an integer >= 1")
    if workers is None and not scheduler:
        return
    if not dask_available():
        option = "--workers" if workers is not None else "--scheduler"
        value = workers if workers is not None else scheduler
        raise UserInputError(option, value, DASK_HINT, needs=DASK_NEEDS)
    if scheduler:
        check_scheduler(scheduler)


def check_scheduler(address: str, timeout_s: float = 3.0) -> None:
    """Refuse a Dask scheduler address that does not accept a connection within
    ``timeout_s`` (our choice: 3 s), before any work starts. ``tcp://host:port`` and
    ``host:port`` are checked; other protocols are left to Dask."""
    rest = address.split("://", 1)[1] if "://" in address else address
    proto = address.split("://", 1)[0] if "://" in address else "tcp"
    if proto not in ("tcp", "tls"):
        return
    host, sep, port = rest.rpartition(":")
    if not sep or not port.isdigit() or not host:
        raise UserInputError("--scheduler", address, "an address such as tcp://10.0.0.5:8786")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s):
            pass
    except OSError as e:
        reason = e.strerror or type(e).__name__
        raise UserInputError(
            "--scheduler", address, f"the address of a running Dask scheduler ({reason})"
        ) from None


# ---- option values ------------------------------------------------------------------
def _number(field_: str, tok: str, spec: str) -> float:
    try:
        return float(tok)
    except ValueError:
        raise UserInputError(
            field_, spec, "START:STOP:STEP (inclusive) or a list like 40,45,50 (degrees)"
        ) from None


def parse_angles_deg(spec: str, field_: str = "--angles") -> tuple[float, ...]:
    """Roller angles [deg] from ``START:STOP:STEP`` (inclusive) or ``A,B,C`` or ``A``.

    Raises :class:`UserInputError` for text that is not numbers, STOP < START, STEP <= 0,
    and angles outside 0 < angle <= 89 deg (the printed model divides by sin d, the exact
    one by cos d).
    """
    from ..studies.roller_angle import check_roller_angle_deg  # the studies load on use only

    s = str(spec).strip()
    if not s:
        raise UserInputError(field_, spec, "START:STOP:STEP or a list like 40,45,50 (degrees)")
    if ":" in s:
        parts = s.split(":")
        if len(parts) != 3:
            raise UserInputError(field_, spec, "START:STOP:STEP (three numbers, degrees)")
        a, b, st = (_number(field_, p, spec) for p in parts)
        if not (st > 0 and math.isfinite(st)):
            raise UserInputError(field_, spec, "START:STOP:STEP with STEP > 0")
        if b < a:
            raise UserInputError(field_, spec, "START:STOP:STEP with START <= STOP")
        n = int(math.floor((b - a) / st + 1e-9)) + 1
        if n > 10_000:
            raise UserInputError(field_, spec, "at most 10000 angles")
        vals = [round(a + i * st, 10) for i in range(n)]
    else:
        vals = [_number(field_, p, spec) for p in re.split(r"[,\s]+", s) if p]
    out = tuple(check_roller_angle_deg(field_, v, spec) for v in vals)
    if len(set(out)) != len(out):
        raise UserInputError(field_, spec, "distinct angles")
    return out


def parse_angle_set_deg(spec: str) -> tuple[float, float, float, float]:
    """Four per-wheel roller angles [deg] (wheels 1..4) from ``A,B,C,D``."""
    from ..studies.roller_angle import check_roller_angle_deg  # the studies load on use only

    vals = [_number("--angle-set", p, spec) for p in re.split(r"[,\s]+", str(spec).strip()) if p]
    if len(vals) != 4:
        raise UserInputError("--angle-set", spec, "four angles (wheels 1..4), e.g. 40,45,45,40")
    return tuple(check_roller_angle_deg("--angle-set", v, spec) for v in vals)  # type: ignore[return-value]


# ---- the vehicle of a command ---------------------------------------------------------------
VEHICLE_HELP = (
    "Vehicle: a preset name (paper-table-1) or a vehicle file (TOML: name plus a [vehicle] "
    "table, see docs/own_robot.md)."
)


def _is_vehicle_file(spec: str) -> bool:
    return spec.endswith(".toml") or Path(spec).exists()


def _check_vehicle_spec(spec: str, option: str) -> str:
    from ..vehicle import VEHICLE_PRESETS

    if spec in VEHICLE_PRESETS:
        return spec
    if not _is_vehicle_file(spec):
        raise UserInputError(
            option,
            spec,
            f"a vehicle file (.toml) or a preset: {', '.join(sorted(VEHICLE_PRESETS))}",
        )
    if not Path(spec).is_file():
        raise UserInputError(option, spec, "an existing vehicle file (.toml) or a preset name")
    return spec


def resolve_vehicle(spec: str | None, option: str = "--vehicle", default: str = "paper-table-1"):
    """The :class:`~mecanum.vehicle.Vehicle` a command's ``--vehicle`` names: a preset name
    or a vehicle file (:func:`mecanum.config.load_vehicle_file`). One resolver for every
    command; a bad value is one :class:`UserInputError` naming ``option``."""
    from ..config import load_vehicle_file
    from ..vehicle import vehicle_preset

    s = _check_vehicle_spec(default if spec is None else str(spec), option)
    if not _is_vehicle_file(s):
        return vehicle_preset(s)
    return load_vehicle_file(s)


def vehicle_table(spec: str, option: str = "--vehicle"):
    """A scenario [vehicle] table that stands for ``--vehicle`` (a preset, or the vehicle
    file by its absolute path), to replace a scenario's own table."""
    from ..config import VehicleTable

    s = _check_vehicle_spec(str(spec), option)
    if _is_vehicle_file(s):
        resolve_vehicle(s, option)  # every mistake in the file surfaces here
        return VehicleTable(file=str(Path(s).resolve()))
    return VehicleTable(preset=s)  # type: ignore[arg-type]


def inherited_vehicle_note(vehicle) -> str | None:
    """One line listing the keys a vehicle inherited from the default preset, or None."""
    from ..config import DEFAULT_VEHICLE_PRESET
    from ..vehicle import inherited_keys

    keys = inherited_keys(vehicle)
    if not keys:
        return None
    return f"[vehicle] names no preset; inherited from {DEFAULT_VEHICLE_PRESET}: {', '.join(keys)}"
