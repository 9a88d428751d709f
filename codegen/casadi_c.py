"""CasADi's generated C made drop-in clean, by a deterministic rewrite that leaves the arithmetic alone.

CasADi's `CodeGenerator` stays the source of every operation. Its output is
rewritten here, by rules that touch no operator, operand or evaluation order:

- the scalar and index types are spelled out (``casadi_real`` becomes the working
  type, ``casadi_int`` becomes ``int``), so no ``casadi_*`` macro is defined or leaks;
- every floating literal of an arithmetic body gets the working type,
  ``2.`` -> ``((rbsteer_real)2.)``: single precision in the float build, the same
  double in the double build (a cast of a double constant to double is the
  constant), so the double build is bit-identical to CasADi's virtual machine;
- each call of a ``<math.h>`` function becomes ``RBSTEER_MATH(f)(...)``, the working
  precision's version (``powf`` in the float build, the same ``pow`` in the double build);
- a parameter a function does not read is cast to ``void``;
- only what the entry points need is kept: the entry points (external), the
  arithmetic bodies, and the helpers and constant tables they use (``static``);
  the metadata functions nothing calls (``*_name_in``, ``*_sparsity_*``,
  ``*_checkout``, ...) and the prefix machinery are dropped;
- the .c includes its own header; the header gets an include guard, includes
  what its prototypes need, and holds the prototypes and CasADi's ``*_SZ_*``
  work-size macros only;
- an entry point that reaches a runtime routine of `WORK_MARGINS` (one that can
  write past the work CasADi sizes for it) gets its ``*_SZ_IW`` or ``*_SZ_W``
  macro raised by the routine's margin, the reason beside it in the header: the
  routine's arithmetic stays CasADi's, and the caller's buffer holds what it writes.

`strip_typing` undoes the literal typing and the ``void`` casts, so a test can
show that the kept arithmetic bodies are CasADi's, character for character.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from design.qp_process import IW_MARGINS

__all__ = ["CleanC", "WORK_MARGINS", "WorkMargin", "clean", "clean_header", "clean_source", "reachable",
           "strip_typing", "top_level_items", "work_margins"]

_FLOAT = re.compile(r"(?<![\w.])((?:\d+\.\d*|\.\d+)(?:[eE][-+]?\d+)?|\d+[eE][-+]?\d+)(?![\w.])")
_IDENT = re.compile(r"[A-Za-z_]\w*")
#: The <math.h> functions CasADi's C calls; each becomes RBSTEER_MATH(f), the working precision's version
#: (`MATH_MACROS`: powf in the float build, pow in the double build). C99's <tgmath.h> would do the
#: same, but newlib's (arm-none-eabi) cannot handle pow of two variables.
#: Defined in the CasADi file that calls <math.h> (and only there): RBSTEER_MATH(pow) is powf in the float
#: build and pow in the double build, so no float computation is promoted to double.
MATH_MACROS = """/* The working precision's <math.h> function: RBSTEER_MATH(pow) is powf for float, pow for double. */
#define RBSTEER_MATH_double(fn) fn
#define RBSTEER_MATH_float(fn) fn##f
#define RBSTEER_MATH_(real, fn) RBSTEER_MATH_##real(fn)
#define RBSTEER_MATH__(real, fn) RBSTEER_MATH_(real, fn)
#define RBSTEER_MATH(fn) RBSTEER_MATH__(RBSTEER_REAL, fn)
"""
_MATH_CALL = re.compile(r"(?<![\w.])(pow|sqrt|exp|log|sin|cos|tan|asin|acos|atan|atan2|fabs|fmin|fmax|floor|ceil|"
                        r"sinh|cosh|tanh|asinh|acosh|atanh|erf|hypot|fmod|copysign|log1p|expm1)\(")
_FUNC_HEAD = re.compile(r"^\s*(static\s+)?[\w\s\*]*?\b(\w+)\s*\(([^)]*)\)\s*\{", re.S)
_DATA_HEAD = re.compile(r"^\s*static\s+const\s+[\w\s]+?\b(\w+)\s*\[")
_DECL_LINE = re.compile(r"^\s*(const\s+)?(rbsteer_real|double|float|int|casadi_real|casadi_int)\s+[^;(]*;\s*$")


@dataclass(frozen=True)
class Item:
    """A top-level piece of a C file: kind is 'func', 'data', 'pp' (preprocessor), 'comment' or 'other'."""

    kind: str
    name: str
    text: str


@dataclass(frozen=True)
class CleanC:
    source: str
    header: str


def top_level_items(text: str) -> list[Item]:
    """Split CasADi's C into top-level items (braces balanced, strings and comments skipped)."""
    items, i, n = [], 0, len(text)
    while i < n:
        if text[i].isspace():
            i += 1
            continue
        start = i
        if text.startswith("/*", i):
            i = text.index("*/", i) + 2
            items.append(Item("comment", "", text[start:i]))
            continue
        if text[i] == "#":
            while True:  # a directive, with its continuation lines
                end = text.find("\n", i)
                end = n if end < 0 else end
                if text[end - 1] != "\\":
                    break
                i = end + 1
            i = end
            items.append(Item("pp", "", text[start:i]))
            continue
        if text.startswith('extern "C"', i) or text[i] == "}":  # C++ linkage block, open or close
            i = text.index("{", i) + 1 if text[i] != "}" else i + 1
            items.append(Item("other", "", text[start:i]))
            continue
        depth = 0
        while i < n:
            c = text[i]
            if c == '"':
                i += 1
                while text[i] != '"':
                    i += 2 if text[i] == "\\" else 1
            elif text.startswith("/*", i):
                i = text.index("*/", i) + 1
            elif c == "{":
                depth += 1
            elif c == "}":
                depth -= 1
                if depth == 0:
                    rest = text[i + 1:].lstrip(" \t")
                    if not rest.startswith(";"):
                        i += 1
                        break
            elif c == ";" and depth == 0:
                i += 1
                break
            i += 1
        chunk = text[start:i]
        head = _FUNC_HEAD.match(chunk)
        data = _DATA_HEAD.match(chunk)
        if head and chunk.rstrip().endswith("}"):
            items.append(Item("func", head.group(2), chunk))
        elif data:
            items.append(Item("data", data.group(1), chunk))
        else:
            items.append(Item("other", "", chunk))
    return items


