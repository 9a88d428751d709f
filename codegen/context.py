"""Every value the templates print, computed here: templates only lay them out."""

from __future__ import annotations

import hashlib
import textwrap
from functools import cache
from importlib import metadata

import casadi as ca

from design.claim import FAILS, UNDECIDED
from design.errors import DesignError
from design.ledger import design_claims
from design.paper.claims import paper_claims

from .api import RETURN_CODES
from .guards import requirement_guards
from .increment import step_increment
from .lowering import Lowered, param_names
from .render import CMAKE_TOOLCHAIN
from .targets import CMAKE_DEFAULT, CROSS
from .toolchain import STD_FLAGS, STRICT_FLAGS, WARN_FLAGS

__all__ = ["RBSTEER_VERSION", "API_FUNCTIONS", "spec_hash", "comment_safe", "design_ledger", "design_context",
           "global_context", "c_literal", "real_literal", "rule_c", "rule_entries", "common_entries",
           "c_sizes"]

RBSTEER_VERSION = metadata.version("rbsteer")
_WIDTH = 86


#: The header's line on how step advances xi, by method.
_METHOD_DOC = {"rk4": "classical RK4 over one sample, x held", "euler": "explicit Euler over one sample, x held"}


def c_literal(value: float) -> str:
    """A float as a C double literal that round-trips (repr is shortest round-trip)."""
    text = repr(float(value))
    return text if any(c in text for c in ".en") else text + ".0"


def real_literal(value: float) -> str:
    """A float as a literal of the working precision: exact in double, the nearest float in float."""
    return f"(rbsteer_real){c_literal(value)}"


#: The public functions of every controller, in header order (each carries the precision in its link name).
API_FUNCTIONS = ("init", "params_default", "params_set", "step", "control", "update")


#: The C helper deciding a + b op c exactly (contract.c.j2), by operator.
_SUM_HELPERS = {">=": "sum_ge", ">": "sum_gt"}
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


def rule_c(rule, index) -> str:
    """A `design.rules.Rule` as a C condition that decides exactly what `Rule.holds` decides.

    Python sums in double. A sign rule compares one value with 0: exact in any
    precision. A rule ``a + b op c`` (the triangle inequality) goes to the C helper
    ``sum_ge`` or ``sum_gt``: the plain sum in double, as Python sums; in float the
    exact sum (TwoSum), which is what Python's double sum of two floats decides (for
    a, b >= 0; see docs/c-api.md). Other shapes are summed in the working
    precision, left to right as Python does: exact agreement in the double build.
    """
    if len(rule.lhs) == 2 and len(rule.rhs) == 1:
        a, b = (f"v[{index[n]}]" for n in rule.lhs)
        return f"{_SUM_HELPERS[rule.op]}({a}, {b}, v[{index[rule.rhs[0]]}]) != 0"
    if rule.is_sign:  # the zero typed for the working precision (MISRA C:2012 rule 10.4)
        return f"v[{index[rule.lhs[0]]}] {rule.op} (rbsteer_real)0"
    return rule.c_condition(index)


def spec_hash(low: Lowered) -> str:
    """sha256 of the CasADi Functions' serialisations: changes whenever the C's arithmetic would."""
    h = hashlib.sha256()
    for f in low.functions:
        h.update(f.name().encode())
        h.update(f.serialize().encode())
    return h.hexdigest()


@cache
def design_ledger(design) -> list:
    """Every claim of ``design`` from the ledger: the paper's about it (a paper design) and its own.

    The requirement ``vdot`` is decided here too; a design whose requirement fails, or
    that the checks cannot decide, is not generated.
    """
    claims = (paper_claims(design) if design.paper else []) + design_claims(design)
    (req,) = [c for c in claims if c.requirement]
    if req.verdict in (FAILS, UNDECIDED):
        what = {"vdot": "its claimed V-dot", "torque-bound": "its torque bound"}.get(req.id, f"its claim {req.id}")
        failed = ("is not an identity of its closed loop" if req.id == "vdot" else f"does not hold ({req.statement})")
        why = f"{what} {failed}" if req.verdict == FAILS else f"the checks cannot decide {what}"
        raise DesignError(f"design {design.name!r} is not generated: {why} ({req.evidence}); run "
                          f"`rbsteer verify --design {design.source or design.name}`")
    return claims


