"""Every value a closed-form design's templates (design.h.j2, design.c.j2) print: templates only lay them out."""

from __future__ import annotations

from design.errors import DesignError

from ...context import (
    c_literal,
    c_sizes,
    claim_lines,
    comment_safe,
    common_entries,
    design_ledger,
    function_entry,
    indent,
    param_entries,
    real_literal,
    rule_entries,
    wrap,
)
from ...guards import requirement_guards
from ...increment import step_increment
from ...lowering import Lowered
from ...targets import CROSS

__all__ = ["design_context", "API_FUNCTIONS"]


#: The header's line on how step advances xi, by method.
_METHOD_DOC = {"rk4": "classical RK4 over one sample, x held", "euler": "explicit Euler over one sample, x held"}


#: The public functions of every controller, in header order (each carries the precision in its link name).
API_FUNCTIONS = ("init", "params_default", "params_set", "step", "control", "update")


#: The comments of the contract's helpers in a closed-form design's C.
_SUM_DOC = (
    "/* a + b {sym} c as Python's Rule.holds decides it: with the sum rounded to double. The",
    " * double build rounds the same sum. In the float build the double sum of two floats decides",
    " * exactly (for a, b >= 0, which the sign rules require), and so does TwoSum in float:",
    " * s + e == a + b without rounding (FLT_EVAL_METHOD 0), and no double arithmetic. */",
)
_NONFINITE_DOC = (
    "/* 0 when every v[i] is finite, NaN otherwise: v - v is exactly 0 for a finite v and NaN",
    " * for a NaN or an infinity. Branch-free, so the common case costs two operations a value. */",
)


def _plant_lines(d) -> list:
    pl = d.plant
    states = ", ".join(f"{s.name} [{s.unit}]" for s in pl.states)
    ins = ", ".join(f"{i.name} = {i.gain + ' ' if i.gain else ''}{i.command} [{i.unit}]" for i in pl.inputs)
    bounds = [f"|{i.name}| <= {i.bound:g} {i.unit}" for i in pl.inputs if i.bound is not None]
    limits = (f" Actuator bounds of the plant: {', '.join(bounds)}; this controller does not saturate its "
              "output, so the caller's actuator clips it." if bounds else "")
    paras = [f"Plant {pl.name}: {pl.description}.",
             f"State x = ({', '.join(pl.state_names)}), {pl.state_quantity}: {states}.",
             f"Inputs: {ins}; the law computes the normalised commands u = ({', '.join(pl.command_names)}) "
             f"[{', '.join(sorted({i.command_unit for i in pl.inputs}))}], and {', '.join(pl.input_names)} "
             f"are what the actuators apply.{limits}"]
    if pl.notes:
        paras.append(pl.notes)
    return wrap(paras)


def _assumptions(d, claims) -> list:
    pl = d.plant
    gains = [i.gain for i in pl.inputs if i.gain]
    if d.law_params:
        out = [f"The law reads {', '.join(d.law_params)}, computed from params {', '.join(pl.param_names)}: "
               "they must be the plant's true parameters."]
    elif not (d.xi_names and pl.params):
        out = ["The law reads none of the plant's parameters."]
    else:
        out = ["Adaptive: the law reads none of the plant's parameters; it estimates what it needs."]
        if gains:
            out[0] += (f" The physical inputs use the nominal {', '.join(gains)} of params: the law is exact "
                       "only when the commands enter with unit gain, i.e. when those are the true values.")
    guards, unchecked = requirement_guards(d)
    for c in claims:
        if c.requirement and c.condition:
            refused = (f" params_set and every call refuse parameters with "
                       f"{' or '.join(g.text().replace('!=', '=') for g in guards)} (RBSTEER_ERR_PARAM)."
                       if guards else "")
            rest = (f" Not checked at run time: {'; '.join(unchecked)}; there expect RBSTEER_ERR_RESULT."
                    if unchecked else "")
            out.append(f"Its V-dot identity holds where {c.condition}.{refused}{rest}")
    return wrap(out)


