"""The ``[sweep]`` table of a scenario file and :class:`SweepPlan`, a validated sweep.

```toml
model = "exact"          # ... the scenario, exactly as for `mecanum simulate` / `track`
[sweep]
method = "lhs"           # grid | random | lhs | sobol
samples = 256            # random, lhs: cases; sobol: base samples N (cases N (d + 2))
seed = 1
chunk_size = 128         # cases per chunk (one Dask task, one file); default from the count
[sweep.vary]
"vehicle.mass_kg" = { dist = "uniform", low = 6.6, high = 12.6 }
"surface.preset" = ["concrete", "wood"]
```

The scenario without its ``[sweep]`` table is validated by the same schema as a single run
(:func:`mecanum.config.parse_scenario`, with :class:`~mecanum.tracking.TrackingScenario`
when it has ``[reference]`` or ``[controller]``), and so is every case.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, ValidationError

from ..config import Scenario, _Table, parse_scenario, validation_to_user_error
from ..errors import UserInputError
from .distributions import Entry, flatten_vary, parse_entry
from .keys import KeyPath, parse_key, set_key

METHODS = ("grid", "random", "lhs", "sobol")

#: Largest number of cases of one sweep (our choice: 10^7 cases of summary rows are ~4 GB).
MAX_CASES = 10_000_000


class SweepTable(_Table):
    """``[sweep]``: how the varied keys are sampled and how the cases are cut into chunks."""

    method: Literal["grid", "random", "lhs", "sobol"] = "grid"
    samples: Annotated[int, Field(ge=1)] | None = None
    seed: Annotated[int, Field(ge=0)] = 0
    chunk_size: Annotated[int, Field(ge=1)] | None = None
    kernel_batch: Annotated[int, Field(ge=1)] | None = None
    keep_trajectories: bool = False
    downsample: Annotated[int, Field(ge=1)] = 10
    extra_outputs: list[Literal["straight_closed_form"]] = Field(default_factory=list)
    vary: dict[str, Any] = Field(default_factory=dict)


def is_tracking(data: dict[str, Any]) -> bool:
    """Whether a parsed scenario is a tracking scenario (it has a reference or controller)."""
    return "reference" in data or "controller" in data


def scenario_schema(data: dict[str, Any]) -> type[Scenario]:
    """The schema of a parsed scenario: tracking or open-loop."""
    if is_tracking(data):
        from ..tracking.schema import TrackingScenario

        return TrackingScenario
    return Scenario


def default_chunk_size(n_cases: int) -> int:
    """Cases per chunk when the file does not say: n/16 within 64..2048 (our choice: enough
    chunks to spread over workers and to resume from, large enough batches for the kernel)."""
    return int(min(2048, max(64, math.ceil(n_cases / 16))))


@dataclass(frozen=True)
class SweepPlan:
    """A validated sweep: the base scenario (parsed TOML without ``[sweep]``), the settings
    and the varied keys with their entries (in file order)."""

    base: dict[str, Any]
    settings: SweepTable
    keys: tuple[KeyPath, ...]
    entries: tuple[Entry, ...]
    where: str = "scenario"
    base_dir: str = "."
    #: SHA-256 of the files the scenario reads (``surface.library``): part of the digest,
    #: so chunks computed with another version of such a file are not reused
    input_files: tuple[tuple[str, str], ...] = ()

    @property
    def method(self) -> str:
        return self.settings.method

    @property
    def tracking(self) -> bool:
        return is_tracking(self.base)

    @property
    def schema(self) -> type[Scenario]:
        return scenario_schema(self.base)

    @property
    def dim(self) -> int:
        return len(self.keys)

    @property
    def grid_shape(self) -> tuple[int, ...]:
        return tuple(len(e.values) for e in self.entries)  # type: ignore[attr-defined]

    @property
    def n_cases(self) -> int:
        s = self.settings
        if s.method == "grid":
            return int(math.prod(self.grid_shape))
        if s.method == "sobol":
            return int(s.samples) * (self.dim + 2)  # type: ignore[operator]
        return int(s.samples)  # type: ignore[arg-type]

    @property
    def chunk_size(self) -> int:
        return self.settings.chunk_size or default_chunk_size(self.n_cases)

    @property
    def kernel_batch(self) -> int:
        """Vehicles per call of the compiled kernel (a fixed part of the plan: the kernel's
        serial, threaded and blocked paths agree to rounding only, so the batch size must
        not depend on who runs a chunk). Default min(chunk size, 256), our choice."""
        return self.settings.kernel_batch or min(self.chunk_size, 256)

    @property
    def n_chunks(self) -> int:
        return -(-self.n_cases // self.chunk_size)

    def chunk_range(self, index: int) -> range:
        lo = index * self.chunk_size
        return range(lo, min(lo + self.chunk_size, self.n_cases))

    @property
    def columns(self) -> tuple[str, ...]:
        """The varied keys' column names."""
        return tuple(k.column for k in self.keys)

    def to_json(self) -> dict[str, Any]:
        return {
            "scenario": self.base,
            "sweep": {
                **self.settings.model_dump(exclude={"vary"}),
                "chunk_size": self.chunk_size,
                "kernel_batch": self.kernel_batch,
            },
            "vary": {k.text: e.describe() for k, e in zip(self.keys, self.entries)},
            "n_cases": self.n_cases,
            "tracking": self.tracking,
            **({"input_files": dict(self.input_files)} if self.input_files else {}),
        }

    @property
    def digest(self) -> str:
        """SHA-256 of the plan (what identifies a sweep's chunks on disk)."""
        txt = json.dumps(self.to_json(), sort_keys=True, default=str)
        return hashlib.sha256(txt.encode()).hexdigest()

    def scenario_for(self, values: dict[str, Any], case: int | None = None) -> Scenario:
        """The validated scenario of one case (values by key text)."""
        data = self.base
        for k in self.keys:
            data = set_key(data, k, values[k.text])
        where = self.where if case is None else f"{self.where} (case {case}: {values})"
        return parse_scenario(data, self.schema, where=where, base_dir=self.base_dir)


