"""Every value the composition templates (composition.h.j2, composition.c.j2) print, computed here: templates only
lay them out."""

from __future__ import annotations

import casadi as ca

from ...context import RBSTEER_VERSION, c_literal, comment_safe, function_entry, indent, real_literal, spec_hash, wrap
from ...lowering import c_prefix

__all__ = ["composition_context", "COMPOSITION_API_FUNCTIONS"]

#: The public functions of a composition's glue, in header order.
COMPOSITION_API_FUNCTIONS = ("watch_init", "replan", "controller_params")


def _sequence(c, est: str, ctl: str, prefix: str) -> list:
    """The call sequence, one paragraph a step (the header's)."""
    every = c.every
    when = ("at every gyro sample" if every == 1 else
            f"when k is a multiple of {prefix.upper()}_EVERY ({every} gyro samples: the controller's sample of "
            f"{c.controller_sample:g} s)")
    steps = [
        f"Once: {est}_params_default(&ep) (or _params_set) and {est}_init(&es); base[{prefix.upper()}_NP], the "
        f"controller's run-time vector ({ctl}_params_default's values, or your gains), {ctl}_params_set(&cp, base) "
        f"and {ctl}_init(&cs); {prefix}_watch_init(&watch).",
        f"At every gyro sample k = 0, 1, ... (every {prefix.upper()}_GYRO_DT = {c.gyro_dt:g} s), with y the "
        f"gyros' measured x and tau_applied the torque the actuators applied over the last sample (zero before "
        f"the first command):",
        f"1. {est}_step(&es, &ep, y, tau_applied, {prefix.upper()}_GYRO_DT, out): out = the estimated x, then "
        f"{', '.join(c.estimator.estimated_names)}, then their variances ({prefix.upper()}_NO values).",
        f"2. Then, {when}:",
    ]
    if c.replan_on:
        steps.append(f"2a. {prefix}_replan(&watch, out, &cold); when cold is 1, {ctl}_init(&cs): the plan was "
                     f"made for another body ({', '.join(c.replan_on)} changed sign, or by more than "
                     f"{c.replan_change:g} of its value at the controller's last cold start).")
    else:
        steps.append(f"2a. {prefix}_replan(&watch, out, &cold) (nothing is watched: cold is always 0).")
    steps += [
        f"2b. {prefix}_controller_params(out, base, values), then {ctl}_params_set(&cp, values): the controller's "
        "plant parameters from the estimates" + (", and its gains " + ", ".join(_tuned_names(c)) + " from them and "
                                                  "the estimated x" if _tuned_names(c) else "")
        + "; a refusal (RBSTEER_ERR_PARAM) keeps the parameters cp holds.",
        f"2c. {ctl}_step(&cs, &cp, out, {prefix.upper()}_CONTROLLER_DT, tau): from the estimated x (out's first "
        f"{c.plant.nx} values); tau is the command until the next controller sample.",
        "A code but RBSTEER_OK from a step leaves that part's state as it was and its outputs zero (its header); "
        "the sequence goes on at the next sample.",
    ]
    return steps


def _tuned_names(c) -> list:
    if c.tuned is None:
        return []
    est = c.estimator
    p = list(est.vector_defaults)
    nominal = dict(zip(est.estimated_names, est.physical(est.nominal(p), p)))
    gains = dict(zip(c.controller.gain_names, c.controller.vector_defaults[len(c.plant.params):]))
    return sorted(c.tuned(nominal, list(c.x0), gains))


def composition_context(low) -> dict:
    c = low.design
    prefix, PREFIX = low.prefix, low.prefix.upper()
    est, ctl = c_prefix(c.estimator), c_prefix(c.controller)
    f = low.map
    no, npc = f.size1_in(0), f.size1_in(1)
    names = c.estimator.estimated_names
    watched = [{"index": i, "name": q} for i, q in zip(c.watched, c.replan_on)]
    return {
        "design": c.name,
        "description": comment_safe(c.description),
        "prefix": prefix,
        "PREFIX": PREFIX,
        "guard": f"{PREFIX}_H",
        "casadi_version": ca.__version__,
        "rbsteer_version": RBSTEER_VERSION,
        "spec_hash": spec_hash(low),
        "est": est, "EST": est.upper(), "est_name": c.estimator.name,
        "ctl": ctl, "CTL": ctl.upper(), "ctl_name": c.controller.name,
        "double_only": tuple(c.precisions) == ("double",),
        "every": c.every,
        "gyro_dt": c_literal(c.gyro_dt), "controller_dt": c_literal(c.controller_sample),
        "no": no, "np": npc, "nx": c.plant.nx,
        "nw": len(watched), "nw_c": max(len(watched), 1), "watched": watched,
        "change_c": real_literal(c.replan_change),
        "watched_doc": comment_safe(", ".join(f"{w['name']} (out[{w['index']}])" for w in watched) or "nothing"),
        "out_doc": comment_safe(f"x ({c.plant.nx}), then {', '.join(names)}, then the variances of all "
                                f"{c.estimator.nz}"),
        "sequence_lines": wrap(_sequence(c, est, ctl, prefix)),
        "map_lines": wrap([f"The map: the controller's run-time vector with its plant parameters "
                           f"({', '.join(c.plant.param_names)}) from the estimates"
                           + (f" and its gains {', '.join(_tuned_names(c))} from them and the estimated x"
                              if _tuned_names(c) else "")
                           + "; every other entry is base's (design.composition.Composition.controller_vector)."]),
        "build_lines": wrap([f"Build: compile {prefix}.c and {prefix}_casadi.c with the parts' files ({est}.c, "
                             f"{est}_casadi.c, {ctl}.c, {ctl}_casadi.c), all with the same RBSTEER_REAL; validated "
                             f"in {', '.join(c.precisions)}. No heap, no globals. Pointers: no argument may be NULL "
                             "(RBSTEER_ERR_NULL)."]),
        "functions": [function_entry("map", f, "const rbsteer_real *out, const rbsteer_real *p, rbsteer_real *p_next",
                                     ["out", "p"], ["p_next"])],
        "api_names": [f"{prefix}_{fn}" for fn in COMPOSITION_API_FUNCTIONS],
        "replan_indent": indent(prefix, "replan"),
        "params_indent": indent(prefix, "controller_params"),
    }
