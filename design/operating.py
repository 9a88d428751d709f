"""Claims about the conditions the C runs in: input bounds (`saturation-region`) and the sample period (`sampled`).

The V-dot proofs are about the continuous-time loop with unbounded inputs. These
claims say what still follows under a torque bound (the level c* of V below
which no input reaches its bound) and at a sample period (the largest dt for
which V still decreases between samples, and the loop still converges).
"""

from __future__ import annotations

from .checks import sampling
from .checks.lyapunov import positivity, vdot_class
from .checks.saturation import REFERENCE_BOUNDS, no_region_witness, saturation_region
from .claim import CERTIFIED, EXACT, FAILS, HOLDS, NUMERICAL, UNDECIDED, Claim
from .text import fmt

__all__ = ["sampled_claim", "saturation_claim"]

SATURATION_STATEMENT = ("on {V <= c*} every input stays within its bound, so the unbounded V-dot proof holds "
                        "unchanged there (the region of guaranteed behaviour)")


def _bound_sets(plant):
    """[(bounds per input, words)]: the plant's own bounds, else the reference levels on every input."""
    unit = plant.inputs[0].unit
    if any(b is not None for b in plant.bounds):
        words = ", ".join(f"|{i.name}| <= {i.bound:g} {i.unit}" for i in plant.inputs if i.bound is not None)
        return [(plant.bounds, words)]
    return [((b,) * plant.nu, f"|{plant.inputs[0].name}|, ... <= {b:g} {unit}" if plant.nu > 1 else
             f"|{plant.inputs[0].name}| <= {b:g} {unit}") for b in REFERENCE_BOUNDS]


def _at(d) -> str:
    pl = d.plant
    body = ", ".join(f"{n} = {v:g}" for n, v in zip(pl.param_names, pl.numeric_values))
    gains = ", ".join(f"{g.name} = {g.default:g}" for g in d.gains)
    return body + (f"; {gains}" if gains else "")


def saturation_claim(d, cl) -> Claim:
    """c* bracketed (certified below, a point above) and the radius of the largest ball of states inside."""
    pl = d.plant
    sets = _bound_sets(pl)
    own = any(b is not None for b in pl.bounds)
    where = (f"at {_at(d)}" + ("" if own else f"; the plant declares no bound, so c* is given at the reference "
                                               f"levels {', '.join(f'{b:g}' for b in REFERENCE_BOUNDS)} "
                                               f"{pl.inputs[0].unit} on every input"))
    pos, em = positivity(cl)
    if not (pos.definite and em.global_diffeo):
        why = (f"V is not positive definite and radially unbounded in the state ({pos.method}; {em.note}), so "
               "{V <= c} is unbounded for every c > 0 and no bounded region of guaranteed behaviour follows "
               "from V")
        w = no_region_witness(cl, sets[0][0])
        if w is None:
            return Claim(d.name, "saturation-region", "", SATURATION_STATEMENT, UNDECIDED, "",
                         f"{why}; no family of states with V -> 0 and an unbounded input was found ({where}).")
        family = ", ".join(f"{k} = {fmt(v)}" for k, v in w["state"].items())
        name = pl.inputs[w["input"]].name
        return Claim(d.name, "saturation-region", "", SATURATION_STATEMENT, FAILS, "",
                     f"{why}. Exactly, along x(delta) = ({family}) V -> 0 while |{name}| -> infinity as "
                     f"delta -> 0+ ({where}): every level set {{V <= c}}, however small c, holds states whose "
                     "input exceeds any bound, so c* = 0.", kind=EXACT, figure="c* = 0: V not definite in the state")
    parts, figures = [], []
    verdict = HOLDS
    for bounds, words in sets:
        r = saturation_region(cl, bounds)
        if r is None:
            return Claim(d.name, "saturation-region", "", SATURATION_STATEMENT, UNDECIDED, "",
                         f"V's sublevel sets are not boxed by its form ({pos.method}); c* not computed.")
        if r.c_hi == 0:
            verdict = FAILS
            parts.append(f"{words}: the input at the equilibrium already exceeds the bound, c* = 0")
            figures.append(f"c* = 0 at {words}")
            continue
        if r.c_lo <= 0:
            verdict = UNDECIDED
        parts.append(f"{words}: c* in [{r.c_lo:.6g}, {r.c_hi:.6g}] (lower end certified, {r.boxes} boxes), "
                     f"the ball |x| <= {r.r_lo:.6g} lies inside {{V <= {r.c_lo:.6g}}} (certified; no ball larger "
                     f"than {r.r_hi:.6g})")
        figures.append(f"c* >= {r.c_lo:.4g}, ball {r.r_lo:.4g} at {words.split('<=')[-1].strip()}")
    how = ("lower ends certified by interval arithmetic with branch and bound on a box of the error coordinates "
           "that contains {V <= c} exactly, outward-rounded; upper ends are points, found along rays from the "
           "origin, where an input reaches its bound")
    return Claim(d.name, "saturation-region", "", SATURATION_STATEMENT, verdict, "",
                 f"{where}. " + "; ".join(parts) + f". {how}.", kind=CERTIFIED, figure="; ".join(figures))


SAMPLED_STATEMENT = ("with the law run every dt and its input held, V decreases between samples for dt <= dt_V and "
                     "the loop converges (stays bounded, V settles) for dt <= dt_conv")


def sampled_claim(d, cl) -> Claim:
    """The largest sample periods found by simulation: numerical evidence, with its grid and tolerances."""
    signed = vdot_class(cl).sign is not None
    r = sampling.sampled_bounds(d, decrease=signed)
    st = "; ".join("(" + ", ".join(f"{v + 0.0:g}" for v in x) + ")" for x in r.starts)
    xi0 = ", ".join(f"{v:g}" for v in d.xi0)
    how = (f"numerical: {r.runs} sampled runs over {r.horizon:g} s (at least {sampling.MIN_SAMPLES} samples) "
           f"at {_at(d)}, from x0 in {{{st}}}"
           + (f" with xi0 = ({xi0})" if xi0 else "") +
           f"; input held over each sample, xi advanced by one RK4 step with x held (as the generated step), "
           f"the plant by RK4 substeps <= {sampling.SUBSTEP:g} s; dt searched downward from "
           f"{sampling.DT_MAX:g} s by factor {sampling.FACTOR:g}, then bisected to {sampling.REL_TOL:.0%}; "
           f"'V decreases': V(k+1) <= V(k) + {sampling.V_TOL:g} V(0) at every sample; 'converges': finite, "
           f"|x_i| <= {sampling.BOUNDED:g} max |x_i(0)|, V(end) <= {sampling.CONVERGED:g} V(0). A dt found passes "
           "and the next one above fails; smaller dt are not all simulated")
    verdict = HOLDS if (r.dt_decrease is None or r.dt_decrease > 0) and r.dt_converge > 0 else FAILS

    def bound(name, dt):  # the scan starts at DT_MAX: a pass there is only a lower bound
        if dt is None:
            return f"{name} not searched (V-dot not shown <= 0)"
        return f"{name} >= {dt:.3g} s" if dt >= sampling.DT_MAX else f"{name} = {dt:.3g} s"

    figure = f"{bound('dt_V', r.dt_decrease)}, {bound('dt_conv', r.dt_converge)}"
    return Claim(d.name, "sampled", "", SAMPLED_STATEMENT, verdict, "",
                 f"{figure}. {how}.", kind=NUMERICAL, figure=figure)
