"""A design as a value: its plant, controller states, laws, Lyapunov function and claims.

A `Design` is a frozen dataclass, validated when it is built: every law is
evaluated once on SymPy symbols, and a wrong dimension, a non-scalar V, a
symbol the design does not declare, or a law that reads a parameter it may not
know raises `DesignError` naming the problem.
"""

from __future__ import annotations

import keyword
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import sympy as sp

from . import functions as _fn
from .errors import DesignError
from .functions import sympy_names
from .kind import PRECISIONS, precision_refusal
from .ledger import CLAIMS
from .params import Params
from .plant import Plant
from .rigid_body import rigid_body
from .symbolic import closed_loop, symbols_for
from .vector import RunTimeVector

#: How lambdify's printed names map onto the dispatching functions of `design.functions`.
_NUMERIC_FUNCTIONS = {"sqrt": _fn.sqrt, "tanh": _fn.tanh, "atan": _fn.atan, "exp": _fn.exp, "Abs": _fn.abs_,
                      "abs": _fn.abs_, "sign": _fn.sign, "sin": _fn.sin, "cos": _fn.cos}

__all__ = ["Design", "Gain", "Params"]


@dataclass(frozen=True)
class Gain:
    """A design gain: a name, its default value, whether it must be > 0, a description and a unit."""

    name: str
    default: float
    positive: bool = True
    doc: str = ""
    unit: str = "1"


def _expression_function(text: str, names: tuple[str, ...], params: tuple[str, ...], what: str):
    """Turn a string such as ``"-k*e1**2"`` into f(e, p), refusing undeclared symbols."""
    local = {n: sp.Symbol(n, real=True) for n in names + params}
    functions = sympy_names()
    clash = sorted(set(local) & set(functions))
    if clash:
        raise DesignError(f"{what}: the names {', '.join(clash)} are functions of design.functions; rename them")
    local.update(functions)
    try:
        expr = sp.parse_expr(text, local_dict=local, evaluate=True)
    except Exception as exc:  # SymPy raises many types for bad text
        raise DesignError(f"{what} = {text!r} is not an expression: {exc}") from None
    if not isinstance(expr, sp.Expr):
        raise DesignError(f"{what} = {text!r} is not a scalar expression")
    unknown = sorted(str(s) for s in expr.free_symbols if str(s) not in local)
    if unknown:
        raise DesignError(
            f"{what} names unknown symbol(s) {', '.join(unknown)} "
            f"(declared: {', '.join(names + params)})"
        )
    syms_e = [local[n] for n in names]
    syms_p = [local[n] for n in params]
    numeric = [_NUMERIC_FUNCTIONS, "math"]

    def evaluate(e, p):
        sub = dict(zip(syms_e, e))
        sub.update({s: p[str(s)] for s in syms_p if s in expr.free_symbols})
        if all(isinstance(v, sp.Basic) or isinstance(v, (int, float)) for v in sub.values()):
            return expr.xreplace({k: sp.sympify(v) for k, v in sub.items()})
        # CasADi or floats: the functions of design.functions dispatch on the argument's type
        return sp.lambdify(list(sub), expr, modules=numeric)(*sub.values())

    evaluate.expression = expr
    return evaluate


