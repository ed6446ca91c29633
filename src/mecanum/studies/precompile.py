"""Background compilation for `mecanum reproduce`: a second process compiles one family of
the report's numba functions into numba's on-disk cache while the run does other work.

With a cold cache most of a reproduce run is numba compiling, one function after the
other on one core. Two families share no compiled function: the controller and tracking
kernels of Figs. 9-13 (:data:`GROUPS` "tracking": the fuzzy inference, the tracking law,
the path projection) and the dynamics kernels (group "dynamics": the scalar exact/printed
kernel, its derived outputs, the steady-state terms). A child process (``python -m
mecanum.studies.precompile GROUP [ARG ...]``) compiles one family while the run compiles
the other; the run waits for it (:meth:`Precompile.wait`) before its first call of a
function of the child's family and then loads them from the cache:

* the full run starts a "tracking" child and compiles the dynamics itself (its sections
  before Figs. 9-13 need them, and much more of them than the child compiles);
* the quick run starts a "dynamics" child (:func:`dynamics_child`; the dynamics are most
  of a quick run's compilation) and compiles the tracking kernels and draws the
  controller's figures itself meanwhile. The child reports on a pipe when the batch kernel
  is in the cache (:data:`STAGES`, :meth:`Precompile.wait_for`); the run then compiles
  the derived outputs' contact pass and the steady-state terms while the child compiles
  their per-sample kernel (:func:`compile_outputs_kernel`, reported as the second stage,
  which the run waits for before it simulates). Measured in one cold quick run (wall time
  of each process's compilation, on 2 cores): the tracking kernels 16 s, the batch kernel
  21.5 s, the per-sample kernel 4.1 s against the rest of the derived outputs 3.9 s. The
  child no longer compiles the closed tracking loop for later quick runs (3.9 s): once the
  quick run lost its tuned-controller runs, the run ended before that compilation and
  waited 2.8 s for it, and the quick run's two tracking runs take 0.1 s longer through
  simulate() than through the loop (engine "auto" takes the loop when another command has
  compiled it; the same numbers either way).

Why the numbers cannot change, and what can go wrong:

* the child compiles the same functions from the same sources (the parent's package
  directory first on its path) for the same argument types, by the same calls the report
  makes (:func:`compile_tracking_kernels`, :func:`compile_dynamics_kernels`), into the same
  cache (inherited environment, ``NUMBA_CACHE_DIR`` included). Loading a cached function
  gives the machine code that compiling it gives, and a cache entry built for other types
  is never picked;
* numba writes each cache file through a temporary file and an atomic rename, but two
  processes adding different signatures of one function at the same time can lose an index
  entry or share a data file name; hence the child compiles nothing of the other family
  (the tests check both children and the quick run's work before it waits), and the
  parent compiles nothing of the child's family before waiting for it (or ending it), or
  of the child's stage that runs meanwhile (the quick run's part of the derived outputs
  against the child's: a test compiles both on a cold cache and compares);
* if the child fails, is slower than :data:`WAIT_S` or cannot start, the run compiles
  what it needs itself, as without it: the child only saves time;
* no child when there is nothing to compile (every target cached: a warm run costs no
  extra process), with numba's JIT disabled, or with ``MECANUM_BACKGROUND_COMPILE=0``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

#: The environment variable that turns the background compilation off ("0").
ENV_SWITCH = "MECANUM_BACKGROUND_COMPILE"

#: How long the run waits for the child before it ends it and compiles itself [s]. Our
#: choice: the child's work takes 10-25 s of one core on a 2-core machine (tracking,
#: dynamics); 300 s only bounds a child that hangs, and waiting for a child that is still
#: compiling never costs more than compiling the same functions after it.
WAIT_S = 300.0


def tracking_kernels() -> tuple:
    """The compiled functions of the Figs. 9-13 section that the child compiles (their
    top-level entries; their callees come with them)."""
    from ..control.fuzzy_kernel import batch_flat, evaluate_flat
    from ..control.trajectories import project_sequence
    from ..tracking.loop import control_step

    return (evaluate_flat, batch_flat, project_sequence, control_step)


def compile_tracking_kernels(scenario: str | Path) -> None:
    """Compile :func:`tracking_kernels` by the calls the report's tracking section makes
    with the tracking scenario file ``scenario`` (its derived controller, its control law
    as a drive of ``simulate()``, the path projection of the metrics, the control surface's
    batch inference), each on one tiny input: the same argument types, so the same cache
    entries."""
    import numpy as np

    from ..tracking import load_tracking_scenario
    from ..tracking.drive import TrackingDrive

    sc = load_tracking_scenario(scenario)  # evaluate_flat (the derived controller)
    path = sc.build_reference()
    s0 = np.asarray(sc.tracking_initial_state(path), dtype=float)
    for kind in ("fuzzy", "pid"):
        ctrl = sc.build_controller(kind)
        TrackingDrive(ctrl, path)(0.0, s0)  # control_step
    path.project(s0[:1], s0[1:2], ctrl.window_m)  # project_sequence
    ctrl.fuzzy_system().evaluate_batch(np.zeros((1, 2)))  # batch_flat


def dynamics_kernels() -> tuple:
    """The compiled functions of :mod:`mecanum.dynamics` that a quick report calls (their
    top-level entries; their callees come with them): the scalar batch kernel, the
    initial-stuck test, the torque schedule, the right-hand side and the wheel terms of the
    steady states, the derived outputs and contact forces. Not the adhesion-extent pass of
    simulate()'s validity check: the report's runs check their validity from the derived
    signals they compute anyway (the same numbers)."""
    from ..dynamics import contact
    from ..dynamics import kernel as K

    return (
        K.rk4_batch_serial,
        K.is_stuck,
        K.schedule_values,
        K.deriv,
        K.wheel_terms,
        K.outputs_block,
        contact._outputs,
        contact._contact_pass,
    )


def compile_dynamics_kernels() -> None:
    """Compile :func:`dynamics_kernels` by the calls the report's quick sections make: the
    stages :func:`compile_batch_kernel` and :func:`compile_outputs_kernel` (the child's)
    and :func:`compile_derived_kernels` (the quick run's own, after the first, while the
    child does the second). The public entry points marshal their arguments (float64 C
    arrays, int64 and float scalars), so these are the same argument types and the same
    cache entries (a test runs the report's calls after these and finds nothing more to
    compile). Nothing outside :mod:`mecanum.dynamics` is compiled (a test checks it)."""
    compile_batch_kernel()
    compile_outputs_kernel()
    compile_derived_kernels()


def _paper_case():
    from ..surface import surface_preset
    from ..vehicle import paper_table_1

    return paper_table_1(), surface_preset("concrete")


def compile_batch_kernel():
    """The scalar batch kernel with its step, event and mode functions (a small batch of
    both no-slip models from rest, as the roller-angle study and the errata run); returns
    the batch. Every other dynamics stage calls functions of this one, so it goes first."""
    import numpy as np

    from ..simulate import simulate_batch

    v, s = _paper_case()
    return simulate_batch([v, v], s, np.full(4, 0.1), 0.002, 1e-3, model=["exact", "paper"])


def compile_outputs_kernel() -> None:
    """The derived outputs' per-sample mode and moments (:func:`.kernel.outputs_block`,
    half of the derived outputs' compilation), called with the argument types of
    :func:`.contact.derived_signals` (C float64 states, torques and parameter row, int64
    bounds, its result arrays); after :func:`compile_batch_kernel`, whose mode and
    holding functions it calls. The child's second stage, while the run compiles
    :func:`compile_derived_kernels` (a test checks that the two compile no function in
    common)."""
    import numpy as np

    from ..dynamics import kernel as K
    from ..simulate import prepare

    v, s = _paper_case()
    row = np.ascontiguousarray(prepare(v, s, "exact", 1e-3)[1])
    n = 2
    K.outputs_block(
        np.zeros((n, 6)), np.full((n, 4), 0.1), row, 0, n,
        np.empty((n, 4)), np.empty((n, 4)), np.empty((n, 3)), np.empty((n, 4), dtype=np.bool_),
    )  # fmt: skip


def compile_derived_kernels() -> None:
    """The rest of the derived outputs of a batch run: the initial-stuck test and the
    torque schedule (building the trajectories), the contact pass with its result arrays
    (:func:`.contact.derived_signals` without :func:`.kernel.outputs_block`, which is
    :func:`compile_outputs_kernel`'s), then the right-hand side and the wheel terms of the
    steady states (the calls of studies.efficiency, made here directly: importing that
    module would import pandas, 0.5 s of a child's start; after the derived outputs, whose
    mode_of they call). After :func:`compile_batch_kernel`."""
    import numpy as np

    from ..dynamics import contact
    from ..dynamics import kernel as K
    from ..simulate import prepare

    v, s = _paper_case()
    for tr in compile_batch_kernel().trajectories:  # is_stuck, schedule_values
        # the arguments of derived_signals' two passes; the contact pass alone here (on
        # result arrays that outputs_block has not filled: only their types matter)
        _, torques, held, _, *law = contact._pass_inputs(
            tr.states, tr.torques, tr.stuck, tr.params, tr.vehicle, tr.surface
        )
        n = torques.shape[0]
        contact._contact_pass(torques, held, 0, n, *law, contact._outputs(n))
    p = prepare(v, s, "exact", 1e-3)[1]
    K.deriv(np.zeros(6), np.full(4, 0.1), p, np.empty(6))
    K.wheel_terms(np.zeros(6), np.zeros(4), p, np.empty(4), np.empty(4))


#: The stages the quick run's child reports (one line each on its stdout, in this order):
#: the batch kernel is in the cache (the run may compile the rest of the derived outputs,
#: :func:`compile_derived_kernels`), then the derived outputs' per-sample kernel (the run
#: may simulate).
STAGES = ("batch", "outputs")


def dynamics_child() -> None:
    """The quick run's child: :func:`compile_batch_kernel` and :func:`compile_outputs_kernel`,
    reporting each of :data:`STAGES` on stdout when done (after the first the run compiles
    the rest of the derived outputs, :func:`compile_derived_kernels`)."""
    out = os.fdopen(os.dup(1), "w")  # the stage lines; anything else printed is dropped
    os.dup2(os.open(os.devnull, os.O_WRONLY), 1)
    needed = _needed("dynamics")
    for stage, compile_stage in zip(STAGES, (compile_batch_kernel, compile_outputs_kernel)):
        if needed:
            compile_stage()
        print(f"{_PREFIX}{stage}", file=out, flush=True)


_PREFIX = "mecanum-precompile: "


#: Groups of work a child can be asked for: name -> (dispatchers it compiles, how (called
#: with the group's arguments)).
GROUPS = {
    "tracking": (tracking_kernels, compile_tracking_kernels),
    "dynamics": (dynamics_kernels, dynamics_child),
}


class Precompile:
    """The child process of :func:`start` (``proc``; None: no child), a context manager
    that ends the child on exit if it still runs (a failed or interrupted run does not
    leave it behind)."""

    def __init__(self, proc: subprocess.Popen | None = None):
        self.proc = proc
        self.stages: set[str] = set()

    def wait(self, timeout_s: float = WAIT_S) -> bool:
        """Wait until the child has finished (True if it ran and succeeded); a child still
        running after ``timeout_s`` is ended (False): the caller then compiles for itself."""
        if self.proc is None:
            return False
        try:
            return self.proc.wait(timeout=timeout_s) == 0
        except subprocess.TimeoutExpired:
            self.close()
            return False

    def wait_for(self, stage: str, timeout_s: float = WAIT_S) -> bool:
        """Wait until the child reports ``stage`` (:data:`STAGES`; True) or ends without it
        (False); a child still running after ``timeout_s`` is ended (False). A child
        started without a pipe (the "tracking" group) reports nothing: this is
        :meth:`wait`."""
        if self.proc is None:
            return False
        if self.proc.stdout is None:
            return self.wait(timeout_s)
        if stage in self.stages:
            return True
        timer = threading.Timer(timeout_s, self.close)  # ending it ends the read below
        timer.start()
        try:
            for line in self.proc.stdout:  # until the child ends (end of file)
                if line.startswith(_PREFIX):
                    self.stages.add(line[len(_PREFIX) :].strip())
                if stage in self.stages:
                    return True
            return False
        except (OSError, ValueError):  # the pipe closed under the read
            return False
        finally:
            timer.cancel()
            timer.join()  # a child it ended is reaped before this returns

    def close(self) -> None:
        """End the child if it still runs."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()

    def __enter__(self) -> Precompile:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
        if self.proc is not None and self.proc.stdout is not None:
            try:
                self.proc.stdout.close()
            except OSError:
                pass


def _needed(group: str) -> bool:
    """True if some target of ``group`` has a cold cache (nothing compiled in this process,
    no valid cache index on disk), judged as the dynamics' compile notice judges it."""
    from ..dynamics.integrate import _is_cold

    return any(_is_cold(d) for d in GROUPS[group][0]())


def start(group: str, *args: str | Path) -> Precompile:
    """Start a child compiling ``group`` (with the arguments ``args``: the tracking scenario
    file for "tracking", none for "dynamics"); without one (``proc`` None) if there is
    nothing to gain (see the module docstring) or it cannot start. A "dynamics" child
    reports its stages on a pipe (:meth:`Precompile.wait_for`)."""
    if os.environ.get(ENV_SWITCH, "1") == "0":
        return Precompile()
    try:
        from numba.core import config

        if config.DISABLE_JIT or not _needed(group):
            return Precompile()
        env = dict(os.environ)
        root = str(Path(__file__).resolve().parents[2])  # the directory holding mecanum/
        env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
        proc = subprocess.Popen(
            [sys.executable, "-m", "mecanum.studies.precompile", group, *map(str, args)],
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE if group == "dynamics" else subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            text=True,
        )
    except Exception:  # noqa: BLE001 - only a speed-up: the run goes on without it
        return Precompile()
    return Precompile(proc)


def main(argv: list[str]) -> int:
    """Child process: ``GROUP [ARG ...]``, compile the group."""
    GROUPS[argv[0]][1](*argv[1:])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
