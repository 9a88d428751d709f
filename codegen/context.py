"""Every value the templates print, computed here: templates only lay them out."""

from __future__ import annotations

import hashlib
import textwrap

import casadi as ca

from design.checks.lyapunov import identity
from design.claim import HOLDS, HOLDS_IF
from design.errors import DesignError
from design.ledger import fmt
from design.symbolic import closed_loop

from .api import RETURN_CODES
from .lowering import Lowered, param_names
from .toolchain import CASADI_FLAGS, CASADI_FLOAT_FLAGS, STD_FLAGS, WARN_FLAGS

__all__ = ["RBSTEER_VERSION", "spec_hash", "required_claims", "design_context", "global_context", "c_literal"]

RBSTEER_VERSION = "0.1.0"
_INERTIA_DOC = {
    "j1": "principal moment of inertia about axis 1",
    "j2": "principal moment of inertia about axis 2",
    "j3": "principal moment of inertia about axis 3",
}


def c_literal(value: float) -> str:
    """A float as a C double literal that round-trips (repr is shortest round-trip)."""
    text = repr(float(value))
    return text if any(c in text for c in ".en") else text + ".0"


def spec_hash(low: Lowered) -> str:
    """sha256 of the CasADi Functions' serialisations: changes whenever the C's arithmetic would."""
    h = hashlib.sha256()
    for f in low.functions:
        h.update(f.name().encode())
        h.update(f.serialize().encode())
    return h.hexdigest()


def required_claims(design) -> list[dict]:
    """The requirement `vdot`, decided now; a design whose requirement fails is not generated."""
    res = identity(closed_loop(design))
    if not res.holds:
        raise DesignError(f"design {design.name!r} is not generated: its claimed V-dot is not an identity of "
                          f"its closed loop (residual {fmt(res.residual)}); run `rbsteer verify`")
    cond = " and ".join(f"{fmt(c)} != 0" for c in res.conditions)
    return [{
        "id": "vdot",
        "verdict": HOLDS_IF if cond else HOLDS,
        "condition": cond,
        "condition_text": f" ({cond})" if cond else "",
        "statement": "the claimed V-dot is an exact identity of the closed loop",
    }]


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
        "sz_iw_storage": max(1, f.sz_iw()), "sz_w_storage": max(1, f.sz_w()),
    }


def design_context(low: Lowered) -> dict:
    d = low.design
    prefix = low.prefix
    inertia = d.plant.numeric_inertia
    claims = required_claims(d)
    params = []
    for i, name in enumerate(param_names(d)):
        if i < 3:
            params.append({"index": i, "name": name, "doc": _INERTIA_DOC[name], "unit": "kg m^2",
                           "default": c_literal(inertia[i]), "rule": ", finite, > 0, triangle inequalities"})
        else:
            g = d.gains[i - 3]
            params.append({"index": i, "name": name, "doc": g.doc or f"gain {name}", "unit": g.unit,
                           "default": c_literal(g.default), "rule": ", finite, > 0" if g.positive else ", finite"})
    nxi = low.nxi
    xi_doc = d.xi_doc or d.xi_names
    assumptions = []
    if d.law_params:
        assumptions.append(f"The law reads {', '.join(d.law_params)}, computed from params j1, j2, j3: "
                           "they must be the body's true inertia.")
    else:
        assumptions.append("Adaptive: the law reads no inertia; it estimates the couplings. The torque is "
                           "tau_i = j_i u_i with the nominal j1, j2 of params: the law is exact only when u "
                           "enters with unit gain, i.e. when j1, j2 are the body's true moments.")
    for c in claims:
        if c["condition"]:
            assumptions.append(f"Its V-dot identity holds where {c['condition']}; elsewhere expect "
                               "RBSTEER_ERR_RESULT.")
    return {
        "design": d.name,
        "description": d.description,
        "prefix": prefix,
        "PREFIX": prefix.upper(),
        "guard": f"{prefix.upper()}_H",
        "casadi_version": ca.__version__,
        "rbsteer_version": RBSTEER_VERSION,
        "spec_hash": spec_hash(low),
        "method": low.method,
        "method_doc": {"rk4": "classical RK4 over one sample, x held",
                       "euler": "explicit Euler over one sample, x held"}[low.method],
        "claims": claims,
        "assumption_lines": [line for a in assumptions for line in textwrap.wrap(a, 86)],
        "nx": 3, "nu": 2, "nxi": nxi, "np": low.np,
        "xi_storage": max(1, nxi),
        "xi_storage_doc": (f"xi holds the {nxi} controller states." if nxi else
                           "This design has no controller states; xi[0] is unused padding (C99 has no "
                           "empty arrays)."),
        "xi": [{"index": i, "macro": n.upper(), "doc": doc, "init": c_literal(v)}
               for i, (n, doc, v) in enumerate(zip(d.xi_names, xi_doc, d.xi0))],
        "xi_init": [c_literal(v) for v in d.xi0] or ["0.0"],
        "xi_dot_null_doc": "may be NULL" if nxi == 0 else "must not be NULL",
        "params": params,
        "param_fields": " ".join(f"X({q['name']})" for q in params),
        "positive_gains": [q for q, g in zip(params[3:], d.gains) if g.positive],
        "default_inertia": ", ".join(f"{j:g}" for j in inertia),
        "functions": [
            _function_entry("control", low.control,
                            "const rbsteer_real *x, const rbsteer_real *xi, const rbsteer_real *p, "
                            "rbsteer_real *u, rbsteer_real *tau",
                            ["x", "xi", "p"], ["u", "tau"]),
            _function_entry("update", low.update,
                            "const rbsteer_real *x, const rbsteer_real *xi, const rbsteer_real *p, "
                            "rbsteer_real *xi_dot",
                            ["x", "xi", "p"], ["xi_dot"]),
            _function_entry("step", low.step,
                            "const rbsteer_real *x, const rbsteer_real *xi, const rbsteer_real *p, "
                            "const rbsteer_real *dt, rbsteer_real *tau, rbsteer_real *xi_next",
                            ["x", "xi", "p", "dt"], ["tau", "xi_next"]),
        ],
        "step_indent": _indent(prefix, "step"),
        "control_indent": _indent(prefix, "control"),
        "update_indent": _indent(prefix, "update"),
    }


def global_context(lowered: list[Lowered]) -> dict:
    return {
        "std_flags": " ".join(STD_FLAGS),
        "warn_flags": " ".join(WARN_FLAGS),
        "casadi_flags": " ".join(CASADI_FLAGS),
        "casadi_float_flags": " ".join(CASADI_FLOAT_FLAGS),
        "casadi_version": ca.__version__,
        "rbsteer_version": RBSTEER_VERSION,
        "codes": [{"name": n, "value": v, "doc": doc} for n, v, doc in RETURN_CODES],
        "designs": [{"prefix": low.prefix} for low in lowered],
    }

