"""The C harness of an NMPC design: its generated C against CasADi's virtual machine, on vectors and in closed loop.

Vectors: the states, measurements and parameters met along the reference closed
loop (design.rti.closed_loop, run by CasADi's virtual machine) and from a few other
initial states, cold and warm, each with the torque and the next plan the VM
computes; then bad inputs, one per check of the C API, with the code expected.
Closed loop: the C controller steers the plant (its RK4 in double, `plant_step.h`)
and every sample's state is compared with the VM's run of the same scheme.

Tolerances (`TOLERANCES`), as |C - VM| <= abs + rel |VM| (abs scaled by 50 N m for the
torque and the plan):

- double: the C runs CasADi's operations in CasADi's order (the QP data, qrqp's own C,
  the shift), and the measured difference is 0 on every record and every sample; the
  tolerance (1e-12 relative) leaves room for a libm that rounds differently, while an
  active-set decision taken differently, a wrong formula or index is far above it.
- float: not asserted, reported, for a design that declares float among its precisions
  (`design.nmpc.Nmpc.precisions`): nmpc-detumble-m4f, whose whitened QP has cond(H) <=
  9001 by construction (its float loop settles at the double build's time, docs/nmpc.md).
  The other built-ins do not: nmpc-detumble's plain QP has a Hessian J_r'J_r + mu I with
  a condition number near 1e8 (rho = 1e6 against mu = 1e-4), so float's relative precision
  6e-8 leaves no correct digit in the solve (built in float anyway, its plans part from
  the double ones on the first sample, by up to the whole torque range), and its C
  refuses a float build. For a float design the harness asserts the contract instead:
  every return code (OK and RESULT may trade places where float's range overflows, and a
  record whose x or state float cannot hold may give X or STATE: reported), |tau| <=
  tau_max at every sample, zeros and an untouched state on every error.
"""

from __future__ import annotations

import math
import subprocess
import tempfile
from importlib import resources
from pathlib import Path

import numpy as np

from codegen.api import CODE
from codegen.generate import generate
from codegen.lowering import c_prefix
from codegen.toolchain import STD_FLAGS, WARN_FLAGS
from design.errors import RbsteerError
from design.rti import NmpcReference, closed_loop, lower_nmpc

from .build import SANITIZE_FLAGS, find_compiler, harness_units, link_program, write_plant_c
from .run import HarnessResult, _run_mode

__all__ = ["TOLERANCES", "SUBSTEPS", "MONITOR_FIELDS", "build_nmpc_harness", "harness_defines", "nmpc_vectors",
           "run_nmpc_harness", "bench_nmpc"]

#: (abs, rel) per precision and mode; see the module docstring.
TOLERANCES = {
    "double": {"vectors": (1e-13, 1e-12), "closed-loop": (1e-12, 1e-12)},
    "float": {"vectors": (-1.0, -1.0), "closed-loop": (-1.0, -1.0)},
}
#: RK4 sub-steps of the plant per sample in the closed-loop mode and the benchmark.
SUBSTEPS = 20


def build_nmpc_harness(low, c_dir: Path, out: Path, real: str = "double", cc: str | None = None,
                       sanitize: bool = False, opt: str = "-O2") -> Path:
    """Compile the design's generated C (strict flags), the plant's C and harness/nmpc_harness.c into ``out``."""
    cc = cc or find_compiler()
    c_dir, out = Path(c_dir), Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    npp = write_plant_c(low.design.plant, out.parent)
    src = Path(str(resources.files("harness").joinpath("nmpc_harness.c")))
    common = [*STD_FLAGS, *WARN_FLAGS, "-Werror", opt, f"-DRBSTEER_REAL={real}", f"-I{c_dir}", f"-I{out.parent}",
              f"-I{src.parent}", *(SANITIZE_FLAGS if sanitize else ())]
    return link_program(cc, common, harness_units(low, c_dir, out.parent, src, npp, harness_defines(low)), out,
                        sanitize)


def harness_defines(low) -> list:
    """nmpc_harness.c's defines for the design: RBS_FALLBACK when its state carries the monitor's fields."""
    return ["-DRBS_FALLBACK=1"] if low.monitor is not None else []


def _fmt(values) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(values))


#: The monitor's fields of the state (a design with a fallback): two ints, then the monitor's reals.
MONITOR_FIELDS = ("fallback", "refused", "monitor")


def _monitor_fields(state) -> list:
    if "fallback" not in state:
        return []
    return [str(int(state["fallback"])), str(int(state["refused"])), _fmt(state["monitor"])]


def _with_monitor(state, index, value) -> dict:
    m = np.array(state["monitor"], float)
    m[index] = value
    return dict(state, monitor=m)