def _claim_lines(claims) -> list:
    """One entry per claim: 'id: verdict condition (kind) -- statement [figure]', wrapped for a C comment."""
    lines = []
    for c in claims:
        cond = f" {c.condition}" if c.condition else ""
        req = " [requirement]" if c.requirement else ""
        kind = f" ({c.kind})" if c.kind != "exact" else ""
        figure = f" [{c.figure}]" if c.figure else ""
        text = f"{c.id}{req}: {c.verdict}{cond}{kind} -- {c.statement}{figure}"
        lines += textwrap.wrap(comment_safe(text), _WIDTH - 4, subsequent_indent="    ", break_on_hyphens=False)
    return lines


def _wrap(paragraphs) -> list:
    return [line for a in paragraphs for line in textwrap.wrap(comment_safe(a), _WIDTH, break_on_hyphens=False)]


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
    return _wrap(paras)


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
    return _wrap(out)


def _param_entries(d) -> list:
    pl, units = d.plant, d.vector_units
    values = tuple(pl.numeric_values) + tuple(g.default for g in d.gains)
    docs = [q.doc for q in pl.params] + [g.doc or f"gain {g.name}" for g in d.gains]
    signs = {r.lhs[0]: r.op for r in d.rules if r.is_sign}
    out = []
    for i, name in enumerate(param_names(d)):
        rule = f", {signs[name]} 0" if name in signs else ""
        out.append({"index": i, "name": name, "doc": comment_safe(docs[i]), "unit": comment_safe(units[name]),
                    "default": c_literal(values[i]), "default_c": real_literal(values[i]),
                    "rule": f", finite{rule}"})
    return out


def _indent(prefix: str, fn: str) -> str:
    return " " * len(f"int {prefix}_{fn}(")


def _function_entry(role, f: ca.Function, params, args, results):
    return {
        "role": role,
        "name": f.name(),
        "signature": f"{f.name()}: ({', '.join(f.name_in())}) -> ({', '.join(f.name_out())})",
        "params": params,
        "args": args,
        "results": results,
        "sz_arg": f.sz_arg(), "sz_res": f.sz_res(), "sz_iw": f.sz_iw(), "sz_w": f.sz_w(),
        "sz_arg_c": f"{f.name()}_SZ_ARG", "sz_res_c": f"{f.name()}_SZ_RES",
        # C99 has no empty arrays: one element where CasADi needs none.
        "sz_iw_c": f"({f.name()}_SZ_IW > 0) ? {f.name()}_SZ_IW : 1",
        "sz_w_c": f"({f.name()}_SZ_W > 0) ? {f.name()}_SZ_W : 1",
    }


def comment_safe(text: str) -> str:
    """Free text (descriptions, docs, labels, statements) made safe inside a C block comment."""
    return text.replace("*/", "* /").replace("/*", "/ *")


def rule_entries(rules, index, guards=()) -> list:
    """The C condition and comment of each validity rule (and each requirement guard)."""
    out = [{"c": rule_c(r, index), "text": comment_safe(r.text() + (f" ({r.label})" if r.label else ""))}
           for r in rules]
    return out + [{"c": g.c_condition(index), "text": f"{g.text()} (the requirement needs {g.source})"}
                  for g in guards]


def c_sizes(prefix: str, names, extra=()) -> list:
    """The short size macros of a <prefix>.c (``NX`` for ``<PREFIX>_NX``, ...), then ``extra`` (name, value) pairs."""
    return [{"name": n, "value": f"{prefix.upper()}_{n}"} for n in names] + [{"name": n, "value": v}
                                                                           for n, v in extra]


