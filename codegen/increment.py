"""The sample step as an increment: (x, xi, p, dt) -> (tau, delta_xi), for a compensated state commit.

``step`` returns xi_next = xi + delta; the float build cannot add an increment of
1e-12 to an estimate of order 1 (float resolution is 6e-8), so the estimator would not
move. This Function returns delta itself, computed with the same operations: the
integrator (`codegen.discretize`) runs on z = xi_next - xi from z = 0, so each stage
evaluates the update law at ``xi + z``, exactly the ``xi + dt/2 k1`` of the step, and the
last operation, ``xi + delta``, is left to the C API. There the double build adds it
plainly (bit-identical to CasADi's ``xi_next``) and the float build adds it with Kahan's
compensated summation, carrying the rounding error in the state.
"""

from __future__ import annotations

import casadi as ca

from design.discretize import METHODS

from .lowering import FUNCTION_OPTIONS, Lowered, control_tau, param_names, update

__all__ = ["step_increment", "increment_name"]


def _vec(items):
    return ca.vertcat(*items) if items else ca.SX(0, 1)


def increment_name(low: Lowered) -> str:
    return f"{low.prefix}_casadi_step_increment"


def step_increment(low: Lowered) -> ca.Function:
    """The CasADi Function ``<prefix>_casadi_step_increment``: (x, xi, p, dt) -> (tau, delta)."""
    d = low.design
    nx, nxi, names = d.plant.nx, low.nxi, param_names(d)
    X, XI, P, DT = ca.SX.sym("x", nx), ca.SX.sym("xi", nxi), ca.SX.sym("p", len(names)), ca.SX.sym("dt")
    x, xi, p = [X[i] for i in range(nx)], [XI[i] for i in range(nxi)], [P[i] for i in range(len(names))]
    _, tau = control_tau(d, x, xi, p)

    def shifted(z):  # the update law at xi + z; at z = 0 it is the law at xi itself
        return update(d, x, tuple(a if isinstance(b, int) and b == 0 else a + b for a, b in zip(xi, z)), p)

    delta = METHODS[low.method](shifted, (0,) * nxi, DT) if nxi else ()
    return ca.Function(increment_name(low), [X, XI, P, DT], [_vec(tau), _vec(delta)],
                       ["x", "xi", "p", "dt"], ["tau", "delta"], FUNCTION_OPTIONS)
