"""nmpc-detumble: the design value, its claims (each shown to fail on a design built to fail it), the real-time
iteration, the generated C against CasADi's virtual machine, and the command line."""

from __future__ import annotations

import dataclasses
import subprocess
from pathlib import Path

import numpy as np
import pytest

from codegen.generate import generate
from codegen.lowering import c_prefix
from design.claim import FAILS, HOLDS, UNDECIDED
from design.errors import DesignError, RbsteerError
from design.functions import clip
from design.library import ALL, NMPC, builtin
from design.nmpc import Nmpc
from design.nmpc_claims import closed_loop_time_claim, torque_bound_claim
from design.rti import NmpcReference, closed_loop, lower_nmpc
from design.spec import Gain
from rbsteer.cli import main

ROOT = Path(__file__).resolve().parents[1]
SMALL = "nmpc-detumble-m4f"  # N = 12: the cheaper of the two


@pytest.fixture(scope="module")
def small():
    return builtin(SMALL)


@pytest.fixture(scope="module")
def small_low(small):
    return lower_nmpc(small)


def with_gains(d, **values):
    return dataclasses.replace(d, gains=tuple(dataclasses.replace(g, default=values.get(g.name, g.default))
                                              for g in d.gains))


# -- the value ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("change, message", [
    ({"horizon": 1}, "horizon must be an integer >= 2"),
    ({"cold_iterations": 0}, "cold_iterations must be an integer >= 1"),
    ({"gains": ()}, "an NMPC design has the gains"),
    ({"claims": ("closed-loop-time",)}, "with 'torque-bound'"),
    ({"claims": ("torque-bound", "vdot")}, "claims from"),
    ({"precisions": ("half",)}, "precisions must name"),
    ({"qp_tol": float("nan")}, "qp_tol, time_unit and terminal_floor must be finite"),
    ({"terminal_floor": 0.0}, "qp_tol, time_unit and terminal_floor must be finite and > 0"),
    ({"time_unit": float("inf")}, "time_unit and terminal_floor must be finite"),
    ({"qp_form": "scaled"}, "qp_form must be one of plain, whitened, got 'scaled'"),
    ({"qp_solver": "osqp"}, "qp_solver must be one of qrqp, daqp, got 'osqp'"),
    ({"cold_retry": 0.5}, "cold_retry must be a finite number >= 1, got 0.5"),
    ({"cold_retry": float("nan")}, "cold_retry must be a finite number >= 1"),
    ({"cold_miss": 0.0}, "cold_miss must be a finite number > 0, got 0.0"),
    ({"x0": (0.5, 0.5)}, "x0 must have 3 components"),
])
def test_malformed_designs_are_refused(small, change, message):
    with pytest.raises(DesignError, match=message):
        dataclasses.replace(small, **change)


def test_a_gain_that_is_not_positive_is_refused(small):
    gains = tuple(Gain(g.name, g.default, positive=g.name != "rho") for g in small.gains)
    with pytest.raises(DesignError, match="must be a positive Gain"):
        dataclasses.replace(small, gains=gains)


def test_registry_and_layout():
    assert set(NMPC) <= set(ALL)
    for name in NMPC:
        d = builtin(name)
        assert isinstance(d, Nmpc) and d.layout.nw == 2 * d.horizon + 1
        assert d.vector_names == ("j1", "j2", "j3", "tau_max", "rho", "mu", "eps", "t_guess")


def test_clip_is_exact_on_every_backend():
    import casadi as ca
    import sympy as sp

    assert clip(75.0, 50.0) == 50.0 and clip(-1e300, 50.0) == -50.0 and clip(3.0, 50.0) == 3.0
    assert float(ca.Function("f", [x := ca.SX.sym("x")], [clip(x, 50)])(-80)) == -50.0
    v = sp.Symbol("v", real=True)
    assert clip(v, 50).subs(v, 60) == 50


