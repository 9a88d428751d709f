"""An estimator's (`design.estimator.Ekf`) sample as CasADi Functions, and the reference that runs them.

One sample of the filter (the same in the generated C and in `EkfReference`):

- cold (the first sample after init): z = (y, eta_nominal), P = diag(r, ..., r, p0): the first
  estimate of x is the measurement, of each quantity its nominal value (``init``);
- warm: the prediction z- = RK4(z, tau, dt) of the augmented model and P- = A P A' + diag(q) dt
  (A its Jacobian, CasADi's ``jacobian``); one scalar update per measured state (variance r), then
  one pseudo-measurement of each equality of the physical set (its value 0, variance
  ``Projection.variance``, linearised at the current estimate), each update's covariance in Joseph
  form, (I - K h) P (I - K h)' + v K K'; P symmetrised; the estimated quantities projected onto the
  physical set (``step``);
- the outputs: x, theta = s eta (physical units) and the diagonal of P in physical units (``output``).

P is a row-major n x n array in the state; every Function's outputs are dense, with fixed sizes, so the C sizes every
buffer from CasADi's size macros.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["LoweredEkf", "lower_ekf", "EkfReference", "joseph"]


def _vec(items):
    return ca.vertcat(*items)


def joseph(P, z, h, innovation, variance):
    """One scalar update of (z, P) by a measurement with row h, innovation and variance: Joseph form.

    ``P`` and ``h`` are CasADi matrices (n x n, 1 x n), ``z`` a column.
    """
    n = P.shape[0]
    s = ca.mtimes(ca.mtimes(h, P), h.T) + variance
    K = ca.mtimes(P, h.T) / s
    IKH = ca.SX.eye(n) - ca.mtimes(K, h)
    return z + K * innovation, ca.mtimes(ca.mtimes(IKH, P), IKH.T) + variance * ca.mtimes(K, K.T)


@dataclass(frozen=True)
class LoweredEkf:
    """The CasADi Functions of one estimator and the sizes its C API needs."""

    design: object
    prefix: str
    init: ca.Function  # (y, p) -> (z, P)
    step: ca.Function  # (z, P, y, tau, p, dt) -> (z_next, P_next)
    output: ca.Function  # (z, P, p) -> out: x, theta, diag P in physical units
    method: str = "rk4"

    @property
    def functions(self) -> tuple:
        return (self.init, self.step, self.output)

    @property
    def nz(self) -> int:
        return self.design.nz

    @property
    def np(self) -> int:
        return len(self.design.vector_names)

    @property
    def nout(self) -> int:
        return 2 * self.design.nz


def lower_ekf(d, prefix: str | None = None) -> LoweredEkf:
    """Build the Functions ``<prefix>_casadi_{init,step,output}`` of estimator ``d``."""
    prefix = prefix or "rbs_" + d.name.replace("-", "_")
    pl, n, nx = d.plant, d.nz, d.plant.nx
    npar = len(d.vector_names)
    z, Pf, y = ca.SX.sym("z", n), ca.SX.sym("P", n * n), ca.SX.sym("y", nx)
    tau, p, dt = ca.SX.sym("tau", pl.nu), ca.SX.sym("p", npar), ca.SX.sym("dt")
    zs, ps = [z[i] for i in range(n)], [p[i] for i in range(npar)]
    r, q, p0 = d.noise(ps)
    # init
    z0 = _vec([y[i] for i in range(nx)] + d.nominal(ps))
    P0 = ca.diag(_vec([r] * nx + p0))
    init = ca.Function(f"{prefix}_casadi_init", [y, p], [ca.densify(z0), ca.densify(ca.reshape(P0, n * n, 1))],
                       ["y", "p"], ["z", "P"], {"cse": True})
    # step: predict
    zp = _vec(d.discrete(zs, [tau[k] for k in range(pl.nu)], ps, dt))
    A = ca.jacobian(zp, z)
    P = ca.reshape(Pf, n, n).T  # row-major in the state
    P = ca.mtimes(ca.mtimes(A, P), A.T) + ca.diag(_vec(q)) * dt
    zc = zp
    for i in range(nx):  # the gyros, one scalar update each
        h = ca.SX(1, n)
        h[0, i] = 1
        zc, P = joseph(P, zc, h, y[i] - zc[i], r)
    es = ca.SX.sym("e", n - nx)
    eqs = d.constraints([es[i] for i in range(n - nx)])
    for g in eqs:  # the physical set's equalities, as measurements of 0, linearised at the current estimate
        at = ca.Function("g", [es], [g, ca.horzcat(ca.SX(1, nx), ca.jacobian(g, es))])
        value, h = at(zc[nx:])
        zc, P = joseph(P, zc, h, -value, d.projection.variance)
    eta = [zc[i] for i in range(nx, n)]
    P = (P + P.T) / 2
    z_next = _vec([zc[i] for i in range(nx)] + d.project(eta))
    step = ca.Function(f"{prefix}_casadi_step", [z, Pf, y, tau, p, dt],
                       [ca.densify(z_next), ca.densify(ca.reshape(P.T, n * n, 1))],
                       ["z", "P", "y", "tau", "p", "dt"], ["z_next", "P_next"], {"cse": True})
    # output
    Pm = ca.reshape(Pf, n, n)
    s = [1] * nx + d.scales(ps)
    out = [zs[i] for i in range(nx)] + d.physical(zs[nx:], ps) + [Pm[i, i] * s[i] * s[i] for i in range(n)]
    output = ca.Function(f"{prefix}_casadi_output", [z, Pf, p], [ca.densify(_vec(out))], ["z", "P", "p"], ["out"],
                         {"cse": True})
    return LoweredEkf(d, prefix, init, step, output)


class EkfReference:
    """The filter's sample in Python, through CasADi's virtual machine: what the C must reproduce.

    ``state``: a dict with ``z`` (n), ``P`` (n * n, row-major) and ``warm`` (bool), as the C's state struct.
    """

    def __init__(self, low: LoweredEkf):
        self.low = low

    def init(self) -> dict:
        n = self.low.nz
        return {"z": np.zeros(n), "P": np.zeros(n * n), "warm": False}

    def step(self, state: dict, y, tau, p, dt) -> tuple[np.ndarray, dict]:
        """(out, next state): one sample, as the generated C runs it (no checks: the harness's bad inputs
        carry their expected codes)."""
        low = self.low
        if state["warm"]:
            z, P = low.step(state["z"], state["P"], y, tau, p, dt)
        else:
            z, P = low.init(y, p)
        z, P = np.asarray(z.full()).ravel(), np.asarray(P.full()).ravel()
        out = np.asarray(low.output(z, P, p).full()).ravel()
        return out, {"z": z, "P": P, "warm": True}

    def run(self, ys, taus, p, dt) -> tuple[np.ndarray, list]:
        """Outputs and states along measurements ``ys`` and the inputs ``taus`` applied before each (row k:
        the input held over the sample that ended at ys[k]; row 0 is unused)."""
        state, outs, states = self.init(), [], []
        for y, tau in zip(ys, taus):
            out, state = self.step(state, y, tau, p, dt)
            outs.append(out)
            states.append(state)
        return np.array(outs), states
