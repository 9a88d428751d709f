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
from design.qp_process import QpSolver
from design.rti import QP_OPTIONS, lower_nmpc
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
    """Each committed header of an NMPC design solved by qrqp sizes qrqp's integer work as CasADi's + 1, with the
    reason beside it."""
    from design.library import NMPC, builtin

    with_qrqp = [name for name in NMPC if builtin(name).qp_solver == "qrqp"]
    assert "nmpc-detumble" in with_qrqp and "nmpc-detumble-m4f" not in with_qrqp  # the M4F's QP is DAQP's
    for name in with_qrqp:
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


def test_an_error_of_the_solver_call_is_raised_in_the_caller(oscillator):
    _, low = oscillator
    with pytest.raises(RuntimeError, match=low.qp.name()):
        low.solver.solve(h=np.eye(3), g=np.zeros(3))  # the wrong size: CasADi refuses the call


_VALGRIND_QP = """
import json, sys
import casadi as ca, numpy as np
from design.qp_process import QpSolver
q = json.load(open(sys.argv[1])); n = len(q["g"])
qp = ca.conic("qp", "qrqp", {"h": ca.Sparsity.dense(n, n), "a": ca.Sparsity(0, n)},
              {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False})
data = dict(h=np.array(q["h"]).reshape(n, n), g=q["g"], lbx=q["lbx"], ubx=q["ubx"], lam_x0=q["lam_x0"])
if sys.argv[2] == "direct":
    qp(**{k: ca.DM(np.asarray(v, float)) for k, v in data.items()})
else:
    assert QpSolver(qp).solve(**data)[1]
"""


def _valgrind_qp(how: str, tmp_path) -> str:
    """valgrind's report of the reproducer solved in this Python, ``how`` "direct" or "padded"."""
    import shutil

    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed (apt-get install valgrind)")
    script = tmp_path / "qp.py"
    script.write_text(_VALGRIND_QP, encoding="utf-8")
    run = subprocess.run(["valgrind", "--error-exitcode=0", sys.executable, str(script), str(REPRODUCER), how],
                         capture_output=True, text=True, check=False, cwd=tmp_path,
                         env=dict(os.environ, PYTHONPATH=str(ROOT)), timeout=600)
    return run.stderr


def test_the_reference_solves_the_reproducer_in_process_with_no_write_past_its_work(tmp_path):
    """Called directly, CasADi's qrqp writes 8 bytes past its 105-int work vector (840 bytes); through
    QpSolver's padded Function, valgrind sees no invalid write at all."""
    direct = _valgrind_qp("direct", tmp_path)
    assert "Invalid write of size 8" in direct and "0 bytes after a block of size 840" in direct, direct[-3000:]
    padded = _valgrind_qp("padded", tmp_path)
    assert "Invalid write" not in padded and "ERROR SUMMARY" in padded, padded[-3000:]


def test_the_padded_solver_has_the_margin_and_the_conics_answers(oscillator):
    """The wrapper's integer work is the conic's + 1; its answers and success flag are the conic's own."""
    _, low = oscillator
    solver = low.solver
    assert isinstance(solver, QpSolver) and solver.margin == WORK_MARGINS["casadi_qrqp_dual_breakpoints"].extra
    assert solver.padded.sz_iw() >= low.qp.sz_iw() + 1
    few = ca.conic("few", "qrqp", {"h": low.qp.sparsity_in("h"), "a": low.qp.sparsity_in("a")},
                   dict(QP_OPTIONS, max_iter=1))
    q = _reproducer()
    sol, ok = QpSolver(few).solve(**q)
    assert not ok  # one iteration does not finish: the conic's own failure, reported
    sol, ok = solver.solve(**q)
    assert ok and np.all(np.isfinite(sol["x"]))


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