def _record(rc, x, dt, p, state, tau, nxt) -> str:
    return " ".join(["R", str(rc), _fmt(x), repr(float(dt)), _fmt(p), str(int(state["warm"])), _fmt(state["w"]),
                     _fmt(state["lam_x"]), *_monitor_fields(state), _fmt(tau), _fmt(nxt["w"]), _fmt(nxt["lam_x"]),
                     *_monitor_fields(nxt)])


def _bad_inputs(d, p, warm_state) -> list:
    """(x, dt, p, state, code): one record per check of the C API, in its documented order."""
    x = np.asarray(d.x0, float)
    nx, dt = d.plant.nx, float(d.sample)

    def x_with(i, v):
        y = np.zeros(nx)
        y[i % nx] = v
        return y

    out = [(x_with(0, math.nan), dt, p, warm_state, CODE["ERR_X"]),
           (x_with(1, math.inf), dt, p, warm_state, CODE["ERR_X"]),
           (x, 0.0, p, warm_state, CODE["ERR_DT"]), (x, -dt, p, warm_state, CODE["ERR_DT"]),
           (x, math.nan, p, warm_state, CODE["ERR_DT"]),
           (x_with(0, math.nan), 0.0, p, warm_state, CODE["ERR_X"])]  # x is checked before dt
    names = list(d.vector_names)
    values = dict(zip(names, (float(v) for v in p)))
    # each of the plant's rules broken just past its edge, and gains outside theirs (the plant's own, whatever it is)
    broken = [r.breaking(values) for r in d.plant.rules]
    broken += [dict(values, **{n: v}) for n, v in (("tau_max", 0.0), ("rho", math.nan), ("mu", -1e-4))]
    out.append((x, -1.0, np.array([broken[0][n] for n in names]), warm_state, CODE["ERR_DT"]))  # dt first
    for b in broken:
        out.append((x, dt, np.array([b[n] for n in names]), warm_state, CODE["ERR_PARAM"]))
    for r in d.gain_rules:  # each rule the gains need together, broken just past its edge
        b = r.breaking(values)
        out.append((x, dt, np.array([b[n] for n in names]), warm_state, CODE["ERR_PARAM"]))
    q = np.array(p, float)
    q[names.index("t_guess")] = 1.5 * d.t_cap  # issue 22: accepted once (> 0 was its only rule), every QP refused
    out.append((x, dt, q, warm_state, CODE["ERR_PARAM"]))
    bad = dict(warm_state, w=np.array(warm_state["w"], float))
    bad["w"][0] = math.nan
    out.append((x, dt, p, bad, CODE["ERR_STATE"]))
    out.append((x, dt, q, bad, CODE["ERR_PARAM"]))  # the parameters before the state
    flag = dict(warm_state, warm=2)
    out.append((x, dt, p, flag, CODE["ERR_STATE"]))
    if "fallback" in warm_state:  # the monitor's fields, each outside what init and step can write
        top = d.fallback.refused_samples
        for field, value in (("fallback", 2), ("fallback", -1), ("refused", -1), ("refused", top + 1)):
            out.append((x, dt, p, dict(warm_state, **{field: value}), CODE["ERR_STATE"]))
        for i, value in enumerate((math.nan, math.inf, -math.inf, math.nan)):
            out.append((x, dt, p, _with_monitor(warm_state, i, value), CODE["ERR_STATE"]))
    return out


def _overflowing(nx: int) -> np.ndarray:
    """A measurement so large (1e10 in the first state) that the plan's rollout overflows on the rigid body and
    the attitude plant (every QP refused there); a linear plant's QPs may take it: the record is what they do."""
    x = np.zeros(nx)
    x[0] = 1e10
    return x


def _monitor_vectors(low, ref, p, warm_state) -> list:
    """Records through each of the monitor's rules, and the fallback law once handed over."""
    d, fb = low.design, low.design.fallback
    if fb is None:
        return []
    x = np.asarray(d.x0, float)
    dt = d.sample
    big = _overflowing(d.plant.nx)  # every QP refused (the rollout overflows)
    low_energy = _with_monitor(warm_state, 0, 1e-3)  # the energy rule: E(x) far above the envelope
    late = _with_monitor(warm_state, 3, 1e3)  # the deadline rule: a thousand seconds since the cold start
    # late by the shorter deadline (20 s + Tr past 1.5 times the cold plan's Tr), E above its cold value
    harm = _with_monitor(_with_monitor(warm_state, 3, 20.0), 1, 1e-3)
    far = _with_monitor(warm_state, 0, 1e300)
    cases = [dict(far, refused=fb.refused_samples - 1), dict(far, refused=fb.refused_samples - 2),
             low_energy, late, harm, dict(warm_state, fallback=1),
             dict(warm_state, fallback=1, refused=fb.refused_samples)]
    lines = []
    for st, meas in zip(cases, (big, big, x, x, x, x, -x)):
        tau, nxt, _ = ref.step(st, meas, p, dt)
        lines.append(_record(0, meas, dt, p, st, tau, nxt))
    for meas in (x, 2 * x, np.zeros(d.plant.nx)):  # a run handed over on the energy rule, and on from there
        st = low_energy
        for _ in range(2):
            tau, nxt, _ = ref.step(st, meas, p, dt)
            lines.append(_record(0, meas, dt, p, st, tau, nxt))
            st = nxt
    return lines


