"""A plant as a value: x' = f(x, p) + G(x, p) u, with its names, units, parameters and rules.

Everything downstream asks the plant: the proofs its symbols and fields, the code
generator its sizes, names, units and validity rules, the harness and the
simulator its dynamics. The drift and the input fields are plain arithmetic on
whatever is passed in (SymPy symbols, CasADi SX, floats), like the laws.

The input map: a design commands the normalised input u; the actuator applies
the physical input ``tau_i = p[gain_i] u_i`` (``tau_i = u_i`` when an input has
no gain). For the rigid body u_i = tau_i / j_i, in rad/s^2, and tau_i in N m.
"""

from __future__ import annotations

import dataclasses
import keyword
import math
from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp

from .errors import ParameterError, PlantError
from .params import Params
from .rules import Rule, check_values

__all__ = ["Derived", "Input", "Parameter", "Plant", "Signal", "exact"]


def exact(values) -> list:
    """Floats as the exact rationals of their shortest decimal form (900.0 -> 900, 0.1 -> 1/10)."""
    return [sp.Rational(repr(float(v))) for v in values]


@dataclass(frozen=True)
class Signal:
    """A state: its name, unit and meaning."""

    name: str
    unit: str
    doc: str = ""


@dataclass(frozen=True)
class Input:
    """An input: the physical input ``name`` [``unit``] = p[``gain``] x the command ``command``.

    ``bound``, if given, is the actuator's limit on the physical input: |tau| <= bound.
    """

    name: str
    unit: str
    command: str
    command_unit: str
    gain: str | None = None
    doc: str = ""
    bound: float | None = None


@dataclass(frozen=True)
class Parameter:
    """A plant parameter: name, default value, unit and meaning."""

    name: str
    default: float
    unit: str
    doc: str = ""


@dataclass(frozen=True)
class Derived:
    """A quantity computed from the parameters, ``value(p)`` as plain arithmetic (e.g. J23 = (j2 - j3)/j1).

    Proofs on a free plant treat it as its own symbol first, so that a verdict
    holds for every value; an identity that needs its definition is then
    decided with the definition substituted.
    """

    name: str
    value: Callable
    doc: str = ""


def _is_name(s) -> bool:
    return isinstance(s, str) and s.isidentifier() and not keyword.iskeyword(s)