@dataclass(frozen=True)
class Design(RunTimeVector):
    """A controller for a plant, with the claims it makes about itself.

    Parameters
    ----------
    name : str
        Identifier, e.g. ``"paper-known"``.
    xi_names, xi0, xi_doc :
        Names, default initial values and meanings of the controller states xi.
    control : callable ``(x, xi, p) -> u``
        The plant's normalised commands u (for the rigid body u = tau / j of eq. (3)).
    update : callable ``(x, xi, p) -> xi_dot``
    error_names, errors : names and map ``(x, xi, p) -> e`` of the error coordinates.
    V, vdot : callables ``(e, p) -> scalar`` or strings in the error names and parameters:
        the Lyapunov function and the V-dot the design claims. V must depend on every
        error coordinate.
    law_params : the plant parameters and derived quantities the laws may read (None: all
        of them); an adaptive design declares none, and a law that reads one is refused.
    gains : tuple of `Gain`.
    claims : ids from the claim registry (`design.ledger.CLAIMS`) the design claims; default
        all. ``vdot``, the requirement, cannot be left out.
    plant : `Plant`; default the rigid body with torques on axes 1 and 2, free, so that the
        proofs hold for every inertia.
    x0 : default initial state (None: the plant's).
    paper : ``"known"``, ``"adaptive"`` or None: the paper's case whose printed claims apply.
    units : (name, unit) pairs for controller states, error coordinates and ``V``; an
        unnamed error coordinate that is a state has its unit, the others the plant's state
        unit when all states share one.
    t_final : default simulation length in seconds, long enough to show the behaviour.
    source : how the user named the design (a file path); set by the loader, not compared.
    """

    name: str
    description: str
    xi_names: tuple
    xi0: tuple
    control: Callable
    update: Callable
    error_names: tuple
    errors: Callable
    V: Callable | str
    vdot: Callable | str
    xi_doc: tuple = ()
    law_params: tuple | None = None
    gains: tuple = ()
    claims: tuple | None = None
    plant: Plant = field(default_factory=rigid_body)
    x0: tuple | None = None
    paper: str | None = None
    notes: str = ""
    units: tuple = ()
    t_final: float = 20.0
    source: str = field(default="", compare=False)

    #: A closed-form law's C is exact in either precision (the harness checks both).
    precisions = PRECISIONS

    def __post_init__(self):
        _validate(self)

    #: its claims' work, the unit of `design.kind.ControllerKind.decide_cost` (about 1 s on one core)
    decide_cost = 1.0

    def decide_claims(self) -> list:
        """Each of ``claims`` decided by its entry of `design.ledger.CLAIMS`, on one closed loop."""
        from .ledger import decide

        try:
            cl = closed_loop(self)
        except Exception:  # each check then says why it cannot decide
            cl = None
        return [decide(cid, self, cl) for cid in self.claims]

    def precision_refusal(self, real: str) -> str | None:
        return precision_refusal(self, real)

    def sampling_rules(self, method: str = "rk4") -> tuple:
        """The rules on dt the sampled loop needs at rest, its controller states advanced by ``method``, derived
        exactly (`design.checks.dt_rules`)."""
        from .checks.dt_rules import known_dt_rules

        return known_dt_rules(self, method).rules

    def symbolic_content(self) -> list:
        """The closed loop, the laws, the error map, V and the claimed V-dot, on symbols."""
        cl = closed_loop(self)
        return [cl.field, cl.u, cl.xi_dot, cl.error_map, cl.V_e, cl.vdot_claimed_e]

    def unit(self, name: str) -> str:
        """The unit of a controller state, an error coordinate or ``V``."""
        given = dict(self.units)
        if name in given:
            return given[name]
        if name == "V":
            units = {self.unit(n) for n in self.error_names}
            return f"({units.pop()})^2" if len(units) == 1 and "1" not in units else "1"
        state = self.plant.state_unit(name)
        if state is not None:
            return state
        common = {s.unit for s in self.plant.states}
        return common.pop() if len(common) == 1 else "1"

    @property
    def param_names(self) -> tuple:
        """Every parameter a design function may read: the plant's, its derived quantities, the gains."""
        return self.plant.param_names + self.plant.derived_names + self.gain_names


#: The controller states the paper's printed derivation reads (design.paper.claims.namespace), per case.
_PAPER_STATES = {"known": ("eta", "theta_tilde"), "adaptive": ("eta", "theta_tilde", "J23_hat", "J31_hat", "J12_hat")}


def _is_finite_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _is_name(s) -> bool:
    return isinstance(s, str) and s.isidentifier() and not keyword.iskeyword(s)


