"""Angles in laws and plants (issue 20 §1): sin and cos in design.functions, on every backend, exact in V-dot
identities (s^2 + c^2 = 1), enclosed by the interval checks, and a user plant with an angle through every command."""

from __future__ import annotations

import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from design.checks.intervals import enclosure
from design.checks.transcendental import reduce_identity
from design.functions import atan2, cos, sin
from harness.scale import Scaled
from rbsteer.cli import main

PENDULUM = str(Path(__file__).resolve().parent / "plants" / "pendulum.py")
x, y = sp.symbols("x y", real=True)


def test_sin_and_cos_on_every_backend():
    assert sin(x) == sp.sin(x) and cos(x) == sp.cos(x)
    v = ca.SX.sym("v")
    assert float(ca.Function("f", [v], [sin(v) + cos(v)])(0.3)) == pytest.approx(math.sin(0.3) + math.cos(0.3), 1e-15)
    assert sin(0.3) == math.sin(0.3) and cos(0.3) == math.cos(0.3)
    s = sin(Scaled(np.array([0.3, 2.0])))
    assert np.allclose(s.v, np.sin([0.3, 2.0])) and np.all(s.s >= np.abs(s.v))


@pytest.mark.parametrize("lhs, rhs", [
    (sp.sin(x) ** 2 + sp.cos(x) ** 2, 1),
    (sp.cos(x) ** 4, (1 - sp.sin(x) ** 2) ** 2),
    (sp.sin(x) ** 3 * sp.cos(x) + sp.sin(x) * sp.cos(x) ** 3, sp.sin(x) * sp.cos(x)),
    (sp.sin(2 * x), 2 * sp.sin(x) * sp.cos(x)),
    (sp.cos(x + y), sp.cos(x) * sp.cos(y) - sp.sin(x) * sp.sin(y)),
    (sp.diff(1 - sp.cos(x) ** 3, x), 3 * sp.cos(x) ** 2 * sp.sin(x)),
])
def test_identities_with_angles_are_proved_exactly(lhs, rhs):
    r = reduce_identity(lhs, rhs)
    assert r.holds and r.decided and r.method.startswith("exact"), r.method


@pytest.mark.parametrize("lhs, rhs", [(sp.sin(x) ** 2, sp.cos(x) ** 2), (sp.sin(2 * x), sp.sin(x) * sp.cos(x))])
def test_a_false_one_has_a_counterexample(lhs, rhs):
    r = reduce_identity(lhs, rhs)
    assert not r.holds and r.decided and r.counterexample is not None, r.method


def test_the_enclosure_of_sin_and_cos_holds_their_range():
    """Against 40-digit values (mpmath), with no slack: points (cos at -pi/2 as a float, large arguments), random
    boxes (the sampled extremes, a crest or a trough inside), [-1, 1] where crests cannot be placed in floats, NaN
    for an undefined argument (as sqrt of a negative gives)."""
    import mpmath

    mpmath.mp.dps = 40
    rng = np.random.default_rng(0)
    def product(v):
        return mpmath.sin(2 * v) * mpmath.cos(v)

    for f, exact in ((sp.sin(x), mpmath.sin), (sp.cos(x), mpmath.cos), (sp.sin(2 * x) * sp.cos(x), product)):
        pts = np.concatenate([rng.uniform(-20, 20, 300), [-np.pi / 2, np.pi / 2, np.pi, 30.0, 100.0, 1e6]])
        lo = np.concatenate([pts, rng.uniform(-1e3, 1e3, 300)])
        hi = lo + np.concatenate([np.zeros(pts.size), rng.uniform(0, 3, 300)])
        got_lo, got_hi = enclosure(f, [x], lo[:, None], hi[:, None])
        for i in range(lo.size):
            vals = [exact(mpmath.mpf(float(v))) for v in np.linspace(lo[i], hi[i], 40)]
            assert mpmath.mpf(float(got_lo[i])) <= min(vals) and max(vals) <= mpmath.mpf(float(got_hi[i])), (f, i)
    crest_lo, crest_hi = enclosure(sp.sin(x), [x], np.array([[1.0]]), np.array([[2.0]]))  # pi/2 inside: exactly 1
    assert crest_hi[0] == 1.0 and crest_lo[0] <= math.sin(1.0)
    far = enclosure(sp.sin(x), [x], np.array([[49328911579.68561]]), np.array([[49328911579.685616]]))
    assert (far[0][0], far[1][0]) == (-1.0, 1.0)  # a crest lies inside; floats cannot place it
    undefined = enclosure(sp.sin(sp.sqrt(x)), [x], np.array([[-2.0]]), np.array([[-1.0]]))
    assert np.isnan(undefined[0][0]) and np.isnan(undefined[1][0])


def test_a_pendulum_is_proved_by_every_claim():
    from design.loader import load_design

    got = {c.id: c.verdict for c in load_design(PENDULUM).decide_claims()}
    assert got == {"vdot": "holds", "v-positive": "holds", "convergence": "holds", "larc": "holds",
                   "saturation-region": "holds", "sampled": "holds"}


@pytest.mark.c
def test_a_pendulum_through_generate_harness_and_simulate(tmp_path, capsys):
    assert main(["generate", "--design", PENDULUM, "--out", str(tmp_path / "c")]) == 0
    assert "RBSTEER_MATH(sin)(" in (tmp_path / "c" / "rbs_pendulum_to_bottom_casadi.c").read_text()  # sinf in float
    assert main(["harness", "--design", PENDULUM, "--real", "double", "--real", "float"]) == 0
    assert main(["simulate", "--design", PENDULUM]) == 0
    out = capsys.readouterr().out
    assert "0 failed" in out and "|x| < 0.001 from then to the end" in out


