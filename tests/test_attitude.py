"""The rigid body's attitude with two torques (issue 20 §4): the plant, its LARC decided exactly, Betts' benchmark."""

from __future__ import annotations

import doctest

import pytest
import sympy as sp

import design.attitude
from design.attitude import BETTS_INERTIA, rigid_body_attitude
from design.checks.lie import _positive_everywhere
from design.errors import DesignError
from design.ledger import larc_claim
from design.library import PLANTS
from rbsteer.cli import PLANT_NAMES, main
from rbsteer.mintime import min_time

#: Betts, Practical Methods for Optimal Control: the asymmetric rigid body's rest-to-rest slew, three torques.
BETTS_T_MIN = 28.6304


def test_the_plant_and_its_examples():
    assert doctest.testmod(design.attitude).failed == 0
    assert PLANT_NAMES == tuple(PLANTS)
    with pytest.raises(DesignError, match="two principal axes or all three"):
        rigid_body_attitude(axes=(1,))


def test_larc_holds_for_every_body_not_symmetric_about_the_unactuated_axis():
    """The known result, exactly: with torques on axes 1 and 2 the brackets span R^6 at every state iff j1 != j2;
    the spanning set needs a depth-4 bracket, and its determinant is J12 times a factor > 0 at every state."""
    c = larc_claim("attitude", rigid_body_attitude(None, (1, 2)))
    assert c.verdict == "holds-if" and c.condition == "J12 != 0 (j1 != j2)", c.evidence
    assert "depth 4" in c.evidence and "s1**2 + s2**2 + s3**2 + 1 > 0 at every real x" in c.evidence
    assert "with J12 = 0 the rank drops at every x (the x3 component of every bracket is 0" in c.evidence
    other = larc_claim("attitude", rigid_body_attitude(None, (1, 3)))
    assert other.verdict == "holds-if" and other.condition == "J31 != 0 (j3 != j1)", other.evidence
    betts = larc_claim("attitude", rigid_body_attitude(BETTS_INERTIA, (1, 2)))
    assert betts.verdict == "holds" and "nonzero at every x" in betts.evidence, betts.evidence


def test_larc_fails_for_a_body_symmetric_about_the_unactuated_axis():
    c = larc_claim("attitude", rigid_body_attitude((900.0, 900.0, 600.0), (1, 2)))
    assert c.verdict == "fails" and "the x3 component of every bracket is 0" in c.evidence, c.evidence


def test_a_factor_is_nonzero_by_its_form_only_when_it_is():
    s, x = sp.symbols("s x", real=True)
    assert _positive_everywhere(1 + s**2 + 3 * x**4, [s, x])
    assert not _positive_everywhere(x, [s, x]) and not _positive_everywhere(s**2 + x**2, [s, x])
    assert not _positive_everywhere(1 + s * x, [s, x])


def test_mintime_reproduces_betts_benchmark_and_gives_the_two_torque_slew():
    """Three torques: Betts' 28.6304 s within 0.5% (50 intervals here give 28.639 s); two torques on axes 1 and
    2: 34.300 s, as an independent multiple-shooting computation found."""
    three = rigid_body_attitude(BETTS_INERTIA, (1, 2, 3))
    r3 = min_time(three, three.x0, 50.0, intervals=50)
    assert abs(r3.t_min / BETTS_T_MIN - 1) < 5e-3 and r3.end_error < 1e-5
    two = rigid_body_attitude(BETTS_INERTIA, (1, 2))
    r2 = min_time(two, two.x0, 50.0, intervals=50)
    assert abs(r2.t_min - 34.30) < 0.01 and r2.end_error < 1e-5 and r2.t_min > r3.t_min


def test_mintime_plant_option(capsys):
    assert main(["mintime", "--plant", "rigid-body-attitude", "--intervals", "20", "--json"]) == 0
    assert '"t_min"' in capsys.readouterr().out
    assert main(["mintime", "--plant", "rigid-body-attitude", "--design", "fast-steering"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("rbsteer: error: --plant names a built-in plant") and err.count("\n") == 1
    assert main(["mintime", "--plant", "rigid-body-attitude", "--inertia", "1,1,5"]) == 2
    assert "triangle" in capsys.readouterr().err
