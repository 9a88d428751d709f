"""CasADi's C made clean (codegen.casadi_c): the rewrite keeps the arithmetic, drops what nobody calls."""

import re
import tempfile
from pathlib import Path

import casadi as ca
import pytest

from codegen.casadi_c import clean, strip_typing, top_level_items
from codegen.generate import CASADI_OPTIONS, casadi_outputs
from codegen.increment import increment_name
from codegen.lowering import lower
from design.library import BUILTIN, builtin

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "generated_c"


def _raw(low):
    """CasADi's own output for a design, untouched."""
    c_name, h_name = casadi_outputs(low)
    cg = ca.CodeGenerator(c_name, CASADI_OPTIONS)
    for f in low.functions:
        cg.add(f)
    with tempfile.TemporaryDirectory() as tmp:
        cg.generate(tmp + "/")
        return (Path(tmp) / c_name).read_text(), (Path(tmp) / h_name).read_text()


@pytest.fixture(scope="module", params=list(BUILTIN))
def pair(request):
    low = lower(builtin(request.param))
    raw_c, raw_h = _raw(low)
    entries = [f.name() for f in low.functions]
    return low, raw_c, raw_h, clean(raw_c, raw_h, entries, casadi_outputs(low)[1])


def _bodies(text):
    return {it.name: it.text for it in top_level_items(text) if it.kind == "func" and re.fullmatch(r"casadi_f\d+",
                                                                                                   it.name)}


def test_arithmetic_bodies_are_casadis_character_for_character(pair):
    """Undo the two typing edits (literal casts, void casts): every body is CasADi's, types spelled out."""
    _, raw_c, _, out = pair
    raw = _bodies(raw_c)
    ours = _bodies(out.source)
    assert raw and set(raw) == set(ours)
    for name, text in raw.items():
        spelled = text.replace("casadi_real", "rbsteer_real").replace("casadi_int", "int")
        assert strip_typing(ours[name]) == re.sub(r"\n\s*\n", "\n", spelled), name


def test_every_float_literal_is_typed_and_nothing_else_is_touched(pair):
    _, raw_c, _, out = pair
    body = "".join(_bodies(out.source).values())
    assert not re.search(r"(?<![\w.(])\d+\.\d*(?![\w.])(?!\))", body)  # no bare double literal left
    n_raw = len(re.findall(r"(?<![\w.])\d+\.\d*(?:e[-+]?\d+)?(?![\w.])", "".join(_bodies(raw_c).values())))
    assert body.count("((rbsteer_real)") == n_raw


def test_only_the_entry_points_are_exported(pair):
    low, _, _, out = pair
    funcs = [it for it in top_level_items(out.source) if it.kind == "func"]
    external = {it.name for it in funcs if not it.text.lstrip().startswith("static")}
    assert external == {f.name() for f in low.functions}
    for meta in ("_name_in", "_sparsity_", "_checkout", "_release", "_incref", "_n_in", "_work", "casadi_version"):
        assert meta not in out.source and meta not in out.header
    assert "casadi_sq" not in out.source or "static rbsteer_real casadi_sq(" in out.source


def test_headers_are_guarded_self_contained_and_leak_no_casadi_macro(pair):
    low, _, _, out = pair
    guard = f"{low.prefix.upper()}_CASADI_H"
    assert f"#ifndef {guard}\n#define {guard}" in out.header and out.header.rstrip().endswith(f"#endif /* {guard} */")
    assert '#include "rbsteer_common.h"' in out.header
    for text in (out.header, out.source):
        assert not re.search(r"#define\s+casadi_|CASADI_PREFIX|casadi_real|casadi_int", text)
    assert out.source.count(f'#include "{low.prefix}_casadi.h"') == 1
    for f in low.functions:
        for sz in ("ARG", "RES", "IW", "W"):
            assert f"#define {f.name()}_SZ_{sz} " in out.header


def test_committed_files_are_the_clean_ones():
    for name in BUILTIN:
        low = lower(builtin(name))
        api = (COMMITTED / f"{low.prefix}.c").read_text()
        called = (low.control.name(), low.update.name(), increment_name(low))  # the API's three calls
        for name in called:  # every work array sized from CasADi's own macros
            for sz in ("ARG", "RES", "IW", "W"):
                assert f"{name}_SZ_{sz}" in api
        assert not re.search(r"\b(iw|w)\[\d+\]", api)
        assert "-Wno-" not in (COMMITTED / "Makefile").read_text()
        assert "-fsingle-precision-constant" not in (COMMITTED / "Makefile").read_text()