@pytest.mark.c
def test_a_pendulum_on_the_cortex_m4f():
    """Its float build on QEMU against Python and the host (newlib's sinf is not glibc's: the harness's stated
    ulps where a library function is called)."""
    from design.loader import load_design
    from harness.target import missing_tools, run_target_harness

    if missing_tools():
        pytest.skip(f"on-target runs need {', '.join(missing_tools())}")
    res = run_target_harness(load_design(PENDULUM), "cortex-m4f")
    assert res.ok, "\n".join(m.output for m in res.modes)


def test_atan2_on_every_backend_and_in_a_string():
    from design.functions import sympy_names

    assert atan2(y, x) == sp.atan2(y, x) and sympy_names()["atan2"] is sp.atan2
    a, b = ca.SX.sym("a"), ca.SX.sym("b")
    assert float(ca.Function("f", [a, b], [atan2(a, b)])(1.0, -2.0)) == math.atan2(1.0, -2.0)
    assert atan2(1.0, -2.0) == math.atan2(1.0, -2.0)
    s = atan2(Scaled(np.array([1.0, -1e-3])), np.array([-2.0, 1.0]))
    assert np.allclose(s.v, np.arctan2([1.0, -1e-3], [-2.0, 1.0])) and np.all(s.s >= np.abs(s.v))
    assert atan2(0.5, Scaled(2.0)).v == math.atan2(0.5, 2.0)
    # the propagated part: |y| s_x / (x^2 + y^2) for an exact y, plus the result's own rounding
    r = atan2(Scaled(1.0, 0.0), Scaled(2.0, 1.0))
    assert r.s == pytest.approx(1.0 / 5.0 + math.atan2(1.0, 2.0), rel=1e-15)
    tiny = atan2(Scaled(np.array([1e-200, 0.0, 0.0])), np.array([1e-200, 0.0, 1.0]))  # no underflow, no NaN
    assert np.allclose(tiny.s, [1.0 + math.pi / 4, 0.0, 0.0])
    assert atan2(Scaled(0.0, 1e-3), 0.0).s == np.inf  # the jump at the origin: no bound


@pytest.mark.parametrize("lhs, rhs, holds", [
    # the angle of a point turning at unit rate (x' = -y, y' = x) grows at unit rate, away from the origin
    (sp.diff(sp.atan2(y, x), x) * (-y) + sp.diff(sp.atan2(y, x), y) * x, 1, True),
    (sp.diff(sp.atan2(y, x), x) * (-y) + sp.diff(sp.atan2(y, x), y) * x, 2, False),
    # the wrapped angle atan2(sin x, cos x) moves as x does
    (sp.diff(sp.atan2(sp.sin(x), sp.cos(x)), x), 1, True),
])
def test_identities_with_atan2_are_decided(lhs, rhs, holds):
    r = reduce_identity(lhs, rhs)
    assert r.decided and r.holds is holds, r.method
    if holds:
        assert r.method.startswith("exact"), r.method


def test_the_enclosure_of_atan2_holds_its_range_and_knows_the_cut():
    rng = np.random.default_rng(1)
    for _ in range(200):
        c = rng.uniform(-3, 3, 2)
        w = rng.uniform(0, 1, 2)
        lo, hi = c - w, c + w
        got = enclosure(sp.atan2(y, x), [y, x], lo[None, :], hi[None, :])
        ys, xs = np.meshgrid(np.linspace(lo[0], hi[0], 30), np.linspace(lo[1], hi[1], 30))
        vals = np.arctan2(ys, xs)
        assert got[0][0] <= vals.min() and vals.max() <= got[1][0]
    across = enclosure(sp.atan2(y, x), [y, x], np.array([[-0.1, -2.0]]), np.array([[0.1, -1.0]]))
    assert across[0][0] < -3.14 and across[1][0] > 3.14  # the box meets the cut at y = 0, x < 0


WRAPPED = """
import dataclasses
from design.functions import atan2, cos, sin
from design.loader import load_design

base = load_design({path!r})


def control(x, xi, p):
    x1, x2 = x  # the angle wrapped into (-pi, pi]: to the bottom the short way
    return (p["w"] * sin(x1) + p["f"] * x2 - p["k1"] * atan2(sin(x1), cos(x1)) - p["k2"] * x2,)


design = dataclasses.replace(base, name="pendulum-wrapped", control=control,
                             errors=lambda x, xi, p: (atan2(sin(x[0]), cos(x[0])), x[1]), claims=("vdot",))
"""


@pytest.mark.c
def test_a_law_with_atan2_is_proved_generated_and_harness_checked(tmp_path, capsys):
    path = tmp_path / "wrapped.py"
    path.write_text(WRAPPED.format(path=PENDULUM))
    from design.loader import load_design

    claims = {c.id: c for c in load_design(str(path)).decide_claims()}
    assert claims["vdot"].verdict == "holds" and claims["vdot"].kind == "exact", claims["vdot"].evidence
    assert main(["generate", "--design", str(path), "--out", str(tmp_path / "c")]) == 0
    assert "RBSTEER_MATH(atan2)(" in (tmp_path / "c" / "rbs_pendulum_wrapped_casadi.c").read_text()
    assert main(["harness", "--design", str(path), "--real", "double", "--real", "float"]) == 0
    assert "0 failed" in capsys.readouterr().out
