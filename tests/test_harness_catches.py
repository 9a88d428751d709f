"""The harness against deliberately broken API templates (the shared contract: for every kind), and the
parameter checks the proof needs."""

import jinja2
import numpy as np
import pytest

import codegen.context
import codegen.render
from codegen.guards import Guard, guards_hold, requirement_guards
from design.library import builtin
from harness.nmpc import run_nmpc_harness
from harness.run import run_harness
from harness.vectors import params_valid, rule_edges

SMOOTH = builtin("smooth-steering")


def _with_template(monkeypatch, edit, template):
    """Make codegen render ``template`` edited by ``edit`` (the edit must change it)."""
    real_env = codegen.render.environment
    src = real_env().loader.get_source(real_env(), template)[0]
    bad = edit(src)
    assert bad != src, "the corruption did not apply"

    def environment():
        env = real_env()
        env.loader = jinja2.ChoiceLoader([jinja2.DictLoader({template: bad}), env.loader])
        return env

    monkeypatch.setattr(codegen.render, "environment", environment)


def _vectors_output(design, real="double"):
    res = run_harness(design, real, n_random=50, steps=200)
    return res, res.modes[0]


#: One design of each kind: a closed-form law and an NMPC (the cheaper of the two built-ins).
KINDS = {"closed-form": "paper-known", "nmpc": "nmpc-detumble-m4f"}


def _kind_vectors(kind):
    """The vectors mode of the harness of the built-in design of ``kind``, generated from the templates now."""
    if kind == "nmpc":
        res = run_nmpc_harness(builtin(KINDS[kind]), "double", samples=10)
    else:
        res = run_harness(builtin(KINDS[kind]), "double", n_random=20, steps=100)
    return res, res.modes[0]


#: The contract's (contract.c.j2) first check, and the error return of every call's entry.
X_CHECK = "    if (finite_all(x, NX) == 0) {\n        return RBSTEER_ERR_X;\n    }\n"
ENTRY_ERROR = "    if (rc != RBSTEER_OK) {\n        return fail({{ outputs }}, rc);\n"


@pytest.mark.c
@pytest.mark.parametrize("kind", list(KINDS))
def test_the_shared_contract_without_its_x_check_fails_the_harness_of_every_kind(monkeypatch, kind):
    """The finiteness check of x dropped (it checks none of x's values; x stays used, so the C still compiles)."""
    _with_template(monkeypatch, lambda s: s.replace(X_CHECK, X_CHECK.replace("x, NX", "x, 0")), "contract.c.j2")
    res, vec = _kind_vectors(kind)
    assert not res.ok and vec.failed > 0
    assert ("return code 6, expected 2" if kind == "closed-form" else "FAIL return code") in vec.output


@pytest.mark.c
@pytest.mark.parametrize("kind", list(KINDS))
def test_the_shared_contract_writing_the_state_before_an_error_return_fails_the_harness_of_every_kind(
        monkeypatch, kind):
    _with_template(monkeypatch, lambda s: s.replace(ENTRY_ERROR, ENTRY_ERROR.replace(
        "{\n", "{\n        (void)memset((void *)state, 0xff, sizeof *state);\n", 1)), "contract.c.j2")
    res, vec = _kind_vectors(kind)
    assert not res.ok and vec.failed > 0
    assert ("state changed on error" if kind == "closed-form" else "FAIL state untouched on error") in vec.output


@pytest.mark.c
def test_params_set_storing_two_gains_swapped_fails_the_harness(monkeypatch):
    _with_template(monkeypatch, lambda s: s.replace(
        "    params->{{ q.name }} = values[{{ q.index }}];",
        '    params->{{ {"c1": "c2", "c2": "c1"}.get(q.name, q.name) }} = values[{{ q.index }}];'), "contract.c.j2")
    res, vec = _vectors_output(SMOOTH)
    assert not res.ok and vec.failed > 0
    assert "a field does not hold the value given for it" in vec.output


@pytest.mark.c
def test_step_checking_dt_before_x_fails_the_harness(monkeypatch):
    dt_check = ("    if ({{ dt_checked_when }}!(isfinite(dt) && (dt > (rbsteer_real)0))) {\n"
                "        return RBSTEER_ERR_DT;\n    }\n")
    _with_template(monkeypatch, lambda s: s.replace(X_CHECK + dt_check, dt_check + X_CHECK), "contract.c.j2")
    res, vec = _vectors_output(builtin("paper-known"))
    assert not res.ok
    assert "return code 3, expected 2" in vec.output