def _missing_start(low, ref, p, tries: int = 80, seed: int = 5):
    """(x, p) of a cold start whose plan misses rest (its ``miss`` above the design's ``cold_miss``: the cold
    start is retried, `design.nmpc.Nmpc.cold_retry`), searched among starts uniform in
    [-0.5, 0.5]^nx and plant parameters within 10 % of the design's (the rigid body's moments: its rules still
    hold), seeded; None if none of ``tries`` does."""
    d = low.design
    rng = np.random.default_rng(seed)
    npl = len(d.plant.params)
    for _ in range(tries):
        x = rng.uniform(-0.5, 0.5, d.plant.nx)
        q = np.array(p, float)
        q[:npl] *= 1 + rng.uniform(-0.1, 0.1, npl)
        guess = low.guess.call([x, q, d.sample])[0].full().ravel()
        w = ref._iterate(guess, np.zeros(low.nw), x, q, d.sample, d.cold_iterations)[0]
        if float(low.miss.call([w, x, q, d.sample])[0]) > d.cold_miss:
            return x, q
    return None


def nmpc_vectors(low, samples: int = 60, others: int = 3, seed: int = 1) -> list[str]:
    """The vector file's records: the reference loop's samples, other starts cold and warm, bad inputs."""
    d = low.design
    ref = NmpcReference(low)
    p = np.asarray(d.vector_defaults, float)
    rng = np.random.default_rng(seed)
    lines = []
    run = closed_loop(low, d.x0, samples * d.sample)
    state = ref.init()
    warm_state = None
    for k in range(samples):
        tau, nxt, _ = ref.step(state, run.x[k], p, d.sample)
        lines.append(_record(0, run.x[k], d.sample, p, state, tau, nxt))
        state, warm_state = nxt, warm_state or nxt
    # a measurement so large that the rollout overflows: every QP is refused, cold and warm
    for st in (ref.init(), warm_state):
        x = _overflowing(d.plant.nx)
        tau, nxt, info = ref.step(st, x, p, d.sample)
        lines.append(_record(0, x, d.sample, p, st, tau, nxt))
    for _ in range(others):  # other initial states, and the next sample warm from there
        x = rng.uniform(-0.5, 0.5, d.plant.nx)
        cold = ref.init()
        tau, nxt, _ = ref.step(cold, x, p, d.sample)
        lines.append(_record(0, x, d.sample, p, cold, tau, nxt))
        tau2, nxt2, _ = ref.step(nxt, x * 0.99, p, d.sample)
        lines.append(_record(0, x * 0.99, d.sample, p, nxt, tau2, nxt2))
    found = _missing_start(low, ref, p) if d.cold_retry > 1 else None
    if found is not None:  # a cold plan that misses rest: the retry from a longer guess (Nmpc.cold_retry)
        x, q = found
        cold = ref.init()
        tau, nxt, info = ref.step(cold, x, q, d.sample)
        assert info["iterations"] == 2 * d.cold_iterations
        lines.append(_record(0, x, d.sample, q, cold, tau, nxt))
        tau2, nxt2, _ = ref.step(nxt, x, q, d.sample)
        lines.append(_record(0, x, d.sample, q, nxt, tau2, nxt2))
    lines += _monitor_vectors(low, ref, p, warm_state)
    zeros_u, zeros_w = np.zeros(d.plant.nu), {"w": np.zeros(low.nw), "lam_x": np.zeros(low.nw)}
    if "fallback" in warm_state:
        zeros_w.update(fallback=0, refused=0, monitor=np.zeros(len(warm_state["monitor"])))
    for x, dt, q, st, code in _bad_inputs(d, p, warm_state):
        lines.append(_record(code, x, dt, q, st, zeros_u, zeros_w))
    return lines


def _loop_header(d, real: str, samples: int) -> list:
    tol = TOLERANCES[real]["closed-loop"]
    return [f"tol {tol[0]!r} {tol[1]!r}", f"n {samples}", f"substeps {SUBSTEPS}", f"dt {d.sample!r}",
            _fmt(d.x0), _fmt(d.vector_defaults), _fmt(d.plant.numeric_values)]


