"""An estimator feeding a controller, as one value: each part at its own rate, the estimates as the controller's input.

A `Composition` is made of two values, an estimator (`design.estimator.Ekf`) and a controller of
any kind on the same plant, and says how they are wired (python-control's interconnection is the
model): at every gyro sample the estimator takes the measured x and the input applied over the last
sample; every ``every`` gyro samples the controller takes the estimated x, and its run-time vector
gets, in place of the plant's nominal parameters, the parameters the estimates stand for
(``parameters``, plain arithmetic on the estimates, so that SymPy, CasADi and floats all run it),
and the gains that depend on the body and the state (``tuned``: for an NMPC design, its cold
start's guess of the time needed) are set from the estimates too. Nothing else of the controller
changes: its other gains, its rules, its C.

A controller that plans (an NMPC design) keeps a plan made for the body it was given, and its
monitor judges the plan against the first one it made (docs/nmpc.md). When an estimated quantity
named in ``replan_on`` changes sign since the controller's last cold start (for the rigid body
J12 = (j1 - j2)/j3: the sign that decides which way x3 is driven), or moves from its value then by
more than ``replan_change`` of it, the plan and the monitor's yardstick are for another body and are
not kept: the controller is started cold (its ``init``) at that sample, from the new parameters.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca

from .errors import DesignError

__all__ = ["Composition"]


@dataclass(frozen=True)
class Composition:
    """An estimator feeding a controller (see the module's docstring)."""

    name: str
    description: str
    estimator: object  # design.estimator.Ekf
    controller: object  # a controller kind on the same plant (design.spec.Design, design.nmpc.Nmpc)
    parameters: Callable  # (estimates: name -> value) -> the plant's parameters, in the plant's order
    gyro_dt: float = 1e-3  # the estimator's sample [s]: the gyros'
    replan_on: tuple = ()  # estimated quantities whose change of sign starts the controller cold
    replan_change: float = 0.0  # ... or whose relative change since the last cold start exceeds this (0: sign only)
    tuned: Callable | None = None  # (estimates, x, gains: name -> value) -> the controller's gains that follow them

    def __post_init__(self):
        est, ctrl = self.estimator, self.controller
        if est.plant.state_names != ctrl.plant.state_names or est.plant.input_names != ctrl.plant.input_names:
            raise DesignError(f"composition {self.name}: the estimator's plant ({est.plant.name}) and the "
                              f"controller's ({ctrl.plant.name}) differ in their states or inputs")
        if not (math.isfinite(self.gyro_dt) and self.gyro_dt > 0):
            raise DesignError(f"composition {self.name}: gyro_dt must be > 0 s, got {self.gyro_dt}")
        unknown = [n for n in self.replan_on if n not in est.estimated_names]
        if unknown:
            raise DesignError(f"composition {self.name}: replan_on names {', '.join(unknown)}, which the "
                              f"estimator does not estimate ({', '.join(est.estimated_names)})")
        if not (math.isfinite(self.replan_change) and self.replan_change >= 0):
            raise DesignError(f"composition {self.name}: replan_change must be >= 0, got {self.replan_change}")
        sample = self.controller_sample
        if abs(sample / self.gyro_dt - round(sample / self.gyro_dt)) > 1e-9 * (sample / self.gyro_dt):
            raise DesignError(f"composition {self.name}: the controller's sample ({sample:g} s) is not a whole "
                              f"number of gyro samples ({self.gyro_dt:g} s)")
        p = list(est.vector_defaults)
        nominal = dict(zip(est.estimated_names, est.physical(est.nominal(p), p)))
        got = tuple(float(v) for v in self.parameters(nominal))
        want = tuple(float(v) for v in ctrl.plant.numeric_values)
        if len(got) != len(want) or any(abs(a - b) > 1e-9 * max(1.0, abs(b)) for a, b in zip(got, want)):
            raise DesignError(f"composition {self.name}: its parameters of the nominal estimates are {got}, not "
                              f"the plant's {want}: the map from the estimates to the plant is not its inverse")

    # -- what the parts share -----------------------------------------------------------------------

    @property
    def plant(self):
        return self.controller.plant

    @property
    def x0(self) -> tuple:
        return tuple(self.controller.x0)

    @property
    def t_final(self) -> float:
        return float(self.controller.t_final)

    @property
    def controller_sample(self) -> float:
        """The controller's own sample period (an NMPC design's ``sample``); a closed-form law runs at the gyros'."""
        return float(getattr(self.controller, "sample", self.gyro_dt))

    @property
    def every(self) -> int:
        """Gyro samples per controller sample."""
        return int(round(self.controller_sample / self.gyro_dt))

    @property
    def parts(self) -> tuple:
        """The estimator, then the controller."""
        return (self.estimator, self.controller)

    @property
    def precisions(self) -> tuple:
        """The C precisions both parts are validated in (an NMPC controller: double only)."""
        return tuple(r for r in self.estimator.precisions if r in self.controller.precisions)

    def precision_refusal(self, real: str) -> str | None:
        """None when both parts are validated in ``real``, else why not (the part's own reason), in one line."""
        whys = [w for w in (q.precision_refusal(real) for q in self.parts) if w]
        return f"composition {self.name}: {'; '.join(whys)}" if whys else None

    @property
    def watched(self) -> tuple:
        """The positions of ``replan_on`` in the estimator's outputs (x, then the estimated quantities)."""
        names = self.estimator.estimated_names
        return tuple(self.plant.nx + names.index(q) for q in self.replan_on)

    def map_function(self, name: str) -> ca.Function:
        """`controller_vector` as a CasADi Function ``name``: (the estimator's outputs, the controller's run-time
        vector) -> that vector with the plant's parameters and the tuned gains from the estimates."""
        est = self.estimator
        nx = est.plant.nx
        out = ca.SX.sym("out", 2 * est.nz)
        p = ca.SX.sym("p", len(self.controller.vector_names))
        e = {n: out[nx + i] for i, n in enumerate(est.estimated_names)}
        v = self.controller_vector(e, [out[i] for i in range(nx)], [p[i] for i in range(p.numel())])
        return ca.Function(name, [out, p], [ca.vertcat(*v)], ["out", "p"], ["p_next"])

    @property
    def xi_names(self) -> tuple:
        return ()

    @property
    def gains(self) -> tuple:
        """A composition has no gains of its own (``--gains``): its parts run with theirs."""
        return ()

    @property
    def gain_names(self) -> tuple:
        return ()

    @property
    def default_gains(self) -> dict:
        return {}

    def replans(self, now: tuple, then: tuple | None) -> bool:
        """Does the controller start cold, the watched estimates ``now`` against ``then``, their values at its
        last cold start (None: it has not started)?"""
        if then is None:
            return False
        return any((a > 0) != (b > 0) or abs(a - b) > self.replan_change * abs(b) > 0
                   for a, b in zip(now, then))

    def controller_defaults(self, tau_max: float | None = None) -> list:
        """The controller's default run-time vector; a controller with a bound of its own (the gain ``tau_max``,
        a planner's) is told the actuators' ``tau_max`` when there is one."""
        p = list(self.controller.vector_defaults)
        names = self.controller.gain_names
        if tau_max is not None and "tau_max" in names:
            p[len(self.plant.params) + names.index("tau_max")] = float(tau_max)
        return p

    def controller_vector(self, estimates: dict, x, values) -> list:
        """The controller's run-time vector ``values`` with the plant's parameters from ``estimates`` and the gains
        that ``tuned`` sets from them and the estimated ``x`` (plain arithmetic: floats, SymPy or CasADi)."""
        n = len(self.plant.params)
        names = self.controller.gain_names
        gains = dict(zip(names, list(values)[n:]))
        if self.tuned is not None:
            gains.update(self.tuned(estimates, list(x), gains))
        return list(self.parameters(estimates)) + [gains[g] for g in names]