def common_entries(low, rules, sum_doc) -> dict:
    """What every design's files print the same way: names, versions, the spec hash, the rules.

    ``sum_doc``: the comment lines over each exact-sum helper, ``{sym}`` standing for its operator.
    """
    d = low.design
    prefix = low.prefix
    return {
        "design": d.name,
        "description": comment_safe(d.description),
        "prefix": prefix,
        "PREFIX": prefix.upper(),
        "guard": f"{prefix.upper()}_H",
        "casadi_version": ca.__version__,
        "rbsteer_version": RBSTEER_VERSION,
        "spec_hash": spec_hash(low),
        "verify_hint": f"rbsteer verify --design {d.source or d.name}",
        "rules": rules,
        "exact_sum_ops": [{"name": name, "sym": op, "doc": [line.format(sym=op) for line in sum_doc]}
                          for op, name in _SUM_HELPERS.items() if any(r["c"].startswith(f"{name}(") for r in rules)],
        "rule_lines": _wrap(["Validity rules of the parameters (params_set and every call refuse values that "
                             "break one, with RBSTEER_ERR_PARAM): every value finite; "
                             + "; ".join(r["text"] for r in rules) + "."]) if rules
        else _wrap(["Validity rule of the parameters: every value finite."]),
    }


def design_context(low: Lowered) -> dict:
    d = low.design
    pl = d.plant
    prefix = low.prefix
    if low.np == 0:
        raise DesignError(f"design {d.name!r} is not generated: it has no run-time parameters (its plant has none "
                          "and it has no gains), and the C API's parameter struct needs at least one")
    claims = design_ledger(d)
    params = _param_entries(d)
    index = {q["name"]: q["index"] for q in params}
    rules = rule_entries(d.rules, index, requirement_guards(d)[0])
    nxi = low.nxi
    xi_doc = d.xi_doc or d.xi_names
    in_units = sorted({i.unit for i in pl.inputs})
    cmd_units = sorted({i.command_unit for i in pl.inputs})
    xi_init = [real_literal(v) for v in d.xi0] or [real_literal(0.0)]
    return {
        **common_entries(low, rules, _SUM_DOC),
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
        "claim_lines": _claim_lines(claims),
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
            _function_entry("control", low.control,
                            "const rbsteer_real *x, const rbsteer_real *xi, const rbsteer_real *p, "
                            "rbsteer_real *u, rbsteer_real *tau",
                            ["x", "xi", "p"], ["u", "tau"]),
            _function_entry("update", low.update,
                            "const rbsteer_real *x, const rbsteer_real *xi, const rbsteer_real *p, "
                            "rbsteer_real *xi_dot",
                            ["x", "xi", "p"], ["xi_dot"]),
            _function_entry("step", step_increment(low),
                            "const rbsteer_real *x, const rbsteer_real *xi, const rbsteer_real *p, "
                            "const rbsteer_real *dt, rbsteer_real *tau, rbsteer_real *delta",
                            ["x", "xi", "p", "dt"], ["tau", "delta"]),
        ],
        "api_names": [f"{prefix}_{fn}" for fn in API_FUNCTIONS],
        "step_indent": _indent(prefix, "step"),
        "control_indent": _indent(prefix, "control"),
        "update_indent": _indent(prefix, "update"),
    }


def _toolchain_entries() -> dict:
    """The build files' target values, from the table of targets (codegen.targets)."""
    t = CMAKE_DEFAULT
    examples = {c.name: f"cmake -S . -B {c.build_dir} -DCMAKE_TOOLCHAIN_FILE={CMAKE_TOOLCHAIN} "
                + (f"-DRBSTEER_REAL={c.hardware_reals[0]}" if c is t else f'-DRBSTEER_ARM_FLAGS="{" ".join(c.flags)}"')
                for c in CROSS}
    return {
        "cmake_processor": t.cmake_processor,
        "cmake_cc": t.cc,
        "cmake_ar": t.tool("ar"),
        "cmake_flags": " ".join(t.flags),
        "cmake_examples": list(examples.values()),
        "cmake_default_example": examples[t.name],
        "make_cross_example": f'make CC={t.cc} REAL={t.hardware_reals[0]} ARCH_FLAGS="{" ".join(t.flags)}"',
    }


def global_context(lowered: list[Lowered]) -> dict:
    return {
        "std_flags": " ".join(STD_FLAGS),
        "warn_flags": " ".join(WARN_FLAGS),
        "strict_flags": " ".join(STRICT_FLAGS),
        **_toolchain_entries(),
        "casadi_version": ca.__version__,
        "rbsteer_version": RBSTEER_VERSION,
        "codes": [{"name": n, "value": v, "doc": doc} for n, v, doc in RETURN_CODES],
        "designs": [{"prefix": low.prefix, "float": "float" in low.design.precisions}
                    for low in lowered],
    }

