"""The ledger's verdicts, pinned. Each pinned verdict is explained in design/paper/notes.py.

Reasons (independent of the code's output):
- eq1-g2: (0,1,1) != (0,1,0) on the page.
- bracket-g5: by hand, [f, g4] = (0, J31 (J23 x3^2 + J12 x1^2), 0).
- P2: det(g1, g2, [g1,[f,g2]]) = -J12, and with J12 = 0 x3 is constant under any input.
- the printed V2-dot before (11) and before (21) has theta_hat' in the theta_tilde term.
- known/adaptive convergence: x1 = x2 = theta_tilde = 0, x3 = -eta is an equilibrium for every x3.
- known/adaptive bounded: V bounds the errors, x1 and z1 are in L2, x3' = J12 x1 (z1 - x1) is integrable.
- smooth-steering: V-dot = -k x3^4 - c1 e1^2 - c2 e2^2 (hand derivation in the design's docstring).
"""

import pytest
import sympy as sp

from design.claim import VERDICTS
from design.library import builtin
from design.verify import explanations, verify

EXPECTED = {
    ("paper", "eq1-g2"): "fails",
    ("paper", "P1"): "holds",
    ("paper", "bracket-g3"): "holds",
    ("paper", "bracket-g4"): "holds",
    ("paper", "bracket-g5"): "fails",
    ("paper", "P2"): "holds-if",
    ("paper", "sussmann-bad-brackets"): "holds",
    ("paper", "setpoint-wlog"): "fails",
    ("paper-known", "known-vdot-steps"): "fails",
    ("paper-known", "known-vdot"): "holds",
    ("paper-known", "known-closed-loop"): "holds",
    ("paper-known", "known-convergence"): "fails",
    ("paper-known", "known-bounded"): "holds",
    ("paper-known", "vdot"): "holds",
    ("paper-known", "v-positive"): "fails",
    ("paper-known", "convergence"): "fails",
    ("paper-known", "larc"): "holds-if",
    ("paper-known", "saturation-region"): "fails",
    ("paper-known", "sampled"): "holds",
    ("paper-adaptive", "adaptive-vdot-steps"): "fails",
    ("paper-adaptive", "adaptive-vdot"): "holds",
    ("paper-adaptive", "adaptive-closed-loop"): "holds",
    ("paper-adaptive", "adaptive-convergence"): "fails",
    ("paper-adaptive", "adaptive-bounded"): "holds",
    ("paper-adaptive", "vdot"): "holds",
    ("paper-adaptive", "v-positive"): "fails",
    ("paper-adaptive", "convergence"): "fails",
    ("paper-adaptive", "larc"): "holds-if",
    ("paper-adaptive", "saturation-region"): "fails",
    ("paper-adaptive", "sampled"): "holds",
    ("paper-adaptive-robust", "vdot"): "holds",
    ("paper-adaptive-robust", "v-positive"): "fails",
    ("paper-adaptive-robust", "larc"): "holds-if",
    ("paper-adaptive-robust", "saturation-region"): "fails",
    ("paper-adaptive-robust", "sampled"): "holds",
    ("paper-adaptive-robust", "ultimate-bound"): "holds",
    ("adaptive-steering", "vdot"): "holds",
    ("adaptive-steering", "v-positive"): "holds-if",
    ("adaptive-steering", "larc"): "holds-if",
    ("smooth-steering", "vdot"): "holds-if",
    ("smooth-steering", "v-positive"): "holds",
    ("smooth-steering", "convergence"): "holds-if",
    ("smooth-steering", "larc"): "holds-if",
    ("fast-steering", "vdot"): "holds-if",
    ("fast-steering", "larc"): "holds-if",
    ("smooth-steering", "saturation-region"): "holds",
    ("smooth-steering", "sampled"): "holds",
    ("smooth-steering", "dt-rule"): "holds",
    ("fast-steering", "dt-rule"): "holds",
    ("paper-known", "dt-rule"): "holds",
    ("paper-adaptive", "dt-rule"): "holds",
    ("paper-adaptive-robust", "dt-rule"): "holds",
    ("adaptive-steering", "dt-rule"): "holds",
}


@pytest.fixture(scope="module")
def ledger(builtin_ledger):
    return builtin_ledger


def test_every_verdict_pinned(ledger):
    got = {(c.design, c.id): c.verdict for c in ledger}
    assert got == EXPECTED


def test_every_pinned_claim_is_explained(ledger):
    assert {c.id for c in ledger} <= set(explanations())


def test_records_are_complete(ledger):
    for c in ledger:
        assert c.verdict in VERDICTS and c.evidence and c.statement
        assert (c.verdict == "holds-if") == bool(c.condition), c.id


