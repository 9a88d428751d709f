"""Worst-case stack of each API function, from GCC's -fstack-usage and -fcallgraph-info=su.

GCC writes, per object, each function's own frame (``N bytes (static)``) and its call
edges (a VCG graph, ``.ci``). The stack a function needs is its frame plus the largest
need of its callees, over the call graph of the design's two objects. A callee outside
them (``memcpy``, a soft-float helper) is named, not counted: its frame is the C
library's.
"""

from __future__ import annotations

import re
import subprocess
from dataclasses import dataclass
from pathlib import Path

__all__ = ["StackUsage", "stack_usage", "callgraph"]

_NODE = re.compile(r'node: \{ title: "([^"]+)" label: "[^"]*?(?:\\n(\d+) bytes \((\w+)\))?"')
_EDGE = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
#: GCC flags that write the two files beside each object.
STACK_FLAGS = ("-fstack-usage", "-fcallgraph-info=su")


@dataclass
class StackUsage:
    function: str
    bytes: int
    bounded: bool  # every frame on the path is static (no alloca, no VLA)
    external: tuple  # callees outside the objects, not counted


def callgraph(ci_files) -> tuple[dict, dict]:
    """(frames: title -> (bytes, kind), or None for an external; edges: title -> callees)."""
    frames, edges = {}, {}
    for path in ci_files:
        text = Path(path).read_text()
        for title, size, kind in _NODE.findall(text):
            if size:
                frames[title] = (int(size), kind)
            else:
                frames.setdefault(title, None)
        for src, dst in _EDGE.findall(text):
            edges.setdefault(src, []).append(dst)
    return frames, edges


def _need(fn, frames, edges, seen=()) -> tuple[int, bool, set]:
    frame = frames.get(fn)
    if frame is None:
        return 0, True, {fn}
    own, kind = frame
    best, bounded, ext = 0, kind == "static", set()
    for callee in edges.get(fn, ()):
        if callee in seen:  # recursion: no static bound
            return own, False, ext
        n, b, e = _need(callee, frames, edges, (*seen, fn))
        best, bounded, ext = max(best, n), bounded and b, ext | e
    return own + best, bounded, ext


def stack_usage(cc: str, flags, sources, out_dir: Path, functions) -> list[StackUsage]:
    """Compile ``sources`` with the stack flags into ``out_dir``; the worst-case stack of each of ``functions``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    ci = []
    for src in sources:
        obj = out_dir / (Path(src).stem + ".o")
        run = subprocess.run([cc, *flags, *STACK_FLAGS, "-c", str(src), "-o", str(obj)], capture_output=True,
                             text=True, check=False, cwd=out_dir)
        if run.returncode != 0:
            raise RuntimeError(f"stack usage: compiling {Path(src).name} failed: {run.stderr.strip()[:300]}")
        ci.append(obj.with_suffix(".ci"))
    frames, edges = callgraph(ci)
    out = []
    for fn in functions:
        n, bounded, ext = _need(fn, frames, edges)
        out.append(StackUsage(fn, n, bounded, tuple(sorted(ext))))
    return out