# -- the claims, each failing on a design built to fail it ----------------------------------------------


class Unclipped(Nmpc):
    """A design that outputs the QP's torque as it is: nothing bounds it."""

    def output(self, tau0, p):
        return list(tau0)


class Doubled(Nmpc):
    """A design that clips to twice its bound."""

    def output(self, tau0, p):
        return [clip(v, 2 * self._split_p(p)[1]["tau_max"]) for v in tau0]


class Squared(Nmpc):
    """A map that is not piecewise linear in (v, tau_max): the exact check does not apply."""

    def output(self, tau0, p):
        T = self._split_p(p)[1]["tau_max"]
        return [clip(v, T * T) / T for v in tau0]


def _as(cls, d):
    return cls(**{f.name: getattr(d, f.name) for f in dataclasses.fields(d)})


def test_torque_bound_holds_exactly_for_the_builtins():
    for name in NMPC:
        c = torque_bound_claim(builtin(name))
        assert c.verdict == HOLDS and c.kind == "exact" and c.requirement


def test_torque_bound_fails_without_the_clip_and_with_a_wrong_one(small):
    c = torque_bound_claim(_as(Unclipped, small))
    assert c.verdict == FAILS and "exceeds tau_max" in c.evidence and "(1, oo)" in c.evidence
    c = torque_bound_claim(_as(Doubled, small))
    assert c.verdict == FAILS and "Min(2*tau_max" in c.evidence and "Interval.open(1, oo)" in c.evidence


def test_torque_bound_is_undecided_for_a_map_it_cannot_decide(small):
    c = torque_bound_claim(_as(Squared, small))
    assert c.verdict == UNDECIDED and "homogeneous" in c.evidence


def test_an_unclipped_design_is_not_generated(small, tmp_path):
    with pytest.raises(DesignError, match="its torque bound does not hold"):
        generate([dataclasses.replace(_as(Unclipped, small), name="nmpc-unclipped")], tmp_path)


def test_closed_loop_time_holds_and_fails_on_a_design_too_weak_to_settle(small):
    c = closed_loop_time_claim(small)
    # DAQP's answers (20.6 s and 22.8 s with qrqp, whose answers outside their box were projected)
    assert c.verdict == HOLDS and c.kind == "numerical" and c.figure == "t_s = 20.4 s from x0, at most 22.6 s"
    assert c.evidence.count("t_s = ") == 4  # x0 and three states near it
    weak = with_gains(dataclasses.replace(small, name="nmpc-weak"), tau_max=5.0)
    c = closed_loop_time_claim(weak)
    assert c.verdict == FAILS and "at t_final" in c.evidence


# -- the real-time iteration ----------------------------------------------------------------------------


def test_the_shift_moves_the_plan_on_by_one_sample(small, small_low):
    lay = small.layout
    w = np.concatenate([np.tile([10.0, -20.0], lay.N), [5.0]])
    ws, _ = (v.full().ravel() for v in small_low.shift(w, np.zeros(lay.nw), 0.2))
    assert ws[-1] == pytest.approx(4.8) and np.allclose(ws[:-1], np.tile([10.0, -20.0], lay.N))
    w_end = np.concatenate([np.zeros(2 * lay.N), [0.1]])  # less time left than one sample
    assert small_low.shift(w_end, np.zeros(lay.nw), 0.2)[0].full().ravel()[-1] == 0.0