@dataclass(frozen=True)
class Plant:
    """A control-affine plant x' = f(x, p) + sum_k G_k(x, p) u_k.

    Parameters
    ----------
    name, description : identifier (letters, digits, '-') and one line of prose.
    states : tuple of `Signal`, the state x in order.
    inputs : tuple of `Input`, the inputs in order.
    params : tuple of `Parameter`, the run-time parameter vector's plant part, in order.
    drift : callable ``(x, p) -> f`` with ``len(states)`` components.
    input_fields : callable ``(x, p) -> (G_1, ..., G_m)``, one column of ``len(states)`` per input.
    derived : tuple of `Derived`, readable by the fields and the laws like parameters.
    rules : tuple of `Rule`, the validity rules of the parameter values (finiteness is implied).
    x0 : a default initial state for simulation.
    values : numeric parameter values, validated here; None leaves the plant free, so that
        proofs hold for every parameter value.
    state_quantity, input_quantity : what x and the physical inputs are, for labels
        ("angular velocity", "torque").
    """

    name: str
    description: str
    states: tuple
    inputs: tuple
    params: tuple
    drift: Callable
    input_fields: Callable
    derived: tuple = ()
    rules: tuple = ()
    x0: tuple | None = None
    values: tuple | None = None
    state_quantity: str = "state"
    input_quantity: str = "input"
    notes: str = ""

    def __post_init__(self):
        _validate(self)

    # --- names and sizes -------------------------------------------------------------
    @property
    def nx(self) -> int:
        return len(self.states)

    @property
    def nu(self) -> int:
        return len(self.inputs)

    @property
    def state_names(self) -> tuple:
        return tuple(s.name for s in self.states)

    @property
    def input_names(self) -> tuple:
        return tuple(i.name for i in self.inputs)

    @property
    def command_names(self) -> tuple:
        return tuple(i.command for i in self.inputs)

    @property
    def param_names(self) -> tuple:
        return tuple(q.name for q in self.params)

    @property
    def derived_names(self) -> tuple:
        return tuple(d.name for d in self.derived)

    @property
    def defaults(self) -> tuple:
        return tuple(q.default for q in self.params)

    @property
    def param_units(self) -> dict:
        return {q.name: q.unit for q in self.params}

    @property
    def bounds(self) -> tuple:
        """The physical input bounds, None where an input is unbounded."""
        return tuple(i.bound for i in self.inputs)

    @property
    def is_symbolic(self) -> bool:
        return self.values is None

    @property
    def numeric_values(self) -> tuple:
        """The parameter values for numerical work: the plant's own, else the defaults."""
        return self.values if self.values is not None else self.defaults

    def state_unit(self, name: str) -> str | None:
        return {s.name: s.unit for s in self.states}.get(name)

    # --- values and rules ------------------------------------------------------------
    def check(self, values) -> tuple:
        """``values`` validated against the finiteness check and every rule; raises `ParameterError`."""
        return check_values(self.param_names, values, self.rules, self.param_units)

    def valid(self, values) -> bool:
        """Whether ``values`` pass `check` (NaN and infinities fail)."""
        try:
            self.check(tuple(float(v) for v in values))
        except ParameterError:
            return False
        return True

    def with_values(self, values) -> Plant:
        """The same plant with numeric parameter values (validated)."""
        return dataclasses.replace(self, values=tuple(values))

    def evaluate(self, base) -> Params:
        """Every parameter and derived quantity by name, from the plant parameters ``base``.

        ``base`` is a mapping by name or a sequence in the order of `params`.
        """
        values = dict(base) if hasattr(base, "keys") else dict(zip(self.param_names, base))
        for d in self.derived:
            values[d.name] = d.value(Params(values, f"plant {self.name!r}: derived {d.name}"))
        return Params(values, f"plant {self.name!r}")

    # --- dynamics and the input map --------------------------------------------------
    def dynamics(self, x, u, p):
        """x' = f(x, p) + sum_k G_k(x, p) u_k, with ``p`` from `evaluate`."""
        f = self.drift(x, p)
        G = self.input_fields(x, p)
        out = []
        for i in range(self.nx):
            acc = f[i]
            for k in range(self.nu):
                acc = acc + G[k][i] * u[k]
            out.append(acc)
        return tuple(out)

    def physical(self, u, p):
        """Physical inputs from commands: tau_k = p[gain_k] u_k."""
        return tuple(p[i.gain] * uk if i.gain else uk for i, uk in zip(self.inputs, u))

    def normalised(self, tau, p):
        """Commands from physical inputs: u_k = tau_k / p[gain_k]."""
        return tuple(tk / p[i.gain] if i.gain else tk for i, tk in zip(self.inputs, tau))

    # --- symbols for proofs ----------------------------------------------------------
    def sympy_params(self) -> tuple[dict, dict]:
        """(params, definitions) for proofs.

        Free plant: each parameter a SymPy symbol (positive or nonnegative where a sign
        rule says so, else real), each derived quantity an independent real symbol, and
        ``definitions`` maps those symbols to their definition in the parameters.
        Numeric plant: the exact rationals of its values, derived computed exactly, and
        no definitions.
        """
        if self.values is not None:
            return dict(self.evaluate(dict(zip(self.param_names, exact(self.values))))), {}
        sign = {r.lhs[0]: r.op for r in self.rules if r.is_sign}
        params = {}
        for n in self.param_names:
            kind = {">": dict(positive=True), ">=": dict(nonnegative=True)}.get(sign.get(n), dict(real=True))
            params[n] = sp.Symbol(n, **kind)
        env = dict(params)  # derived quantities by their definitions, for the next definitions
        definitions = {}
        for d in self.derived:
            sym = sp.Symbol(d.name, real=True)
            definitions[sym] = sp.sympify(d.value(Params(env, f"plant {self.name!r}: derived {d.name}")))
            env[d.name] = definitions[sym]
            params[d.name] = sym
        return params, definitions

    def sympy_states(self) -> tuple:
        return tuple(sp.Symbol(n, real=True) for n in self.state_names)


