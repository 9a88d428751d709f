"""Laws beyond polynomials: the function table's backends agree, and every such design gets a verdict."""

import math

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from codegen.context import design_ledger
from design import Design, DesignError, Gain
from design import functions as fn
from design.checks.transcendental import is_rational, reduce_identity
from design.ledger import design_claims

a = sp.Symbol("a", real=True)


def _points(name, rng, n=60):
    vals = rng.uniform(-4, 4, n)
    return np.abs(vals) + 1e-3 if name == "sqrt" else vals


@pytest.mark.parametrize("name", sorted(fn.FUNCTIONS))
def test_sympy_casadi_and_floats_agree_at_random_points(name):
    entry, call = fn.FUNCTIONS[name], getattr(fn, name)
    v = ca.SX.sym("v")
    f_ca = ca.Function(name, [v], [call(v)])
    f_sp = sp.lambdify(a, call(a), modules=[{"sign": np.sign}, "mpmath"])
    for x in _points(name, np.random.default_rng(7)):
        want = float(f_sp(float(x)))
        got_ca, got_float = float(f_ca(x)), call(float(x))
        assert isinstance(got_float, float)
        assert math.isclose(got_ca, want, rel_tol=1e-13, abs_tol=1e-300), (name, x, got_ca, want)
        assert math.isclose(got_float, want, rel_tol=1e-13, abs_tol=1e-300), (name, x, got_float, want)
        assert math.isclose(entry.float(float(x)), want, rel_tol=1e-13, abs_tol=1e-300)



@pytest.mark.parametrize("name", sorted(fn.FUNCTIONS))
def test_every_function_runs_on_the_harness_error_scale_type(name):
    from harness.scale import Scaled  # the harness evaluates a law on it for its rounding scales

    call = getattr(fn, name)
    for x in _points(name, np.random.default_rng(11), n=10):
        out = call(Scaled(float(x)))
        assert isinstance(out, Scaled) and out.s >= 0
        assert math.isclose(float(out.v), call(float(x)), rel_tol=1e-15, abs_tol=0.0), (name, x)

def _design(name, u1, V, vdot):
    def control(x, xi, p):
        x1, x2, x3 = x
        return (-p["J23"] * x2 * x3 + u1(x1, p["c"]), -p["J31"] * x1 * x3 - p["c"] * x2)

    return Design(name=name, description="a user law beyond polynomials", xi_names=(), xi0=(), control=control,
                  update=lambda x, xi, p: (), error_names=("x1", "x2"), errors=lambda x, xi, p: (x[0], x[1]),
                  V=V, vdot=vdot, gains=(Gain("c", 2.0),))