def _spell_types(text: str, real: str) -> str:
    text = re.sub(r"\bcasadi_real\b", real, text)
    return re.sub(r"\bcasadi_int\b", "int", text)


def _type_literals(body: str, real: str) -> str:
    return _MATH_CALL.sub(r"RBSTEER_MATH(\1)(", _FLOAT.sub(lambda m: f"(({real}){m.group(1)})", body))


def _void_unused(func: str) -> str:
    """Cast to void the parameters the body never reads, after the body's leading declarations."""
    head = _FUNC_HEAD.match(func)
    params = [p.strip() for p in head.group(3).split(",")]
    names = [_IDENT.findall(p)[-1] for p in params if p and p != "void"]
    brace = head.end()
    body = func[brace:]
    unused = [p for p in names if not re.search(rf"\b{p}\b", body)]
    if not unused:
        return func
    casts = " ".join(f"(void){p};" for p in unused)
    if "\n" not in body.strip():  # a one-line body: { return x*x;}
        return func[:brace] + " " + casts + body
    lines = body.split("\n")
    k = 1  # lines[0] is the rest of the line holding '{'
    while k < len(lines) and _DECL_LINE.match(lines[k]):
        k += 1
    indent = re.match(r"\s*", lines[k]).group(0) or "  "
    lines.insert(k, indent + casts)
    return func[:brace] + "\n".join(lines)


def _referenced(text: str) -> set:
    return set(_IDENT.findall(re.sub(r"/\*.*?\*/", "", text, flags=re.S)))


def _definitions(items) -> dict:
    return {it.name: it for it in items if it.kind in ("func", "data")}


def reachable(defs: dict, entries) -> set:
    """The names of ``defs`` (name -> `Item`) that ``entries`` use, directly or through each other, and entries."""
    keep, todo = set(), list(entries)
    while todo:
        name = todo.pop()
        if name in keep:
            continue
        keep.add(name)
        todo += [r for r in _referenced(defs[name].text) if r in defs and r != name]
    return keep