def design_context(low: Lowered) -> dict:
    d = low.design
    pl = d.plant
    prefix = low.prefix
    if low.np == 0:
        raise DesignError(f"design {d.name!r} is not generated: it has no run-time parameters (its plant has none "
                          "and it has no gains), and the C API's parameter struct needs at least one")
    claims = design_ledger(d)
    params = param_entries(d)
    index = {q["name"]: q["index"] for q in params}
    rules = rule_entries(d.rules, index, requirement_guards(d)[0])
    nxi = low.nxi
    xi_doc = d.xi_doc or d.xi_names
    in_units = sorted({i.unit for i in pl.inputs})
    cmd_units = sorted({i.command_unit for i in pl.inputs})
    xi_init = [real_literal(v) for v in d.xi0] or [real_literal(0.0)]
    dt_rules = d.sampling_rules(low.method)
    dt_rule = ("RBSTEER_ERR_DT (dt breaks a sampling rule, above), " if dt_rules else "")
    return {
        **common_entries(low, rules, _SUM_DOC),
        "dt_doc": "sample period [s], finite and > 0" + (", within the sampling rules" if dt_rules else ""),
        "dt_check_lines": wrap([
            "Whether step accepts the sample period dt with these parameters, without a state: RBSTEER_OK, or "
            f"RBSTEER_ERR_NULL, RBSTEER_ERR_DT (dt not finite or <= 0), RBSTEER_ERR_PARAM, {dt_rule}in that order, "
            "as step decides them. " + ("Call it when the sample period or the gains are chosen."
                                        if dt_rules else "No sampling rule is derived for this design.")]),
        "step_codes_lines": wrap([
            "Returns RBSTEER_OK, or: RBSTEER_ERR_NULL (a null pointer), RBSTEER_ERR_X (x not finite), "
            f"RBSTEER_ERR_DT (dt not finite or <= 0), RBSTEER_ERR_PARAM, {dt_rule}RBSTEER_ERR_STATE (state not "
            "finite), RBSTEER_ERR_RESULT (tau or the next state would not be finite, e.g. overflow), checked in "
            "that order. On error *state is left exactly as it was and tau_out is zero: the caller can retry "
            "with the next sample."]),
        # the C contract's values for this kind (contract.c.j2)
        "double_only": False,
        "c_sizes": c_sizes(prefix, ("NX", "NU", "NXI", "NP"), [("XI_STORAGE", max(1, nxi))]),
        "nonfinite_doc": _NONFINITE_DOC,
        "dt_checked_when": "(with_dt != 0) && ",
        "state_refused": ("(finite_all(s->xi, NXI) == 0) || ((sizeof(rbsteer_real) < sizeof(double)) && "
                          "(finite_all(s->xi_err, NXI) == 0))"),
        "fail_outputs": [{"out": "out1", "n": "n1"}, {"out": "out2", "n": "n2"}],
        "init_statements": [line for i, v in enumerate(xi_init)
                            for line in (f"state->xi[{i}] = {v};", f"state->xi_err[{i}] = (rbsteer_real)0;")],
        "method": low.method,
        "claim_lines": claim_lines(claims),
        "plant_lines": _plant_lines(d),
        # the header contract's values for this kind (contract.h.j2)
        "design_note": "",
        "trace_lines": [f"xi update:     {_METHOD_DOC[low.method]}"],
        "notes_lines": _assumptions(d, claims),
        "param_fields_doc": "X(j1) X(j2) ...",
        "init_doc": "The design's initial controller state.",
        "extern_c_close": "}",
        "cross_targets": "|".join(t.name for t in CROSS),
        "nx": pl.nx, "nu": pl.nu, "nxi": nxi, "np": low.np,
        "x_doc": comment_safe(f"{pl.state_quantity} [{', '.join(sorted({s.unit for s in pl.states}))}]"),
        "u_unit": comment_safe(", ".join(cmd_units)),
        "tau_unit": comment_safe(", ".join(in_units)),
        "tau_doc": comment_safe(f"{pl.input_quantity} {', '.join(pl.input_names)} [{', '.join(in_units)}]"),
        "xi_storage": max(1, nxi),
        "xi_storage_doc": (f"xi holds the {nxi} controller states." if nxi else
                           "This design has no controller states; xi[0] is unused padding (C99 has no "
                           "empty arrays)."),
        "xi": [{"index": i, "macro": n.upper(), "doc": comment_safe(doc), "init": c_literal(v)}
               for i, (n, doc, v) in enumerate(zip(d.xi_names, xi_doc, d.xi0))],
        "xi_init": xi_init,
        "xi_dot_null_doc": "may be NULL" if nxi == 0 else "must not be NULL",
        "params": params,
        "param_fields": " ".join(f"X({q['name']})" for q in params),
        "default_params": ", ".join(f"{n} = {v:g}" for n, v in zip(pl.param_names, pl.numeric_values)),
        "functions": [
            function_entry("control", low.control,
                            "const rbsteer_real *x, const rbsteer_real *xi, const rbsteer_real *p, "
                            "rbsteer_real *u, rbsteer_real *tau",
                            ["x", "xi", "p"], ["u", "tau"]),
            function_entry("update", low.update,
                            "const rbsteer_real *x, const rbsteer_real *xi, const rbsteer_real *p, "
                            "rbsteer_real *xi_dot",
                            ["x", "xi", "p"], ["xi_dot"]),
            function_entry("step", step_increment(low),
                            "const rbsteer_real *x, const rbsteer_real *xi, const rbsteer_real *p, "
                            "const rbsteer_real *dt, rbsteer_real *tau, rbsteer_real *delta",
                            ["x", "xi", "p", "dt"], ["tau", "delta"]),
        ],
        "api_names": [f"{prefix}_{fn}" for fn in API_FUNCTIONS],
        "step_indent": indent(prefix, "step"),
        "control_indent": indent(prefix, "control"),
        "update_indent": indent(prefix, "update"),
    }