def _validate(pl: Plant) -> None:
    if not isinstance(pl.name, str) or not pl.name or any(c.isspace() for c in pl.name):
        raise PlantError(f"plant name {pl.name!r} must be a non-empty string without spaces")
    where = f"plant {pl.name!r}"
    for what, items, kind in (("states", pl.states, Signal), ("inputs", pl.inputs, Input),
                              ("params", pl.params, Parameter), ("derived", pl.derived, Derived),
                              ("rules", pl.rules, Rule)):
        if not isinstance(items, tuple) or not all(isinstance(v, kind) for v in items):
            raise PlantError(f"{where}: {what} must be a tuple of {kind.__name__}, got {items!r}")
    if not pl.states:
        raise PlantError(f"{where}: needs at least one state")
    if not pl.inputs:
        raise PlantError(f"{where}: needs at least one input")
    names = pl.state_names + pl.input_names + pl.command_names + pl.param_names + pl.derived_names
    bad = [n for n in names if not _is_name(n)]
    if bad:
        raise PlantError(f"{where}: names must be identifiers, got {bad}")
    clash = sorted({n for n in names if names.count(n) > 1})
    if clash:
        raise PlantError(f"{where}: names used twice: {', '.join(clash)}")
    for i in pl.inputs:
        if i.gain is not None and i.gain not in pl.param_names:
            raise PlantError(f"{where}: input {i.name} has gain {i.gain!r}, not a parameter "
                             f"({', '.join(pl.param_names)})")
        if i.bound is not None and not (isinstance(i.bound, (int, float)) and math.isfinite(i.bound)
                                        and i.bound > 0):
            raise PlantError(f"{where}: input {i.name} bound must be finite and > 0, got {i.bound!r}")
    for r in pl.rules:
        unknown = [n for n in r.names if n not in pl.param_names]
        if unknown:
            raise PlantError(f"{where}: rule {r.text()} names unknown parameter(s) {unknown}")
    if not all(callable(f) for f in (pl.drift, pl.input_fields)):
        raise PlantError(f"{where}: drift and input_fields must be callables (x, p)")
    try:
        check_values(pl.param_names, pl.defaults, pl.rules, pl.param_units)
    except ParameterError as exc:
        raise PlantError(f"{where}: default parameters are invalid: {exc}") from None
    if pl.values is not None:
        values = tuple(pl.values)
        if len(values) != len(pl.params):
            raise ParameterError(f"{where}: needs {len(pl.params)} parameter values "
                                 f"({', '.join(pl.param_names)}), got {len(values)}")
        object.__setattr__(pl, "values", check_values(pl.param_names, values, pl.rules, pl.param_units))
    if pl.x0 is not None and len(pl.x0) != pl.nx:
        raise PlantError(f"{where}: x0 has {len(pl.x0)} components for {pl.nx} states")
    # Evaluate the fields once on symbols: dimensions and the symbols they read.
    x = pl.sympy_states()
    params, _ = pl.sympy_params()
    p = Params(params, where)
    allowed = set(x) | {v for v in params.values() if isinstance(v, sp.Symbol)}
    try:
        f = tuple(pl.drift(x, p))
        G = tuple(tuple(col) for col in pl.input_fields(x, p))
    except (PlantError, ParameterError):
        raise
    except Exception as exc:  # a user's field failing on symbols is a plant error
        raise PlantError(f"{where}: drift or input_fields failed on symbolic input: "
                         f"{type(exc).__name__}: {exc}") from None
    if len(f) != pl.nx:
        raise PlantError(f"{where}: drift has {len(f)} components for {pl.nx} states")
    if len(G) != pl.nu or any(len(col) != pl.nx for col in G):
        raise PlantError(f"{where}: input_fields must give {pl.nu} columns of {pl.nx} components")
    used = set().union(*(sp.sympify(e).free_symbols for e in f + sum(G, ())))
    unknown = sorted(str(s) for s in used - allowed)
    if unknown:
        raise PlantError(f"{where}: drift or input_fields use undeclared symbol(s) {', '.join(unknown)}")
