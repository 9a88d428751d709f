"""Code generation: reproducible output, --check, the requirement gate, and what the C may contain."""

import filecmp
import re
import shutil
import subprocess
from pathlib import Path

import casadi as ca
import jinja2
import pytest

from codegen.context import design_ledger, spec_hash
from codegen.generate import generate
from codegen.lowering import c_prefix, lower
from codegen.render import environment
from design import DesignError
from design.library import ALL as ALL_NAMES
from design.library import BUILTIN, COMPOSITIONS, builtin
from rbsteer.cli import main

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "generated_c"
ALL = [builtin(n) for n in BUILTIN]
#: Every built-in of every kind validated in each precision, and the compositions validated in it (their glue):
#: what `make REAL=...` builds.
IN_PRECISION = {r: [d for d in [builtin(n) for n in ALL_NAMES] + [make() for make in COMPOSITIONS.values()]
                    if r in d.precisions] for r in ("double", "float")}


def test_committed_generated_c_matches_a_fresh_regeneration(capsys, with_builtin_verdicts):
    assert main(["generate", "--check", "--out", str(COMMITTED)]) == 0
    assert "up to date" in capsys.readouterr().out


def test_output_is_byte_identical_run_to_run(tmp_path, with_builtin_verdicts):
    a, b = generate(ALL, tmp_path / "a"), generate(ALL, tmp_path / "b")
    assert [p.name for p in a] == [p.name for p in b]
    _, mismatch, errors = filecmp.cmpfiles(tmp_path / "a", tmp_path / "b", [p.name for p in a], shallow=False)
    assert not mismatch and not errors


def test_check_lists_changed_missing_and_stale_files(tmp_path, capsys, with_builtin_verdicts):
    copy = tmp_path / "c"
    shutil.copytree(COMMITTED, copy)
    (copy / "rbs_paper_known.c").write_text((copy / "rbs_paper_known.c").read_text() + "/* edited */\n")
    (copy / "rbs_smooth_steering.h").unlink()
    (copy / "rbs_old_design.c").write_text("/* no longer generated */\n")
    (copy / "notes.txt").write_text("not C: ignored\n")
    assert main(["generate", "--check", "--out", str(copy)]) == 1
    out = capsys.readouterr().out
    assert f"differs: {copy}/rbs_paper_known.c" in out
    assert f"missing: {copy}/rbs_smooth_steering.h" in out
    assert f"stale: {copy}/rbs_old_design.c" in out and "notes.txt" not in out


def test_a_design_whose_requirement_fails_is_not_generated(tmp_path, flipped):
    bad = flipped(builtin("paper-known"), 0)
    with pytest.raises(DesignError, match="is not generated: its claimed V-dot is not an identity"):
        generate([bad], tmp_path / "out")
    assert not (tmp_path / "out").exists()


def _header_verdicts(header: str) -> dict:
    """claim id -> verdict word, from the claim lines of a generated header."""
    pattern = re.compile(r"^ \*     ([\w-]+)( \[requirement\])?: (holds-if|holds|fails|undecided)\b", re.M)
    return {m.group(1): m.group(3) for m in pattern.finditer(header)}


def test_headers_trace_back_to_the_proof():
    for d in ALL:
        low = lower(d)
        header = (COMMITTED / f"{low.prefix}.h").read_text()
        assert f"design:        {d.name}" in header
        assert f"sha256 {spec_hash(low)}" in header
        assert f"CasADi {ca.__version__}" in header
        # every claim of the design, with the ledger's verdict word for word (holds is not holds-if)
        ledger = {c.id: c.verdict for c in design_ledger(d)}
        assert _header_verdicts(header) == ledger
        assert f"`rbsteer verify --design {d.name}`" in header
    known = _header_verdicts((COMMITTED / "rbs_paper_known.h").read_text())
    assert known["convergence"] == "fails" and known["v-positive"] == "fails" and known["vdot"] == "holds"
    smooth = _header_verdicts((COMMITTED / "rbs_smooth_steering.h").read_text())
    assert smooth["vdot"] == "holds-if"
    for path in COMMITTED.iterdir():
        if path.suffix in (".c", ".h"):
            text = path.read_text()
            assert f"CasADi {ca.__version__}" in text, path.name
            assert not re.search(r"20\d\d-\d\d-\d\d|\d\d:\d\d:\d\d", text), f"timestamp in {path.name}"


def test_spec_hash_follows_the_arithmetic():
    d = builtin("paper-adaptive")
    assert spec_hash(lower(d, "rk4")) == spec_hash(lower(d, "rk4"))
    assert spec_hash(lower(d, "rk4")) != spec_hash(lower(d, "euler"))


def test_templates_are_strict():
    env = environment()
    assert env.undefined is jinja2.StrictUndefined and env.autoescape is False
    with pytest.raises(jinja2.UndefinedError):
        env.get_template("design.h.j2").render()


def test_bad_output_folder_is_one_line(tmp_path, capsys, monkeypatch):
    """Refused before any design is lowered: the error comes at once, not after the C is made."""
    import codegen.generate as generate_module

    def lowered(*a):
        raise AssertionError("a design was lowered for a folder that cannot be made")

    monkeypatch.setattr(generate_module, "lower_any", lowered)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["generate", "--out", str(blocker / "sub")]) == 2
    err = capsys.readouterr().err
    assert err == f"rbsteer: error: cannot create output folder {blocker / 'sub'}: Not a directory\n"