def test_evidence_carries_the_findings(ledger):
    ev = {(c.design, c.id): c for c in ledger}
    x1, x2, x3 = sp.symbols("x1 x2 x3", real=True)
    J23, J31, J12 = sp.symbols("J23 J31 J12", real=True)
    ((label, g5),) = ev["paper", "bracket-g5"].math  # compared as expressions, not as printed text
    assert label == "[f, g4]"
    assert (g5 - sp.Matrix([0, J31 * (J23 * x3**2 + J12 * x1**2), 0])).applyfunc(sp.expand).is_zero_matrix
    assert "[g1, g4] = [g2, g3]" in ev["paper", "bracket-g5"].evidence
    assert "det = 0 (never spans)" in ev["paper", "P2"].evidence
    assert ev["paper", "P2"].condition.startswith("J12 != 0")
    steps = ev["paper-known", "known-vdot-steps"]
    ((label, residual),) = steps.math  # only the step printed before (11) has a residual
    assert label.startswith("(10)")
    tt, eta_dot, tt_dot = (sp.Symbol(n, real=True) for n in ("theta_tilde", "eta_dot", "theta_tilde_dot"))
    assert sp.expand(residual - (-tt * (eta_dot - tt_dot))) == 0
    assert steps.evidence.count("identity") == 5
    conv = ev["paper-known", "known-convergence"].evidence
    assert "x3(inf) = 23/48" in conv
    assert "x3 = -eta" in ev["paper-adaptive", "adaptive-convergence"].evidence
    assert ev["smooth-steering", "vdot"].condition == "J12 != 0"


def test_paper_claims_appear_once_for_any_paper_design():
    claims = verify([builtin("paper-adaptive")])
    ids = [c.id for c in claims if c.design == "paper"]
    assert ids.count("P2") == 1
    assert not [c for c in verify([builtin("smooth-steering")]) if c.design == "paper"]


def test_only_vdot_claims_are_requirements(ledger):
    assert {c.id for c in ledger if c.requirement} == {"vdot"}


def test_a_wrong_printed_closed_loop_row_fails(monkeypatch):
    from design.paper import printed

    eq, rows = printed.CLOSED_LOOPS["known"]
    wrong = dict(rows, z2=lambda n: -n.z2 - n.z1 + 3 * n.tt)
    monkeypatch.setitem(printed.CLOSED_LOOPS, "known", (eq, wrong))
    claims = verify([builtin("paper-known")])
    (cl,) = [c for c in claims if c.id == "known-closed-loop"]
    assert cl.verdict == "fails" and "z2' differs by" in cl.evidence


def test_a_wrong_printed_bracket_fails(monkeypatch):
    from design.paper import printed

    monkeypatch.setitem(printed.BRACKETS, "g3", ("[f, g1]", lambda x, J: (0, J[1] * x[2], -J[2] * x[1])))
    from design.paper.claims import plant_claims

    (g3,) = [c for c in plant_claims() if c.id == "bracket-g3"]
    assert g3.verdict == "fails"


def _lyapunov_singular_mutant():
    """paper-known with u1 + 2 x1, eta' with -2 z2 and theta_tilde' without -theta_tilde: its error dynamics
    are linear, with two eigenvalues that sum to 0, so the Lyapunov equation has no unique solution."""
    import dataclasses

    from design.library.paper_known import errors

    def control(x, xi, p):
        x1, x2, x3 = x
        eta, theta_tilde = xi
        return (x2 - p["J23"] * x2 * x3 + 2 * x1, x3 - p["J31"] * x1 * x3 + eta + theta_tilde)

    def update(x, xi, p):
        x1, x2, _ = x
        _, z1, z2, _ = errors(x, xi, p)
        return (-p["J12"] * x1 * x2 - 2 * z2 + z1 + 2 * x1, -z1 - 2 * z2)

    return dataclasses.replace(builtin("paper-known"), control=control, update=update, name="paper-known-mutant")


def test_a_paper_design_whose_exact_limit_cannot_be_computed_keeps_its_verdicts():
    claims = {c.id: c for c in verify([_lyapunov_singular_mutant()]) if c.design == "paper-known-mutant"}
    conv = claims["known-convergence"]
    assert conv.verdict == "fails"  # the equilibria decide it; the exact limit is extra evidence
    assert "Exact limit not computed (ValueError: the Lyapunov equation has no unique solution" in conv.evidence
    assert claims["convergence"].verdict == "fails"


def test_a_paper_check_that_raises_is_undecided(monkeypatch):
    from design.paper import claims as paper

    def broken(d, cl, case):
        raise RuntimeError("a check that breaks")

    monkeypatch.setitem(paper.PAPER_CHECKS, "closed-loop", broken)
    (cl,) = [c for c in verify([builtin("paper-known")]) if c.id == "known-closed-loop"]
    assert cl.verdict == "undecided" and cl.equation == "(12)"
    assert cl.evidence == "the check could not decide this design: RuntimeError: a check that breaks"
