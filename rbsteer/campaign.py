"""Monte Carlo campaigns: runs drawn from one seed (x(0), true body, noise, delay), run in C or CasADi.

Each run is drawn reproducibly from ``--seed``: x(0) uniform in a ball (as
`rbsteer.sweep.initial_states`), the true body (each plant parameter x (1 + U(-s, s)),
redrawn until the plant's rules hold: the rigid body's triangle inequalities), and the
seed of its measurement noise. The torque bound and the delay are the campaign's.
A run is the scheme of `codegen.sampled.delayed_sample_function`; ``backend="c"`` runs
it through the generated C (`harness.compiled`), ``backend="casadi"`` (the reference)
folds it with CasADi and maps the runs over threads. The compiled runs go to this
process's threads (``scheduler="threads"``) or, as batches, to Dask workers: a
LocalCluster started for the campaign (``"local"``) or a running scheduler's
(``"tcp://HOST:PORT"``), see `rbsteer.campaign_dask`; the results are the same either way.
The worst run comes with the ``rbsteer simulate`` command that reproduces it alone.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shlex
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from codegen.lowering import lower
from codegen.sampled import delayed_sample_function
from design.errors import RbsteerError

from . import progress
from .simulate import make_setup, with_true_plant
from .sweep import QUANTILES, V_INCREASE_TOL, initial_states

__all__ = ["Run", "Outcome", "CampaignReport", "draw_runs", "run_campaign", "reproduce_command", "draw_body",
           "check_options",
           "BACKENDS", "MAX_DELAY", "format_report"]

BACKENDS = ("c", "casadi")
#: The longest --delay, in samples (harness/campaign.c keeps the buffer on the stack).
MAX_DELAY = 1000


@dataclass(frozen=True)
class Run:
    index: int
    x0: tuple
    body: tuple  # the true plant's parameters
    seed: int  # of this run's measurement noise


@dataclass
class Outcome:
    x_final: list
    norm_final: float
    settle_time: float | None  # from then to the end |x| < tol; None: not settled by the end
    v_nonincreasing: bool | None  # None: the design has no V (an NMPC design)
    peak_tau: float
    bad_rc: int  # steps whose return code was not RBSTEER_OK (the C path; 0 for CasADi's)


@dataclass
class CampaignReport:
    design: str
    backend: str
    samples: int
    radius: float
    seed: int
    t_final: float
    dt: float
    tol: float
    body_spread: float
    noise: float
    tau_max: float | None
    delay: int
    body: list | None
    fraction_settled: float
    settle_time: dict | None  # quantile -> s, over the runs that settle
    final_norm: dict  # quantile -> |x(T)|
    fraction_v_nonincreasing: float | None  # None: the design has no V
    peak_tau: float
    bad_rc: int
    worst: dict
    seconds: float  # running the runs (not building the C or CasADi's Functions; Dask: from submit to the last)
    runs_per_second: float
    executor: str = "threads"  # where the runs ran (threads, or Dask's workers and batches)
    extra: dict = field(default_factory=dict)
    tau_unit: str = ""  # the plant's input unit, for the text (not a JSON key: the JSON stays as it was)
    fixed_start: dict | None = None  # the same runs from the design's x(0) (`run_campaigns`' fixed_start)
    reference: dict | None = None  # settle times against each run's minimum time (`rbsteer.references.summary`)
    figures: dict | None = None  # a kind's own figures (a composition's: its estimates, its steps' times)
    notes: tuple = ()  # those figures as lines of the text (not a JSON key)

    def as_dict(self) -> dict:
        d = dict(self.__dict__)
        d.pop("extra")
        d.pop("tau_unit")
        d.pop("notes")
        for key in ("fixed_start", "reference", "figures"):  # without them the JSON stays as it was
            if d[key] is None:
                d.pop(key)
        return d


def _draw_body(pl, base, spread: float, rng) -> tuple:
    """One true body: each parameter of ``base`` x (1 + U(-spread, spread)), redrawn until the plant's rules hold."""
    for _ in range(1000):
        cand = tuple(float(v) for v in base * (1 + rng.uniform(-spread, spread, base.size)))
        if pl.valid(cand):
            return cand
    raise RbsteerError(f"--body-spread {spread}: 1000 draws broke the plant's rules")