@pytest.mark.c
@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_generated_folder_builds_with_zero_warnings(strict_make, cc):
    """The Makefile builds every design's library at -O2 -Wall -Wextra -Wpedantic -Werror and its own strict
    flags (-Wconversion, -Wdouble-promotion, ...) with nothing on stderr."""
    run = strict_make(cc, "double")
    assert run.returncode == 0 and not run.stderr, run.stderr
    every = [f"lib{c_prefix(d)}.a" for d in IN_PRECISION["double"]]
    assert sorted(p.name for p in run.folder.glob("*.a")) == sorted(every)


@pytest.mark.c
@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_float_build_is_single_precision(strict_make, cc):
    """Clean under -Wdouble-promotion (in the Makefile's strict flags), and no double-precision arithmetic in
    the objects at -O2, DAQP's included (`design.qp_daqp.PATCHES`)."""
    if shutil.which(cc) is None or shutil.which("objdump") is None:
        pytest.skip(f"needs {cc} and objdump")
    run = strict_make(cc, "float")
    build = run.folder
    assert run.returncode == 0 and not run.stderr, run.stderr
    double_ops = re.compile(r"\b(cvtss2sd|cvtsd2ss|addsd|subsd|mulsd|divsd|sqrtsd)\b")
    objects = list(build.glob("*.o"))
    assert len(objects) == 2 * len(IN_PRECISION["float"])  # the NMPC designs are double only
    for obj in objects:
        dis = subprocess.run(["objdump", "-d", str(obj)], capture_output=True, text=True, check=True).stdout
        found = set()
        for block in re.split(r"\n(?=[0-9a-f]+ <)", dis):
            head = re.match(r"[0-9a-f]+ <(\w+)>:", block)
            if head and double_ops.search(block):
                found.add(head.group(1))
        assert not found, f"double-precision arithmetic in {obj.name}: {sorted(found)}"


@pytest.mark.c
def test_no_heap_no_mutable_globals_and_designs_link_together(tmp_path, strict_make):
    if shutil.which("nm") is None:
        pytest.skip("needs nm")
    run = strict_make("cc", "double")
    build = run.folder
    assert run.returncode == 0, run.stderr
    for obj in build.glob("*.o"):
        syms = subprocess.run(["nm", str(obj)], capture_output=True, text=True, check=True).stdout.split("\n")
        kinds = {line.split()[-2]: line for line in syms if len(line.split()) >= 2}
        assert not set(kinds) & set("BbDdCG"), f"writable data in {obj.name}: {kinds}"
        undefined = {line.split()[-1] for line in syms if line.split()[:1] == ["U"]}
        assert not undefined & {"malloc", "calloc", "realloc", "free"}, obj.name
    main_c = tmp_path / "all.c"
    main_c.write_text("".join(f'#include "{lower(d).prefix}.h"\n' for d in ALL) + "int main(void) {\n"
                      + "".join(f"  {{ {lower(d).prefix}_state s; if ({lower(d).prefix}_init(&s)) return 1; }}\n"
                                for d in ALL) + "  return 0;\n}\n")
    libs = [str(build / f"lib{lower(d).prefix}.a") for d in ALL]
    exe = tmp_path / "all"
    link = subprocess.run(["cc", "-std=c99", f"-I{COMMITTED}", str(main_c), *libs, "-lm", "-o", str(exe)],
                          capture_output=True, text=True, check=False)
    assert link.returncode == 0, link.stderr
    assert subprocess.run([str(exe)], check=False).returncode == 0


@pytest.mark.c
def test_fast_math_builds_are_refused():
    """The finiteness checks need IEEE NaN and infinity: -ffast-math must not compile silently."""
    run = subprocess.run(["cc", "-std=c99", "-ffast-math", "-c", str(COMMITTED / "rbs_paper_known.c"),
                          "-o", "/dev/null"], capture_output=True, text=True, check=False)
    assert run.returncode != 0 and "must not be built with -ffast-math" in run.stderr


def test_generate_decides_the_missing_verdicts_on_every_core_first(tmp_path, monkeypatch):
    """With the verdict cache on, the designs' claims go to design.verify's parallel map in one call (the headers
    then read them), not one by one in this process; the C is the same."""
    import design.verify as verify_module

    monkeypatch.delenv("RBSTEER_CACHE", raising=False)
    monkeypatch.setenv("RBSTEER_CACHE_DIR", str(tmp_path / "verdicts"))
    maps = []
    real = verify_module.ordered_map
    monkeypatch.setattr(verify_module, "ordered_map", lambda fns, **kw: maps.append(len(fns)) or real(fns, **kw))
    designs = [builtin("smooth-steering"), builtin("adaptive-steering")]
    files = generate(designs, tmp_path / "out")
    assert maps == [2]
    own = [f for f in files if f.name.startswith(tuple(c_prefix(d) for d in designs))]
    assert len(own) >= 4 and all(f.read_bytes() == (COMMITTED / f.name).read_bytes() for f in own)