def _closed_loop_file(low, path: Path, real: str, samples: int) -> None:
    d = low.design
    run = closed_loop(low, d.x0, samples * d.sample, substeps=SUBSTEPS)
    head = _loop_header(d, real, samples)
    path.write_text("\n".join(head + [_fmt(row) for row in run.x[1:]]) + "\n", encoding="utf-8")


def _bench_file(d, path: Path, real: str, samples: int) -> None:
    """The closed-loop header, then "settle G n1 tol1 ... nG tolG" (the design's `design.settle.Settle` groups) and
    "target x[NX]" (the set point they are measured from)."""
    groups = " ".join(f"{g.size} {float(g.tol)!r}" for g in d.settle)
    path.write_text("\n".join(_loop_header(d, real, samples) + [f"settle {len(d.settle)} {groups}",
                                                               f"target {_fmt(d.target_state)}"]) + "\n",
                    encoding="utf-8")


def run_nmpc_harness(design, real: str = "double", sanitize: bool = False, work: str | Path | None = None,
                     samples: int | None = None, cc: str | None = None,
                     generated: str | Path | None = None) -> HarnessResult:
    """Generate the design's C afresh (or read it from ``generated``), build the NMPC harness, run vectors, closed
    loop and the API checks.

    A precision the design is not validated in (`design.nmpc.Nmpc.precisions`) is refused: its C
    does not compile in it.
    """
    if real not in design.precisions:
        raise RbsteerError(f"design {design.name} is validated in {', '.join(design.precisions)} only: its C "
                           f"refuses a {real} build (see its header, and harness/nmpc.py for why)")
    samples = samples or int(round(design.t_final / design.sample))
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(work) if work else Path(tmp)
        low = lower_nmpc(design, c_prefix(design))
        c_dir = Path(generated) if generated else base / "c"
        if not generated:
            generate([design], c_dir)
        exe = build_nmpc_harness(low, c_dir, base / f"obj-{real}" / "nmpc_harness", real, cc, sanitize)
        vec = base / f"vectors-{real}.txt"
        tol = TOLERANCES[real]["vectors"]
        vec.write_text(f"tol {tol[0]!r} {tol[1]!r}\n" + "\n".join(nmpc_vectors(low)) + "\n", encoding="utf-8")
        loop = base / f"closed-loop-{real}.txt"
        _closed_loop_file(low, loop, real, samples)
        modes = [_run_mode(exe, "vectors", vec), _run_mode(exe, "closed-loop", loop), _run_mode(exe, "api")]
        return HarnessResult(design.name, real, modes)


def build_bench_nmpc(design, work: str | Path, real: str = "double", cc: str | None = None,
                     opt: str = "-O2") -> Path:
    """Generate ``design``'s C into ``work``/c and build its harness program for `bench_nmpc` there; returns it.
    A build does not depend on the machine's load, so builds may run side by side; a timing runs alone."""
    base = Path(work)
    low = lower_nmpc(design, c_prefix(design))
    c_dir = base / "c"
    generate([design], c_dir)
    return build_nmpc_harness(low, c_dir, base / f"obj-bench-{real}" / "nmpc_harness", real, cc, opt=opt)


def bench_nmpc(design, runs: int = 5, real: str = "double", cc: str | None = None, opt: str = "-O2",
               work: str | Path | None = None, exe: Path | None = None) -> dict:
    """Time the C step in closed loop: per-step wall and thread-CPU ns (first sample apart), each run's settle time.
    ``exe``: the program `build_bench_nmpc` built for the same design and ``real`` (else it is built here)."""
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(work) if work else Path(tmp)
        exe = exe or build_bench_nmpc(design, base, real, cc, opt)
        loop = base / "bench.txt"
        _bench_file(design, loop, real, int(round(design.t_final / design.sample)))
        run = subprocess.run([str(exe), "bench", str(loop), str(runs)], capture_output=True, text=True, check=False)
        if run.returncode != 0:
            raise RuntimeError(f"nmpc bench failed: {run.stderr.strip()}")
        first, rest, rest_cpu, settle = [], [], [], []
        for line in run.stdout.splitlines():
            parts = line.split()
            if parts[0] == "T":
                (first if parts[1] == "first" else rest).append(float(parts[2]))
                if parts[1] == "rest":
                    rest_cpu.append(float(parts[3]))
            elif parts[0] == "S":
                settle.append(float(parts[1]))
        return {"first_ns": first, "rest_ns": rest, "rest_cpu_ns": rest_cpu, "settle": settle}