def test_a_plan_that_has_ended_shifts_its_first_input_on():
    """Once Tr = 0 (at rest) the intervals after the first have zero length, their inputs never refined: the
    shifted plan takes the first interval's (the input that holds the set point; at rest about 0) for every
    interval, with its multiplier. Before, it took the last one's: in float the full bound long after rest, which
    a refused QP's step applied (a 0.017 rad/s kick at rest). With Tr > 0 each new interval takes the old one
    holding its midpoint (or the last, past the old plan's end), as before."""
    from design.rti import lower_nmpc

    low = lower_nmpc(builtin("nmpc-detumble-m4f"), "probe")
    lay = low.design.layout
    stale = np.concatenate([[1e-5, -2e-5], np.tile([-49.91, 50.0], lay.N - 1), [0.0]])
    lam = np.concatenate([[3.0, 4.0], np.ones(2 * lay.N - 2), [0.0]])
    ws, lxs = (v.full().ravel() for v in low.shift(stale, lam, 0.2))
    assert np.array_equal(ws[:-1], np.tile([1e-5, -2e-5], lay.N)) and ws[-1] == 0.0
    assert np.array_equal(lxs[:-1], np.tile([3.0, 4.0], lay.N))
    ramp = np.arange(2.0 * lay.N)
    ws, lxs = (v.full().ravel() for v in low.shift(np.append(ramp, 0.0), np.append(ramp + 100, 7.0), 0.2))
    assert np.array_equal(ws[:-1], np.tile(ramp[:2], lay.N)) and ws[-1] == 0.0
    assert np.array_equal(lxs, np.append(np.tile(ramp[:2] + 100, lay.N), 7.0))
    ws = low.shift(np.append(ramp, 1e-9), np.zeros(lay.nw), 0.2)[0].full().ravel()  # Tr > 0, past the plan's end:
    assert np.array_equal(ws[:-1], np.tile(ramp[-2:], lay.N))  # the last interval, as before (not covered by the fix)
    ws = low.shift(np.append(ramp, 3.0), np.zeros(lay.nw), 0.2)[0].full().ravel()
    j = int(1 + 0.1 / (3.0 / (lay.N - 1)))  # Tr >= dt: the old interval holding the first new midpoint, 0.3 s
    assert j == 1 and list(ws[:2]) == list(ramp[2 * j:2 * j + 2]) and ws[-1] == pytest.approx(2.8)


def test_the_reference_steers_to_rest_within_the_bound(small, small_low):
    run = closed_loop(small_low, small.x0, 25.0)
    assert run.settle_time(1e-3) == pytest.approx(20.4)  # by DAQP; 20.6 s by qrqp
    assert np.abs(run.tau).max() <= 50.0
    assert run.taken[0] == small.cold_iterations and all(t == small.iterations for t in run.taken[1:])


def test_a_qp_whose_data_overflow_is_refused_and_the_plan_kept(small_low, small):
    ref = NmpcReference(small_low)
    p = np.asarray(small.vector_defaults)
    _, warm, _ = ref.step(ref.init(), small.x0, p, 0.2)
    tau, nxt, info = ref.step(warm, (1e10, 0.0, 0.0), p, 0.2)  # the rollout overflows
    assert info["taken"] == 0 and np.all(np.isfinite(tau)) and np.abs(tau).max() <= 50.0
    kept, _ = (v.full().ravel() for v in small_low.shift(warm["w"], warm["lam_x"], 0.2))
    assert np.array_equal(nxt["w"], kept)  # the plan as it was, moved on by one sample


def test_the_trust_region_bounds_each_qps_change_of_the_remaining_time(small_low, small):
    p = np.asarray(small.vector_defaults)
    w = small_low.guess(np.asarray(small.x0), p, 0.2).full().ravel()
    lbx, ubx = (v.full().ravel() for v in small_low.qp_data(w, np.asarray(small.x0), p, 0.2)[2:])
    assert lbx[-1] == -small.tr_step and ubx[-1] == small.tr_step


# -- the generated C --------------------------------------------------------------------------------------


@pytest.mark.c
def test_the_c_matches_the_virtual_machine_bit_for_bit(small):
    from harness.nmpc import run_nmpc_harness

    res = run_nmpc_harness(small, "double")
    assert res.ok, "\n".join(m.output for m in res.modes)
    assert {m.mode for m in res.modes} == {"vectors", "closed-loop", "api"}
    for m in res.modes[:2]:
        assert "worst |tau error| 0 N m, |plan error| 0, |multiplier error| 0, |x error| 0" in m.output