def _check_samples(s: SweepTable, where: str) -> None:
    if s.method == "grid" and s.samples is not None:
        raise UserInputError(
            "sweep.samples",
            s.samples,
            "no samples with method = 'grid' (the grid gives the cases)",
            where=where,
        )
    if s.method != "grid" and s.samples is None:
        raise UserInputError("sweep.samples", None, f"N with method = {s.method!r}", where=where)
    if s.method == "sobol" and s.samples & (s.samples - 1):  # type: ignore[operator]
        raise UserInputError(
            "sweep.samples",
            s.samples,
            "a power of 2 with method = 'sobol' (Sobol balance)",
            where=where,
        )


def check_scenario(sc: Scenario, where: str) -> None:
    """Build what a case needs (vehicle, surface; path and controller of a tracking case)
    so that every user mistake surfaces as a :class:`UserInputError` before a sweep runs."""
    try:
        sc.build_vehicle()
        sc.build_surface()
        if sc.motor is not None or sc.drive.mode != "torque":  # not run by the sweep engine
            raise UserInputError(
                "[motor] / drive.mode", sc.drive.mode, "plain torques (no drive train) in a sweep"
            )
        if hasattr(sc, "build_reference"):
            sc.build_reference()
            sc.build_controller()
    except UserInputError as e:
        raise UserInputError(e.field, e.value, e.allowed, where=e.where or where) from None


def _input_files(data: dict[str, Any], base_dir: str) -> tuple[tuple[str, str], ...]:
    """(key, SHA-256) of the files the base scenario reads (its surface library)."""
    lib = (data.get("surface") or {}).get("library")
    if not isinstance(lib, str):
        return ()
    path = Path(lib) if Path(lib).is_absolute() else Path(base_dir) / lib
    try:
        return (("surface.library", hashlib.sha256(path.read_bytes()).hexdigest()),)
    except OSError:
        return ()  # the scenario check has reported a missing library already