def _validate(d: Design) -> None:
    if not isinstance(d.name, str) or not d.name or any(c.isspace() for c in d.name):
        raise DesignError(f"design name {d.name!r} must be a non-empty string without spaces")
    where = f"design {d.name!r}"
    if not isinstance(d.plant, Plant):
        raise DesignError(f"{where}: plant must be a Plant, got {type(d.plant).__name__}")
    pl = d.plant
    if d.law_params is None:
        object.__setattr__(d, "law_params", pl.param_names + pl.derived_names)
    if d.claims is None:
        object.__setattr__(d, "claims", tuple(cid for cid, c in CLAIMS.items() if c.default))
    if d.x0 is None:
        object.__setattr__(d, "x0", tuple(pl.x0) if pl.x0 is not None else (0.0,) * pl.nx)
    for what, names in (("xi_names", d.xi_names), ("error_names", d.error_names)):
        if not isinstance(names, tuple) or not all(_is_name(n) for n in names):
            raise DesignError(f"{where}: {what} must be a tuple of identifiers, got {names!r}")
    for g in d.gains:
        if not isinstance(g, Gain) or not _is_name(g.name):
            raise DesignError(f"{where}: gains must be Gain values with identifier names, got {g!r}")
        if g.positive and not g.default > 0:
            raise DesignError(f"{where}: gain {g.name} must be > 0, default is {g.default!r}")
    every = pl.state_names + d.xi_names + d.param_names
    clash = sorted({n for n in every if every.count(n) > 1})
    if clash:
        raise DesignError(f"{where}: names used twice: {', '.join(clash)}")
    clash = sorted(set(d.error_names) & set(d.param_names))
    if clash:
        raise DesignError(f"{where}: error names clash with parameters: {', '.join(clash)}")
    if len(set(d.error_names)) != len(d.error_names):
        raise DesignError(f"{where}: error names repeat: {d.error_names}")
    if not d.error_names:
        raise DesignError(f"{where}: needs at least one error coordinate")
    if len(d.xi0) != len(d.xi_names):
        raise DesignError(f"{where}: xi0 has {len(d.xi0)} values for {len(d.xi_names)} controller states")
    if d.xi_doc and len(d.xi_doc) != len(d.xi_names):
        raise DesignError(f"{where}: xi_doc has {len(d.xi_doc)} entries for {len(d.xi_names)} controller states")
    if len(d.x0) != pl.nx:
        raise DesignError(f"{where}: x0 must have {pl.nx} components, got {len(d.x0)}")
    for what, values in (("x0", d.x0), ("xi0", d.xi0)):
        if isinstance(values, str) or not all(_is_finite_number(v) for v in values):
            raise DesignError(f"{where}: {what} must be finite numbers, got {values!r}")
    bad = [c for c in d.claims if c not in CLAIMS]
    if bad:
        raise DesignError(f"{where}: unknown claim id(s) {bad}; a design claims from {list(CLAIMS)}")
    if "vdot" not in d.claims:
        raise DesignError(f"{where}: claims must include 'vdot', the requirement: the V-dot identity is what "
                          "`generate` relies on, and cannot be switched off")
    bad = [n for n in d.law_params if n not in pl.param_names + pl.derived_names]
    if bad:
        raise DesignError(f"{where}: law_params may name only the plant's parameters and derived quantities "
                          f"({', '.join(pl.param_names + pl.derived_names)}), got {bad}")
    bad = [n for n, _ in d.units if n not in d.xi_names + d.error_names + ("V",)]
    if bad:
        raise DesignError(f"{where}: units name unknown signals {bad}")
    if not (isinstance(d.t_final, (int, float)) and d.t_final > 0):
        raise DesignError(f"{where}: t_final must be > 0 s, got {d.t_final!r}")
    if d.paper not in (None, "known", "adaptive"):
        raise DesignError(f"{where}: paper must be 'known', 'adaptive' or None, got {d.paper!r}")
    if d.paper and pl.name != "rigid-body-2":
        raise DesignError(f"{where}: the paper's claims are about the rigid body with two torques, "
                          f"not plant {pl.name!r}")
    if d.paper and tuple(d.xi_names) != _PAPER_STATES[d.paper]:
        raise DesignError(f"{where}: paper={d.paper!r} checks the paper's printed derivation, which reads the "
                          f"controller states {_PAPER_STATES[d.paper]}; this design has {tuple(d.xi_names)}")
    params = d.param_names
    for attr in ("V", "vdot"):
        value = getattr(d, attr)
        if isinstance(value, str):
            object.__setattr__(
                d, attr, _expression_function(value, d.error_names, params, f"{where}: {attr}")
            )
        elif not callable(value):
            raise DesignError(f"{where}: {attr} must be a callable (e, p) or an expression string")
    for attr in ("control", "update", "errors"):
        if not callable(getattr(d, attr)):
            raise DesignError(f"{where}: {attr} must be a callable (x, xi, p)")
    # Evaluate every function once on symbols: dimensions, scalars, symbols used.
    s = symbols_for(d)
    law_p = Params(s.law_params, f"{where}: control/update law")
    all_p = Params(s.params, where)
    checks = (
        ("control", lambda: d.control(s.x, s.xi, law_p), pl.nu),
        ("update", lambda: d.update(s.x, s.xi, law_p), len(d.xi_names)),
        ("errors", lambda: d.errors(s.x, s.xi, all_p), len(d.error_names)),
    )
    for what, call, n in checks:
        out = _call(where, what, call)
        if not isinstance(out, (tuple, list)) or len(out) != n:
            got = len(out) if isinstance(out, (tuple, list)) else type(out).__name__
            raise DesignError(f"{where}: {what} must return {n} components, got {got}")
        _check_symbols(where, what, out, s.allowed)
    for what, fn in (("V", d.V), ("vdot", d.vdot)):
        out = _call(where, what, lambda fn=fn: fn(s.e, all_p))
        if isinstance(out, (tuple, list, sp.MatrixBase)):
            raise DesignError(f"{where}: {what} must be a scalar, got a sequence of {len(out)}")
        _check_symbols(where, what, [out], s.allowed_e)
        if what == "V":
            _check_not_vacuous(where, sp.sympify(out), s.e)
    _check_plain_arithmetic(d, where)


