"""Every value the NMPC templates (nmpc.h.j2, nmpc.c.j2) print, computed here: templates only lay them out."""

from __future__ import annotations

import textwrap

import casadi as ca

from design.qp_daqp import DAQP_VERSION
from design.rti import monitor_values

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

__all__ = ["nmpc_context", "NMPC_API_FUNCTIONS"]

#: The public functions of an NMPC controller, in header order.
NMPC_API_FUNCTIONS = ("init", "params_default", "params_set", "step")
#: The comments of the contract's helpers in an NMPC design's C.
_SUM_DOC = ("/* a + b {sym} c as Python's Rule.holds decides it (see the closed-form designs' sources). */",)
_NONFINITE_DOC = ("/* 0 when every v[i] is finite, NaN otherwise: v - v is exactly 0 for a finite v. */",)


def _solver_doc(d) -> str:
    """The QP solver as the header names it: which, its version and licence."""
    if d.qp_solver == "daqp":
        return (f"DAQP {DAQP_VERSION} (a dual active-set solver for embedded MPC by Daniel Arnstrom, MIT licence; "
                "its C compiled from its own sources, rbsteer_daqp.c beside this file with DAQP's licence, no heap)")
    return f"CasADi {ca.__version__}'s qrqp (LGPL-3.0, generated with the rest by CasADi)"


def _retry_doc(d) -> str:
    if d.cold_retry <= 1:
        return ""
    return (f"; when that plan's end misses the set point by more than {d.cold_miss:g}, {d.cold_iterations} more "
            f"from the guess with its Tr {d.cold_retry:g} times as long, the plan that misses less kept")


def _daqp_lines(prefix: str) -> list:
    """The lines of the controller's source that compile DAQP into it, before its own macros (DAQP's
    rbsteer_daqp.c leaves none of its own behind)."""
    return [f"/* The QP solver, DAQP {DAQP_VERSION} (MIT licence, at the top of rbsteer_daqp.c), compiled from its",
            f" * sources with its external names prefixed {prefix}_ and suffixed with the precision. */",
            f"#define RBSTEER_DAQP_PREFIX {prefix}",
            '#include "rbsteer_daqp.c"',
            ""]

def _stack_doc(low) -> str:
    worst = max(low.functions, key=lambda f: f.sz_w())
    nw = low.nw
    own = nw * nw + 10 * nw + low.np + low.design.plant.nu + 1  # the step's own arrays (nmpc.c.j2)
    return (f"Stack: no recursion, no VLA; step keeps CasADi's work arrays on the stack: the largest, "
            f"{worst.name()}'s, {worst.sz_w()} reals and {worst.sz_iw()} ints, plus the step's own {own} reals "
            "(measured figures in docs/performance.md).")


def _precision_doc(d) -> str:
    if tuple(d.precisions) != ("double",):
        return f"Precision: validated in {', '.join(d.precisions)}."
    return ("Precision: double only. The QP's Hessian J_r'J_r + mu I has a condition number near 1e8 (measured "
            "4.6e7 to 8.8e7 along the run from x0), so float's 6e-8 leaves no correct digit in the solve: a float "
            "build takes other QP steps and follows another path than the one verified (docs/nmpc.md), so it does "
            "not compile.")


def _coupling_doc(fb) -> str:
    return "" if fb.coupling is None else ", or " + fb.coupling.rule_text


def _monitor_doc(d) -> str:
    """The comment on the state's monitor array, its values in order (`design.rti.monitor_values`)."""
    doc = "at the cold start: the plan's energy envelope, E(x), the plan's Tr [s]; then the time since [s]"
    if d.fallback is not None and d.fallback.coupling is not None:
        doc += "; the last measured x; the coupling estimate's sums of dt phi dx and of (dt phi)^2"
    return doc