@dataclass(frozen=True)
class WorkMargin:
    """Elements a CasADi runtime routine can write past the work vector CasADi sizes for it."""

    vector: str  # "IW" (the integer work vector) or "W" (the real one), as in the *_SZ_* macros
    extra: int
    reason: str


#: Runtime routines that write past the work CasADi 3.8.2 sizes for them, and by how much.
#:
#: qrqp's dual line search (casadi_qrqp_dual_blocking) lists its breakpoints with
#: casadi_qrqp_dual_breakpoints(d, d->w, d->iw, tau): the list starts with one entry (tau, index -1)
#: and gains one for every multiplier lam[i] (i < nz) that changes sign within the step, so it can
#: hold nz + 1 entries; inserting the (nz + 1)-th shifts the entries right and reads and writes
#: tau_list[nz] and ind_list[nz] (the last write is the initial -1, which dual_blocking then reads
#: back to stop). tau_list lies in d->w, whose scratch part casadi_qrqp_work sizes
#: max(..., 2 nz) >= nz + 1; ind_list is d->iw, the scratch part of the integer work vector,
#: sized max(casadi_qp_work's, nz) = nz for a conic without integer work of its own, and last in it.
#: One more int is therefore exactly what the routine can write, and enough whatever precedes it
#: (d->iw starts after qrqp's persistent integer vectors, at the end of the caller's iw).
WORK_MARGINS = {
    # the Python reference pads the same conic by the same margin (design.qp_process.IW_MARGINS)
    "casadi_qrqp_dual_breakpoints": WorkMargin("IW", *IW_MARGINS["Qrqp"]),
}


def work_margins(source: str, entries) -> dict:
    """entry -> {vector: (extra, reasons)} for the entry points of CasADi's ``source`` that reach a routine
    of `WORK_MARGINS` (margins of several routines on one vector add up: safe, if not tight)."""
    defs = _definitions(top_level_items(source))
    out = {}
    for e in entries:
        used = reachable(defs, [e])
        for routine, m in WORK_MARGINS.items():
            if routine in used:
                extra, reasons = out.setdefault(e, {}).get(m.vector, (0, ()))
                out[e][m.vector] = (extra + m.extra, reasons + (m.reason,))
    return out


#: CasADi's runtime constants (its QP solvers use them), defined for rbsteer's scalar type.
RUNTIME_CONSTANTS = {
    "casadi_inf": "#define casadi_inf ((rbsteer_real)INFINITY)",
    "casadi_nan": "#define casadi_nan ((rbsteer_real)NAN)",
    "casadi_real_min": "#include <float.h>\n#define casadi_real_min ((sizeof(rbsteer_real) < sizeof(double)) ? "
                       "(rbsteer_real)FLT_MIN : (rbsteer_real)DBL_MIN)",
    "CASADI_CAST": "#define CASADI_CAST(x, y) ((x) (y))",
}


def _runtime_types(items, real: str) -> list:
    """The struct and typedef definitions of CasADi's runtime (its QP solvers' data), in order.

    A ``typedef enum {...} name;`` arrives as two items (the brace closes before the name).
    """
    out, k = [], 0
    while k < len(items):
        it = items[k]
        text = it.text.lstrip()
        if it.kind == "other" and text.startswith("typedef") and k + 1 < len(items):
            out.append(_spell_types(text + " " + items[k + 1].text.strip(), real) + "\n")
            k += 2
            continue
        if it.kind == "other" and text.startswith("struct") and text.rstrip().endswith("};"):
            out.append(_spell_types(text, real) + "\n")
        k += 1
    return out


