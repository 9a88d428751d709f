"""Every value the estimator templates (estimator.h.j2, estimator.c.j2) print, computed here: templates only lay
them out."""

from __future__ import annotations

from ...context import (
    c_sizes,
    claim_lines,
    comment_safe,
    common_entries,
    design_ledger,
    function_entry,
    indent,
    param_entries,
    rule_entries,
    wrap,
)

__all__ = ["estimator_context", "ESTIMATOR_API_FUNCTIONS"]

#: The public functions of an estimator, in header order.
ESTIMATOR_API_FUNCTIONS = ("init", "params_default", "params_set", "step")
_SUM_DOC = ("/* a + b {sym} c as Python's Rule.holds decides it (see the closed-form designs' sources). */",)
_NONFINITE_DOC = ("/* 0 when every v[i] is finite, NaN otherwise: v - v is exactly 0 for a finite v. */",)


def estimator_context(low) -> dict:
    d = low.design
    pl = d.plant
    prefix = low.prefix
    claims = design_ledger(d)
    params = param_entries(d)
    index = {q["name"]: q["index"] for q in params}
    rules = rule_entries(d.rules, index)
    n = d.nz
    quantities = ", ".join(f"{e.name} = {e.text} [{e.unit}]" for e in d.estimated)
    inputs = (f"{', '.join(f'{i.name} [{i.unit}]' for i in pl.inputs)}, the inputs applied over the last sample"
              if d.inputs == "physical" else
              f"{', '.join(f'{i.command} [{i.command_unit}]' for i in pl.inputs)}, the commands over the last sample")
    plant = [f"Plant {pl.name}: {pl.description}.",
             f"Estimates: x = ({', '.join(pl.state_names)}), {pl.state_quantity} "
             f"[{', '.join(sorted({s.unit for s in pl.states}))}], and {quantities}.",
             f"Inputs of a step: the measured x and {inputs}."]
    algorithm = [
        "Algorithm: a discrete extended Kalman filter on the model's RK4 over dt (a run-time input): the state "
        f"z = ({', '.join(d.state_names)}) ({', '.join(e.name for e in d.estimated if e.scaled)} kept relative to "
        "their nominal values), P = A P A' + diag(q) dt, one scalar update per measured state (variance r), one "
        f"pseudo-measurement of each equality of the physical set (variance {d.projection.variance:g}), each in "
        "Joseph form; P symmetrised; the estimates projected onto the physical set: "
        f"{d.projection.text}. The first step after init takes x from the measurement, P = diag(r, p0).",
        d.notes,
    ]
    return {
        **common_entries(low, rules, _SUM_DOC),
        "double_only": tuple(d.precisions) == ("double",),
        "c_sizes": c_sizes(prefix, ("NX", "NU", "NP", "NZ", "NO")),
        "nonfinite_doc": _NONFINITE_DOC,
        "dt_checked_when": "",
        "state_refused": "(finite_all(s->z, NZ) == 0) || (finite_all(s->P, NZ * NZ) == 0) || "
                         "((s->warm != 0) && (s->warm != 1))",
        "fail_outputs": [{"out": "out", "n": "n"}],
        "init_statements": ["zero(state->z, NZ);", "zero(state->P, NZ * NZ);", "state->warm = 0;"],
        "claim_lines": claim_lines(claims),
        "plant_lines": wrap(plant),
        "design_note": " (extended Kalman filter of the state and the plant's identifiable quantities)",
        "trace_lines": [],
        "notes_lines": wrap([a for a in algorithm if a]),
        "param_fields_doc": " ".join(f"X({q['name']})" for q in params[:2]) + " ...",
        "init_doc": "A cold estimator: the next step starts from the measurement and the nominal values.",
        "extern_c_close": '} /* extern "C" */',
        "nx": pl.nx, "nu": pl.nu, "np": low.np, "nz": n, "no": low.nout,
        "x_doc": comment_safe(f"{pl.state_quantity} [{', '.join(sorted({s.unit for s in pl.states}))}]"),
        "tau_doc": comment_safe(inputs),
        "out_doc": comment_safe(f"x ({pl.nx}), then {', '.join(d.estimated_names)} in their units, then the "
                                f"variances of all {n} in their units squared"),
        "state_doc": comment_safe(", ".join(d.state_names)),
        "params": params,
        "param_fields": " ".join(f"X({q['name']})" for q in params),
        "default_params": ", ".join(f"{nm} = {v:g}" for nm, v in zip(pl.param_names, pl.numeric_values)),
        "functions": [
            function_entry("init", low.init, "const rbsteer_real *y, const rbsteer_real *p, rbsteer_real *z, "
                           "rbsteer_real *P", ["y", "p"], ["z", "P"]),
            function_entry("step", low.step, "const rbsteer_real *z, const rbsteer_real *P, const rbsteer_real *y, "
                           "const rbsteer_real *tau, const rbsteer_real *p, const rbsteer_real *dt, "
                           "rbsteer_real *z_next, rbsteer_real *P_next", ["z", "P", "y", "tau", "p", "dt"],
                           ["z_next", "P_next"]),
            function_entry("output", low.output, "const rbsteer_real *z, const rbsteer_real *P, "
                           "const rbsteer_real *p, rbsteer_real *out", ["z", "P", "p"], ["out"]),
        ],
        "api_names": [f"{prefix}_{fn}" for fn in ESTIMATOR_API_FUNCTIONS],
        "step_indent": indent(prefix, "step"),
        "precision_lines": wrap([f"Precision: validated in {', '.join(d.precisions)} (the harness's tolerances, "
                                 "docs/estimator.md)."]),
    }
