"""The rules the NMPC's gains need together (issue 22 section 2): Python refuses, the C refuses, the harness catches.

``t_guess = 150`` was accepted (> 0 was its only rule): Tr started above t_cap = 100 s,
every QP was refused and the body spun up with every step RBSTEER_OK. Each rule of
`design.nmpc.Nmpc.gain_rules` is one `design.rules.Rule`, rendered into the C's
params_set and step and decided in Python by `Rule.holds`.
"""

import math
import re
import subprocess

import pytest

from codegen.api import CODE
from codegen.generate import generate
from codegen.lowering import c_prefix
from codegen.toolchain import STD_FLAGS, WARN_FLAGS
from design.errors import DesignError, ParameterError
from design.library import builtin
from design.nmpc import COND_MAX, RHO_OVER_MU
from design.rti import lower_nmpc
from design.rules import Rule, check_values
from harness.build import find_compiler

SMALL = "nmpc-detumble-m4f"


def _with(d, **values):
    names = list(d.vector_names)
    p = list(d.vector_defaults)
    for k, v in values.items():
        p[names.index(k)] = v
    return p


#: (gain values, the rule's text they break): the issue's two values of t_guess, and each rule just past its edge,
#: for the whitened QP of the rigid body's designs (cond(H) <= 1 + (rho + eps) / mu: eps counts, so rho = 9999 mu
#: is past the edge).
BROKEN = [({"t_guess": 150.0}, "t_guess <= 100"), ({"t_guess": 1e16}, "t_guess <= 100"),
          ({"t_guess": 100.5}, "t_guess <= 100"),
          ({"rho": 1e4}, "rho + eps <= 9999 * mu"), ({"rho": 1e3, "mu": 0.09}, "rho + eps <= 9999 * mu"),
          ({"rho": 9999.0, "mu": 1.0}, "rho + eps <= 9999 * mu")]
#: Values on the accepted side of each edge.
KEPT = [{"t_guess": 100.0}, {"t_guess": 99.0}, {"rho": 1999.0}, {"rho": 9998.0, "mu": 1.0}]
#: The plain QP's numerical rule (nmpc-detumble, nmpc-reorient): broken and kept values.
PLAIN_BROKEN = [({"rho": 1e12 * 1e-4 * 2}, "rho <= 1e+12 * mu"), ({"rho": 1e6, "mu": 1e-7}, "rho <= 1e+12 * mu")]
PLAIN_KEPT = [{"rho": 1e8}, {"rho": 1e10, "mu": 1e-2}]


def test_rules_with_a_bound_or_a_scale_read_decide_and_render_alike():
    cap = Rule(("t_guess",), "<=", (), "the cap", const=100.0)
    assert cap.text() == "t_guess <= 100" and not cap.is_sign
    assert cap.holds({"t_guess": 100.0}) and not cap.holds({"t_guess": math.nan})
    assert cap.c_condition({"t_guess": 7}) == "v[7] <= (rbsteer_real)100"
    assert not cap.holds(cap.breaking({"t_guess": 20.0}))
    cond = Rule(("rho",), "<=", ("mu",), scale=1e12)
    assert cond.text() == "rho <= 1e+12 * mu" and cond.c_condition({"rho": 4, "mu": 5}) == \
        "v[4] <= (rbsteer_real)1e+12 * v[5]"
    assert cond.holds({"rho": 1e6, "mu": 1e-4}) and not cond.holds({"rho": 1e9, "mu": 1e-4})
    assert not cond.holds(cond.breaking({"rho": 1e6, "mu": 1e-4}))
    assert Rule(("a",), "<", ("b",)).holds({"a": 1.0, "b": 2.0})
    with pytest.raises(ValueError, match="scale is > 0"):
        Rule(("a",), "<=", ("b",), scale=0.0)
    with pytest.raises(ValueError, match="const is a finite number"):
        Rule(("a",), "<=", (), const=math.inf)


def test_the_defaults_hold_and_python_refuses_each_broken_rule():
    d = builtin(SMALL)
    assert [r.text() for r in d.gain_rules] == ["t_guess <= 100", "rho + eps <= 9999 * mu"]
    assert d.vector_valid(d.vector_defaults)
    for values, text in BROKEN:
        p = _with(d, **values)
        assert not d.vector_valid(p)
        with pytest.raises(ParameterError, match=re.escape(text)):
            check_values(d.vector_names, p, d.rules, d.vector_units)
    for values in KEPT:
        assert d.vector_valid(_with(d, **values)), values


def test_the_plain_qp_keeps_its_numerical_rule():
    d = builtin("nmpc-detumble")
    assert d.qp_form == "plain" and [r.text() for r in d.gain_rules] == ["t_guess <= 100", "rho <= 1e+12 * mu"]
    assert d.vector_valid(d.vector_defaults)
    for values, text in PLAIN_BROKEN:
        with pytest.raises(ParameterError, match=re.escape(text)):
            check_values(d.vector_names, _with(d, **values), d.rules, d.vector_units)
    for values in PLAIN_KEPT:
        assert d.vector_valid(_with(d, **values)), values


def test_the_whitened_rule_is_the_hessians_bound():
    """rho + eps <= (COND_MAX - 1) mu is cond(H) <= COND_MAX for H = rho P + eps E + mu I (P a projection, E the
    inputs' identity): at the edge the bound is COND_MAX exactly, and the numbers agree."""
    d = builtin(SMALL)
    rule = d.gain_rules[1]
    assert rule.scale == COND_MAX - 1 == 9999
    g = dict(d.default_gains)
    assert 1 + (g["rho"] + g["eps"]) / g["mu"] <= COND_MAX
    assert rule.holds(g) and not rule.holds(dict(g, rho=(COND_MAX - 1) * g["mu"]))