def draw_body(pl, base, spread: float, seed: int) -> tuple:
    """The true body of the first run of a campaign of ``seed`` (what `rbsteer simulate --seed S` flies)."""
    return _draw_body(pl, np.asarray(base, float), spread, np.random.default_rng([seed, 1]))


def draw_runs(setup, samples: int, radius: float, seed: int, body_spread: float = 0.0, x0=None) -> list[Run]:
    """The campaign's runs, the same for the same arguments (three streams of ``seed``); ``x0``: every run
    starts there, its body and noise seed as drawn (else x(0) is drawn too)."""
    pl = setup.design.plant
    x0s = initial_states(samples, radius, seed, pl.nx) if x0 is None else np.tile(np.asarray(x0, float), (samples, 1))
    base = np.array(setup.true_params, float)
    rng_body = np.random.default_rng([seed, 1])
    seeds = np.random.default_rng([seed, 2]).integers(0, 2**31 - 1, size=samples)
    runs = []
    for i in range(samples):
        body = _draw_body(pl, base, body_spread, rng_body) if body_spread > 0 else tuple(float(v) for v in base)
        runs.append(Run(i, tuple(float(v) for v in x0s[i]), body, int(seeds[i])))
    return runs


def _noise(setup, run: Run, steps: int):
    if setup.noise <= 0:
        return None
    return np.random.default_rng(run.seed).normal(0.0, setup.noise, size=(setup.design.plant.nx, steps))


def _casadi_fold(setup, steps: int) -> ca.Function:
    low = lower(setup.design)
    d = setup.design
    nx, nxi, K = d.plant.nx, low.nxi, setup.delay
    samp = delayed_sample_function(low, setup.substeps, setup.bound, K)
    x, xi, buf = ca.SX.sym("x", nx), ca.SX.sym("xi", nxi), ca.SX.sym("buf", K * nx)
    V, inc, k, last, peak = (ca.SX.sym(n) for n in ("V", "inc", "k", "last", "peak"))
    p, pp, dt, n = ca.SX.sym("p", low.np), ca.SX.sym("pp", len(d.plant.params)), ca.SX.sym("dt"), ca.SX.sym("n", nx)
    x_next, xi_next, buf_next, tau = samp(x, xi, buf, p, pp, dt, n)
    params = setup.params
    e = d.errors([x_next[i] for i in range(nx)], [xi_next[i] for i in range(nxi)], params)
    V_next = d.V(list(e), params)
    z = ca.vertcat(x, xi, buf, V, inc, k, last, peak)
    z_next = ca.vertcat(x_next, xi_next, buf_next, V_next, ca.fmax(inc, (V_next - V) / ca.fmax(1, V)), k + 1,
                        ca.if_else(ca.norm_2(x_next) >= setup.tol, k + 1, last), ca.fmax(peak, ca.mmax(ca.fabs(tau))))
    fold = ca.Function("one", [z, p, pp, dt, n], [z_next]).fold(steps)
    # One run's inputs as columns (the noise one column a sample, or one zero column), so that `map`
    # over runs gives each run its own body rather than spreading the bodies over the samples.
    Z, P, PP, DT = (ca.MX.sym(name, s.shape[0]) for name, s in zip(("z", "p", "pp", "dt"), (z, p, pp, dt)))
    N = ca.MX.sym("n", nx, steps if setup.noise > 0 else 1)
    return ca.Function("run", [Z, P, PP, DT, N], [fold(Z, P, PP, DT, N)])


def _run_casadi(setup, runs, steps, threads, progress):
    d = setup.design
    nx, nxi, K = d.plant.nx, len(d.xi_names), setup.delay
    fold = _casadi_fold(setup, steps)
    params = setup.params
    xi0 = np.array(setup.xi0, float)

    def z0(run):
        V0 = float(d.V(list(d.errors(list(run.x0), list(setup.xi0), params)), params))
        return np.concatenate([run.x0, xi0, np.tile(run.x0, K), [V0, -np.inf, 0.0,
                               0.0 if np.linalg.norm(run.x0) >= setup.tol else -1.0, 0.0]])

    chunk = max(threads, min(64, len(runs)))
    out, mapped = [], {}
    t0 = time.perf_counter()
    for start in range(0, len(runs), chunk):
        block = runs[start:start + chunk]
        m = len(block)
        if m not in mapped:
            mapped[m] = fold.map(m, "thread", threads)
        Z0 = np.array([z0(r) for r in block]).T
        P = np.tile(np.array(setup.pvec, float)[:, None], (1, m))
        PP = np.array([r.body for r in block], float).T
        N = (np.hstack([_noise(setup, r, steps) for r in block]) if setup.noise > 0 else np.zeros((nx, m)))
        Z = mapped[m](Z0, P, PP, np.full((1, m), setup.dt), N).full().T
        for z in Z:
            out.append((z[:nx], z[nx + nxi + K * nx + 1], z[nx + nxi + K * nx + 3], z[nx + nxi + K * nx + 4], 0))
        _progress(progress, start + m, len(runs), t0)
    return out, time.perf_counter() - t0


