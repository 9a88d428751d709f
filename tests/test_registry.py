"""The claim registry: one entry per claim, the requirement always on, undecidable checks as verdicts."""

import dataclasses

import pytest

from design import Design, DesignError, RigidBody
from design.ledger import CLAIMS, ClaimCheck, decide, design_claims
from design.library import builtin
from rbsteer.cli import main


def _damper(**over):
    kw = dict(name="lossless", description="cancel the gyroscopic terms on axes 1 and 2, no damping",
              xi_names=(), xi0=(),
              control=lambda x, xi, p: (-p["J23"] * x[1] * x[2], -p["J31"] * x[0] * x[2]),
              update=lambda x, xi, p: (), error_names=("a", "b"), errors=lambda x, xi, p: (x[0], x[1]),
              V="(a**2 + b**2)/2", vdot="0")
    kw.update(over)
    return Design(**kw)


def test_every_claim_is_one_entry_with_a_check_and_an_explanation():
    assert list(CLAIMS) == ["vdot", "v-positive", "convergence", "larc", "saturation-region", "sampled",
                           "dt-rule", "ultimate-bound"]
    assert all(isinstance(c, ClaimCheck) and callable(c.check) and c.explanation for c in CLAIMS.values())
    assert [cid for cid, c in CLAIMS.items() if c.requirement] == ["vdot"]


def test_the_requirement_cannot_be_switched_off():
    with pytest.raises(DesignError, match="claims must include 'vdot'"):
        _damper(claims=("v-positive", "convergence"))


@pytest.mark.parametrize("V, message", [
    ("0", "V is identically zero"),
    ("a**2/2", r"V does not depend on the error coordinate\(s\) b"),
])
def test_a_vacuous_V_is_refused(V, message):
    with pytest.raises(DesignError, match=message):
        _damper(V=V, vdot="0")


def test_a_lossless_law_is_decided_without_a_traceback(capsys, tmp_path):
    """V-dot = 0: the exact-limits step cannot solve its Lyapunov equation; the verdict stands."""
    claims = {c.id: c for c in design_claims(_damper())}
    assert claims["vdot"].verdict == "holds"
    assert claims["convergence"].verdict == "fails"  # x1 x2 = 0 is a set of equilibria
    path = tmp_path / "lossless.py"
    path.write_text("from design import Design\n"
                    "design = Design(name='lossless', description='d', xi_names=(), xi0=(),\n"
                    "    control=lambda x, xi, p: (-p['J23']*x[1]*x[2], -p['J31']*x[0]*x[2]),\n"
                    "    update=lambda x, xi, p: (), error_names=('a', 'b'), errors=lambda x, xi, p: (x[0], x[1]),\n"
                    "    V='(a**2 + b**2)/2', vdot='0')\n")
    assert main(["verify", "--design", str(path)]) == 0
    captured = capsys.readouterr()
    assert "Traceback" not in captured.out + captured.err


def test_a_check_that_raises_gives_undecided_with_the_reason(monkeypatch):
    def broken(d, cl):
        raise ValueError("the solver gave up\nsecond line")

    monkeypatch.setitem(CLAIMS, "larc", dataclasses.replace(CLAIMS["larc"], check=broken))
    c = decide("larc", builtin("smooth-steering"))
    assert c.verdict == "undecided"
    assert c.evidence == "the check could not decide this design: ValueError: the solver gave up"


def test_a_raising_requirement_is_undecided_and_not_generated(monkeypatch, tmp_path):
    from codegen.context import design_ledger
    from codegen.generate import generate

    def broken(d, cl):
        raise RuntimeError("no")

    monkeypatch.setitem(CLAIMS, "vdot", dataclasses.replace(CLAIMS["vdot"], check=broken))
    d = _damper(name="undecidable", plant=RigidBody((900, 800, 600)))
    design_ledger.cache_clear()
    (req,) = [c for c in design_claims(d) if c.requirement]
    assert req.verdict == "undecided"
    with pytest.raises(DesignError, match="is not generated: the checks cannot decide its claimed V-dot"):
        generate([d], tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_a_set_point_design_does_not_claim_convergence_to_the_origin():
    """V and V-dot definite in e = (x1 - r, ...): the state converges to x1 = r, so x -> 0 fails."""
    from design import Input, Parameter, Plant, Signal

    plant = Plant(name="integrators", description="two integrators", states=(Signal("y1", "m"), Signal("y2", "m")),
                  inputs=(Input("v1", "m/s", "w1", "m/s"), Input("v2", "m/s", "w2", "m/s")),
                  params=(Parameter("r", 0.5, "m"),), drift=lambda x, p: (0, 0),
                  input_fields=lambda x, p: ((1, 0), (0, 1)))
    d = Design(name="setpoint", description="to a set point", xi_names=(), xi0=(),
               control=lambda x, xi, p: (-(x[0] - p["r"]), -x[1]), update=lambda x, xi, p: (),
               error_names=("a", "b"), errors=lambda x, xi, p: (x[0] - p["r"], x[1]),
               V="(a**2 + b**2)/2", vdot="-a**2 - b**2", plant=plant)
    got = {c.id: c for c in design_claims(d)}
    assert got["vdot"].verdict == "holds"
    assert got["convergence"].verdict == "fails" and "y1 = r" in got["convergence"].evidence
    assert got["v-positive"].verdict == "fails"
    assert got["larc"].verdict == "holds"  # a driftless plant: the zero drift spans nothing, g1, g2 do


def test_a_law_that_divides_by_zero_for_every_body_fails():
    """N/D with D = J23 + J31 + J12 + J23 J31 J12, zero for every rigid body: N = D x2 cancels, undefined."""
    def control_nd(x, xi, p):
        x1, x2, x3 = x
        J23, J31, J12 = p["J23"], p["J31"], p["J12"]
        N = J23 * x2 + J31 * x2 + J12 * x2 + J23 * J31 * J12 * x2  # written expanded: SymPy keeps N/D
        D = J23 + J31 + J12 + J23 * J31 * J12
        return (-J23 * x2 * x3 - p["c"] * x1 + N / D - x2, -J31 * x1 * x3 - p["c"] * x2)

    from design import Gain

    d = _damper(name="impossible", control=control_nd, vdot="-c*a**2 - c*b**2", gains=(Gain("c", 2.0),))
    (req,) = [c for c in design_claims(d) if c.id == "vdot"]
    assert req.verdict == "fails" and "divides by" in req.evidence
    ok = _damper(name="possible", control=lambda x, xi, p: (-p["J23"] * x[1] * x[2] - p["c"] * x[0],
                                                            -p["J31"] * x[0] * x[2] - p["c"] * x[1]),
                 vdot="-c*a**2 - c*b**2", gains=(Gain("c", 2.0),))
    assert [c.verdict for c in design_claims(ok) if c.id == "vdot"] == ["holds"]


def test_a_spherical_body_fails_larc_without_a_crash():
    d = builtin("smooth-steering").with_plant(RigidBody((900, 900, 900)))
    (larc,) = [c for c in design_claims(d) if c.id == "larc"]
    assert larc.verdict == "fails"
