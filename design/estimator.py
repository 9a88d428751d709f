"""A state and parameter estimator as a value: an extended Kalman filter on the plant's own model.

The filter's state is z = (x, eta): the plant's states and the quantities it identifies,
each of the latter in its own scale (eta_i = theta_i / s_i, s_i its nominal value for an
input gain, 1 for a coupling), so that every entry of the covariance has the same order
in float. The model, written once as plain arithmetic (`Ekf.model`), is the plant's
dynamics with the estimated quantities in place of the values they stand for:

    x' = f(x, q) + sum_k G_k(x, q) u_k,    u_k = theta_k tau_k (an estimated input gain) or tau_k / p[gain_k],
    eta' = 0 (a random walk: its process noise is a run-time variance),

where q is the plant's parameters at their run-time (nominal) values with every
estimated parameter or derived quantity replaced by its estimate. The step is
discrete: the model's RK4 over the sample dt (a run-time input) with the inputs held,
its Jacobian for the covariance, one scalar update per measured state (gyros measure x,
each with variance r), one pseudo-measurement of each equality of the physical set
(`Projection.constraints`, variance `Projection.variance`), every covariance update in
Joseph form and symmetrised, then the estimates projected onto the physical set.
`design.ekf` builds the CasADi Functions; `design.estimator_claims` decides the claims.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from .errors import DesignError
from .kind import PRECISIONS, precision_refusal
from .params import Params
from .plant import Plant
from .rigid_body import rigid_body
from .spec import Gain
from .vector import RunTimeVector

__all__ = ["Ekf", "Estimated", "Projection", "Trial", "ESTIMATOR_CLAIMS", "INPUTS"]

#: The claims an estimator makes (design.estimator_claims decides them); ``observability`` is the requirement.
ESTIMATOR_CLAIMS = ("observability", "estimator-consistency")
#: What the step's input vector holds: the physical inputs (torques, N m) or the normalised commands u.
INPUTS = ("physical", "commands")


@dataclass(frozen=True)
class Estimated:
    """One quantity the filter identifies.

    ``value(p)``: its true value from the plant's parameters (``p`` from `design.plant.Plant.evaluate`);
    the name of a plant parameter or derived quantity replaces it in the model, and ``input`` (an input's
    name) makes it that input's gain instead (u_k = theta tau_k). ``scaled``: the filter keeps theta divided
    by its nominal value. ``q`` and ``p0``: the names of its gains (random-walk variance per second, initial
    variance, both in the filter's scale).
    """

    name: str
    value: Callable
    text: str
    unit: str
    q: str
    p0: str
    input: str | None = None
    scaled: bool = False
    doc: str = ""


@dataclass(frozen=True)
class Projection:
    """The physical set of the estimates, as plain arithmetic on a mapping name -> filter value.

    ``constraints(e)``: the equalities (expressions = 0) the set holds, each also a pseudo-measurement
    of variance ``variance``; ``project(e)``: the mapping moved into the set (every inequality and
    equality), idempotent on it; ``text``: the set in words.
    """

    text: str
    constraints: Callable
    project: Callable
    variance: float = 1e-8


@dataclass(frozen=True)
class Trial:
    """The world the claim ``estimator-consistency`` runs the filter in (the truth, not the filter's model).

    ``runs`` Monte Carlo runs of ``duration`` s at the filter's sample; gyros with white noise of
    ``gyro_sigma``; the true quantities drawn from the filter's prior (its nominal values and initial
    variances) and projected onto the physical set; the inputs ``amplitude`` sin(2 pi t / period_k)
    (a different period per input), from x0 = the plant's x0.
    """

    runs: int = 24
    duration: float = 3.0
    gyro_sigma: float = 1e-3
    amplitude: float = 20.0
    periods: tuple = (1.3, 0.7, 1.9)
    seed: int = 1
    #: the fraction of checked times whose mean NEES must lie in its two-sided 95% band
    inside: float = 0.9
    #: NEES checked every this many samples (and at the first)
    every: int = 10


@dataclass(frozen=True)
class Ekf(RunTimeVector):
    """An extended Kalman filter of the plant's state and of the quantities ``estimated``.

    Parameters
    ----------
    name, description : identifier and one line.
    estimated : the `Estimated` quantities, in the filter's order after the plant's states.
    gains : run-time variances: ``r`` (each measured state's), ``q_x`` (process noise of x per second), and
        each estimated quantity's ``q`` and ``p0``; every one a positive `Gain`.
    projection : the physical set of the estimates (`Projection`).
    inputs : ``"physical"`` (the step takes the applied inputs, tau in N m) or ``"commands"`` (u).
    sample : the sample the design is run at in the harness and the claims, s.
    trial : the world of the consistency claim (`Trial`).
    claims : ids from `ESTIMATOR_CLAIMS` (None: both).
    precisions : the C builds it is validated in.
    """

    name: str
    description: str
    estimated: tuple
    gains: tuple
    projection: Projection
    plant: Plant = field(default_factory=rigid_body)
    inputs: str = "physical"
    sample: float = 1e-3
    trial: Trial = field(default_factory=Trial)
    claims: tuple | None = None
    precisions: tuple = PRECISIONS
    notes: str = ""
    source: str = field(default="", compare=False)

    #: What the CLI, the ledger and the code generator ask of every design.
    paper = None
    xi_names = ()

    def __post_init__(self):
        _validate(self)

    #: its claims' work against a closed-form design's (about 1), to start the longest first: its campaigns of
    #: filter runs (ekf-rigid-body: 2.9 s measured, against 1.0 s for smooth-steering)
    decide_cost = 3.0

    def decide_claims(self) -> list:
        from .estimator_claims import estimator_claims

        return estimator_claims(self)

    def precision_refusal(self, real: str) -> str | None:
        return precision_refusal(self, real)

    def symbolic_content(self) -> list:
        """The model's x' and the constraints on symbols, the projection's map, and each quantity's value."""
        import sympy as sp

        pl = self.plant
        x = list(pl.sympy_states())
        tau = [sp.Symbol(f"tau_{k}", real=True) for k in range(pl.nu)]
        e = [sp.Symbol(f"eta_{q.name}", real=True) for q in self.estimated]
        p = [sp.Symbol(n, positive=True) for n in self.vector_names]
        named = dict(zip(self.estimated_names, e))
        base = pl.evaluate(dict(zip(pl.param_names, p[:len(pl.params)])))
        return [self.model(x, tau, e, p), list(self.projection.constraints(named)),
                list(self.projection.project(named).values()), [q.value(base) for q in self.estimated]]

    # -- names and sizes ---------------------------------------------------------------------------
    @property
    def estimated_names(self) -> tuple:
        return tuple(q.name for q in self.estimated)

    @property
    def nx(self) -> int:
        return self.plant.nx

    @property
    def nz(self) -> int:
        """The filter's state: the plant's states, then the estimated quantities."""
        return self.plant.nx + len(self.estimated)

    @property
    def state_names(self) -> tuple:
        return self.plant.state_names + self.estimated_names

    @property
    def param_names(self) -> tuple:
        return self.vector_names

    # -- the model, as plain arithmetic on x, tau, eta and the run-time vector p -----------------
    def _split(self, p):
        n = len(self.plant.params)
        return self.plant.evaluate(dict(zip(self.plant.param_names, p[:n]))), dict(zip(self.gain_names, p[n:]))

    def scales(self, p) -> list:
        """s_i of each estimated quantity: its nominal value (from p's plant parameters) when scaled, else 1."""
        base, _ = self._split(p)
        return [q.value(base) if q.scaled else 1 for q in self.estimated]

    def nominal(self, p) -> list:
        """The filter's nominal eta: each quantity's value on the nominal plant, in its scale (1 when scaled)."""
        base, _ = self._split(p)
        return [1 if q.scaled else q.value(base) for q in self.estimated]

    def physical(self, eta, p) -> list:
        """theta_i = s_i eta_i."""
        return [s * v for s, v in zip(self.scales(p), eta)]

    def model(self, x, tau, eta, p) -> list:
        """x' of the plant with the estimates theta = s eta in place of the values they stand for."""
        pl = self.plant
        base, _ = self._split(p)
        theta = dict(zip(self.estimated_names, self.physical(eta, p)))
        own = {n: theta[n] for n in pl.param_names if n in theta}
        values = dict(pl.evaluate({**{n: base[n] for n in pl.param_names}, **own}))
        values.update({n: theta[n] for n in pl.derived_names if n in theta})
        q = Params(values, f"estimator {self.name!r}")
        gains = {e.input: theta[e.name] for e in self.estimated if e.input}
        if self.inputs == "commands":
            u = list(tau)
        else:
            u = [gains[i.name] * t if i.name in gains else (t / q[i.gain] if i.gain else t)
                 for i, t in zip(pl.inputs, tau)]
        return list(pl.dynamics(list(x), u, q))

    def augmented(self, z, tau, p) -> list:
        """z' = (x', 0): the estimated quantities as constants (random walks in the filter)."""
        nx = self.plant.nx
        return self.model(z[:nx], tau, z[nx:], p) + [0 * v for v in z[nx:]]

    def discrete(self, z, tau, p, dt) -> list:
        """One RK4 step of dt of the augmented model with tau held: the filter's prediction."""
        k1 = self.augmented(z, tau, p)
        k2 = self.augmented([a + dt / 2 * b for a, b in zip(z, k1)], tau, p)
        k3 = self.augmented([a + dt / 2 * b for a, b in zip(z, k2)], tau, p)
        k4 = self.augmented([a + dt * b for a, b in zip(z, k3)], tau, p)
        return [a + dt / 6 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(z, k1, k2, k3, k4)]

    def noise(self, p) -> tuple:
        """(r, q, p0): the measurement variance, the process variances per second of z, the initial variances of
        the estimated quantities (the states' initial variance is r: the first estimate is the measurement)."""
        _, g = self._split(p)
        q = [g["q_x"]] * self.plant.nx + [g[e.q] for e in self.estimated]
        return g["r"], q, [g[e.p0] for e in self.estimated]

    def project(self, eta) -> list:
        named = self.projection.project(dict(zip(self.estimated_names, eta)))
        return [named[n] for n in self.estimated_names]

    def constraints(self, eta) -> list:
        return list(self.projection.constraints(dict(zip(self.estimated_names, eta))))


_NOISE_GAINS = ("r", "q_x")


def _validate(d: Ekf) -> None:
    where = f"estimator {d.name!r}"
    if not isinstance(d.name, str) or not d.name or any(c.isspace() for c in d.name):
        raise DesignError(f"design name {d.name!r} must be a non-empty string without spaces")
    if not isinstance(d.plant, Plant):
        raise DesignError(f"{where}: plant must be a Plant, got {type(d.plant).__name__}")
    if not d.estimated or not all(isinstance(e, Estimated) for e in d.estimated):
        raise DesignError(f"{where}: estimated must be a non-empty tuple of Estimated")
    names = d.estimated_names
    taken = set(d.plant.state_names)
    bad = [n for n in names if not n.isidentifier() or n in taken or names.count(n) > 1]
    if bad:
        raise DesignError(f"{where}: estimated names must be identifiers, distinct and not a state's, got {bad}")
    inputs = set(d.plant.input_names)
    for e in d.estimated:
        if e.input is not None and e.input not in inputs:
            raise DesignError(f"{where}: {e.name} is the gain of input {e.input!r}, not one of {sorted(inputs)}")
        if e.input is None and e.name not in d.plant.param_names + d.plant.derived_names:
            raise DesignError(f"{where}: {e.name} is neither an input's gain nor a parameter or derived quantity "
                              f"of plant {d.plant.name!r} ({', '.join(d.plant.param_names + d.plant.derived_names)})")
    if d.inputs not in INPUTS:
        raise DesignError(f"{where}: inputs must be one of {INPUTS}, got {d.inputs!r}")
    need = set(_NOISE_GAINS) | {e.q for e in d.estimated} | {e.p0 for e in d.estimated}
    have = [g.name for g in d.gains]
    if set(have) != need or len(have) != len(need):
        raise DesignError(f"{where}: an estimator has the gains {sorted(need)} (variances), got {sorted(have)}")
    for g in d.gains:
        if not (isinstance(g, Gain) and g.positive and g.default > 0):
            raise DesignError(f"{where}: gain {g!r} must be a positive Gain with a default > 0 (a variance)")
    if not isinstance(d.projection, Projection):
        raise DesignError(f"{where}: projection must be a design.estimator.Projection")
    if not (isinstance(d.sample, (int, float)) and math.isfinite(d.sample) and d.sample > 0):
        raise DesignError(f"{where}: sample must be finite and > 0, got {d.sample!r}")
    if not isinstance(d.trial, Trial):
        raise DesignError(f"{where}: trial must be a design.estimator.Trial")
    if d.claims is None:
        object.__setattr__(d, "claims", ESTIMATOR_CLAIMS)
    if "observability" not in d.claims or any(c not in ESTIMATOR_CLAIMS for c in d.claims):
        raise DesignError(f"{where}: an estimator claims from {list(ESTIMATOR_CLAIMS)}, with 'observability' "
                          f"(the requirement); got {list(d.claims)}")
    if not d.precisions or any(r not in PRECISIONS for r in d.precisions):
        raise DesignError(f"{where}: precisions must name 'double' and/or 'float', got {d.precisions!r}")
