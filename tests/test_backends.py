"""Every function of every design, evaluated as SymPy, CasADi SX and plain floats, agrees.

The laws are written once as plain arithmetic; this is the test that the one
definition really means the same thing on each backend.
"""

import casadi as ca
import numpy as np
import sympy as sp

from design.spec import Params
from design.symbolic import closed_loop

N_POINTS = 120
RTOL = 1e-12


def _random_inputs(design, rng):
    mag = 10.0 ** rng.uniform(-3, 2, size=3 + len(design.xi_names))
    vals = mag * rng.choice([-1.0, 1.0], size=mag.size)
    x, xi = vals[:3], vals[3:]
    params = {"j1": 900.0, "j2": 800.0, "j3": 600.0}
    params.update(dict(zip(("J23", "J31", "J12"), rng.uniform(0.05, 1.0, 3) * rng.choice([-1, 1], 3))))
    params.update({g.name: rng.uniform(0.1, 10.0) for g in design.gains})
    return x, xi, params


def _functions(design):
    """name -> (callable(x, xi, p), output length)."""
    return {
        "control": lambda x, xi, p: design.control(x, xi, p),
        "update": lambda x, xi, p: design.update(x, xi, p),
        "errors": lambda x, xi, p: design.errors(x, xi, p),
        "V": lambda x, xi, p: (design.V(design.errors(x, xi, p), p),),
        "vdot": lambda x, xi, p: (design.vdot(design.errors(x, xi, p), p),),
    }


def test_sympy_casadi_and_floats_agree(any_design):
    d = any_design
    cl = closed_loop(d)
    s = cl.s
    rng = np.random.default_rng(1234)
    names = list(s.params)
    psyms_sp = [sp.Symbol(f"p_{n}", real=True) for n in names]
    pmap_sp = Params(dict(zip(names, psyms_sp)))
    X = ca.SX.sym("x", 3)
    XI = ca.SX.sym("xi", len(d.xi_names))
    P = ca.SX.sym("p", len(names))
    pmap_ca = Params({n: P[i] for i, n in enumerate(names)})
    xs_ca = [X[i] for i in range(3)]
    xis_ca = [XI[i] for i in range(len(d.xi_names))]
    for fname, fn in _functions(d).items():
        exprs = [sp.sympify(v) for v in fn(s.x, s.xi, pmap_sp)]
        if not exprs:
            continue
        f_sp = sp.lambdify(list(s.x) + list(s.xi) + psyms_sp, exprs, modules="math")
        f_ca = ca.Function(fname, [X, XI, P], [ca.vertcat(*fn(xs_ca, xis_ca, pmap_ca))])
        for _ in range(N_POINTS):
            x, xi, params = _random_inputs(d, rng)
            pv = [params[n] for n in names]
            a = np.array(f_sp(*x, *xi, *pv), dtype=float)
            b = np.array(f_ca(x, xi, pv)).ravel()
            c = np.array(fn(list(x), list(xi), Params(params)), dtype=float)
            scale = np.maximum(np.abs(a), 1e-300)
            assert np.all(np.abs(a - b) <= RTOL * scale + 1e-300), (fname, x, xi, a, b)
            assert np.all(np.abs(a - c) <= RTOL * scale + 1e-300), (fname, x, xi, a, c)

