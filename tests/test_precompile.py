"""The background compilation of `mecanum reproduce` (studies.precompile): each child compiles
only its own family of functions (tracking: nothing of the dynamics; dynamics: nothing
else), the quick run compiles nothing of the dynamics before it waits for its child, a warm
cache or the switch starts no child, and a failing or hanging child is ended and changes
nothing; the tracking loop compiles no literal specialisation of the kernels it shares with
the batch runs."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import numpy as np
from numba.core import types

from mecanum.studies import precompile
from mecanum.studies.reproduce import data_file

SCENARIO = data_file("track_sinusoid.toml")

_CHILD = """
import sys, numba
from mecanum.studies import precompile
precompile.compile_tracking_kernels(sys.argv[1])
import mecanum.dynamics as D, pkgutil, importlib
compiled = []
for m in pkgutil.iter_modules(D.__path__):
    mod = importlib.import_module("mecanum.dynamics." + m.name)
    for name, obj in vars(mod).items():
        if isinstance(obj, numba.core.registry.CPUDispatcher) and obj.overloads:
            compiled.append(m.name + "." + name)
missing = [d.__name__ for d in precompile.tracking_kernels() if not d.overloads]
print(sorted(set(compiled)), missing)
"""


def test_the_child_compiles_its_targets_and_nothing_of_the_dynamics():
    """Concurrent writers of one function's cache entries are what the design rules out:
    the child must not compile what the sections before the tracking one compile."""
    out = subprocess.run(
        [sys.executable, "-c", _CHILD, str(SCENARIO)], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip() == "[] []", out


# every compiled function of the package that this process compiled or loaded
_TOUCHED = """
import sys, numba
def touched():
    out = []
    for name, mod in list(sys.modules.items()):
        if not name.startswith("mecanum"):
            continue
        for attr, obj in vars(mod).items():
            if (isinstance(obj, numba.core.registry.CPUDispatcher) and obj.overloads
                    and obj.py_func.__module__ == name):
                out.append(name + "." + attr)
    return sorted(set(out))
"""

_DYNAMICS_CHILD = (
    _TOUCHED
    + """
from mecanum.studies import precompile
precompile.compile_dynamics_kernels()
other = [n for n in touched() if not n.startswith("mecanum.dynamics.")]
missing = [d.__name__ for d in precompile.dynamics_kernels() if not d.overloads]
print(other, missing)

# then the quick report's own dynamics calls: they must find every specialisation made
import tempfile, warnings
import mecanum.dynamics as D
from mecanum.studies.errata import errata_report
from mecanum.studies.reproduce import QUICK, data_file, _tracking_scenario
from mecanum.studies.roller_angle import run_roller_angle_study
from mecanum.tracking import run_tracking

def signatures():
    out = {}
    for name, mod in list(sys.modules.items()):
        if name.startswith("mecanum.dynamics"):
            for attr, obj in vars(mod).items():
                if isinstance(obj, numba.core.registry.CPUDispatcher):
                    out[name + "." + attr] = len(obj.signatures)
    return out

before = signatures()
warnings.simplefilter("ignore")
run_roller_angle_study((45.0, 50.0), out_dir=tempfile.mkdtemp(), figures=False)
errata_report(angles_deg=(45.0,))
sc = _tracking_scenario(data_file("track_sinusoid.toml"), QUICK).model_copy(
    update={"duration_s": 0.5})
run_tracking(sc, controller="fuzzy", engine="simulate")
after = signatures()
print(sorted(k for k, n in after.items() if n > before.get(k, 0)))
"""
)


def test_the_dynamics_child_compiles_its_targets_and_nothing_else():
    """The quick run's child: the dynamics kernels, nothing of the controller and tracking
    kernels that the run compiles meanwhile; and every specialisation that the quick
    report's roller-angle study, errata and tracking runs call (else the run, having waited
    for the child, would compile them after it)."""
    out = subprocess.run(
        [sys.executable, "-c", _DYNAMICS_CHILD], capture_output=True, text=True, check=True
    ).stdout
    assert out.split("\n")[:2] == ["[] []", "[]"], out


# the functions of mecanum that one stage compiles (sys.argv[1], a function of precompile)
_STAGE = """
import json, sys
from numba.core import event
from mecanum.studies import precompile

compiled = set()

class Listener(event.Listener):
    def on_start(self, ev):
        d = ev.data.get("dispatcher")
        if d is not None and d.py_func.__module__.startswith("mecanum"):
            compiled.add(d.py_func.__module__ + "." + d.py_func.__qualname__)

    def on_end(self, ev):
        pass