Q = "(x1**2 + x2**2)/2"
CASES = {  # name: (u1(x1, c), V, claimed V-dot, expected verdict of vdot)
    "rational": (lambda x, c: -c * x / (1 + x**2), Q, "-c*x1**2/(1+x1**2) - c*x2**2", "holds"),
    "rational-wrong": (lambda x, c: -c * x / (1 + x**2), Q, "-c*x1**2 - c*x2**2", "fails"),
    "tanh": (lambda x, c: -c * fn.tanh(x), Q, "-c*x1*tanh(x1) - c*x2**2", "holds"),
    "tanh-wrong": (lambda x, c: -c * fn.tanh(x), Q, "-c*x1*tanh(2*x1) - c*x2**2", "fails"),
    "atan": (lambda x, c: -c * fn.atan(x), Q, "-c*x1*atan(x1) - c*x2**2", "holds"),
    "exp": (lambda x, c: -c * x * fn.exp(-x**2), Q, "-c*x1**2*exp(-x1**2) - c*x2**2", "holds"),
    "sat": (lambda x, c: -c * fn.sat(x), Q, "-c*x1*sat(x1) - c*x2**2", "holds"),
    "real-power": (lambda x, c: -c * x * (1 + x**2) ** 0.5, Q, "-c*x1**2*(1+x1**2)**0.5 - c*x2**2", "holds"),
    "sqrt-in-V": (lambda x, c: -c * x, "sqrt(1+x1**2) + x2**2/2 - 1", "-c*x1**2/sqrt(1+x1**2) - c*x2**2",
                  "holds"),
    "abs": (lambda x, c: -c * x * fn.abs_(x), Q, "-c*x1**2*abs(x1) - c*x2**2", "holds"),
    "abs-in-V": (lambda x, c: -c * fn.sign(x), "abs(x1) + x2**2/2", "-c - c*x2**2", "holds-if"),
    "sign-in-V": (lambda x, c: -c * x, "sign(x1)*x1**2 + x2**2/2", "-c*x1**2 - c*x2**2", "undecided"),
    "tanh-in-V": (lambda x, c: -c * fn.tanh(x) * (1 - fn.tanh(x)**2), "tanh(x1)**2/2 + x2**2/2",
                  "-c*tanh(x1)**2*(1-tanh(x1)**2)**2 - c*x2**2", "holds"),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_every_non_polynomial_design_gets_a_verdict(name):
    u1, V, vdot, want = CASES[name]
    claims = design_claims(_design(name, u1, V, vdot))
    (req,) = [c for c in claims if c.id == "vdot"]
    assert req.verdict == want, req.evidence
    assert all(c.verdict in ("holds", "fails", "holds-if", "undecided") for c in claims)
    if name == "tanh-wrong":  # refuted at a sampled point: numerical evidence, said so
        assert req.kind == "numerical" and "counterexample" in req.evidence
    if name == "abs-in-V":
        assert req.condition == "x1 != 0"


@pytest.mark.parametrize("name", ["rational-wrong", "sign-in-V"])
def test_generate_refuses_failing_and_undecided_requirements(name):
    u1, V, vdot, _ = CASES[name]
    with pytest.raises(DesignError, match="is not generated"):
        design_ledger(_design(name, u1, V, vdot))


def test_a_law_calling_sympy_functions_is_refused_with_the_way_out():
    with pytest.raises(DesignError, match="design.functions"):
        _design("sympy-tanh", lambda x, c: -c * sp.tanh(x), Q, "-c*x1*tanh(x1) - c*x2**2")


def test_string_v_with_functions_evaluates_on_casadi_and_floats():
    d = _design("tanh-v", CASES["tanh-in-V"][0], *CASES["tanh-in-V"][1:3])
    e = ca.SX.sym("e", 2)
    p = {"c": 2.0}
    f = ca.Function("V", [e], [d.V([e[0], e[1]], p)])
    assert math.isclose(float(f([0.3, 0.4])), math.tanh(0.3) ** 2 / 2 + 0.08, rel_tol=1e-14)
    assert math.isclose(float(d.V([0.3, 0.4], p)), math.tanh(0.3) ** 2 / 2 + 0.08, rel_tol=1e-14)


def test_reduction_knows_roots_and_refuses_what_it_cannot_reduce():
    assert is_rational(a / (1 + a**2)) and not is_rational(sp.sqrt(1 + a**2))
    assert reduce_identity(sp.sqrt(1 + a**2) ** 3, (1 + a**2) * sp.sqrt(1 + a**2)).holds
    r = reduce_identity(sp.sqrt(a) * (a + 1), a ** sp.Rational(3, 2) + sp.sqrt(a))
    assert r.holds and r.domain == ["a > 0"]
    # tanh(2a) = 2 tanh(a)/(1 + tanh(a)^2) is true but not a relation the reduction knows (tanh(2a) and tanh(a) are
    # two symbols): undecided, not "fails". (sin^2 + cos^2 = 1 it knows: tests/test_angles.py.)
    r = reduce_identity(sp.tanh(2 * a), 2 * sp.tanh(a) / (1 + sp.tanh(a) ** 2))
    assert not r.holds and not r.decided and "vanishes" in r.method


def test_evidence_names_symbols_as_the_design_does_and_gives_reasons_in_words():
    """No SymPy Dummy (``_x1``) and no raw SymPy exception (``PolynomialError: ...``) in a verdict's text."""
    import re
    from pathlib import Path

    from design.ledger import decide
    from design.library import builtin
    from design.loader import load_design

    tanh_sat = load_design(str(Path(__file__).parent / "designs" / "tanh_sat_damper.py"))
    claims = design_claims(tanh_sat) + [decide("vdot", builtin("fast-steering"))]
    for c in claims:
        text = " ".join((c.statement, c.condition, c.evidence))
        assert not re.search(r"(?<![\w.])_[A-Za-z]", text), (c.design, c.id, text)
        assert "Error:" not in text and "Error(" not in text, (c.design, c.id, text)
    vdot = next(c for c in claims if c.design == "tanh-sat-damper" and c.id == "vdot")
    assert "tanh(x1)" in vdot.evidence


def test_a_sympy_exception_becomes_a_reason_in_the_designs_names():
    from design.claim import reason

    x1 = sp.Dummy("x1", real=True)  # SymPy's own message, as sp.Poly raised it for the tanh/sat example
    err = sp.PolynomialError(f"{sp.tanh(x1)} contains an element of the set of generators.")
    assert reason(err) == "tanh(x1) is not a polynomial, and this check handles polynomials only"
    assert reason(ValueError(f"no root near {x1}")) == "ValueError: no root near x1"