def clean_source(source: str, entries, own_header: str, real: str) -> str:
    """CasADi's .c reduced to ``entries`` (the entry-point names) and what they use; see the module doc."""
    items = top_level_items(source)
    defs = _definitions(items)
    missing = [e for e in entries if e not in defs]
    if missing:
        raise ValueError(f"CasADi's C has no entry point {missing}")
    keep = reachable(defs, entries)
    banner = items[0].text if items and items[0].kind == "comment" else ""
    includes = [it.text for it in items if it.kind == "pp" and it.text.startswith("#include")
                and '"rbsteer_common.h"' not in it.text]
    out = [banner, f'#include "{own_header}"', ""]
    out += includes + [""]
    types = _runtime_types(items, real)
    body = []
    for k, it in enumerate(items):
        if it.kind not in ("func", "data") or it.name not in keep:
            continue
        prev = items[k - 1]
        comment = prev.text + "\n" if prev.kind == "comment" and prev is not items[0] else ""
        text = _spell_types(it.text, real)
        if it.kind == "func":
            text = _void_unused(_type_literals(text, real))
            if it.name not in entries and not text.lstrip().startswith("static"):
                text = "static " + text.lstrip()
        body.append(comment + text + "\n")
    if any("RBSTEER_MATH(" in b for b in body):
        out.append(MATH_MACROS)
    used = _referenced("\n".join(body))
    constants = [text for name, text in RUNTIME_CONSTANTS.items() if name in used]
    if constants:
        out += ["/* CasADi's runtime constants in the working precision (its own definitions leave the",
                " * smallest normal number unspecified for a user-named scalar type). */", *constants, ""]
    return "\n".join(out + types + body)


def _with_margin(line: str, e: str, margins: dict) -> list:
    """A ``#define e_SZ_X n`` line, raised by ``margins[X]`` (extra, reasons) with the reasons above it."""
    m = re.fullmatch(rf"#define {e}_SZ_(\w+) (\d+)", line.strip())
    if not m or m.group(1) not in margins:
        return [line]
    extra, reasons = margins[m.group(1)]
    why = [f"/* {m.group(1).lower()}: CasADi's {m.group(2)} + {extra}: {r}. */" for r in reasons]
    return [*why, f"#define {e}_SZ_{m.group(1)} {int(m.group(2)) + extra}"]


def clean_header(header: str, entries, guard: str, includes=(), symbol_macro: str | None = None,
                 real: str = "rbsteer_real", margins: dict | None = None) -> str:
    """CasADi's header reduced to an include guard, ``includes``, the entry points' prototypes and
    their ``*_SZ_*`` macros. With ``symbol_macro`` each entry point's link name is
    ``symbol_macro(name)`` (the precision-suffixed symbols of rbsteer_common.h); ``margins`` (from
    `work_margins`) raises an entry point's work sizes by what its runtime routines can write past them."""
    margins = margins or {}
    lines = header.split("\n")
    banner_end = next(i for i, line in enumerate(lines) if line.strip().endswith("*/"))
    body = []
    for e in entries:
        proto = [line for line in lines if re.match(rf"\w[\w\s\*]*\b{e}\(", line)]
        sizes = [line for line in lines if line.startswith(f"#define {e}_SZ_")]
        if len(proto) != 1 or len(sizes) != 4:
            raise ValueError(f"CasADi's header lacks the prototype or work sizes of {e}")
        if symbol_macro:
            body.append(f"#define {e} {symbol_macro}({e})")
        body += [_spell_types(proto[0], real)] + [out for line in sizes
                                                    for out in _with_margin(line, e, margins.get(e, {}))]
    return "\n".join([*lines[:banner_end + 1], f"#ifndef {guard}", f"#define {guard}", "",
                      *[f'#include "{inc}"' for inc in includes], "",
                      "#ifdef __cplusplus", 'extern "C" {', "#endif", "", *body, "",
                      "#ifdef __cplusplus", '} /* extern "C" */', "#endif", "", f"#endif /* {guard} */", ""])


def clean(source: str, header: str, entries, own_header: str, real: str = "rbsteer_real",
          includes=("rbsteer_common.h",), symbol_macro: str | None = "RBSTEER_SYMBOL") -> CleanC:
    """Both files of one CasADi code generation, cleaned (see the module docstring)."""
    guard = re.sub(r"\W", "_", own_header).upper()
    hdr = clean_header(header, entries, guard, includes, symbol_macro, real, work_margins(source, entries))
    return CleanC(clean_source(source, entries, own_header, real), hdr)


def strip_typing(text: str, real: str = "rbsteer_real") -> str:
    """Undo the literal typing and the void casts (for tests: what remains is CasADi's arithmetic)."""
    text = re.sub(rf"\(\({re.escape(real)}\)([^()]+)\)", r"\1", text)
    text = re.sub(r"RBSTEER_MATH\((\w+)\)\(", r"\1(", text)
    text = re.sub(r" ?\(void\)\w+;", "", text)
    return re.sub(r"\n\s*\n", "\n", text)
