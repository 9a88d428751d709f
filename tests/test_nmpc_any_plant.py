"""An NMPC design on any plant (issue 20 §3): a gain that takes a plant's name is refused in one line, and the
input bound comes from the plant's `Input.bound` when its inputs declare one."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest

from design.errors import DesignError
from design.library import builtin
from design.loader import load_design
from design.rigid_body import rigid_body
from rbsteer.cli import main

PLANTS = Path(__file__).resolve().parent / "plants"

CLASH = f'''
import dataclasses
from design.library import builtin
from design.loader import load_design

plant = load_design({str(PLANTS / "van_der_pol.py")!r}).plant  # its parameter "mu" is the NMPC's damping gain
design = dataclasses.replace(builtin("nmpc-detumble"), name="nmpc-vdp", plant=plant, x0=(2.0, 0.0))
'''


def test_a_gain_named_as_a_plant_parameter_is_refused_in_one_line(tmp_path, capsys):
    path = tmp_path / "nmpc_vdp.py"
    path.write_text(CLASH)
    assert main(["verify", "--design", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "the gain 'mu' has the name of the plant's parameter 'mu'" in err, err


@pytest.mark.parametrize("field, name", [("states", "x1"), ("inputs", "tau1")])
def test_a_gain_named_as_a_state_or_an_input_is_refused(field, name):
    d = builtin("nmpc-detumble")
    gains = tuple(dataclasses.replace(g, name=name) if g.name == "eps" else g for g in d.gains)
    with pytest.raises(DesignError, match="an NMPC design has the gains"):  # the NMPC's own names come first
        dataclasses.replace(d, gains=gains)
    pl = d.plant
    renamed = dataclasses.replace(pl, **{field: tuple(dataclasses.replace(s, name="rho") if s.name == name else s
                                                      for s in getattr(pl, field))})
    with pytest.raises(DesignError, match=f"the gain 'rho' has the name of the plant's {field[:-1]} 'rho'"):
        dataclasses.replace(d, plant=renamed)


def test_the_bound_comes_from_the_plant():
    d = dataclasses.replace(builtin("nmpc-detumble"), plant=rigid_body(torque_bound=500.0))
    assert d.default_gains["tau_max"] == 500.0
    assert builtin("nmpc-detumble").default_gains["tau_max"] == 50.0  # the plant declares none: the gain's own
    pl = rigid_body(torque_bound=500.0)
    uneven = dataclasses.replace(pl, inputs=(pl.inputs[0], dataclasses.replace(pl.inputs[1], bound=100.0)))
    with pytest.raises(DesignError, match="bounds every input by one tau_max"):
        dataclasses.replace(builtin("nmpc-detumble"), plant=uneven)


def test_the_van_der_pol_plant_loads():
    assert load_design(str(PLANTS / "van_der_pol.py")).plant.param_names == ("m", "mu")


def test_the_cold_guess_follows_the_bound_so_500_n_m_needs_no_retuning():
    """nmpc-detumble with its default gains but tau_max = 500 N m: the cold plan takes the rigid body's time scale of
    x, the body and the bound (4.70 s from (0.5, 0.5, 0.5), at most t_guess = 20 s), and the sampled loop reaches
    |x| < 1e-3 within 1.15 times the minimum time (measured: 5.2 s against 4.68 s, 1.11x); with the constant
    20 s guess it did not settle in 12 s. At 50 N m the guess (21.8 s) is capped at 20 s: the plan is today's."""
    import numpy as np

    from design.rigid_body import rigid_body_time_scale
    from design.rti import closed_loop, lower_nmpc
    from rbsteer.mintime import min_time

    d = builtin("nmpc-detumble")
    q = dict(zip(d.plant.param_names, d.plant.numeric_values))
    assert rigid_body_time_scale(list(d.x0), q, 500.0) == pytest.approx(4.70, abs=0.01)
    assert rigid_body_time_scale(list(d.x0), q, 50.0) == pytest.approx(21.8, abs=0.05)
    p = np.array(d.vector_defaults, float)
    p[list(d.vector_names).index("tau_max")] = 500.0
    r = closed_loop(lower_nmpc(d), d.x0, 12.0, params=p)
    norms = np.linalg.norm(r.x, axis=1)
    above = np.flatnonzero(~(norms < 1e-3))
    assert above[-1] < len(norms) - 1, "not settled in 12 s"
    settle = r.t[above[-1] + 1]
    t_min = min_time(d.plant, d.x0, 500.0, radius=1e-3).t_min
    assert settle <= 1.15 * t_min, (settle, t_min)


