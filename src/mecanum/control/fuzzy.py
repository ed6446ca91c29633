"""Mamdani fuzzy inference: readable rules, exact centroids, compiled evaluation.

The paper (Tong et al. 2024, section 4, Figs. 8-12) steers the AGV with a two-input
(``Error``, ``d_Error``), four-output (torque increments ``d_FL, d_FR, d_RL, d_RR``) Mamdani
controller.  This module is the general engine; the paper's controller is built on it.

Building a system
-----------------
>>> from mecanum.control.fuzzy import FuzzySystem, FuzzyVariable, triangular
>>> e = FuzzyVariable("error", (-1.0, 1.0), {"N": triangular(-1, -1, 0),
...                   "Z": triangular(-1, 0, 1), "P": triangular(0, 1, 1)}, unit="m")
>>> u = FuzzyVariable("u", (-2.0, 2.0), {"NL": triangular(-2, -2, 0),
...                   "Z": triangular(-2, 0, 2), "PL": triangular(0, 2, 2)}, unit="N m")
>>> fs = FuzzySystem([e], [u], ["IF error IS N THEN u IS PL", "IF error IS Z THEN u IS Z",
...                             "IF error IS P THEN u IS NL"])
>>> round(fs.evaluate(error=0.0)["u"], 12)
0.0

* Membership functions: :func:`triangular`, :func:`trapezoidal`, :func:`gaussian`, or a spec
  tuple in the ``terms`` mapping (``("triangular", a, b, c)``, ``("trapezoidal", a, b, c,
  d)``, ``("gaussian", mean, sigma)``; aliases ``tri``/``trimf``, ``trap``/``trapmf``,
  ``gauss``/``gaussmf``), convenient for configuration files.  ``a == b`` (or ``c == d``) is a
  vertical shoulder.
* Rules: text ``IF error IS LTN AND d_error IS P THEN d_FL IS NL AND d_FR IS PS``; keywords
  ``IF THEN IS AND OR NOT`` (any case), parentheses, ``NOT x IS T`` or ``x IS NOT T``; several
  consequents joined by ``AND``.  Precedence NOT > AND > OR.  Or a table, see
  :func:`rule_table`.
* Operators: AND = min, OR = max, NOT = 1 - mu, implication min, aggregation max.
* Every mistake (unknown variable or term, empty or inverted universe, bad MF parameters,
  unknown method) raises :class:`mecanum.errors.UserInputError` with one line naming it.

Defuzzification (``FuzzySystem(..., defuzz=...)``)
--------------------------------------------------
``"centroid"`` (default)
    Exact for triangles/trapezoids: the clipped aggregate is piecewise linear; its breakpoints
    (clipped-set corners and pairwise edge intersections) are found and the area and moment
    integrated in closed form (agrees with a 10^5-point numeric centroid to < 1e-9 of the
    universe width).  For an output with a Gaussian term, the integral is sampled on
    ``gauss_resolution`` points (default 4001, our choice), clip points inserted, and
    integrated as a piecewise-linear function: error O((width / gauss_resolution)^2), below
    1e-6 of the width for sets wider than a tenth of the universe.
``"centroid_sampled"``
    scikit-fuzzy's scheme (``skfuzzy.control``): every output set sampled on
    ``linspace(lo, hi, resolution)``, the crossings of each sampled set with its clip level
    added, piecewise-linear integral.  Use it, with ``resolution`` equal to the length of the
    other tool's universe array, to reproduce that tool.
``"bisector"``, ``"mom"``, ``"som"``, ``"lom"``
    Bisector of area; mean / smallest / largest of the maximum, computed on the same exact
    piecewise-linear aggregate.  MOM is the mean over the set where the aggregate is maximal
    (its measure-weighted mean; if the maximum is reached at isolated points only, their mean).

Edge cases (documented choices)
-------------------------------
* An input outside its universe (incl. +-inf) is clipped to the nearest end and counted;
  never NaN.  The per-variable counts live in a :class:`FuzzyEvaluator` (``system.evaluator()``)
  or are returned by ``evaluate_batch(..., return_clip_counts=True)`` / accumulated in the
  ``clip_counts`` array of the compiled path.  Non-finite inputs raise UserInputError in the
  Python API; in the compiled path a NaN input makes every output NaN (a NaN state is a bug
  of the caller's loop, which should show).
* An output for which no rule fires (all its term activations are 0) takes the variable's
  ``default`` (constructor argument), or the midpoint of its universe if none was given.
* Results are clipped to the output universe.

Compiled path (for use inside other ``@numba.njit`` code)
---------------------------------------------------------
>>> import numpy as np
>>> from mecanum.control.fuzzy import evaluate_compiled
>>> fa = fs.compile()                     # FuzzyArrays: a NamedTuple of read-only arrays
>>> ws = np.empty(fa.ws_size)             # float64 scratch, one per thread
>>> counts = np.zeros(fa.n_in, np.int64)  # clip counters, accumulated
>>> out = np.empty(fa.n_out)
>>> evaluate_compiled(fa, np.array([0.5]), out, counts, ws)   # also callable from njit
>>> float(out[0]) < 0.0
True

``evaluate_compiled(fa, x_in, out, clip_counts, ws) -> None`` takes the inputs in the order
of ``system.inputs`` (``system.input_names``) and writes the outputs in the order of
``system.outputs``.  It does not allocate; pass ``fa`` as an argument to your own njit function
(numba types it as a named tuple).  ``evaluate_batch_compiled(fa, X, out, clip_counts)`` does a
whole (N, n_in) batch.  Inside a compiled closed loop::

    @numba.njit
    def run(fa, ...):
        ws = np.empty(fa.ws_size)                  # once, outside the loop
        counts = np.zeros(fa.n_in, np.int64)
        x = np.empty(fa.n_in)
        u = np.empty(fa.n_out)
        for step in range(n_steps):
            x[0] = error; x[1] = d_error           # system.input_names order
            evaluate_compiled(fa, x, u, counts, ws)  # u in system.output_names order
            ...

All FuzzyArrays have the same numba type, so one compiled loop serves every system.  The
kernels are compiled on first use and cached on disk (``cache=True``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import UserInputError
from . import fuzzy_kernel as K
from .fuzzy_kernel import (
    KIND_GAUSS,
    KIND_TRAP,
    METHOD_CODES,
    OP_AND,
    OP_NOT,
    OP_OR,
    OP_PUSH,
    FuzzyArrays,
    activations_flat,
    batch_flat,
    evaluate_batch_compiled,
    evaluate_compiled,
    evaluate_flat,
)

__all__ = [
    "DEFUZZ_METHODS",
    "FuzzyArrays",
    "FuzzyEvaluator",
    "FuzzySystem",
    "FuzzyVariable",
    "MembershipFunction",
    "Rule",
    "evaluate_batch_compiled",
    "evaluate_compiled",
    "gaussian",
    "parse_rule",
    "rule_table",
    "system_from_spec",
    "trapezoidal",
    "triangular",
]

DEFUZZ_METHODS = tuple(METHOD_CODES)

_KIND_ALIASES = {
    "triangular": "triangular",
    "tri": "triangular",
    "trimf": "triangular",
    "trapezoidal": "trapezoidal",
    "trap": "trapezoidal",
    "trapmf": "trapezoidal",
    "gaussian": "gaussian",
    "gauss": "gaussian",
    "gaussmf": "gaussian",
}
_N_PARAMS = {"triangular": 3, "trapezoidal": 4, "gaussian": 2}
_PARAM_NAMES = {
    "triangular": "(a, b, c)",
    "trapezoidal": "(a, b, c, d)",
    "gaussian": "(mean, sigma)",
}
_KEYWORDS = {"IF", "THEN", "IS", "AND", "OR", "NOT"}
_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


# ---- membership functions ------------------------------------------------------------------


@dataclass(frozen=True)
class MembershipFunction:
    """A membership function mu(x) in [0, 1] of a linguistic term (x in the variable's unit).

    ``kind`` is ``"triangular"`` (params a <= b <= c, a < c: 0 at a, 1 at b, 0 at c),
    ``"trapezoidal"`` (a <= b <= c <= d, a < d: 1 on [b, c]) or ``"gaussian"`` (mean, sigma > 0:
    exp(-(x - mean)^2 / (2 sigma^2))).  Same definitions as scikit-fuzzy's trimf/trapmf/gaussmf.
    """

    kind: str
    params: tuple[float, ...]

    def __post_init__(self) -> None:
        kind = _KIND_ALIASES.get(str(self.kind).lower())
        if kind is None:
            raise UserInputError(
                "membership function kind", self.kind, "one of triangular, trapezoidal, gaussian"
            )
        object.__setattr__(self, "kind", kind)
        allowed = {
            "triangular": "3 finite numbers a <= b <= c with a < c",
            "trapezoidal": "4 finite numbers a <= b <= c <= d with a < d",
            "gaussian": "2 finite numbers (mean, sigma) with sigma > 0",
        }[kind]
        field_name = f"{kind} parameters {_PARAM_NAMES[kind]}"
        try:
            p = tuple(float(v) for v in self.params)
        except (TypeError, ValueError):
            raise UserInputError(field_name, self.params, allowed) from None
        if len(p) != _N_PARAMS[kind] or not all(math.isfinite(v) for v in p):
            raise UserInputError(field_name, self.params, allowed)
        if kind == "gaussian":
            ok = p[1] > 0.0
        else:
            ok = all(p[i] <= p[i + 1] for i in range(len(p) - 1)) and p[0] < p[-1]
        if not ok:
            raise UserInputError(field_name, p, allowed)
        object.__setattr__(self, "params", p)

    @property
    def piecewise_linear(self) -> bool:
        """True for triangles and trapezoids (exact centroid available)."""
        return self.kind != "gaussian"

    @property
    def trapezoid(self) -> tuple[float, float, float, float]:
        """(a, b, c, d) of the equivalent trapezoid (a triangle is (a, b, b, c))."""
        p = self.params
        if self.kind == "triangular":
            return (p[0], p[1], p[1], p[2])
        if self.kind == "trapezoidal":
            return (p[0], p[1], p[2], p[3])
        raise ValueError("a Gaussian has no trapezoid form")

    @property
    def support(self) -> tuple[float, float]:
        """Closed interval where mu > 0 (Gaussian: (-inf, inf))."""
        if self.kind == "gaussian":
            return (-math.inf, math.inf)
        a, _, _, d = self.trapezoid
        return (a, d)

    def __call__(self, x: Any) -> np.ndarray:
        """Membership degree [-] at x (array-like, the variable's unit)."""
        x = np.asarray(x, dtype=float)
        if self.kind == "gaussian":
            m, s = self.params
            return np.exp(-0.5 * ((x - m) / s) ** 2)
        a, b, c, d = self.trapezoid
        y = np.zeros_like(x)
        with np.errstate(divide="ignore", invalid="ignore"):
            rise = (x >= a) & (x < b)
            y = np.where(rise, (x - a) / (b - a if b > a else 1.0), y)
            y = np.where((x >= b) & (x <= c), 1.0, y)
            fall = (x > c) & (x <= d)
            y = np.where(fall, (d - x) / (d - c if d > c else 1.0), y)
        return y


def triangular(a: float, b: float, c: float) -> MembershipFunction:
    """Triangle: 0 at a, 1 at b, 0 at c (a <= b <= c, a < c); a == b or b == c: shoulder."""
    return MembershipFunction("triangular", (a, b, c))


def trapezoidal(a: float, b: float, c: float, d: float) -> MembershipFunction:
    """Trapezoid: rises on [a, b], 1 on [b, c], falls on [c, d] (a <= b <= c <= d, a < d)."""
    return MembershipFunction("trapezoidal", (a, b, c, d))


def gaussian(mean: float, sigma: float) -> MembershipFunction:
    """Gaussian exp(-(x - mean)^2 / (2 sigma^2)), sigma > 0 (same unit as x)."""
    return MembershipFunction("gaussian", (mean, sigma))


def _as_mf(spec: Any) -> MembershipFunction:
    if isinstance(spec, MembershipFunction):
        return spec
    if isinstance(spec, Mapping):
        kind = spec.get("kind", spec.get("type"))
        params = spec.get("params")
        return MembershipFunction(kind, tuple(params) if params is not None else ())
    if isinstance(spec, Sequence) and not isinstance(spec, str) and len(spec) >= 1:
        return MembershipFunction(spec[0], tuple(spec[1:]))
    raise UserInputError(
        "membership function",
        spec,
        "a MembershipFunction or a tuple like ('triangular', a, b, c)",
    )


# ---- variables ------------------------------------------------------------------------------


@dataclass(frozen=True)
class FuzzyVariable:
    """A linguistic variable: a name, a universe [lo, hi] (in ``unit``) and named terms.

    ``terms``: mapping term name -> :class:`MembershipFunction` or spec tuple (stored as a
    tuple of (name, mf) pairs, order kept).  ``unit`` labels plots (e.g. ``"m"``, ``"N m"``).
    ``default`` (outputs only): the crisp value when no rule fires; ``None`` = universe
    midpoint (our choice: the neutral value of a symmetric increment).  ``label``: a display
    name for plots (defaults to ``name``).
    """

    name: str
    universe: tuple[float, float]
    terms: Any
    unit: str = ""
    default: float | None = None
    label: str | None = None

    def __post_init__(self) -> None:
        where = f"fuzzy variable {self.name!r}"
        if (
            not isinstance(self.name, str)
            or not _NAME_RE.match(self.name)
            or (self.name.upper() in _KEYWORDS)
        ):
            raise UserInputError(
                "variable name", self.name, "an identifier (letters, digits, _), not a keyword"
            )
        try:
            lo, hi = (float(v) for v in self.universe)
        except (TypeError, ValueError):
            raise UserInputError(
                "universe", self.universe, "two finite numbers (lo, hi) with lo < hi", where=where
            ) from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise UserInputError(
                "universe", self.universe, "two finite numbers (lo, hi) with lo < hi", where=where
            )
        object.__setattr__(self, "universe", (lo, hi))
        items = self.terms.items() if isinstance(self.terms, Mapping) else self.terms
        try:
            items = list(items)
        except TypeError:
            raise UserInputError(
                "terms", self.terms, "a mapping term name -> membership function", where=where
            ) from None
        if not items:
            raise UserInputError("terms", self.terms, "at least one term", where=where)
        seen: set[str] = set()
        out = []
        for item in items:
            try:
                tname, spec = item
            except (TypeError, ValueError):
                raise UserInputError(
                    "terms", item, "(term name, membership function) pairs", where=where
                ) from None
            if (
                not isinstance(tname, str)
                or not _NAME_RE.match(tname)
                or (tname.upper() in _KEYWORDS)
            ):
                raise UserInputError(
                    "term name",
                    tname,
                    "an identifier (letters, digits, _), not a keyword",
                    where=where,
                )
            if tname in seen:
                raise UserInputError("term name", tname, "names unique in a variable", where=where)
            seen.add(tname)
            try:
                mf = _as_mf(spec)
            except UserInputError as exc:
                raise UserInputError(
                    exc.field, exc.value, exc.allowed, where=f"{where}, term {tname!r}"
                ) from None
            s0, s1 = mf.support
            if s1 <= lo or s0 >= hi:
                raise UserInputError(
                    f"{mf.kind} parameters {_PARAM_NAMES[mf.kind]}",
                    mf.params,
                    f"a set overlapping the universe ({lo:g}, {hi:g})",
                    where=f"{where}, term {tname!r}",
                )
            out.append((tname, mf))
        object.__setattr__(self, "terms", tuple(out))
        if self.default is not None:
            d = float(self.default)
            if not (math.isfinite(d) and lo <= d <= hi):
                raise UserInputError(
                    "default",
                    self.default,
                    f"a number in the universe [{lo:g}, {hi:g}]",
                    where=where,
                )
            object.__setattr__(self, "default", d)
        if not isinstance(self.unit, str):
            raise UserInputError("unit", self.unit, "a string", where=where)

    @property
    def lo(self) -> float:
        """Lower end of the universe."""
        return self.universe[0]

    @property
    def hi(self) -> float:
        """Upper end of the universe."""
        return self.universe[1]

    @property
    def term_names(self) -> tuple[str, ...]:
        """Term names, in declaration order."""
        return tuple(t for t, _ in self.terms)

    @property
    def default_value(self) -> float:
        """Crisp value used when no rule fires: ``default`` or the universe midpoint."""
        return 0.5 * (self.lo + self.hi) if self.default is None else float(self.default)

    @property
    def piecewise_linear(self) -> bool:
        """True if every term is a triangle or trapezoid."""
        return all(mf.piecewise_linear for _, mf in self.terms)

    def term(self, name: str) -> MembershipFunction:
        """The membership function of term ``name`` (UserInputError if unknown)."""
        for t, mf in self.terms:
            if t == name:
                return mf
        raise UserInputError(f"term of {self.name!r}", name, "one of " + ", ".join(self.term_names))

    def membership(self, term: str, x: Any) -> np.ndarray:
        """Membership degree [-] of ``x`` in ``term`` (x not clipped)."""
        return self.term(term)(x)


# ---- rules ---------------------------------------------------------------------------------

_TOKEN_RE = re.compile(r"\s*(\(|\)|[A-Za-z_][A-Za-z0-9_]*|\S)")


def _tokenize(text: str) -> list[str]:
    pos = 0
    toks = []
    text = text.strip()
    while pos < len(text):
        m = _TOKEN_RE.match(text, pos)
        if m is None:  # only trailing whitespace
            break
        toks.append(m.group(1))
        pos = m.end()
    return toks


class _Parser:
    def __init__(self, text: str, where: str):
        self.text = text
        self.toks = _tokenize(text)
        self.i = 0
        self.where = where

    def _fail(self, got: Any, allowed: str) -> UserInputError:
        return UserInputError("rule token", got, allowed, where=self.where)

    def peek(self) -> str | None:
        return self.toks[self.i] if self.i < len(self.toks) else None

    def kw(self, word: str) -> bool:
        t = self.peek()
        if t is not None and t.upper() == word:
            self.i += 1
            return True
        return False

    def expect_kw(self, word: str) -> None:
        if not self.kw(word):
            raise self._fail(self.peek() or "<end of rule>", f"the keyword {word}")

    def name(self, what: str) -> str:
        t = self.peek()
        if t is None or not _NAME_RE.match(t) or t.upper() in _KEYWORDS:
            raise self._fail(t or "<end of rule>", what)
        self.i += 1
        return t

    def parse_rule(self) -> tuple[tuple, tuple[tuple[str, str], ...]]:
        self.expect_kw("IF")
        ante = self.expr()
        self.expect_kw("THEN")
        cons = [self.consequent()]
        while self.kw("AND"):
            cons.append(self.consequent())
        if self.peek() is not None:
            raise self._fail(self.peek(), "AND <output> IS <term> or the end of the rule")
        return ante, tuple(cons)

    def consequent(self) -> tuple[str, str]:
        var = self.name("an output variable name")
        self.expect_kw("IS")
        term = self.name("a term name")
        return (var, term)

    def expr(self) -> tuple:
        node = self.conj()
        while self.kw("OR"):
            node = ("or", node, self.conj())
        return node

    def conj(self) -> tuple:
        node = self.factor()
        while True:
            # AND inside the antecedent; stop before THEN
            if self.peek() is not None and self.peek().upper() == "AND":
                self.i += 1
                node = ("and", node, self.factor())
            else:
                return node

    def factor(self) -> tuple:
        if self.kw("NOT"):
            return ("not", self.factor())
        if self.peek() == "(":
            self.i += 1
            node = self.expr()
            if self.peek() != ")":
                raise self._fail(self.peek() or "<end of rule>", "a closing parenthesis")
            self.i += 1
            return node
        var = self.name("an input variable name, NOT or (")
        self.expect_kw("IS")
        negate = self.kw("NOT")
        term = self.name("a term name")
        node: tuple = ("is", var, term)
        return ("not", node) if negate else node


def _render(node: tuple, parent: str = "or") -> str:
    op = node[0]
    if op == "is":
        return f"{node[1]} IS {node[2]}"
    if op == "not":
        inner = node[1]
        if inner[0] == "is":
            return f"{inner[1]} IS NOT {inner[2]}"
        return f"NOT ({_render(inner)})"
    s = f"{_render(node[1], op)} {op.upper()} {_render(node[2], op)}"
    return f"({s})" if (op == "or" and parent == "and") else s


@dataclass(frozen=True)
class Rule:
    """One Mamdani rule: an antecedent expression tree and one or more consequents.

    ``antecedent``: nested tuples ``("is", var, term)``, ``("not", x)``, ``("and", x, y)``,
    ``("or", x, y)``; ``consequents``: ``((output, term), ...)``.  Build with
    :func:`parse_rule` / :meth:`Rule.parse` or :func:`rule_table`.
    """

    antecedent: tuple
    consequents: tuple[tuple[str, str], ...]

    @classmethod
    def parse(cls, text: str, *, where: str | None = None) -> Rule:
        """Parse ``IF <expr> THEN <out> IS <term> [AND <out> IS <term> ...]``."""
        return parse_rule(text, where=where)

    @property
    def text(self) -> str:
        """The rule in the text syntax."""
        cons = " AND ".join(f"{v} IS {t}" for v, t in self.consequents)
        return f"IF {_render(self.antecedent)} THEN {cons}"

    def __str__(self) -> str:
        return self.text

    def input_refs(self) -> list[tuple[str, str]]:
        """All (variable, term) pairs used by the antecedent, in order."""
        refs: list[tuple[str, str]] = []

        def walk(n: tuple) -> None:
            if n[0] == "is":
                refs.append((n[1], n[2]))
            else:
                for c in n[1:]:
                    walk(c)

        walk(self.antecedent)
        return refs


def parse_rule(text: str, *, where: str | None = None) -> Rule:
    """Parse one text rule into a :class:`Rule` (syntax errors -> UserInputError)."""
    if not isinstance(text, str):
        raise UserInputError("rule", text, "a string 'IF ... THEN ...' or a Rule", where=where)
    where = where or f"rule {text!r}"
    ante, cons = _Parser(text, where).parse_rule()
    return Rule(ante, cons)


def rule_table(
    row_var: str,
    col_var: str,
    table: Any,
    outputs: str | Sequence[str],
    *,
    row_terms: Sequence[str] | None = None,
    col_terms: Sequence[str] | None = None,
) -> tuple[Rule, ...]:
    """Rules ``IF row_var IS r AND col_var IS c THEN ...`` from a 2-input rule table.

    ``table`` is a nested mapping ``table[r][c]`` or a 2-D sequence ``table[i][j]`` with
    ``row_terms[i]``, ``col_terms[j]``.  A cell is a term name (one output: ``outputs`` is its
    name), a sequence of terms aligned with ``outputs``, a mapping output -> term, or
    ``None``/``""``/``"-"`` for no rule.  Names are checked when the system is built.
    """
    outs = [outputs] if isinstance(outputs, str) else list(outputs)
    where = f"rule table {row_var} x {col_var}"
    cells: list[tuple[str, str, Any]] = []
    if isinstance(table, Mapping):
        for r, row in table.items():
            if not isinstance(row, Mapping):
                raise UserInputError(
                    f"row {r!r}", row, "a mapping column term -> cell", where=where
                )
            for c, cell in row.items():
                cells.append((str(r), str(c), cell))
    else:
        if row_terms is None or col_terms is None:
            raise UserInputError(
                "row_terms/col_terms", None, "both given for a 2-D sequence table", where=where
            )
        rows = list(table)
        if len(rows) != len(row_terms):
            raise UserInputError("number of rows", len(rows), f"{len(row_terms)}", where=where)
        for i, row in enumerate(rows):
            row = list(row)
            if len(row) != len(col_terms):
                raise UserInputError(
                    f"row {row_terms[i]!r} length", len(row), f"{len(col_terms)}", where=where
                )
            for j, cell in enumerate(row):
                cells.append((row_terms[i], col_terms[j], cell))
    rules = []
    for r, c, cell in cells:
        if cell is None or (isinstance(cell, str) and cell.strip() in ("", "-")):
            continue
        if isinstance(cell, str):
            if len(outs) != 1:
                raise UserInputError(
                    f"cell ({r}, {c})", cell, f"{len(outs)} terms, one per output", where=where
                )
            cons = ((outs[0], cell),)
        elif isinstance(cell, Mapping):
            cons = tuple((str(k), str(v)) for k, v in cell.items())
        else:
            cell = list(cell)
            if len(cell) != len(outs):
                raise UserInputError(
                    f"cell ({r}, {c})", cell, f"{len(outs)} terms, one per output", where=where
                )
            cons = tuple((o, str(t)) for o, t in zip(outs, cell))
        rules.append(Rule(("and", ("is", row_var, r), ("is", col_var, c)), cons))
    return tuple(rules)


# ---- the system ----------------------------------------------------------------------------


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a


@dataclass(frozen=True)
class FuzzySystem:
    """An immutable Mamdani system: input and output variables, rules, defuzzification.

    ``rules``: :class:`Rule` objects and/or text rules (a single multi-line string is split
    into lines; blank lines and lines starting with ``#`` are ignored).  ``defuzz``: one of
    :data:`DEFUZZ_METHODS` (see the module docstring).  ``resolution``: points of the sampled
    output universe for ``"centroid_sampled"`` (default 1001, our choice matching a typical
    scikit-fuzzy ``np.linspace`` universe).  ``gauss_resolution``: points of the sampled
    integral for outputs with Gaussian terms under the exact methods (default 4001, our
    choice).  Two systems never share state; the compiled arrays are cached per instance.
    """

    inputs: tuple[FuzzyVariable, ...]
    outputs: tuple[FuzzyVariable, ...]
    rules: tuple[Rule, ...]
    defuzz: str = "centroid"
    resolution: int = 1001
    gauss_resolution: int = 4001
    name: str = field(default="fuzzy system", compare=False)

    def __post_init__(self) -> None:
        ins = tuple(self.inputs) if not isinstance(self.inputs, FuzzyVariable) else (self.inputs,)
        outs = (
            tuple(self.outputs) if not isinstance(self.outputs, FuzzyVariable) else (self.outputs,)
        )
        where = self.name
        for what, vs in (("inputs", ins), ("outputs", outs)):
            if not vs:
                raise UserInputError(what, vs, "at least one FuzzyVariable", where=where)
            for v in vs:
                if not isinstance(v, FuzzyVariable):
                    raise UserInputError(what, v, "FuzzyVariable objects", where=where)
        names = [v.name for v in ins + outs]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise UserInputError("variable name", dup[0], "names unique across inputs and outputs")
        object.__setattr__(self, "inputs", ins)
        object.__setattr__(self, "outputs", outs)
        if self.defuzz not in METHOD_CODES:
            raise UserInputError("defuzz", self.defuzz, "one of " + ", ".join(DEFUZZ_METHODS))
        for key, lo_allowed in (("resolution", 3), ("gauss_resolution", 101)):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < lo_allowed:
                raise UserInputError(key, v, f"an integer >= {lo_allowed}")
            object.__setattr__(self, key, int(v))
        object.__setattr__(self, "rules", self._validated_rules(self.rules))

    # -- validation ---------------------------------------------------------------------------

    def _validated_rules(self, rules: Any) -> tuple[Rule, ...]:
        if isinstance(rules, str | Rule):
            rules = [rules]
        items: list[Any] = []
        for r in rules:
            if isinstance(r, str):
                items.extend(
                    ln.strip()
                    for ln in r.splitlines()
                    if ln.strip() and not ln.strip().startswith("#")
                )
            else:
                items.append(r)
        if not items:
            raise UserInputError("rules", list(rules), "at least one rule", where=self.name)
        ins = {v.name: v for v in self.inputs}
        outs = {v.name: v for v in self.outputs}
        out_rules = []
        for k, r in enumerate(items, start=1):
            where = f"rule {k}"
            if isinstance(r, str):
                rule = parse_rule(r, where=f"rule {k} {r!r}")
            elif isinstance(r, Rule):
                rule = r
            else:
                raise UserInputError("rule", r, "a string 'IF ... THEN ...' or a Rule", where=where)
            where = f"rule {k} {rule.text!r}"
            for var, term in rule.input_refs():
                if var not in ins:
                    hint = " (it is an output)" if var in outs else ""
                    raise UserInputError(
                        "input variable",
                        var,
                        "one of " + ", ".join(ins) + hint,
                        where=where,
                    )
                if term not in ins[var].term_names:
                    raise UserInputError(
                        f"term of {var!r}",
                        term,
                        "one of " + ", ".join(ins[var].term_names),
                        where=where,
                    )
            seen: set[str] = set()
            for var, term in rule.consequents:
                if var not in outs:
                    hint = " (it is an input)" if var in ins else ""
                    raise UserInputError(
                        "output variable", var, "one of " + ", ".join(outs) + hint, where=where
                    )
                if term not in outs[var].term_names:
                    raise UserInputError(
                        f"term of {var!r}",
                        term,
                        "one of " + ", ".join(outs[var].term_names),
                        where=where,
                    )
                if var in seen:
                    raise UserInputError(
                        "consequent output", var, "each output at most once per rule", where=where
                    )
                seen.add(var)
            out_rules.append(rule)
        return tuple(out_rules)

    # -- constructors -------------------------------------------------------------------------

    def with_defuzz(self, method: str, **kw: Any) -> FuzzySystem:
        """A copy using another defuzzification method (and e.g. ``resolution=``)."""
        return dataclasses.replace(self, defuzz=method, **kw)

    # -- introspection ------------------------------------------------------------------------

    @property
    def input_names(self) -> tuple[str, ...]:
        """Input names, in the column order of batches and of the compiled path."""
        return tuple(v.name for v in self.inputs)

    @property
    def output_names(self) -> tuple[str, ...]:
        """Output names, in the column order of batch results and of the compiled path."""
        return tuple(v.name for v in self.outputs)

    def variable(self, name: str) -> FuzzyVariable:
        """Input or output variable by name."""
        for v in self.inputs + self.outputs:
            if v.name == name:
                return v
        raise UserInputError(
            "variable", name, "one of " + ", ".join(self.input_names + self.output_names)
        )

    # -- compilation --------------------------------------------------------------------------

    @functools.cached_property
    def _arrays(self) -> FuzzyArrays:
        return self._build_arrays()

    def compile(self) -> FuzzyArrays:
        """The :class:`FuzzyArrays` for :func:`evaluate_compiled` (built once, cached)."""
        fa = self._arrays
        if fa.f.flags.writeable or fa.i.flags.writeable:  # e.g. after unpickling
            fa.f.flags.writeable = False
            fa.i.flags.writeable = False
        return fa

    def _build_arrays(self) -> FuzzyArrays:
        in_index: dict[tuple[str, str], int] = {}
        in_kind, in_par, in_tstart = [], [], [0]
        for v in self.inputs:
            for t, mf in v.terms:
                in_index[(v.name, t)] = len(in_kind)
                k, p = _kind_params(mf)
                in_kind.append(k)
                in_par.append(p)
            in_tstart.append(len(in_kind))
        out_index: dict[tuple[str, str], int] = {}
        out_kind, out_par, out_tstart = [], [], [0]
        for v in self.outputs:
            for t, mf in v.terms:
                out_index[(v.name, t)] = len(out_kind)
                k, p = _kind_params(mf)
                out_kind.append(k)
                out_par.append(p)
            out_tstart.append(len(out_kind))
        prog_op: list[int] = []
        prog_arg: list[int] = []
        pstart = [0]
        cons: list[int] = []
        cstart = [0]
        max_stack = 1

        def emit(n: tuple, depth: int) -> int:
            op = n[0]
            if op == "is":
                prog_op.append(OP_PUSH)
                prog_arg.append(in_index[(n[1], n[2])])
                return depth + 1
            if op == "not":
                d = emit(n[1], depth)
                prog_op.append(OP_NOT)
                prog_arg.append(0)
                return d
            d1 = emit(n[1], depth)
            d2 = emit(n[2], depth + 1)
            prog_op.append(OP_AND if op == "and" else OP_OR)
            prog_arg.append(0)
            return max(d1, d2)

        for r in self.rules:
            max_stack = max(max_stack, emit(r.antecedent, 0))
            pstart.append(len(prog_op))
            cons.extend(out_index[c] for c in r.consequents)
            cstart.append(len(cons))
        sampled = [
            self.defuzz == "centroid_sampled" or not v.piecewise_linear for v in self.outputs
        ]
        if self.defuzz == "centroid_sampled":
            n_grid = self.resolution
        elif any(sampled):
            n_grid = self.gauss_resolution
        else:
            n_grid = 2
        grid = np.empty((len(self.outputs), n_grid))
        table = np.empty((len(out_kind), n_grid))
        for o, v in enumerate(self.outputs):
            g = np.linspace(v.lo, v.hi, n_grid)
            grid[o] = g
            for j, (_, mf) in enumerate(v.terms):
                table[out_tstart[o] + j] = mf(g)
        k_max = max(len(v.terms) for v in self.outputs)
        exact_pts = 2 + 4 * k_max + 9 * k_max * (k_max - 1) // 2
        sampled_pts = n_grid + 2 * k_max + 2 if any(sampled) else 0
        max_points = max(exact_pts, sampled_pts)

        ints: list[int] = [0] * K.HEADER_SIZE
        floats: list[float] = []

        def put_i(slot: int, values: Iterable[int]) -> None:
            ints[slot] = len(ints)
            ints.extend(int(v) for v in values)

        def put_f(slot: int, values: Iterable[float]) -> None:
            ints[slot] = len(floats)
            floats.extend(float(v) for v in values)

        put_i(K.I_IN_TSTART, in_tstart)
        put_i(K.I_IN_KIND, in_kind)
        put_i(K.I_OUT_TSTART, out_tstart)
        put_i(K.I_OUT_KIND, out_kind)
        put_i(K.I_OUT_SAMPLED, sampled)
        put_i(K.I_PROG_OP, prog_op)
        put_i(K.I_PROG_ARG, prog_arg)
        put_i(K.I_RULE_PSTART, pstart)
        put_i(K.I_CONS, cons)
        put_i(K.I_RULE_CSTART, cstart)
        put_f(K.I_F_IN_LO, [v.lo for v in self.inputs])
        put_f(K.I_F_IN_HI, [v.hi for v in self.inputs])
        put_f(K.I_F_IN_PAR, np.ravel(in_par))
        put_f(K.I_F_OUT_LO, [v.lo for v in self.outputs])
        put_f(K.I_F_OUT_HI, [v.hi for v in self.outputs])
        put_f(K.I_F_OUT_DEF, [v.default_value for v in self.outputs])
        put_f(K.I_F_OUT_PAR, np.ravel(out_par))
        put_f(K.I_F_GRID, grid.ravel())
        put_f(K.I_F_TABLE, table.ravel())
        ws = 0
        for slot, size in (
            (K.I_W_MU, len(in_kind)),
            (K.I_W_W, len(out_kind)),
            (K.I_W_STACK, max_stack + 1),
            (K.I_W_X, max_points),
            (K.I_W_YL, max_points),
            (K.I_W_YR, max_points),
            (K.I_W_CELL, max_points),
            (K.I_W_ACT, 5 * k_max),
        ):
            ints[slot] = ws
            ws += size
        ints[K.I_N_IN] = len(self.inputs)
        ints[K.I_N_OUT] = len(self.outputs)
        ints[K.I_N_RULES] = len(self.rules)
        ints[K.I_METHOD] = METHOD_CODES[self.defuzz]
        ints[K.I_N_GRID] = n_grid
        ints[K.I_MAX_POINTS] = max_points
        ints[K.I_K_MAX] = k_max
        ints[K.I_WS_SIZE] = ws
        return FuzzyArrays(
            n_in=len(self.inputs),
            n_out=len(self.outputs),
            ws_size=ws,
            f=_ro(np.array(floats, dtype=np.float64)),
            i=_ro(np.array(ints, dtype=np.int64)),
        )

    # -- evaluation ---------------------------------------------------------------------------

    def _input_vector(self, inputs: Mapping[str, Any] | None, kw: Mapping[str, Any]) -> np.ndarray:
        names = self._names_in
        given: Mapping[str, Any]
        if inputs is None:
            given = kw
        elif not isinstance(inputs, Mapping):
            raise UserInputError("inputs", inputs, "a mapping input name -> value", where=self.name)
        elif kw:
            given = {**inputs, **kw}
        else:
            given = inputs
        try:  # fast path: every name present, plain numbers
            vals = [float(given[n]) for n in names]
            ok = len(given) == len(names) and all(math.isfinite(v) for v in vals)
        except (KeyError, TypeError, ValueError):
            ok = False
        if ok:
            return np.array(vals)
        for k in given:
            if k not in names:
                raise UserInputError("input", k, "one of " + ", ".join(names), where=self.name)
        for n in names:
            if n not in given:
                raise UserInputError(f"input {n!r}", None, "a finite number", where=self.name)
            try:
                val = float(given[n])
            except (TypeError, ValueError):
                raise UserInputError(f"input {n!r}", given[n], "a finite number") from None
            if not math.isfinite(val):
                raise UserInputError(f"input {n!r}", given[n], "a finite number")
        raise AssertionError("unreachable")  # pragma: no cover

    @functools.cached_property
    def _names_in(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.inputs)

    @functools.cached_property
    def _names_out(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.outputs)

    def _batch_matrix(self, X: Any) -> np.ndarray:
        if isinstance(X, Mapping):
            cols = [np.asarray(X[n], dtype=float).ravel() for n in self.input_names]
            X = np.column_stack(cols)
        X = np.ascontiguousarray(np.asarray(X, dtype=float))
        if X.ndim == 1 and len(self.inputs) == 1:
            X = X[:, None]
        if X.ndim != 2 or X.shape[1] != len(self.inputs):
            raise UserInputError(
                "batch shape", X.shape, f"(N, {len(self.inputs)}) columns {self.input_names}"
            )
        if not np.all(np.isfinite(X)):
            raise UserInputError("batch inputs", "non-finite values", "finite numbers")
        return X

    def evaluate(
        self, inputs: Mapping[str, float] | None = None, /, **kw: float
    ) -> dict[str, float]:
        """Crisp outputs for one set of crisp inputs: ``evaluate(error=0.1, d_error=0.0)`` or
        ``evaluate({"error": 0.1, ...})`` -> ``{output: value}`` (units of the variables).

        Stateless (clip counts are discarded; use :meth:`evaluator` to keep them)."""
        return self.evaluator().evaluate(inputs, **kw)

    def evaluate_batch(self, X: Any, *, return_clip_counts: bool = False) -> Any:
        """Outputs (N, n_out) for inputs X (N, n_in), columns in ``input_names`` order (or a
        mapping name -> 1-D array).  With ``return_clip_counts`` also the per-input number of
        clipped values, as a dict."""
        ev = self.evaluator()
        out = ev.evaluate_batch(X)
        return (out, ev.clip_counts) if return_clip_counts else out

    def activations(self, inputs: Mapping[str, float] | None = None, /, **kw: float) -> dict:
        """Clip level of every output term: ``{output: {term: w}}`` (for inspection/plots)."""
        fa = self.compile()
        x = self._input_vector(inputs, kw)
        n_ot = sum(len(v.terms) for v in self.outputs)
        w = np.empty(n_ot)
        activations_flat(fa.f, fa.i, x, w, np.zeros(fa.n_in, np.int64))
        res: dict[str, dict[str, float]] = {}
        s = 0
        for v in self.outputs:
            res[v.name] = {t: float(w[s + j]) for j, t in enumerate(v.term_names)}
            s += len(v.terms)
        return res

    def evaluator(self) -> FuzzyEvaluator:
        """A new :class:`FuzzyEvaluator` (own clip counters and workspace)."""
        return FuzzyEvaluator(self)

    def aggregate(self, output: str, inputs: Mapping[str, float], y: Any) -> np.ndarray:
        """The aggregated output set mu(y) = max_j min(w_j, mu_j(y)) at points y (for plots)."""
        var = self.variable(output)
        acts = self.activations(inputs)[output]
        y = np.asarray(y, dtype=float)
        agg = np.zeros_like(y)
        for t, mf in var.terms:
            agg = np.maximum(agg, np.minimum(acts[t], mf(y)))
        return agg


class FuzzyEvaluator:
    """Evaluates a :class:`FuzzySystem` and counts inputs clipped into their universes.

    Mutable by design (the counters); one per controller.  ``clip_counts`` -> ``{input: n}``;
    ``reset()`` zeroes them.  ``counts_array`` is the raw int64 array (input order), which the
    compiled path can keep accumulating into.
    """

    def __init__(self, system: FuzzySystem):
        self.system = system
        self.arrays = system.compile()
        self.counts_array = np.zeros(self.arrays.n_in, dtype=np.int64)
        self._ws = np.empty(self.arrays.ws_size)
        self._out = np.empty(self.arrays.n_out)
        self._f = self.arrays.f
        self._i = self.arrays.i

    @property
    def clip_counts(self) -> dict[str, int]:
        """Number of clipped values per input variable since creation / :meth:`reset`."""
        return {n: int(c) for n, c in zip(self.system.input_names, self.counts_array)}

    def reset(self) -> None:
        """Zero the clip counters."""
        self.counts_array[:] = 0

    def evaluate(
        self, inputs: Mapping[str, float] | None = None, /, **kw: float
    ) -> dict[str, float]:
        """Like :meth:`FuzzySystem.evaluate`, counting clipped inputs."""
        x = self.system._input_vector(inputs, kw)
        evaluate_flat(self._f, self._i, x, self._out, self.counts_array, self._ws)
        return dict(zip(self.system._names_out, self._out.tolist()))

    def evaluate_array(self, x: np.ndarray) -> np.ndarray:
        """Fast path: x (n_in,) float64 in input order -> new array (n_out,); no validation."""
        out = np.empty(self.arrays.n_out)
        evaluate_flat(self._f, self._i, x, out, self.counts_array, self._ws)
        return out

    def evaluate_batch(self, X: Any) -> np.ndarray:
        """Like :meth:`FuzzySystem.evaluate_batch`, counting clipped inputs."""
        X = self.system._batch_matrix(X)
        out = np.empty((X.shape[0], self.arrays.n_out))
        batch_flat(self._f, self._i, X, out, self.counts_array)
        return out


def _kind_params(mf: MembershipFunction) -> tuple[int, list[float]]:
    if mf.kind == "gaussian":
        return KIND_GAUSS, [mf.params[0], mf.params[1], 0.0, 0.0]
    return KIND_TRAP, list(mf.trapezoid)


def system_from_spec(spec: Mapping[str, Any], *, name: str = "fuzzy system") -> FuzzySystem:
    """Build a :class:`FuzzySystem` from plain data (e.g. a TOML table)::

        {"inputs":  {"error": {"universe": [-0.5, 0.5], "unit": "m",
                               "terms": {"KL": ["triangular", -0.15, 0, 0.15], ...}}, ...},
         "outputs": {"d_FL": {"universe": [-0.3, 0.3], "unit": "N m", "default": 0.0,
                              "terms": {...}}, ...},
         "rules": ["IF error IS KL AND d_error IS Z THEN d_FL IS Z", ...],
         "defuzz": "centroid", "resolution": 1001}

    Variables keep the order of the mappings.  Optional variable keys: ``unit``, ``label``,
    ``default`` (outputs).  Unknown keys raise UserInputError naming them."""
    if not isinstance(spec, Mapping):
        raise UserInputError("fuzzy system", spec, "a table with inputs, outputs, rules")
    top = {"inputs", "outputs", "rules", "defuzz", "resolution", "gauss_resolution"}
    for k in spec:
        if k not in top:
            raise UserInputError("key", k, "one of " + ", ".join(sorted(top)), where=name)
    for k in ("inputs", "outputs", "rules"):
        if k not in spec:
            raise UserInputError(k, None, f"a {k} table/list", where=name)

    def variables(kind: str) -> list[FuzzyVariable]:
        table = spec[kind]
        if not isinstance(table, Mapping) or not table:
            raise UserInputError(kind, table, "a non-empty table name -> variable", where=name)
        allowed = {"universe", "terms", "unit", "label", "default"}
        out = []
        for vname, v in table.items():
            where = f"{name}, {kind}.{vname}"
            if not isinstance(v, Mapping):
                raise UserInputError(kind + "." + str(vname), v, "a table", where=name)
            for k in v:
                if k not in allowed:
                    raise UserInputError(
                        "key", k, "one of " + ", ".join(sorted(allowed)), where=where
                    )
            for k in ("universe", "terms"):
                if k not in v:
                    raise UserInputError(k, None, "given", where=where)
            out.append(
                FuzzyVariable(
                    str(vname),
                    v["universe"],
                    v["terms"],
                    unit=v.get("unit", ""),
                    default=v.get("default"),
                    label=v.get("label"),
                )
            )
        return out

    rules = spec["rules"]
    kw = {k: spec[k] for k in ("defuzz", "resolution", "gauss_resolution") if k in spec}
    return FuzzySystem(
        tuple(variables("inputs")), tuple(variables("outputs")), rules, name=name, **kw
    )
