"""Verdicts cached by content: a design whose content, checks and libraries did not change is not decided again.

The key of a design's verdicts is a SHA-256 of everything they depend on:

- the design's content: every field that is a value (names, gains, x0, claims, the
  plant's parameters, rules and values), and what every field that is code computes,
  evaluated on SymPy symbols (`content`: the plant's dynamics and derived quantities;
  a closed-form law's closed loop, errors, V and claimed V-dot);
- the checks: the source of every module of the ``design`` package (a changed check
  is a new key: no version to bump by hand);
- the versions of rbsteer, SymPy, CasADi and NumPy, and Python's.

Entries live in the user's cache folder (``$XDG_CACHE_HOME/rbsteer/verdicts``, by
default ``~/.cache/rbsteer/verdicts``), never in the project tree; ``RBSTEER_CACHE_DIR``
names another. An entry is written whole or not at all, and one that cannot be read
or parsed is recomputed, never trusted. ``rbsteer verify --no-cache`` bypasses it, and so does
``RBSTEER_CACHE=off`` in the environment (the tests set it: they patch checks at run time, which
no key can see).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from functools import cache, partial

import sympy as sp

from .cache_folder import cache_dir, enabled, sources, versions, write_entry
from .claim import Claim

__all__ = ["cache_dir", "content", "key", "load", "store", "cached", "cached_all", "enabled"]

#: Bump to drop every entry when the format of an entry changes.
FORMAT = 1


def _plain(expr):
    """``expr`` with every Dummy as a Symbol of its name (a Dummy's index differs from run to run)."""
    expr = sp.sympify(expr)
    return expr.xreplace({d: sp.Symbol(f"_{d.name}", **d.assumptions0) for d in expr.atoms(sp.Dummy)})


def _srepr(items) -> str:
    return "|".join(sp.srepr(_plain(sp.Matrix(list(v)) if isinstance(v, (list, tuple)) else v)) for v in items)


def _values(obj) -> str:
    """Every field of a dataclass that is a value, recursively; code (callables) is left to `content`."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        parts = []
        for f in dataclasses.fields(obj):
            if f.compare:
                v = getattr(obj, f.name)
                parts.append(f"{f.name}={'<code>' if callable(v) else _values(v)}")
        return f"{type(obj).__qualname__}({', '.join(parts)})"
    if isinstance(obj, (tuple, list)):
        return "(" + ", ".join(_values(v) for v in obj) + ")"
    if isinstance(obj, dict):
        return "{" + ", ".join(f"{k!r}: {_values(v)}" for k, v in sorted(obj.items())) + "}"
    if callable(obj) and not isinstance(obj, type):  # code inside a value (a Settle's signal): named, since a
        # function's repr holds its address, which differs from process to process
        return f"<code {getattr(obj, '__module__', '')}.{getattr(obj, '__qualname__', type(obj).__qualname__)}>"
    return repr(obj)


def _plant_code(pl) -> str:
    """What the plant's code computes, on symbols: its dynamics with symbolic inputs, its derived quantities."""
    x = pl.sympy_states()
    u = tuple(sp.Symbol(f"u_{i}", real=True) for i in range(pl.nu))
    params, definitions = pl.sympy_params()
    return _srepr([pl.dynamics(x, u, params), list(params.values()), list(definitions.items())])


#: id(design) -> (design, its content): a design is a value, so its content is computed once a process
_CONTENT: dict = {}


def content(design) -> str:
    """The design's content as text: its values, what its plant's code computes on symbols, and what its
    own code computes (its kind's `design.kind.ControllerKind.symbolic_content`)."""
    kept = _CONTENT.get(id(design))
    if kept is None or kept[0] is not design:
        kept = _CONTENT[id(design)] = (design, "\n".join([
            type(design).__module__, type(design).__qualname__, _values(design), _plant_code(design.plant),
            _srepr(design.symbolic_content())]))
    return kept[1]


def _environment() -> str:
    """The checks' source (every module of the design package) and the libraries' versions."""
    return sources("design") + "\n" + versions()


def key(design, what: str) -> str:
    """The key of ``what`` (a name for a set of claims) of ``design`` (None: claims of no design)."""
    text = f"format {FORMAT}\n{what}\n{_environment()}\n{'' if design is None else content(design)}"
    return hashlib.sha256(text.encode()).hexdigest()


def _to_json(c: Claim) -> dict:
    return {**dataclasses.asdict(c), "math": [(label, sp.srepr(_plain(e))) for label, e in c.math]}


@cache
def _sympy_names() -> dict:
    return {**vars(sp), "__builtins__": {}}


def _from_json(d: dict) -> Claim:
    # srepr is SymPy's constructors by name: evaluated in SymPy's namespace (as sympify would, 10x faster)
    math = [(label, sp.sympify(eval(text, _sympy_names()))) for label, text in d.pop("math")]
    return Claim(**d, math=math)


def load(k: str) -> list[Claim] | None:
    """The claims stored under ``k``; None if there are none, or the entry cannot be read or parsed."""
    path = cache_dir() / f"{k}.json"
    try:
        entry = json.loads(path.read_text(encoding="utf-8"))
        if entry.get("key") != k:
            return None
        return [_from_json(dict(c)) for c in entry["claims"]]
    except Exception:  # missing, unreadable, truncated, tampered: recompute, never trust
        return None


def store(k: str, claims) -> None:
    """Keep ``claims`` under ``k``, written whole or not at all; a cache that cannot be written is skipped."""
    try:
        entry = {"key": k, "claims": [_to_json(c) for c in claims]}
    except (TypeError, ValueError):  # a claim that cannot be printed: not kept
        return
    write_entry(cache_dir() / f"{k}.json", entry)


def _off(use: bool) -> bool:
    return not use or not enabled()


def _key_or_none(design, what: str) -> str | None:
    try:
        return key(design, what)
    except Exception:  # content that cannot be printed (a user's exotic value): no caching, same verdicts
        return None


def _lookup_or_decide(use: bool, design, what: str, decide) -> tuple[list[Claim], bool, str | None]:
    """(claims, whether they came from the cache, the design's `content` if it was computed): ``what`` of
    ``design`` from the cache, else decided and kept."""
    k = None if _off(use) else _key_or_none(design, what)
    text = None if k is None or design is None else _CONTENT[id(design)][1]
    claims = None if k is None else load(k)
    if claims is not None:
        return claims, True, text
    claims = decide()
    if k is not None:
        store(k, claims)
    return claims, False, text


def cached_all(tasks, use: bool = True, run=None, counts: dict | None = None) -> list[list[Claim]]:
    """The claims of each ``(design, what, decide)`` of ``tasks``, in order: from the cache when ``use`` and it
    holds them, else decided and kept. Each task's key, lookup and decision run together in ``run`` (a map of a
    list of callables to their results, in order; default: one by one here, e.g. `design.parallel.ordered_map`
    to spread them over the cores: a key needs the design evaluated on symbols, which is work too).
    ``counts``, if given, gets how many were ``cached`` and how many ``decided``."""
    tasks = list(tasks)
    run = run or (lambda fns: [f() for f in fns])
    results = run([partial(_lookup_or_decide, use, *task) for task in tasks])
    for (design, _, _), (_, _, text) in zip(tasks, results):
        if text is not None:  # computed in a worker: kept here too, for the keys asked next (generate's, build's)
            _CONTENT[id(design)] = (design, text)
    if counts is not None:
        hits = sum(1 for _, hit, _ in results if hit)
        counts.update(cached=hits, decided=len(tasks) - hits)
    return [claims for claims, _, _ in results]


def cached(design, what: str, decide, use: bool = True) -> list[Claim]:
    """``decide()``'s claims of ``design``, from the cache when ``use`` and it holds them, else decided and kept."""
    return cached_all([(design, what, decide)], use)[0]