def test_a_design_whose_default_gains_break_a_rule_is_refused():
    import dataclasses

    d = builtin(SMALL)
    gains = tuple(dataclasses.replace(g, default=200.0) if g.name == "t_guess" else g for g in d.gains)
    with pytest.raises(DesignError, match=r"default gains break a rule: .*t_guess <= 100"):
        dataclasses.replace(d, gains=gains)
    assert RHO_OVER_MU == 1e12


_PROBE = r"""
#include <stdio.h>
#include "PREFIX.h"
/* One parameter vector per line of stdin: print params_set's code, then step's with those values. */
int main(void)
{
    rbsteer_real v[PREFIX_UP_NP];
    PREFIX_params prm;
    PREFIX_state st;
    rbsteer_real x[PREFIX_UP_NX], tau[PREFIX_UP_NU];
    double d;
    int i, rc;
    for (;;) {
        for (i = 0; i < PREFIX_UP_NP; ++i) {
            if (scanf("%lg", &d) != 1) {
                return 0;
            }
            v[i] = (rbsteer_real)d;
        }
        rc = PREFIX_params_set(&prm, v);
        (void)PREFIX_params_default(&prm);
        (void)PREFIX_init(&st);
        for (i = 0; i < PREFIX_UP_NX; ++i) {
            x[i] = (rbsteer_real)0.5;
        }
        printf("%d", rc);
        /* step re-checks the rules on the struct as given */
        {
            int k = 0;
#define SET(name) prm.name = v[k++];
            PREFIX_UP_PARAM_FIELDS(SET)
#undef SET
            (void)k;
        }
        printf(" %d\n", PREFIX_step(&st, &prm, x, (rbsteer_real)0.2, tau));
    }
}
"""


@pytest.mark.c
def test_the_committed_c_refuses_each_broken_rule_with_err_param(tmp_path):
    """params_set and step of the shipped generated_c/ (nmpc-detumble-m4f) on the same vectors as Python."""
    from pathlib import Path

    d = builtin(SMALL)
    prefix = c_prefix(d)
    gen = Path(__file__).resolve().parents[1] / "generated_c"
    header = (gen / f"{prefix}.h").read_text()
    fields = re.search(rf"#define ({prefix.upper()}\w*PARAM_FIELDS)\(", header)
    if fields is None:
        pytest.skip("the header has no X-macro of the parameter fields")
    src = tmp_path / "probe.c"
    up = prefix.upper()
    src.write_text(_PROBE.replace("PREFIX_UP_PARAM_FIELDS", fields.group(1)).replace("PREFIX_UP", up)
                   .replace("PREFIX", prefix))
    exe = tmp_path / "probe"
    cc = find_compiler()
    subprocess.run([cc, *STD_FLAGS, *WARN_FLAGS, "-O0", f"-I{gen}", str(src), str(gen / f"{prefix}.c"),
                    str(gen / f"{prefix}_casadi.c"), "-o", str(exe), "-lm"], check=True, capture_output=True)
    rows = [_with(d, **v) for v, _ in BROKEN] + [_with(d, **v) for v in KEPT]
    run = subprocess.run([str(exe)], input="\n".join(" ".join(repr(float(x)) for x in p) for p in rows) + "\n",
                         capture_output=True, text=True, check=True)
    codes = [tuple(int(c) for c in line.split()) for line in run.stdout.splitlines()]
    bad = (CODE["ERR_PARAM"], CODE["ERR_PARAM"])
    assert codes[:len(BROKEN)] == [bad] * len(BROKEN)
    assert all(c == (CODE["OK"], CODE["OK"]) for c in codes[len(BROKEN):]), codes


@pytest.mark.c
@pytest.mark.parametrize("rule", [0, 1], ids=["t_guess<=t_cap", "conditioning"])
def test_the_harness_catches_a_c_without_the_rule(tmp_path, rule):
    """The generated C with one gain rule's check deleted: the NMPC harness's vectors must fail on it."""
    from harness.nmpc import TOLERANCES, build_nmpc_harness, nmpc_vectors
    from harness.run import _run_mode

    d = builtin(SMALL)
    low = lower_nmpc(d, c_prefix(d))
    c_dir = tmp_path / "c"
    generate([d], c_dir)
    src = c_dir / f"{low.prefix}.c"
    text = src.read_text()
    index = {n: i for i, n in enumerate(d.vector_names)}
    cond = d.gain_rules[rule].c_condition(index)
    block = re.search(rf"    if \(!\({re.escape(cond)}\)\) {{[^\n]*\n        return 0;\n    }}\n", text)
    assert block is not None, cond
    src.write_text(text.replace(block.group(0), ""))
    exe = build_nmpc_harness(low, c_dir, tmp_path / "obj" / "h")
    vec = tmp_path / "v.txt"
    tol = TOLERANCES["double"]["vectors"]
    vec.write_text(f"tol {tol[0]} {tol[1]}\n" + "\n".join(nmpc_vectors(low, samples=4, others=1)) + "\n")
    res = _run_mode(exe, "vectors", vec)
    assert res.failed > 0 and "FAIL params_set's code" in res.output and "FAIL return code" in res.output