@pytest.mark.c
def test_a_rounded_triangle_inequality_fails_the_float_harness(monkeypatch):
    """The rules summed in float (what the C did before) accept j = (1, 0.75 eps, 1 + eps): Python refuses it."""
    monkeypatch.setattr(codegen.context, "rule_c", lambda rule, index: rule.c_condition(index))
    res, vec = _vectors_output(builtin("paper-known"), "float")
    assert not res.ok and "return code 0, expected 4" in vec.output


def test_the_requirement_condition_becomes_a_guard():
    guards, unchecked = requirement_guards(SMOOTH)
    assert [(g.name, g.other, g.sign) for g in guards] == [("j1", "j2", 1)] and not unchecked
    assert guards[0].text() == "j1 != j2" and guards[0].source == "J12 != 0"
    assert requirement_guards(builtin("paper-known")) == ((), ())
    p = list(SMOOTH.vector_defaults)
    assert params_valid(SMOOTH, p)
    p[1] = p[0]
    assert SMOOTH.vector_valid(p) and not guards_hold(SMOOTH, p) and not params_valid(SMOOTH, p)


def test_guards_render_for_c_and_decide_in_python():
    g = Guard("a", "b", -1)
    assert g.text() == "a != -b" and g.c_condition({"a": 0, "b": 3}) == "v[0] != -v[3]"
    assert not g.holds({"a": 2.0, "b": -2.0}) and g.holds({"a": 2.0, "b": 2.0})
    assert Guard("k").c_condition({"k": 4}) == "v[4] != (rbsteer_real)0"


def test_rule_edges_straddle_the_triangle_inequality():
    """In float, a + b rounds onto c where Python's double sum does not: refused; the twin is accepted."""
    d = builtin("paper-known")
    edges = rule_edges(d, "float")
    assert len(edges) == 6  # three triangle rules, a refused vector and an accepted twin each
    for refused, accepted in zip(edges[::2], edges[1::2]):
        assert [float(np.float32(v)) for v in refused] == refused  # exact in float
        assert not params_valid(d, refused) and params_valid(d, accepted)
    a, b, c = edges[0][:3]
    assert np.float32(a) + np.float32(b) >= np.float32(c)  # what summing in float would accept


def _bits(v: float) -> str:
    import struct

    return struct.pack(">f", v).hex()


def test_host_identical_is_bit_for_bit_without_a_library_call_and_within_the_ulp_bound_with_one():
    """fast-steering's control and step call powf, its update nothing (codegen.libm): a 1-bit difference passes in
    control, fails in update; a difference past LIBM_ULPS x FLT_EPSILON x scale fails in control too."""
    from codegen.lowering import lower
    from harness.run import ModeResult
    from harness.target import LIBM_ULPS, TARGETS, _identical
    from harness.vectors import EPS, Record

    low = lower(builtin("fast-steering"))
    nu = low.design.plant.nu
    recs = [Record("C", 0, [], [2.0] * 2 * nu, [100.0] * 2 * nu), Record("U", 0, [], [2.0] * 3, [100.0] * 3)]
    one_bit_up = np.nextafter(np.float32(2.0), np.float32(3.0))
    far = float(np.float32(2.0 + 2 * LIBM_ULPS * EPS["float"] * 100.0))

    def dump(record, values):
        return f"= {record} 0 " + " ".join(_bits(v) for v in values)

    def compare(control, update):
        host = ModeResult("vectors", 2, 0, "\n".join([dump(1, [2.0] * 2 * nu), dump(2, [2.0] * 3)]), 0)
        tgt = ModeResult("vectors", 2, 0, "\n".join([dump(1, control), dump(2, update)]), 0)
        return _identical(host, tgt, TARGETS["cortex-m4f"], low, recs)

    assert (compare([2.0] * 2 * nu, [2.0] * 3)).failed == 0
    near = compare([one_bit_up] + [2.0] * (2 * nu - 1), [2.0] * 3)
    assert near.failed == 0 and "records through powf" in near.output and "1 did" in near.output
    assert compare([2.0] * 2 * nu, [one_bit_up, 2.0, 2.0]).failed == 1  # no library call: bit for bit
    assert compare([far] + [2.0] * (2 * nu - 1), [2.0] * 3).failed == 1  # past the stated bound
