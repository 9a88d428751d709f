"""`rbsteer generate`: lower designs, run CasADi's code generator, render the API, write or check."""

from __future__ import annotations

import filecmp
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from design.errors import RbsteerError

from .casadi_c import clean
from .context import design_context, global_context
from .increment import step_increment
from .lowering import Lowered, lower
from .render import MANIFEST, render

__all__ = ["casadi_outputs", "generate", "check", "CheckResult"]

#: CasADi code generator options: our scalar type, plain int indices, no DLL export noise.
CASADI_OPTIONS = {"with_header": True, "casadi_real": "rbsteer_real", "casadi_int": "int", "with_export": False}


def casadi_outputs(low: Lowered) -> tuple[str, str]:
    """File names of the CasADi part of a design."""
    return f"{low.prefix}_casadi.c", f"{low.prefix}_casadi.h"


def _emit_casadi(low: Lowered, out: Path) -> list[Path]:
    """CasADi's code generator for the design's Functions, then `codegen.casadi_c.clean` on its output."""
    c_name, h_name = casadi_outputs(low)
    cg = ca.CodeGenerator(c_name, CASADI_OPTIONS)
    functions = (*low.functions, step_increment(low))  # the API's step commits the increment itself
    for f in functions:
        cg.add(f)
    with tempfile.TemporaryDirectory() as tmp:
        cg.generate(tmp + "/")
        raw_c = (Path(tmp) / c_name).read_text(encoding="utf-8")
        raw_h = (Path(tmp) / h_name).read_text(encoding="utf-8")
    cleaned = clean(raw_c, raw_h, [f.name() for f in functions], h_name)
    (out / c_name).write_text(cleaned.source, encoding="utf-8")
    (out / h_name).write_text(cleaned.header, encoding="utf-8")
    return [out / c_name, out / h_name]


def generate(designs, out: str | Path, method: str = "rk4") -> list[Path]:
    """Write the C of ``designs`` and the shared files into ``out``; returns the files written.

    Output is byte-identical from run to run (no timestamps). A design whose
    V-dot requirement fails raises `DesignError` before anything is written.
    """
    out = Path(out)
    lowered = [lower(d, method) for d in designs]
    contexts = [design_context(low) for low in lowered]  # decides the requirements first
    prefixes = [low.prefix for low in lowered]
    if len(set(prefixes)) != len(prefixes):
        raise RbsteerError(f"two designs share a C prefix: {prefixes}")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RbsteerError(f"cannot create output folder {out}: {exc.strerror}") from None
    written = []
    for low, ctx in zip(lowered, contexts):
        written += _emit_casadi(low, out)
        for template, pattern in MANIFEST:
            if "{prefix}" in pattern:
                path = out / pattern.format(prefix=low.prefix)
                path.write_text(render(template, ctx), encoding="utf-8")
                written.append(path)
    gctx = global_context(lowered)
    for template, name in MANIFEST:
        if "{prefix}" not in name:
            path = out / name
            path.write_text(render(template, gctx), encoding="utf-8")
            written.append(path)
    return written


@dataclass
class CheckResult:
    differ: list  # generated files whose committed copy differs
    missing: list  # generated files with no committed copy
    stale: list  # committed C sources, headers or build files no longer generated

    @property
    def ok(self) -> bool:
        return not (self.differ or self.missing or self.stale)


def check(designs, committed: str | Path, method: str = "rk4") -> CheckResult:
    """Regenerate in a temporary folder and compare with ``committed`` file by file."""
    committed = Path(committed)
    with tempfile.TemporaryDirectory() as tmp:
        fresh = generate(designs, tmp, method)
        names = sorted(p.name for p in fresh)
        differ, missing = [], []
        for name in names:
            ours = committed / name
            if not ours.is_file():
                missing.append(name)
            elif not filecmp.cmp(ours, Path(tmp) / name, shallow=False):
                differ.append(name)
    stale = sorted(p.name for p in committed.glob("*") if p.is_file() and p.name not in names
                   and (p.suffix in (".c", ".h") or p.name == "Makefile")) if committed.is_dir() else []
    return CheckResult(differ, missing, stale)
