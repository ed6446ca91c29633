"""The house rules: one registry per extension point, and an import graph without cycles
or upward imports (docs/architecture.md)."""

from __future__ import annotations

import ast
import functools
import os
import subprocess
import sys
from pathlib import Path

import pytest

from mecanum.errors import UserInputError
from mecanum.registry import Registry
from mecanum.surface import (
    SURFACE_PRESETS,
    TABLE_3_TRACTION_N,
    TABLE_3_WHEEL_LOAD_N,
    surface_preset,
)


# ---- registries -----------------------------------------------------------------------
def test_registry_refuses_a_second_entry_of_the_same_name_and_lists_names_on_a_miss():
    reg: Registry[int] = Registry("number", "config.number")
    reg.register("one", 1)

    @reg.register("two")
    def two() -> int:
        return 2

    assert list(reg) == ["one", "two"] and reg["two"] is two and len(reg) == 2
    with pytest.raises(ValueError, match="already registered"):
        reg.register("one", 11)
    reg.register("one", 11, replace=True)
    assert reg["one"] == 11
    with pytest.raises(UserInputError) as e:
        reg.lookup("three")
    assert e.value.field == "config.number" and "'one', 'two'" in e.value.allowed


def test_surface_provenance_says_where_each_number_comes_from():
    for name, s in SURFACE_PRESETS.items():
        assert set(s.provenance) == {"rolling", "adhesion"}
        adhesion = s.provenance["adhesion"]
        if name in TABLE_3_TRACTION_N:  # the paper's numbers, divided by one wheel's load
            lon_n, lat_n = TABLE_3_TRACTION_N[name]
            assert "Table 3" in adhesion and f"{lon_n} N" in adhesion
            assert s.adhesion_longitudinal == lon_n / TABLE_3_WHEEL_LOAD_N
            assert s.adhesion_lateral == lat_n / TABLE_3_WHEEL_LOAD_N
        else:  # no Table 3 row: our choice, and said so in the floor's own name
            assert "our choice" in adhesion and name in adhesion
        others = set(SURFACE_PRESETS) - {name} - {"concrete", "wood", "marble"}
        assert not any(o in adhesion for o in others), (name, adhesion)


def test_a_registered_floor_is_a_preset(monkeypatch):
    tiles = surface_preset("wood").__class__(
        name="tiles",
        rolling_K_s_per_m=0.02,
        rolling_F0=0.06,
        adhesion_longitudinal=0.2,
        adhesion_lateral=0.25,
        provenance={"rolling": "test", "adhesion": "test"},
    )
    monkeypatch.setitem(SURFACE_PRESETS._entries, "tiles", tiles)
    assert surface_preset("tiles") is tiles
    with pytest.raises(UserInputError, match="tiles"):
        surface_preset("carpet")  # the error lists the registered floors


# ---- the import graph -----------------------------------------------------------------
SRC = Path(__file__).resolve().parents[1] / "src" / "mecanum"

#: Layers, lowest first: a module may import only from its own layer or below. A module
#: belongs to the layer of its longest listed prefix.
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    (
        "foundation",
        (
            "errors",
            "registry",
            "io",
            "limits",
            "report",
            "parallel",
            "display",
            "columns",
            "tablefile",
            "csvformat",
        ),
    ),
    ("parameters", ("vehicle", "surface", "kinematics", "motor")),
    # pure models and laws (dynamics, drives, controllers, reference paths, the coast-down
    # model of straight-line motion and the identification's result record)
    (
        "models",
        (
            "dynamics",
            "drive",
            "drive_modes",
            "control",
            "identify.result",
            "identify.coastdown",
        ),
    ),
    # figures read results by attribute: they sit below everything that produces results
    ("plots", ("plots",)),
    (
        "engines",
        (
            "simulate",
            "trajectory",
            "streaming",
            "validity",
            "config",
            "identify",
            "tracking",
            "inverse",
            "sizing",
            "sizing_scenario",
            "drive_sim",
            "ros2",
        ),
    ),
    ("studies", ("studies", "sweeps", "validate")),
    ("interface", ("commands", "cli", "__main__", "")),  # "": the top-level facade
)

#: Cycles that exist and are to be removed (issue 9, items 3 and 4): every strongly
#: connected component of the graph must lie inside one of these. Shrinking them is fine.
KNOWN_CYCLES: tuple[frozenset[str], ...] = (
    frozenset(  # kernel <-> kernel_blocked, through the dynamics package itself
        f"mecanum.dynamics{s}"
        for s in ("", ".exact", ".kernel", ".kernel_blocked", ".model", ".paper")
    ),
    frozenset({"mecanum.identify", "mecanum.identify.methods"}),
)