def _fallback_doc(d) -> list:
    fb = d.fallback
    if fb is None:
        return []
    return [f"Monitor and fallback (claim no-spin-up): each step checks its plan and hands the actuators over to "
            f"a verified fallback law, {fb.text} (E' = sum tau_i y_i <= 0 on every body), on the first sample where "
            f"every QP was refused {fb.refused_samples} samples running, Tr leaves [0, {d.t_cap:g}] s, E(x) exceeds "
            f"{fb.energy_ratio:g} times the cold plan's energy envelope (the most E over its predicted states), or "
            f"Tr exceeds {fb.rest_time:g} s and what is left of "
            f"{fb.deadline_ratio:g} times the cold plan's Tr, or {fb.harm_deadline_ratio:g} times it while E(x) is "
            "above its value at the cold start" + _coupling_doc(fb) + ". The hand-over is latched: state.fallback is 1 "
            "and every "
            "later step applies the fallback law (no QP, still RBSTEER_OK) until init. The caller reads "
            "state.fallback after each step."]


def nmpc_context(low) -> dict:
    d = low.design
    pl = d.plant
    prefix = low.prefix
    claims = design_ledger(d)
    params = param_entries(d)
    index = {q["name"]: q["index"] for q in params}
    rules = rule_entries(d.rules, index)
    in_units = sorted({i.unit for i in pl.inputs})
    lay = d.layout
    assert lay.tr == lay.nw - 1, "the C's step reads Tr as the plan's last element"
    plant = [f"Plant {pl.name}: {pl.description}.",
             f"State x = ({', '.join(pl.state_names)}), {pl.state_quantity}: "
             f"{', '.join(f'{s.name} [{s.unit}]' for s in pl.states)}.",
             f"Inputs: {', '.join(f'{i.name} [{i.unit}]' for i in pl.inputs)}, computed directly (the plan is in "
             f"physical inputs) and clipped to |tau_i| <= tau_max."]
    if pl.notes:
        plant.append(pl.notes)
    algorithm = [
        f"Algorithm: minimum-time NMPC over N = {lay.N} intervals (the first of dt, then N - 1 of Tr/(N - 1)), "
        f"single shooting with the plant's RK4; each sample {d.iterations} Gauss-Newton QP(s) ({d.cold_iterations} "
        f"on a cold state{_retry_doc(d)}) solved by {_solver_doc(d)} with at most {d.qp_max_iter} iterations, "
        "warm-started "
        "from the previous plan shifted by dt; the QP's answer is projected onto its bounds, one QP moves Tr by "
        f"at most {d.tr_step:g} s, and Tr <= {d.t_cap:g} s. The parameters j1, j2, j3 are the controller's model of "
        "the body.",
        d.notes,
    ]
    return {
        **common_entries(low, rules, _SUM_DOC),
        # the C contract's values for this kind (contract.c.j2)
        "double_only": tuple(d.precisions) == ("double",),
        "c_sizes": c_sizes(prefix, ("NX", "NU", "NP", "NW")),
        "nonfinite_doc": _NONFINITE_DOC,
        "dt_checked_when": "",
        "state_refused": ("(finite_all(s->w, NW) == 0) || (finite_all(s->lam_x, NW) == 0) || "
                          "((s->warm != 0) && (s->warm != 1))"
                          + (" || ((s->fallback != 0) && (s->fallback != 1)) || (s->refused < 0) || "
                             "(s->refused > REFUSED_SAMPLES) || (finite_all(s->monitor, NM) == 0)"
                             if d.fallback else "")),
        "fail_outputs": [{"out": "out", "n": "n"}],
        "init_statements": ["zero(state->w, NW);", "zero(state->lam_x, NW);", "state->warm = 0;"]
        + (["state->fallback = 0;", "state->refused = 0;", "zero(state->monitor, NM);"] if d.fallback else []),
        "monitor_values": len(monitor_values(d)),
        "monitor_lines": textwrap.wrap("monitor: " + _monitor_doc(d), 100),
        "fallback": d.fallback is not None,
        "refused_samples": d.fallback.refused_samples if d.fallback else 0,
        "fallback_lines": wrap(_fallback_doc(d)),
        "claim_lines": claim_lines(claims),
        "plant_lines": wrap(plant),
        # the header contract's values for this kind (contract.h.j2)
        "design_note": f" (NMPC by real-time iteration, sized for {comment_safe(d.target)})",
        "trace_lines": [],
        "notes_lines": wrap([a for a in algorithm if a]),
        "param_fields_doc": " ".join(f"X({q['name']})" for q in params[:2]) + " ...",
        "init_doc": "A cold controller: the next step starts from the cold guess.",
        "extern_c_close": '} /* extern "C" */',
        "nx": pl.nx, "nu": pl.nu, "np": low.np, "nw": lay.nw, "horizon": lay.N,
        "cold_iterations": d.cold_iterations, "iterations": d.iterations, "qp_max_iter": d.qp_max_iter,
        "x_doc": comment_safe(f"{pl.state_quantity} [{', '.join(sorted({s.unit for s in pl.states}))}]"),
        "tau_doc": comment_safe(f"{pl.input_quantity} {', '.join(pl.input_names)} [{', '.join(in_units)}]"),
        "stack_lines": wrap([_stack_doc(low)]),
        "params": params,
        "param_fields": " ".join(f"X({q['name']})" for q in params),
        "default_params": ", ".join(f"{n} = {v:g}" for n, v in zip(pl.param_names, pl.numeric_values)),
        "functions": [
            function_entry("guess", low.guess, "const rbsteer_real *x, const rbsteer_real *p, "
                            "const rbsteer_real *dt, rbsteer_real *w_out", ["x", "p", "dt"], ["w_out"]),
            function_entry("qp_data", low.qp_data, "const rbsteer_real *plan, const rbsteer_real *x, "
                            "const rbsteer_real *p, const rbsteer_real *dt, rbsteer_real *h, rbsteer_real *g, "
                            "rbsteer_real *lbx, rbsteer_real *ubx", ["plan", "x", "p", "dt"], ["h", "g", "lbx", "ubx"]),
        ] + ([] if low.qp is None else [
            function_entry("qp", low.qp, "const rbsteer_real *h, const rbsteer_real *g, const rbsteer_real *lbx, "
                            "const rbsteer_real *ubx, const rbsteer_real *lam_x, rbsteer_real *dw, "
                            "rbsteer_real *lam_out",
                            ["h", "g", "NULL", "NULL", "NULL", "lbx", "ubx", "NULL", "lam_x", "NULL"],
                            ["dw", "NULL", "NULL", "lam_out"])]) + [
            function_entry("update", low.update, "const rbsteer_real *plan, const rbsteer_real *dw, "
                            "const rbsteer_real *lbx, const rbsteer_real *ubx, const rbsteer_real *p, "
                            "rbsteer_real *w_out, rbsteer_real *viol", ["plan", "dw", "lbx", "ubx", "p"],
                            ["w_out", "viol"]),
            function_entry("shift", low.shift, "const rbsteer_real *plan, const rbsteer_real *lam_x, "
                            "const rbsteer_real *dt, rbsteer_real *w_out, rbsteer_real *lam_out",
                            ["plan", "lam_x", "dt"], ["w_out", "lam_out"]),
            function_entry("output", low.output, "const rbsteer_real *plan, const rbsteer_real *p, "
                            "rbsteer_real *tau", ["plan", "p"], ["tau"]),
        ] + ([function_entry("monitor", low.monitor, "const rbsteer_real *x, const rbsteer_real *plan, "
                             "const rbsteer_real *p, const rbsteer_real *m, const rbsteer_real *refused, "
                             "const rbsteer_real *warm, const rbsteer_real *dt, rbsteer_real *trip, "
                             "rbsteer_real *m_next, rbsteer_real *tau_fb",
                             ["x", "plan", "p", "m", "refused", "warm", "dt"],
                             ["trip", "m_next", "tau_fb"])] if low.monitor is not None else [])
        + ([function_entry("miss", low.miss, "const rbsteer_real *plan, const rbsteer_real *x, "
                           "const rbsteer_real *p, const rbsteer_real *dt, rbsteer_real *miss",
                           ["plan", "x", "p", "dt"], ["miss"])] if low.miss is not None else []),
        "api_names": [f"{prefix}_{fn}" for fn in NMPC_API_FUNCTIONS],
        "step_indent": indent(prefix, "step"),
        "precision_lines": wrap([_precision_doc(d)]),
        "qp_solver_name": "DAQP" if low.qp is None else "qrqp",
        "cold_retry": repr(float(d.cold_retry)) if d.cold_retry > 1 else None,
        "cold_miss": repr(float(d.cold_miss)),
        "t_cap": repr(float(d.t_cap)),
        "daqp": {"tol": repr(float(d.qp_tol)), "max_iter": d.qp_max_iter} if low.qp is None else None,
        "solver_lines": _daqp_lines(prefix) if low.qp is None else [],
    }