def _check_plain_arithmetic(d, where):
    """A law that calls SymPy's functions (sympy.tanh) builds SymPy objects from floats and NaN from CasADi.

    Evaluated once on floats at the plant's values and the default gains: a SymPy object in the result
    means the law is not plain arithmetic, and generated code and simulations would be wrong.
    """
    pl = d.plant
    try:
        every = dict(pl.evaluate(pl.numeric_values))
    except Exception:  # a plant whose derived quantities fail at its defaults is checked elsewhere
        return
    every.update(d.default_gains)
    law = Params({n: every[n] for n in d.law_params + d.gain_names}, f"{where}: control/update law")
    x = [0.3 + 0.1 * i for i in range(pl.nx)]
    xi = [0.2 + 0.1 * i for i in range(len(d.xi_names))]
    for what, call in (("control", lambda: d.control(x, xi, law)), ("update", lambda: d.update(x, xi, law))):
        try:
            out = call()
        except Exception:  # a domain error at this point is not what this check is about
            continue
        if any(isinstance(v, sp.Basic) for v in out):
            raise DesignError(f"{where}: {what} returns SymPy objects for float input: it calls SymPy "
                              "functions (sympy.tanh, sympy.sqrt, ...), which CasADi cannot evaluate; "
                              "use the functions of design.functions (" + ", ".join(_fn.FUNCTIONS) + ")")


def _check_not_vacuous(where, V, e):
    """A V that is identically zero, or ignores an error coordinate, proves nothing about it."""
    if sp.expand(V) == 0:
        raise DesignError(f"{where}: V is identically zero: a vacuous Lyapunov function proves nothing")
    missing = [v.name for v in e if not V.has(v)]
    if missing:
        raise DesignError(f"{where}: V does not depend on the error coordinate(s) {', '.join(missing)}: "
                          "a Lyapunov function must weigh every error coordinate")


def _call(where, what, thunk):
    try:
        return thunk()
    except DesignError:
        raise
    except Exception as exc:  # a user's law failing on symbols is a design error
        raise DesignError(f"{where}: {what} failed on symbolic input: {type(exc).__name__}: {exc}") from None


def _check_symbols(where, what, exprs, allowed):
    used = set()
    for e in exprs:
        try:
            used |= sp.sympify(e).free_symbols
        except (sp.SympifyError, TypeError):
            raise DesignError(f"{where}: {what} returned {e!r}, not an expression") from None
    unknown = sorted(str(u) for u in used - allowed)
    if unknown:
        raise DesignError(f"{where}: {what} uses undeclared symbol(s) {', '.join(unknown)}")