@pytest.mark.c
@pytest.mark.parametrize("old, new, caught", [
    ("state->warm = 1;\n    state->fallback", "state->warm = 0;\n    state->fallback", "warm after a step"),  # cold
    # the monitor: a hand-over forgotten, the fallback's torque not applied, the deadline not kept
    ("state->fallback = (trip != (rbsteer_real)0) ? 1 : 0;", "state->fallback = 0;", "the monitor's hand-over"),
    ("(void)memcpy(tau, tau_fb, sizeof tau);", "(void)tau_fb;", "tau"),
    ("(void)memcpy(state->monitor, m_next, sizeof m_next);", "zero(state->monitor, NM);", "the monitor's values"),
    ("call_shift(w, lam, &dt,", "call_shift(w, lam, &v[0],", "next plan"),  # shifts by j1 seconds, not dt
    ("(void)memcpy(state->lam_x, lam_next, sizeof lam_next);", "zero(state->lam_x, NW);", "next multipliers"),
])
def test_the_harness_catches_a_wrong_step(small, tmp_path, old, new, caught):
    """A mutant of the generated step: the vectors must catch it, and say where."""
    from harness.nmpc import TOLERANCES, build_nmpc_harness, nmpc_vectors
    from harness.run import _run_mode

    low = lower_nmpc(small, c_prefix(small))
    c_dir = tmp_path / "c"
    generate([small], c_dir)
    src = c_dir / f"{low.prefix}.c"
    text = src.read_text()
    assert text.count(old) == 1
    src.write_text(text.replace(old, new))
    exe = build_nmpc_harness(low, c_dir, tmp_path / "obj" / "h")
    vec = tmp_path / "v.txt"
    tol = TOLERANCES["double"]["vectors"]
    vec.write_text(f"tol {tol[0]} {tol[1]}\n" + "\n".join(nmpc_vectors(low, samples=4, others=1)) + "\n")
    res = _run_mode(exe, "vectors", vec)
    assert res.failed > 0 and f"FAIL {caught}" in res.output


@pytest.mark.c
@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_committed_nmpc_c_is_clean_under_strict_flags_and_refuses_float(cc, strict_make):
    committed = ROOT / "generated_c"
    strict = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Wdouble-promotion", "-Wconversion", "-Wshadow",
              "-Wstrict-prototypes", "-Wmissing-prototypes", "-Werror"]
    # the Makefile's builds under these flags, shared with tests/test_firmware_c.py: the float build holds the
    # designs validated in float (nmpc-detumble-m4f's whitened QP) and leaves the others out
    made = {real: strict_make(cc, real) for real in ("double", "float")}
    for real, run in made.items():
        assert run.returncode == 0 and not run.stderr, f"{real}: {run.stderr}"
    objects = {real: {p.name for p in run.folder.glob("*.o")} for real, run in made.items()}
    for name in NMPC:
        d = builtin(name)
        prefix = c_prefix(d)
        pair = {f"{prefix}.o", f"{prefix}_casadi.o"}
        assert pair <= objects["double"]
        if "float" in d.precisions:
            assert pair <= objects["float"]
            continue
        assert not pair & objects["float"]
        run = subprocess.run([cc, *strict, "-DRBSTEER_REAL=float", "-c", str(committed / f"{prefix}.c"), "-o",
                              "/dev/null"], capture_output=True, text=True)
        assert run.returncode != 0 and f"{prefix}_needs_double_precision" in run.stderr
    assert {n for n in NMPC if "float" in builtin(n).precisions} == {"nmpc-detumble-m4f"}


def test_the_harness_refuses_a_precision_the_design_is_not_validated_in():
    from harness.nmpc import run_nmpc_harness

    with pytest.raises(RbsteerError, match="validated in double only"):
        run_nmpc_harness(builtin("nmpc-detumble"), "float")