event.register("numba:compile", Listener())
getattr(precompile, sys.argv[1])()
print(json.dumps(sorted(compiled)))
"""


def _stage(name: str, cache) -> list[str]:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    out = subprocess.run(
        [sys.executable, "-W", "ignore", "-c", _STAGE, name],
        capture_output=True, text=True, check=True, env=env,
    ).stdout  # fmt: skip
    return json.loads(out.strip().splitlines()[-1])


def test_the_childs_outputs_stage_and_the_runs_derived_stage_share_no_function(tmp_path):
    """The quick run compiles the rest of the derived outputs while its child compiles
    their per-sample kernel, both on a cache that holds the batch kernel: on such a cold
    cache the two stages must compile disjoint sets of functions (concurrent writers of
    one function's cache entries are what the design rules out)."""
    batch = tmp_path / "batch"
    assert "mecanum.dynamics.kernel.rk4_batch_serial" in _stage("compile_batch_kernel", batch)
    shutil.copytree(batch, tmp_path / "run")
    child = _stage("compile_outputs_kernel", batch)
    run = _stage("compile_derived_kernels", tmp_path / "run")
    assert "mecanum.dynamics.kernel.outputs_block" in child, child
    assert "mecanum.dynamics.contact._contact_pass" in run, run
    assert not set(child) & set(run), set(child) & set(run)


_QUICK_BEFORE_WAIT = (
    _TOUCHED
    + """
import tempfile, types
from pathlib import Path
from mecanum.studies import precompile
from mecanum.studies import reproduce as R

class Reached(Exception):
    pass

class Stop(precompile.Precompile):
    def wait(self, timeout_s=precompile.WAIT_S):
        print([n for n in touched() if n.startswith("mecanum.dynamics.")])
        raise Reached

    wait_for = lambda self, stage, timeout_s=precompile.WAIT_S: self.wait()  # noqa: E731

started = []
def start(group, *args):
    started.append(group)
    # a child that runs (its pipes closed): the run compiles its share before it waits
    return Stop(types.SimpleNamespace(stdout=None, poll=lambda: 0))

precompile.start = start
try:
    R.reproduce(Path(tempfile.mkdtemp()) / "out", quick=True)
except Reached:
    print(started)
"""
)


def test_the_quick_run_compiles_nothing_of_the_dynamics_before_it_waits():
    """What `reproduce --quick` does before its first wait (Table 1, the adhesion and
    rolling tables, the controller's kernels and figures) runs while the dynamics child
    compiles: it must not call (so, cold, compile) any function of mecanum.dynamics."""
    out = subprocess.run(
        [sys.executable, "-W", "ignore", "-c", _QUICK_BEFORE_WAIT],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert out.split() == ["[]", "['dynamics']"], out


def test_no_child_when_switched_off_or_nothing_to_compile(monkeypatch):
    monkeypatch.setenv(precompile.ENV_SWITCH, "0")
    assert precompile.start("tracking", SCENARIO).proc is None
    assert precompile.start("dynamics").proc is None
    monkeypatch.delenv(precompile.ENV_SWITCH)
    precompile.compile_tracking_kernels(SCENARIO)  # compiled (or loaded) in this process: warm
    precompile.compile_dynamics_kernels()
    for group, args in (("tracking", (SCENARIO,)), ("dynamics", ())):
        with precompile.start(group, *args) as bg:
            assert bg.proc is None
            assert bg.wait() is False


def test_a_failing_or_hanging_child_is_reported_and_ended():
    failing = precompile.Precompile(subprocess.Popen([sys.executable, "-c", "raise SystemExit(3)"]))
    assert failing.wait() is False
    hanging = precompile.Precompile(
        subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    )
    assert hanging.wait(timeout_s=0.2) is False
    assert hanging.proc.poll() is not None  # ended, not left behind


def test_tracking_loop_and_metrics_pass_no_literal_to_shared_kernels():
    """A literal argument (the knot row 0, the first projection index -1) would compile a
    second specialisation of the whole RK4/event kernel and of the projection."""
    from mecanum.control import trajectories as T
    from mecanum.dynamics import kernel as K
    from mecanum.surface import surface_preset
    from mecanum.tracking import TrackingController, track
    from mecanum.vehicle import paper_table_1

    path = T.sinusoid(0.5, 5.0, 20.0)
    r = track(paper_table_1(), surface_preset("concrete"), path, TrackingController(), 0.1)
    assert np.all(np.isfinite(r.cross_track))
    for fn in (K.rk4_step, T.project):
        # compiled in this process, or loaded: then the signatures of its cache index
        sigs = list(fn.signatures) + [key[0] for key in fn._cache._cache_file._load_index()]
        assert sigs, fn
        for sig in sigs:
            assert not any(isinstance(a, types.Literal) for a in sig), (fn, sig)


_AUTO = """
import sys, numpy as np
from mecanum.studies.reproduce import QUICK, data_file, _tracking_scenario
from mecanum.tracking import CompiledRun, run_compiled, run_tracking
from mecanum.tracking.loop import run_compiled_ready
sc = _tracking_scenario(data_file("track_sinusoid.toml"), QUICK).model_copy(
    update={"duration_s": 0.5})
path = sc.build_reference()
run = CompiledRun(sc.build_vehicle(), sc.build_surface(), path, sc.build_controller("pid"),
                  0.5, sc.dt_s, sc.tracking_initial_state(path))
wrong = list(run._args())
wrong[0] = wrong[0].astype(np.float32)  # types the cache has no entry for
print(run.ready(), bool(run_compiled.overloads), run_compiled_ready(*wrong))
print(run_tracking(sc, controller="fuzzy", engine="auto").engine, bool(run_compiled.overloads))
"""


def test_auto_engine_runs_the_compiled_loop_only_when_it_is_compiled_and_equals_simulate():
    """engine="auto" (the quick report's tracking runs): through simulate() unless the
    closed loop is compiled in this process or in numba's on-disk cache, where a new process
    finds it by the cache index alone (loading it, never compiling); the two engines give
    bitwise the same run, so the report does not depend on the cache."""
    from mecanum.studies.reproduce import QUICK, _tracking_scenario
    from mecanum.tracking import loop as L
    from mecanum.tracking import run_compiled, run_tracking

    sc = _tracking_scenario(SCENARIO, QUICK).model_copy(update={"duration_s": 2.0})
    if not run_compiled.overloads and not L.run_compiled_ready(*_pid_run_args(sc)):
        auto = run_tracking(sc, controller="fuzzy", engine="auto")
        assert auto.engine == "simulate" and not run_compiled.overloads  # nothing compiled
    for kind in ("fuzzy", "pid"):
        sim = run_tracking(sc, controller=kind, engine="simulate")
        comp = run_tracking(sc, controller=kind, engine="compiled")
        auto = run_tracking(sc, controller=kind, engine="auto")
        assert auto.engine == "compiled"
        for r in (comp, auto):
            for name in ("pose", "twist", "torques", "stuck"):
                a, b = getattr(r.trajectory, name), getattr(sim.trajectory, name)
                assert np.array_equal(a, b), (kind, r.engine, name)
            assert np.array_equal(r.cross_track, sim.cross_track)
            assert r.metrics == sim.metrics
    # a new process: on disk (this process compiled or loaded it into the same cache)
    out = subprocess.run(
        [sys.executable, "-c", _AUTO], capture_output=True, text=True, check=True
    ).stdout.split()
    assert out == ["True", "False", "False", "compiled", "True"], out


def _pid_run_args(sc) -> tuple:
    from mecanum.tracking import CompiledRun

    path = sc.build_reference()
    ctrl = sc.build_controller("pid")
    return CompiledRun(
        sc.build_vehicle(), sc.build_surface(), path, ctrl, 0.5, sc.dt_s,
        sc.tracking_initial_state(path),
    )._args()  # fmt: skip


def test_a_cache_check_that_fails_counts_as_not_compiled(monkeypatch):
    from mecanum.tracking import loop as L

    monkeypatch.setattr(L.run_compiled, "typeof_pyval", None)  # numba's internals changed
    assert L.run_compiled_ready(np.zeros(6)) is False


_FAKE_CHILD = """
print("noise without a newline", end="", flush=True)
print()
print("mecanum-precompile: batch", flush=True)
print("mecanum-precompile: outputs", flush=True)
"""


def _piped(code: str) -> precompile.Precompile:
    return precompile.Precompile(
        subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    )


def test_the_run_waits_for_its_dynamics_childs_stages_on_a_pipe():
    """The quick run waits for the child's stages in order (a stage already seen returns at
    once), and a child that ends or hangs before a stage is reported as such (the run then
    compiles for itself)."""
    with _piped(_FAKE_CHILD) as bg:
        assert bg.wait_for("batch") and bg.wait_for("outputs") and bg.wait_for("batch")
        assert bg.wait() is True
        assert bg.wait_for("never") is False  # ended without it
    with _piped("import time; time.sleep(60)") as hanging:
        assert hanging.wait_for("batch", timeout_s=0.3) is False
        assert hanging.proc.poll() is not None  # ended, not left behind
    assert precompile.Precompile().wait_for("batch") is False


def test_the_dynamics_child_reports_its_stages_on_a_warm_cache():
    """The real child on a cache that holds everything: its stages at once, in order
    (nothing to compile)."""
    precompile.compile_dynamics_kernels()
    proc = subprocess.run(
        [sys.executable, "-m", "mecanum.studies.precompile", "dynamics"],
        capture_output=True,
        text=True,
        check=True,
        stdin=subprocess.DEVNULL,
        timeout=120,
    )
    lines = proc.stdout.split("\n")
    assert lines[: len(precompile.STAGES)] == [
        f"mecanum-precompile: {s}" for s in precompile.STAGES
    ]
