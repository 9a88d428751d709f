"""`convergence` from what is proved (issue 20 §2): V radially unbounded and V-dot <= 0 bound every trajectory, and
LaSalle's invariance principle gives convergence to the largest invariant set in {V-dot = 0}."""

from __future__ import annotations

from pathlib import Path

from design.loader import load_design

PLANTS = Path(__file__).resolve().parent / "plants"

#: A design built to fail: an undamped oscillator (x1, x2) beside a damped mode x3. V = |x|^2/2, V-dot = -c x3^2;
#: the largest invariant set in {x3 = 0} is the whole (x1, x2) plane, whose orbits keep x1^2 + x2^2.
UNDAMPED = '''
from design import Design, Gain, Input, Parameter, Plant, Signal, positive

plant = Plant(
    name="oscillator-and-mode",
    description="an undamped oscillator beside a driven mode",
    states=(Signal("x1", "m", "position"), Signal("x2", "m/s", "velocity"), Signal("x3", "m/s", "mode")),
    inputs=(Input("F", "N", "u", "m/s^2", "m", "force on the mode"),),
    params=(Parameter("m", 1.0, "kg", "mass"),),
    drift=lambda x, p: (x[1], -x[0], 0),
    input_fields=lambda x, p: ((0, 0, 1),),
    rules=(positive("m"),),
    x0=(1.0, 0.0, 1.0),
)

design = Design(
    name="mode-damping",
    description="damps the mode only",
    xi_names=(), xi0=(),
    control=lambda x, xi, p: (-p["c"] * x[2],),
    update=lambda x, xi, p: (),
    error_names=("z1", "z2", "z3"),
    errors=lambda x, xi, p: (x[0], x[1], x[2]),
    V="(z1**2 + z2**2 + z3**2)/2",
    vdot="-c*z3**2",
    gains=(Gain("c", 1.0, doc="mode damping", unit="1/s"),),
    plant=plant,
    t_final=10.0,
)
'''


def _convergence(d):
    return next(c for c in d.decide_claims() if c.id == "convergence")


def test_lasalle_proves_convergence_where_v_dot_is_only_semidefinite():
    c = _convergence(load_design(str(PLANTS / "van_der_pol.py")))
    assert c.verdict == "holds", c.evidence
    assert "LaSalle" in c.evidence and "radially unbounded" in c.evidence
    assert "{x1 = 0, x2 = 0}" in c.evidence and "zero exactly on {z2 = 0}" in c.evidence


def test_it_fails_where_the_invariant_set_is_larger_than_the_origin(tmp_path):
    path = tmp_path / "mode_damping.py"
    path.write_text(UNDAMPED)
    c = _convergence(load_design(str(path)))
    assert c.verdict == "fails", c.evidence
    assert "holds real states x != 0" in c.evidence and "x3 = 0" in c.evidence


def test_without_a_semidefinite_v_dot_there_is_no_lasalle_argument(tmp_path):
    """A law with an extra x1 term: V-dot = x1 x2 - c x2^2 is an identity but not <= 0 by its form, so no LaSalle
    verdict (the claim fails on its own grounds: every (x1, 0) is an equilibrium)."""
    src = (PLANTS / "van_der_pol.py").read_text()
    src = src.replace('return (-p["mu"] * (1 - x1**2) * x2 - p["c"] * x2,)',
                      'return (-p["mu"] * (1 - x1**2) * x2 - p["c"] * x2 + x1,)')
    src = src.replace('vdot="-c*z2**2"', 'vdot="z1*z2 - c*z2**2"')
    path = tmp_path / "vdp.py"
    path.write_text(src)
    d = load_design(str(path))
    assert next(c for c in d.decide_claims() if c.id == "vdot").verdict == "holds"
    c = _convergence(d)
    assert c.verdict == "fails" and "LaSalle's invariance principle it converges" not in c.evidence, c.evidence
    assert "Equilibria with x != 0 exist" in c.evidence


#: A field with sin in it whose equilibria SymPy's solve misses: h = sin(2 x1) - 2 sin(x1) vanishes at every
#: k pi, but solve returns 0 alone. (pi, 0) is an equilibrium, so x -> 0 does not hold from every state.
TRIG = UNDAMPED.replace('drift=lambda x, p: (x[1], -x[0], 0)',
                        'drift=lambda x, p: (x[1] * h(x), -x[0] * h(x), 0)').replace(
    'from design import', 'from design.functions import sin\nfrom design import').replace(
    'plant = Plant(', 'def h(x):\n    return sin(2 * x[0]) - 2 * sin(x[0]) + 1\n\n\nplant = Plant(')


def test_no_lasalle_verdict_where_the_field_has_sin_or_cos(tmp_path):
    """With sin or cos in the closed-loop field the solves behind the argument are not complete: undecided."""
    path = tmp_path / "trig.py"
    path.write_text(TRIG)
    c = _convergence(load_design(str(path)))
    assert c.verdict != "holds" and "LaSalle's invariance principle it converges" not in c.evidence, c.evidence
    assert c.verdict == "undecided" and "not solved: the closed-loop field has sin or cos" in c.evidence, c.evidence
