"""Fixed-step integrators for the controller states, written as plain arithmetic.

Like the laws, they run on CasADi SX (for the generated step), on SymPy (for the
sampling rules of `design.checks.dt_rules`), on floats, and on any number type
with + - * / (the harness's error-scale type), so the step the C computes and the
step the checks and tests reason about are one definition.
"""

from __future__ import annotations

__all__ = ["METHODS", "euler", "rk4"]


def euler(f, xi, dt):
    """xi + dt f(xi)."""
    k1 = f(xi)
    return tuple(a + dt * b for a, b in zip(xi, k1))


def rk4(f, xi, dt):
    """The classical fourth-order Runge-Kutta step."""
    k1 = f(xi)
    k2 = f(tuple(a + dt / 2 * b for a, b in zip(xi, k1)))
    k3 = f(tuple(a + dt / 2 * b for a, b in zip(xi, k2)))
    k4 = f(tuple(a + dt * b for a, b in zip(xi, k3)))
    return tuple(a + dt / 6 * (b1 + 2 * b2 + 2 * b3 + b4) for a, b1, b2, b3, b4 in zip(xi, k1, k2, k3, k4))


#: name -> integrator(f, xi, dt)
METHODS = {"rk4": rk4, "euler": euler}