# -- the command line -----------------------------------------------------------------------------------


def test_simulate_reports_the_settling_time(capsys):
    assert main(["simulate", "--design", SMALL, "--t-final", "25"]) == 0
    out = capsys.readouterr().out
    assert "sampled every 0.2 s" in out and "from then to the end: at t = 20.4 s" in out


@pytest.mark.parametrize("argv, message", [
    (["--mode", "continuous"], "runs sampled only"),
    (["--delay", "200"], "must be shorter than the controller's sample"),
    (["--dt", "0"], "--dt must be > 0"),
    (["--tau-max", "-1"], "--tau-max must be > 0"),
    (["--body", "1,1,5"], "triangle"),
])
def test_simulate_refuses_bad_input_in_one_line(capsys, argv, message):
    assert main(["simulate", "--design", SMALL, *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and err.count("\n") == 1




def test_verify_lists_both_claims_with_their_kinds(capsys):
    import json

    assert main(["verify", "--design", SMALL, "--json"]) == 0
    claims = {c["id"]: c for c in json.loads(capsys.readouterr().out)}
    assert claims["torque-bound"]["kind"] == "exact" and claims["closed-loop-time"]["kind"] == "numerical"


def test_header_states_the_caps_and_sizes():
    h = (ROOT / "generated_c" / "rbs_nmpc_detumble.h").read_text()
    for text in ("#define RBS_NMPC_DETUMBLE_HORIZON 20", "#define RBS_NMPC_DETUMBLE_NW 41",
                 "#define RBS_NMPC_DETUMBLE_COLD_ITERATIONS 30", "#define RBS_NMPC_DETUMBLE_QP_MAX_ITER 100",
                 "torque-bound [requirement]: holds", "closed-loop-time: holds (numerical)", "Precision: double only"):
        assert text in h


def test_a_user_nmpc_file_goes_through_verify_and_generate(tmp_path, capsys):
    path = tmp_path / "my_nmpc.py"
    path.write_text("import dataclasses\nfrom design.library.nmpc_detumble import make_m4f\n\n"
                    "design = dataclasses.replace(make_m4f(), name='my-nmpc', horizon=6)\n")
    assert main(["verify", "--design", str(path)]) == 0
    assert "requirements held: 1" in capsys.readouterr().out
    assert main(["generate", "--design", str(path), "--out", str(tmp_path / "c")]) == 0
    header = (tmp_path / "c" / "rbs_my_nmpc.h").read_text()
    assert "#define RBS_MY_NMPC_HORIZON 6" in header and f"rbsteer verify --design {path}" in header


@pytest.mark.c
def test_the_float_build_stays_at_rest_once_there(tmp_path):
    """nmpc-detumble-m4f's C in float from (0.5, 0.5, 0.5) for 60 s, the plant in double: before the shift gave an
    ended plan no input, refused QPs at rest applied its stale last input (the full bound) at samples 203, 238,
    245 and 267-268, kicks of 0.017 rad/s, so the run settled only at 54.2 s; now it stays at rest from the
    sample the double build settles at, or within issue 19's 1.05 times it."""
    from design.rti import lower_nmpc
    from harness.nmpc import build_nmpc_harness
    from harness.nmpc_runs import NmpcRunner

    d = builtin("nmpc-detumble-m4f")
    low = lower_nmpc(d, c_prefix(d))
    generate([d], tmp_path / "c")
    settled = {}
    for real in ("double", "float"):
        exe = build_nmpc_harness(low, tmp_path / "c", tmp_path / f"obj-{real}" / "harness", real)
        (run,) = NmpcRunner(exe, d).batch(list(d.vector_defaults), [(tuple(d.plant.numeric_values), (0.5, 0.5, 0.5))],
                                          300, d.sample, clip=50.0)
        settled[real] = run.settled_at
    assert 0 < settled["double"] <= settled["float"] <= 1.05 * settled["double"], settled
