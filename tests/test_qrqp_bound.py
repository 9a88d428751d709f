"""CasADi 3.8.2's qrqp writes iw[nz]: the generated C's work vector holds it, the reference cannot crash on it.

The reproducer (tests/data/qrqp_nz_plus_1.json) is the 69th QP of the closed-loop run of
tests/designs/oscillator_nmpc.py from its x0: every one of its 21 bound multipliers
changes sign in one dual line search, so casadi_qrqp_dual_breakpoints lists 22
breakpoints in a list of 21 ints (docs/findings.md).
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from codegen.casadi_c import WORK_MARGINS, work_margins
from codegen.generate import generate
from codegen.lowering import c_prefix
from design.errors import RbsteerError
from design.loader import load_design
from design.qp_process import QpSolver, SolverCrash
from design.rti import lower_nmpc
from harness.build import find_compiler, supports
from harness.qp_replay import build_qp_replay, collect_qps, read_corpus, replay, same_answer, write_corpus

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
DESIGN = HERE / "designs" / "oscillator_nmpc.py"
REPRODUCER = HERE / "data" / "qrqp_nz_plus_1.json"


def _reproducer() -> dict:
    q = {k: np.array(v, float) for k, v in json.loads(REPRODUCER.read_text()).items()}
    n = len(q["g"])
    q["h"] = q["h"].reshape(n, n)  # symmetric: row- or column-major alike
    return q


def _asan_cc():
    try:
        cc = find_compiler()
    except RbsteerError as exc:
        pytest.skip(str(exc))
    if not supports(cc, "-fsanitize=address"):
        pytest.skip(f"{cc} has no AddressSanitizer (-fsanitize=address refused)")
    return cc


@pytest.fixture(scope="module")
def oscillator():
    d = load_design(str(DESIGN))
    return d, lower_nmpc(d, c_prefix(d))


@pytest.fixture(scope="module")
def replay_exe(oscillator, tmp_path_factory):
    cc = _asan_cc()
    d, low = oscillator
    base = tmp_path_factory.mktemp("qrqp")
    generate([d], base / "c")
    return build_qp_replay(low, base / "c", base / "obj" / "qp_replay", cc=cc)


def test_the_margin_is_one_int_on_the_qp_entry_point_and_nothing_else(oscillator):
    """Only the entry point that reaches qrqp's dual line search gets the margin; the others keep CasADi's sizes."""
    _, low = oscillator
    cg = ca.CodeGenerator("m.c", {"casadi_real": "double", "casadi_int": "int"})
    for f in low.functions:
        cg.add(f)
    margins = work_margins(cg.dump(), [f.name() for f in low.functions])
    assert margins == {low.qp.name(): {"IW": (1, (WORK_MARGINS["casadi_qrqp_dual_breakpoints"].reason,))}}


def test_committed_headers_give_qrqp_its_breakpoint(oscillator):
    """Each committed NMPC header sizes qrqp's integer work as CasADi's + 1, with the reason beside it."""
    from design.library import builtin

    for name in ("nmpc-detumble", "nmpc-detumble-m4f"):
        low = lower_nmpc(builtin(name))
        header = (ROOT / "generated_c" / f"{low.prefix}_casadi.h").read_text()
        assert f"#define {low.qp.name()}_SZ_IW {low.qp.sz_iw() + 1}\n" in header
        assert "qrqp_dual_breakpoints can write iw[nz]" in header


def test_the_reproducer_overflows_casadis_size_and_not_the_headers(oscillator, replay_exe):
    """Through the generated C under AddressSanitizer: clean with the header's iw, a heap-buffer-overflow
    with CasADi's own (one int less), and the answer bit-identical with the reference's."""
    _, low = oscillator
    q = _reproducer()
    ours = replay(replay_exe, [q])
    assert ours.clean, ours.report
    casadis = replay(replay_exe, [q], iw_extra=-1)
    assert "heap-buffer-overflow" in casadis.report and not casadis.answers
    sol, ok = low.solver.solve(**q)
    flag, x, lam = ours.answers[0]
    assert ok and flag == 0
    assert np.array_equal(x, sol["x"]) and np.array_equal(lam, sol["lam_x"])


def test_a_short_corpus_from_closed_loops_replays_clean_and_bit_identical(oscillator, replay_exe, tmp_path):
    """QPs collected from closed-loop runs (the oscillator's x0 and three nearby starts, 15 s): the generated
    C answers every one as the reference does, with no sanitizer report."""
    d, low = oscillator
    rng = np.random.default_rng(3)
    starts = [d.x0] + [tuple(rng.uniform(-3, 3, 2)) for _ in range(3)]
    qps = collect_qps(low, starts, 15.0)
    write_corpus(tmp_path / "corpus.npz", qps)
    qps = read_corpus(tmp_path / "corpus.npz")
    assert len(qps) > 100
    out = replay(replay_exe, qps)
    assert out.clean, out.report
    assert len(out.answers) == len(qps)
    for q, (flag, x, lam) in zip(qps, out.answers):
        assert same_answer(low.solver.solve(**q), flag, x, lam)


def test_a_solver_that_dies_is_one_error_not_an_abort():
    """The reference's solver process dying (as glibc aborts on qrqp's corrupted heap) is a SolverCrash."""

    class Aborts:
        def __call__(self, **data):
            os.abort()

        def name(self):
            return "aborts"

    with pytest.raises(SolverCrash, match=r"aborts died \(signal 6\) on a QP, twice"):
        QpSolver(Aborts()).solve(g=np.zeros(1))


def test_an_error_of_the_solver_call_is_raised_in_the_caller(oscillator):
    _, low = oscillator
    with pytest.raises(RuntimeError, match=low.qp.name()):
        low.solver.solve(h=np.eye(3), g=np.zeros(3))  # the wrong size: CasADi refuses the call


def test_a_child_killed_after_a_qp_is_replaced_and_the_qp_answered(oscillator):
    """glibc may abort on a later QP than the one that corrupted the heap: a fresh child answers it."""
    _, low = oscillator
    q = _reproducer()
    solver = QpSolver(low.qp)
    first = solver.solve(**q)
    solver._proc.kill()  # as if the corrupted heap had made glibc abort
    solver._proc.join()
    again = solver.solve(**q)
    assert np.array_equal(first[0]["x"], again[0]["x"]) and first[1] == again[1]


@pytest.mark.parametrize("command", ["verify", "harness"])
def test_no_command_aborts_on_the_reproducers_design(command, tmp_path):
    """Before the fix both died at exit with munmap_chunk(): invalid pointer (exit 134)."""
    run = subprocess.run([sys.executable, "-m", "rbsteer.cli", command, "--design", str(DESIGN)], cwd=tmp_path,
                         capture_output=True, text=True, check=False, env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert run.returncode in (0, 1, 2), run.stderr
    assert "munmap_chunk" not in run.stderr and "Aborted" not in run.stderr
    if command == "verify":
        assert run.returncode == 0 and "closed-loop-time" in run.stdout
    else:  # the NMPC harness's C assumes three states today: one line, not a crash
        assert run.returncode == 0 or len(run.stderr.strip().splitlines()) == 1