def test_mintime_serves_any_plant_with_a_bound(capsys):
    """rbsteer mintime --design: the plant of a design file, its x0, its units; --tau-max where the plant declares no
    bound (refused in one line without it); the rigid body's default output unchanged."""
    vdp = str(PLANTS / "van_der_pol.py")
    assert main(["mintime", "--design", vdp, "--tau-max", "5", "--intervals", "60", "--json"]) == 0
    import json

    got = json.loads(capsys.readouterr().out)
    assert 1.0 < got["t_min"] < 2.0 and got["end_error"] < 1e-3  # from (2, 0) at |F| <= 5 N: 1.36 s at N = 100
    assert main(["mintime", "--design", vdp, "--tau-max", "5", "--intervals", "60"]) == 0
    assert "from x0 = (2.0, 0.0) at |F| <= 5 N:" in capsys.readouterr().out
    assert main(["mintime", "--design", vdp]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "declares no single bound on its inputs (F): pass --tau-max" in err
    assert main(["mintime", "--design", vdp, "--inertia", "1,2,3", "--tau-max", "5"]) == 2
    assert "--inertia sets the rigid body's moments" in capsys.readouterr().err


@pytest.fixture(scope="module")
def oscillator():
    return load_design(str(PLANTS / "oscillator.py"))


def test_an_nmpc_on_a_user_plant_settles_within_1_10_of_its_minimum_time(oscillator):
    """tests/plants/oscillator.py: the bound from the plant's Input.bound, the claim in the plant's units, and the
    closed loop from (2, 0) within 1.10 times the minimum time to |x| <= 1e-3 (3.3 s against 3.1056 s)."""
    from design.nmpc_claims import closed_loop_time_claim
    from rbsteer.mintime import min_time

    d = oscillator
    assert d.default_gains["tau_max"] == 1.0
    claim = closed_loop_time_claim(d)
    assert claim.verdict == "holds", claim.evidence
    assert "|tau| <= 1 N and" in claim.statement and "peak |tau| = 1 N," in claim.evidence
    t_s = float(claim.figure.split("t_s = ")[1].split(" s")[0])
    # to rest exactly: F = +1 N for half a turn about x1 = 1 m, pi seconds (a constant input: no grid error)
    assert min_time(d.plant, d.x0, 1.0, intervals=100).t_min == pytest.approx(math.pi, abs=1e-5)
    t_min = min_time(d.plant, d.x0, 1.0, radius=1e-3, intervals=100).t_min  # the 1e-3 ball comes sooner
    assert 3.0 < t_min < math.pi
    assert t_s <= 1.10 * t_min, (t_s, t_min)


def test_one_qp_a_sample_leaves_the_oscillator_short_of_rest(oscillator):
    """The same design with the real-time iteration's single QP a sample: the plan stalls near the end with
    Tr = 0, holding x1 where the spring and the force balance (|x| = 0.016 at 20 s); the claim fails."""
    from design.nmpc_claims import closed_loop_time_claim

    claim = closed_loop_time_claim(dataclasses.replace(oscillator, iterations=1))
    assert claim.verdict == "fails", claim.evidence


@pytest.mark.c
def test_the_user_nmpc_c_matches_the_reference_bit_for_bit(oscillator):
    from harness.nmpc import run_nmpc_harness

    res = run_nmpc_harness(oscillator, "double")
    assert res.ok, "\n".join(m.output for m in res.modes)
    for m in res.modes[:2]:
        assert "worst |tau error| 0 N m, |plan error| 0, |multiplier error| 0, |x error| 0" in m.output


@pytest.mark.parametrize("setpoint, message", [
    ((1.5, 0.0), "holding the set point (x1 = 1.5, x2 = 0) takes F = 1.5, beyond the bound tau_max = 1"),
    ((0.0, 1.0), "cannot hold the set point (x1 = 0, x2 = 1): whatever the inputs, x1' = 1 there"),
    ((0.0, math.nan), "setpoint must be a tuple of 2 finite numbers"),
    ((0.0,), "setpoint must be a tuple of 2 finite numbers"),
])
def test_a_set_point_the_plant_cannot_hold_is_refused(oscillator, setpoint, message):
    with pytest.raises(DesignError, match=re.escape(message)):
        dataclasses.replace(oscillator, setpoint=setpoint)


def test_the_rigid_body_holds_only_a_set_point_with_j12_x1_x2_zero():
    """The paper's setpoint-wlog finding, as the NMPC meets it: (0.1, 0.1, 0) is refused (x3' = J12 x1 x2 there, which
    no torque cancels); a pure spin about the unactuated axis, (0, 0, 0.2), is held with no torque, and steered to."""
    from design.nmpc_claims import closed_loop_time_claim

    d = builtin("nmpc-detumble")
    with pytest.raises(DesignError, match=re.escape("whatever the inputs, x3' = 0.00166667 there")):
        dataclasses.replace(d, setpoint=(0.1, 0.1, 0.0))
    spin = dataclasses.replace(d, setpoint=(0.0, 0.0, 0.2))
    claim = closed_loop_time_claim(spin)
    assert claim.verdict == "holds", claim.evidence
    assert "from the set point (0.0, 0.0, 0.2)" in claim.statement


@pytest.mark.c
def test_a_set_point_is_steered_to_and_held_in_the_c(oscillator, capsys):
    """The oscillator to x1 = 0.5 m (held by F = 0.5 N), arrived when |x1 - 0.5| < 1e-3 m and |x2| < 2e-3 m/s (two
    settle groups): the reference settles there, the C bench (reading the groups, measured from the set point)
    finds the same time, and simulate reports it from the set point."""
    from design.nmpc_claims import closed_loop_time_claim
    from design.settle import Settle
    from harness.nmpc import bench_nmpc

    groups = (Settle(1, 1e-3, "|x1 - 0.5| < 1e-3 m"), Settle(1, 2e-3, "|x2| < 2e-3 m/s"))
    d = dataclasses.replace(oscillator, setpoint=(0.5, 0.0), settle=groups)
    claim = closed_loop_time_claim(d)
    assert claim.verdict == "holds", claim.evidence
    t_s = float(claim.figure.split("t_s = ")[1].split(" s")[0])
    assert bench_nmpc(d, runs=1)["settle"] == [pytest.approx(t_s)]
    from rbsteer.nmpc_sim import simulate_nmpc, summary_nmpc

    r = simulate_nmpc(d)
    assert r.settled_at == pytest.approx(t_s) and abs(r.run.x[-1][0] - 0.5) < 1e-3
    assert f"|x - set point| < 0.001 from then to the end: at t = {t_s:g} s" in summary_nmpc(r, d)[1]


def test_mintime_goes_to_a_design_s_set_point(tmp_path, capsys):
    import json

    path = tmp_path / "held.py"
    plant_file = str(PLANTS / "oscillator.py")
    path.write_text("import dataclasses\nfrom design.loader import load_design\n"
                    f"design = dataclasses.replace(load_design({plant_file!r}), setpoint=(0.5, 0.0))\n")
    assert main(["mintime", "--design", str(path), "--intervals", "60"]) == 0
    out = capsys.readouterr().out
    assert "minimum time to the set point (0.5, 0.0) from x0 = (2.0, 0.0) at |F| <= 1 N:" in out, out
    assert main(["mintime", "--design", str(path), "--intervals", "60", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    from rbsteer.mintime import min_time

    d = load_design(plant_file)
    to_rest = min_time(d.plant, d.x0, 1.0, intervals=60).t_min
    to_half = min_time(d.plant, d.x0, 1.0, intervals=60, target=(0.5, 0.0))
    assert got["t_min"] == pytest.approx(to_half.t_min, rel=1e-9) and got["end_error"] < 1e-6
    assert abs(to_half.t_min - to_rest) > 0.1  # another problem, not the one to rest
    assert np.linalg.norm(np.asarray(to_half.x_end) - (0.5, 0.0)) < 1e-6


def test_a_set_point_held_by_redundant_inputs_within_the_bound_is_accepted():
    """Two forces on one mass, F1 and F2 / 5 (bounds 1 N): x1 = 1.1 m is held by F1 = 1, F2 = 0.5, though the
    least-norm holding input (1.058, 0.212) breaks the bound; 1.3 m needs 1.083 on both and is refused."""
    from design import Gain, Input, Parameter, Plant, Signal
    from design.nmpc import Nmpc

    plant = Plant(name="two-forces", description="a mass on a spring, two forces",
                  states=(Signal("x1", "m", "position"), Signal("x2", "m/s", "velocity")),
                  inputs=(Input("F1", "N", "u1", "m/s^2", "m", "first force", bound=1.0),
                          Input("F2", "N", "u2", "m/s^2", "m", "second force", bound=1.0)),
                  params=(Parameter("m", 1.0, "kg", "mass"), Parameter("k", 1.0, "N/m", "stiffness")),
                  drift=lambda x, p: (x[1], -p["k"] / p["m"] * x[0]),
                  input_fields=lambda x, p: ((0, 1), (0, 0.2)), x0=(2.0, 0.0))
    gains = (Gain("tau_max", 1.0), Gain("rho", 1e5), Gain("mu", 1e-4), Gain("eps", 1e-6), Gain("t_guess", 20.0))
    d = Nmpc(name="two-forces-nmpc", description="held by two forces", plant=plant, gains=gains, setpoint=(1.1, 0.0))
    assert d.setpoint == (1.1, 0.0)
    with pytest.raises(DesignError, match=re.escape("takes F1 = 1.08333, F2 = 1.08333, beyond the bound")):
        dataclasses.replace(d, setpoint=(1.3, 0.0))


@pytest.mark.parametrize("argv", [["sweep", "--samples", "2"], ["robustness", "--tau-max", "1"]])
def test_a_set_point_design_is_refused_where_rest_is_the_measure(tmp_path, capsys, argv):
    path = tmp_path / "held.py"
    path.write_text("import dataclasses\nfrom design.loader import load_design\n"
                    f"design = dataclasses.replace(load_design({str(PLANTS / 'oscillator.py')!r}), "
                    "setpoint=(0.5, 0.0))\n")
    assert main([argv[0], "--design", str(path), *argv[1:]]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "steers to the set point (0.5, 0.0)" in err, err
