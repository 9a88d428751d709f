"""The values every kind's templates print alike, and the folder's (global_context): templates only lay them out.

Each kind computes its own in its folder (``codegen/kinds/<kind>/context.py``) from these.
"""

from __future__ import annotations

import hashlib
import textwrap
from functools import cache
from importlib import metadata

import casadi as ca

from design.cache import cached
from design.claim import FAILS, UNDECIDED
from design.errors import DesignError
from design.ledger import design_claims
from design.paper.claims import paper_claims

from .api import RETURN_CODES
from .lowering import Lowered, c_prefix, param_names
from .render import CMAKE_TOOLCHAIN
from .targets import CMAKE_DEFAULT, CROSS
from .toolchain import STD_FLAGS, STRICT_FLAGS, WARN_FLAGS

__all__ = ["RBSTEER_VERSION", "spec_hash", "comment_safe", "design_ledger", "global_context", "c_literal",
           "real_literal", "rule_c", "rule_entries", "common_entries", "c_sizes", "claim_lines", "function_entry",
           "indent", "param_entries", "wrap"]

RBSTEER_VERSION = metadata.version("rbsteer")
_WIDTH = 86


def c_literal(value: float) -> str:
    """A float as a C double literal that round-trips (repr is shortest round-trip)."""
    text = repr(float(value))
    return text if any(c in text for c in ".en") else text + ".0"


def real_literal(value: float) -> str:
    """A float as a literal of the working precision: exact in double, the nearest float in float."""
    return f"(rbsteer_real){c_literal(value)}"


#: The C helper deciding a + b op c exactly (contract.c.j2), by operator.
_SUM_HELPERS = {">=": "sum_ge", ">": "sum_gt"}
def rule_c(rule, index) -> str:
    """A `design.rules.Rule` as a C condition that decides exactly what `Rule.holds` decides.

    Python sums in double. A sign rule compares one value with 0: exact in any
    precision. A rule ``a + b op c`` (the triangle inequality) goes to the C helper
    ``sum_ge`` or ``sum_gt``: the plain sum in double, as Python sums; in float the
    exact sum (TwoSum), which is what Python's double sum of two floats decides (for
    a, b >= 0; see docs/c-api.md). Other shapes (a scaled right-hand side, another operator) are summed in the working
    precision, left to right as Python does: exact agreement in the double build.
    """
    if len(rule.lhs) == 2 and len(rule.rhs) == 1 and rule.op in _SUM_HELPERS and rule.scale == 1 and rule.const == 0:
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
    that the checks cannot decide, is not generated. The verdicts come from the verdict cache
    (`design.cache`, the keys of `rbsteer verify`) where nothing they depend on changed.
    """
    claims = ((cached(design, "paper-claims", lambda: paper_claims(design)) if design.paper else [])
              + cached(design, "claims", lambda: design_claims(design)))
    (req,) = [c for c in claims if c.requirement]
    if req.verdict in (FAILS, UNDECIDED):
        what = {"vdot": "its claimed V-dot", "torque-bound": "its torque bound"}.get(req.id, f"its claim {req.id}")
        failed = ("is not an identity of its closed loop" if req.id == "vdot" else f"does not hold ({req.statement})")
        why = f"{what} {failed}" if req.verdict == FAILS else f"the checks cannot decide {what}"
        raise DesignError(f"design {design.name!r} is not generated: {why} ({req.evidence}); run "
                          f"`rbsteer verify --design {design.source or design.name}`")
    return claims


def claim_lines(claims) -> list:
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


def wrap(paragraphs) -> list:
    return [line for a in paragraphs for line in textwrap.wrap(comment_safe(a), _WIDTH, break_on_hyphens=False)]


def param_entries(d) -> list:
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


def indent(prefix: str, fn: str) -> str:
    return " " * len(f"int {prefix}_{fn}(")


def function_entry(role, f: ca.Function, params, args, results):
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
    index = {n: i for i, n in enumerate(param_names(d))}
    sampling = d.sampling_rules(low.method)
    dt_rules = [{"c": r.c_condition(index), "text": comment_safe(f"{r.edge}, written {r.text()}")} for r in sampling]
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
        "rule_lines": wrap(["Validity rules of the parameters (params_set and every call refuse values that "
                             "break one, with RBSTEER_ERR_PARAM): every value finite; "
                             + "; ".join(r["text"] for r in rules) + "."]) if rules
        else wrap(["Validity rule of the parameters: every value finite."]),
        "dt_rules": dt_rules,
        "dt_rules_read_params": any(r.names for r in sampling),
        "dt_rule_lines": wrap([f"Sampling rule{'s' if len(dt_rules) > 1 else ''} of step's dt, with valid "
                               "parameters (step refuses a dt that breaks one with RBSTEER_ERR_DT, checked after "
                               "the parameters; rbsteer verify's claim dt-rule): "
                               + "; ".join(r["text"] for r in dt_rules) + ". Past one the sampled loop's "
                               "Jacobian at rest has an eigenvalue outside the unit circle: rest is unstable."])
        if dt_rules else [],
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
        "designs": [{"prefix": low.prefix, "float": "float" in low.design.precisions,
                     "parts": [c_prefix(q) for q in getattr(low.design, "parts", ())],
                     "included": list(getattr(low, "included", {}))} for low in lowered],
    }