def build_plan(
    data: dict[str, Any], where: str = "scenario", base_dir: str | Path = "."
) -> SweepPlan:
    """A :class:`SweepPlan` from a parsed scenario file with a ``[sweep]`` table; every key
    checked against the scenario schema with a representative value before anything runs."""
    data = dict(data)
    raw = data.pop("sweep", None)
    if not isinstance(raw, dict):
        raise UserInputError("[sweep]", raw, "a [sweep] table with [sweep.vary]", where=where)
    if "base_dir" in data:
        raise UserInputError("base_dir", data["base_dir"], "no such key", where=where)
    raw = dict(raw)
    vary = flatten_vary(raw.get("vary") or {})
    raw["vary"] = vary
    try:
        settings = SweepTable.model_validate(raw)
    except ValidationError as err:
        e = validation_to_user_error(err, where, SweepTable)
        raise UserInputError(f"sweep.{e.field}", e.value, e.allowed, where=where) from None
    _check_samples(settings, where)
    if not vary:
        raise UserInputError("[sweep.vary]", "empty", "at least one varied key", where=where)
    keys, entries = [], []
    for text, spec in vary.items():
        key = parse_key(text, f"sweep.vary.{text}")
        if key.text in (k.text for k in keys):
            raise UserInputError(f"sweep.vary.{text}", spec, "each key once", where=where)
        keys.append(key)
        entries.append(parse_entry(text, spec))
    if settings.method == "grid":
        for k, e in zip(keys, entries):
            if not e.is_set:
                raise UserInputError(
                    f"sweep.vary.{k.text}",
                    e.describe(),
                    "a grid or list with method = 'grid' (or method = random, lhs, sobol)",
                    where=where,
                )
    if settings.extra_outputs and is_tracking(data):
        raise UserInputError(
            "sweep.extra_outputs",
            settings.extra_outputs,
            "none for a tracking scenario (the groups are of open-loop runs)",
            where=where,
        )
    if len(set(settings.extra_outputs)) != len(settings.extra_outputs):
        raise UserInputError(
            "sweep.extra_outputs", settings.extra_outputs, "each group once", where=where
        )
    if settings.keep_trajectories:
        timing = [k.text for k in keys if k.parts[0] in ("duration_s", "dt_s", "record_every")]
        if timing:
            raise UserInputError(
                f"sweep.vary.{timing[0]}",
                vary[timing[0]],
                "no varied time grid with keep_trajectories = true (one time axis)",
                where=where,
            )
    base_dir = str(base_dir)
    schema = scenario_schema(data)
    check_scenario(parse_scenario(data, schema, where=where, base_dir=base_dir), where)
    plan = SweepPlan(
        data, settings, tuple(keys), tuple(entries), where, base_dir, _input_files(data, base_dir)
    )
    probe = {k.text: e.representative() for k, e in zip(keys, entries)}
    check_scenario(plan.scenario_for(probe), where)
    for k, e in zip(keys, entries):  # every listed value, the others at their first one
        for v in e.values[1:] if e.is_set else ():  # type: ignore[attr-defined]
            check_scenario(plan.scenario_for({**probe, k.text: v}), where)
    if plan.n_cases > MAX_CASES:
        raise UserInputError("sweep", plan.n_cases, f"at most {MAX_CASES} cases", where=where)
    return plan


def load_sweep(path: str | Path, overrides: dict[str, Any] | None = None) -> SweepPlan:
    """Read a scenario file with a ``[sweep]`` table. ``overrides`` replace keys of the
    ``[sweep]`` table (``vary`` entries are added to or replace the file's)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise UserInputError("SCENARIO", str(path), "an existing TOML file") from None
    except (IsADirectoryError, PermissionError) as e:
        raise UserInputError("SCENARIO", str(path), f"a readable file ({e.strerror})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise UserInputError("SCENARIO", path.name, f"valid TOML ({e})") from None
    if overrides:
        sweep = dict(data.get("sweep") or {})
        over = dict(overrides)
        if "vary" in over:
            sweep["vary"] = {**flatten_vary(sweep.get("vary") or {}), **over.pop("vary")}
        sweep.update(over)
        data["sweep"] = sweep
    return build_plan(data, where=path.name, base_dir=path.parent)