def _run_c(setup, runs, steps, threads, progress, work=None):
    from harness.compiled import build_runner

    with tempfile.TemporaryDirectory() as tmp:
        runner = build_runner(setup, Path(work or tmp))
        t0 = time.perf_counter()
        per = max(runner.chunk, min(50, -(-len(runs) // threads)))
        blocks = [runs[i:i + per] for i in range(0, len(runs), per)]
        out = []
        with ThreadPoolExecutor(threads) as pool:
            for res in pool.map(runner.batch, blocks):
                out += res
                _progress(progress, len(out), len(runs), t0)
        return out, time.perf_counter() - t0


def _outcome(raw, setup, steps) -> Outcome:
    xf, worst_inc, last, peak, bad = raw
    norm = float(np.linalg.norm(xf))
    if not math.isfinite(norm):
        norm = math.inf
    settled = math.isfinite(norm) and last < steps and norm < setup.tol
    return Outcome([float(v) for v in xf], norm, float((last + 1) * setup.dt) if settled else None,
                   bool(worst_inc <= V_INCREASE_TOL), float(peak), int(bad))


def reproduce_command(setup, design_arg: str, run: Run) -> str:
    """The `rbsteer simulate` command that runs ``run`` alone (its x(0), body, noise seed; the campaign's rest)."""
    def vec(v):
        return ",".join(repr(float(a)) for a in v)

    cmd = ["rbsteer", "simulate", "--design", design_arg, "--mode", "sampled", "--t-final", repr(setup.t_final),
           "--dt", repr(setup.dt), "--tol", repr(setup.tol), "--x0", vec(run.x0), "--body", vec(run.body)]
    if setup.tau_max is not None:
        cmd += ["--tau-max", repr(setup.tau_max)]
    if setup.noise > 0:
        cmd += ["--noise", repr(setup.noise), "--seed", str(run.seed)]
    if setup.delay:
        cmd += ["--delay", str(setup.delay)]
    return shlex.join(cmd)


def check_options(samples, radius, body_spread, delay, backend) -> None:
    """A campaign's own options, each refused in one line when out of range."""
    if samples < 1:
        raise RbsteerError(f"--samples must be >= 1, got {samples}")
    if not (math.isfinite(radius) and radius > 0):
        raise RbsteerError(f"--radius must be > 0, got {radius}")
    if not (math.isfinite(body_spread) and 0 <= body_spread < 1):
        raise RbsteerError(f"--body-spread must be in [0, 1), got {body_spread}")
    if not 0 <= delay <= MAX_DELAY:
        raise RbsteerError(f"--delay must be in 0..{MAX_DELAY} samples, got {delay}")
    if backend not in BACKENDS:
        raise RbsteerError(f"unknown backend {backend!r} (choose from {', '.join(BACKENDS)})")


def run_campaign(design, samples: int = 100, radius: float = 0.5, seed: int = 0, t_final: float | None = None,
                 dt: float | None = None, tol: float = 1e-3, tau_max: float | None = None, body=None,
                 body_spread: float = 0.0, noise: float = 0.0, delay: int = 0, backend: str = "c",
                 threads: int | None = None, progress: bool = False, out=None, design_arg: str | None = None,
                 keep_outcomes: bool = False, scheduler: str = "threads", workers: int | None = None,
                 client=None, on_batch=None, gyro_dt: float | None = None, x0=None) -> CampaignReport:
    """Run ``samples`` closed loops of a closed-form law and summarise them; ``out`` (a path) gets one JSON
    line a run. ``dt``: the law's sample (default the gyros' ``gyro_dt``, else 1 ms); ``x0``: every run
    starts there (its body and noise as drawn), else x(0) is drawn.

    ``scheduler`` (the C backend): ``"threads"`` runs them in this process on ``threads`` threads;
    ``"local"`` on a Dask LocalCluster of ``workers`` processes (default one a core) started and
    closed here; ``"tcp://HOST:PORT"`` on that Dask scheduler's workers; ``client``, a
    ``dask.distributed.Client``, on its cluster. ``on_batch(done, total)`` is called as Dask's
    batches come in. ``progress``: a bar on stderr when it is a terminal.
    """
    check_options(samples, radius, body_spread, delay, backend)
    dask = _check_scheduler(scheduler, backend) or client is not None
    if dask and backend != "c":
        raise RbsteerError("--backend casadi (the reference) runs in this process: --scheduler is for the C runs")
    dt = dt if dt is not None else gyro_dt if gyro_dt is not None else 1e-3
    setup = with_true_plant(make_setup(design, t_final=t_final, mode="sampled", dt=dt), body=body,
                            tau_max=tau_max, noise=noise, tol=tol, delay=delay)
    steps = int(round(setup.t_final / dt))
    runs = draw_runs(setup, samples, radius, seed, body_spread, x0=x0)
    threads = threads or os.cpu_count() or 1
    extra = {}
    if dask:
        raw, seconds, executor, extra = _run_dask(setup, runs, steps, scheduler, workers, client, progress, on_batch)
    else:
        raw, seconds = (_run_c if backend == "c" else _run_casadi)(setup, runs, steps, threads, progress)
        executor = f"this process, {threads} thread{'s' if threads > 1 else ''}"
    outcomes = [_outcome(r, setup, steps) for r in raw]
    if out is not None:
        _write_runs(out, setup, runs, outcomes)
    rep = _summary(setup, design_arg or design.name, backend, runs, outcomes, radius, seed, body_spread,
                   seconds, keep_outcomes)
    rep.executor = executor
    rep.extra.update(extra)
    return rep


def _run_dask(setup, runs, steps, scheduler, workers, client, progress, on_batch):
    from .campaign_dask import connect, run_on_dask

    t0 = time.perf_counter()

    def each(done, total):
        _progress(progress, done, total, t0)
        if on_batch is not None:
            on_batch(done, total)

    with contextlib.ExitStack() as stack:
        if client is None:
            client = stack.enter_context(connect(None if scheduler == "local" else scheduler, workers))
        t0 = time.perf_counter()
        res = run_on_dask(client, setup, runs, steps, on_batch=each)
    where = {"local": "LocalCluster", "threads": "cluster"}.get(scheduler, f"scheduler {scheduler}")
    executor = (f"Dask {where}: {res.workers} worker{'s' if res.workers > 1 else ''}, {res.batches} batches of "
                f"{res.batch_runs} runs; building the C {res.build_seconds:.1f} s, scheduling and waiting "
                f"{100 * res.overhead:.1f}% of the workers' time")
    return res.raw, res.seconds, executor, {"overhead": res.overhead, "build_seconds": res.build_seconds,
                                            "batches": res.batches, "pids": res.pids}


def _check_scheduler(scheduler: str, backend: str) -> bool:
    """Is ``scheduler`` Dask's (refused with one line when it is neither threads, local nor an address)?"""
    if scheduler not in ("threads", "local") and "://" not in scheduler:
        raise RbsteerError(f"--scheduler must be threads, local or an address such as tcp://HOST:8786, "
                           f"got {scheduler!r}")
    if scheduler != "threads" and backend != "c":
        raise RbsteerError("--backend casadi (the reference) runs in this process: --scheduler is for the C runs")
    return scheduler != "threads"


def _write_runs(path, setup, runs, outcomes):
    with open(path, "w", encoding="utf-8") as fh:
        for r, o in zip(runs, outcomes):
            row = {"run": r.index, "x0": list(r.x0), "body": list(r.body), "seed": r.seed, "noise": setup.noise,
                   "tau_max": setup.tau_max, "delay": setup.delay, **o.__dict__}
            fh.write(json.dumps(row, allow_nan=False, default=str) + "\n" if math.isfinite(o.norm_final)
                     else json.dumps({**row, "norm_final": None, "x_final": None}) + "\n")


def _summary(setup, design_arg, backend, runs, outcomes, radius, seed, body_spread, seconds, keep):
    def quantiles(v):
        return {str(q): float(np.quantile(v, q)) for q in QUANTILES}

    norms = np.array([o.norm_final for o in outcomes])
    settles = np.array([o.settle_time for o in outcomes if o.settle_time is not None])
    w = int(np.argmax(norms))
    worst = {"run": w, "x0": list(runs[w].x0), "body": list(runs[w].body), "seed": runs[w].seed,
             "x_final": outcomes[w].x_final, "norm_final": outcomes[w].norm_final,
             "command": reproduce_command(setup, design_arg, runs[w])}
    rep = CampaignReport(
        setup.design.name, backend, len(runs), radius, seed, setup.t_final, setup.dt, setup.tol, body_spread,
        setup.noise, setup.tau_max, setup.delay, None if setup.body is None else list(setup.body),
        float(np.mean([o.settle_time is not None for o in outcomes])),
        quantiles(settles) if settles.size else None,
        quantiles(np.where(np.isfinite(norms), norms, np.finfo(float).max)),
        None if any(o.v_nonincreasing is None for o in outcomes) else
        float(np.mean([o.v_nonincreasing for o in outcomes])), float(max(o.peak_tau for o in outcomes)),
        int(sum(o.bad_rc for o in outcomes)), worst, seconds, len(runs) / seconds if seconds > 0 else math.inf)
    units = {i.unit for i in setup.design.plant.inputs}
    rep.tau_unit = units.pop() if len(units) == 1 else ""  # inputs of several units: the text names none
    if keep:
        rep.extra["runs"], rep.extra["outcomes"] = runs, outcomes
    return rep


def _progress(enabled, done, total, t0):
    """The campaign's share of the command's progress line (`rbsteer.progress`; a terminal only)."""
    elapsed = time.perf_counter() - t0
    if not enabled or elapsed < 1.0:
        return
    rate = done / elapsed
    width = 20
    filled = int(width * done / total)
    progress.part(done / total, f"[{'#' * filled}{'.' * (width - filled)}] {done}/{total} runs, {rate:.0f} runs/s")


def format_report(rep: CampaignReport) -> str:
    """The report as text, for a terminal."""
    bound = rep.tau_max if rep.tau_max is not None else "the plant's"
    lines = [f"{rep.design}: {rep.samples} runs ({rep.backend}), x(0) uniform in |x| <= {rep.radius} (seed "
             f"{rep.seed}), {rep.t_final:g} s at dt = {rep.dt:g} s, {rep.runs_per_second:.1f} runs/s",
             f"  ran on: {rep.executor}",
             f"  body spread {rep.body_spread:g}" + (f" about {rep.body}" if rep.body else "")
             + f", noise {rep.noise:g}, torque bound {bound}, delay {rep.delay} samples"
             + (f" of the gyros (the torque {1e3 * rep.extra['lag']:g} ms into each)" if "lag" in rep.extra else ""),
             f"  {'quantile':<13}" + "  ".join(f"{float(q):>9.2f}" for q in rep.final_norm),
             f"  {'|x|(T)':<13}" + "  ".join(f"{v:9.3g}" for v in rep.final_norm.values())]
    if rep.settle_time:
        lines.append(f"  {'settled at':<13}" + "  ".join(f"{v:9.4g}" for v in rep.settle_time.values()) + "  s")
    lines += [f"  settled (|x| < {rep.tol:g} to the end): {100 * rep.fraction_settled:.1f}%",
              "  V non-increasing at every sample: " + ("none (the design has no V)"
                                                        if rep.fraction_v_nonincreasing is None
                                                        else f"{100 * rep.fraction_v_nonincreasing:.1f}%"),
              f"  peak torque: {rep.peak_tau:.4g}{' ' + rep.tau_unit if rep.tau_unit else ''}; "
              f"non-OK return codes: {rep.bad_rc}",
              f"  worst: run {rep.worst['run']} ends at |x| = {rep.worst['norm_final']:.4g}; alone:",
              f"    {rep.worst['command']}"]
    lines += [f"  {n}" for n in rep.notes]
    if rep.reference:
        from .references import format_reference

        lines.append(format_reference(rep.reference, rep.t_final))
    f = rep.fixed_start
    if f:
        at = ", ".join(f"{v:g}" for v in f["x0"])
        median = f" (median {f['settle_time']['0.5']:.4g} s)" if f["settle_time"] else ""
        lines += [f"  from x(0) = ({at}), the same bodies and noise: settled {100 * f['fraction_settled']:.1f}%"
                  f"{median}; non-OK return codes: {f['bad_rc']}; worst ends at |x| = "
                  f"{f['worst']['norm_final']:.4g}"]
    return "\n".join(lines)