def _modules() -> dict[str, tuple[Path, bool]]:
    mods = {}
    for f in SRC.rglob("*.py"):
        parts = list(f.relative_to(SRC.parent).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        mods[".".join(parts[:-1] if is_pkg else parts)] = (f, is_pkg)
    return mods


def _type_checking_only(node: ast.AST, parents: dict[ast.AST, ast.AST]) -> bool:
    while node in parents:
        node = parents[node]
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            return True
    return False


@functools.cache
def import_graph() -> dict[str, dict[str, set[str]]]:
    """module -> {imported module: names imported from it} for every import statement of
    the package (top level and inside functions; not ``if TYPE_CHECKING:`` blocks).
    ``from pkg import sub`` counts as an import of ``pkg`` and of the module ``pkg.sub``."""
    mods = _modules()
    graph: dict[str, dict[str, set[str]]] = {}
    for mod, (path, is_pkg) in mods.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        parents = {c: p for p in ast.walk(tree) for c in ast.iter_child_nodes(p)}
        edges: dict[str, set[str]] = {}
        for node in ast.walk(tree):
            if not isinstance(node, (ast.Import, ast.ImportFrom)):
                continue
            if _type_checking_only(node, parents):
                continue
            if isinstance(node, ast.Import):
                for a in node.names:
                    if a.name.split(".")[0] == "mecanum":
                        edges.setdefault(a.name, set())
                continue
            if node.level:
                base = mod.split(".") if is_pkg else mod.split(".")[:-1]
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "mecanum":
                continue
            names = {a.name for a in node.names}
            subs = {n for n in names if f"{target}.{n}" in mods}
            # ``from . import sub`` inside a package names a sibling module, not the package's
            # facade: only a name that is not a submodule reads the package itself
            if names - subs or not mod.startswith(target + "."):
                edges.setdefault(target, set()).update(names - subs or names)
            for n in subs:
                edges.setdefault(f"{target}.{n}", set())
        graph[mod] = {t: n for t, n in edges.items() if t != mod and t in mods}
    return graph


def _facade_version_only(graph: dict[str, dict[str, set[str]]]) -> dict[str, set[str]]:
    """The edges without the reads of ``mecanum.__version__`` from the top-level facade
    (which imports the user API from everyone), checked separately."""
    return {
        m: {t for t, names in e.items() if not (t == "mecanum" and names == {"__version__"})}
        for m, e in graph.items()
    }


def _strongly_connected(graph: dict[str, set[str]]) -> list[set[str]]:
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[set[str]] = []

    def visit(v: str) -> None:  # Tarjan's algorithm
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(comp)

    for v in graph:
        if v not in index:
            visit(v)
    return out


def _layer(module: str) -> int:
    rel = module.removeprefix("mecanum").removeprefix(".")
    best, best_len = None, -1
    for k, (_, prefixes) in enumerate(LAYERS):
        for p in prefixes:
            hit = rel == p or (p and rel.startswith(p + "."))
            if hit and len(p) > best_len:
                best, best_len = k, len(p)
    assert best is not None, f"{module} has no layer in LAYERS"
    return best


def test_strongly_connected_components_finds_a_cycle_and_only_it():
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert _strongly_connected(g) == [{"a", "b", "c"}]


def test_import_graph_has_no_new_cycles():
    graph = _facade_version_only(import_graph())
    assert "mecanum.plots.core" in graph and "mecanum.tracking.loop" in graph
    for comp in _strongly_connected(graph):
        assert any(comp <= known for known in KNOWN_CYCLES), f"import cycle: {sorted(comp)}"


def test_no_module_imports_upward():
    graph = _facade_version_only(import_graph())
    upward = [
        f"{m} ({LAYERS[_layer(m)][0]}) imports {t} ({LAYERS[_layer(t)][0]})"
        for m, targets in graph.items()
        for t in targets
        if _layer(t) > _layer(m)
    ]
    assert not upward, "\n".join(upward)


def test_the_plots_do_not_import_the_simulator_or_select_a_backend():
    graph = import_graph()
    for m, targets in graph.items():
        if m.startswith("mecanum.plots"):
            assert not {"mecanum.simulate", "mecanum.tracking"} & set(targets), m
    for f in SRC.rglob("*.py"):
        tree = ast.parse(f.read_text(encoding="utf-8"))
        calls = [
            n
            for n in ast.walk(tree)
            if isinstance(n, ast.Call) and ast.unparse(n.func).endswith("matplotlib.use")
        ]
        where = f.relative_to(SRC).as_posix()
        # only the function a command-line entry point calls
        assert not calls or where == "plots/__init__.py", where


def test_modules_read_only_the_version_from_the_facade():
    for m, targets in import_graph().items():
        names = targets.get("mecanum")
        if names is not None and m != "mecanum.__main__":
            assert names == {"__version__"}, (m, names)


# ---- the plotting conventions ---------------------------------------------------------
def test_plots_draw_on_the_axes_given_and_return_them():
    import matplotlib.pyplot as plt

    from mecanum import paper_table_1, simulate
    from mecanum.plots import core

    traj = simulate(paper_table_1(), surface_preset("concrete"), [0.1, 0.1, 0.1, 0.1], 0.5)
    fig, (left, right) = plt.subplots(1, 2)
    assert core.plot_speeds(traj, ax=left) is left
    assert core.plot_path(traj, "my title", ax=right) is right
    assert right.get_title() == "my title" and right.get_xlabel() == "X [m]"
    assert left.get_xlabel() == "time t [s]" and left.get_legend() is not None
    assert len(fig.axes) == 2  # nothing else was drawn into the figure
    sub = plt.figure().subfigures(1, 2)
    assert core.plot_wheels(traj, fig=sub[0]) is sub[0] and len(sub[0].axes) == 3
    plt.close("all")
    new = core.plot_speeds(traj)  # a new pyplot figure when no axes are given
    assert new.get_title().startswith("Fig. 5") and new.figure in map(plt.figure, plt.get_fignums())
    plt.close(new.figure)


def test_importing_and_plotting_leaves_the_backend_alone(tmp_path):
    code = (
        "import matplotlib; matplotlib.use('svg')\n"
        "import mecanum, mecanum.plots.core, mecanum.tracking, mecanum.studies.roller_angle\n"
        "traj = mecanum.simulate(mecanum.paper_table_1(), mecanum.surface_preset('concrete'),"
        " [0.1] * 4, 0.1)\n"
        "mecanum.plots.core.plot_wheels(traj)\n"
        "assert matplotlib.get_backend() == 'svg', matplotlib.get_backend()\n"
    )
    env = {**os.environ, "PYTHONPATH": str(SRC.parent)}
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert res.returncode == 0, res.stderr[-2000:]
