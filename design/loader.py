"""Find a design by built-in name or load it from a user's Python file."""

from __future__ import annotations

import runpy
from pathlib import Path

from .errors import DesignError, RbsteerError
from .library import BUILTIN, builtin
from .spec import Design

__all__ = ["load_design", "load_designs"]


def load_design(name_or_file: str) -> Design:
    """A built-in design by name, or the ``design`` defined by a Python file.

    The file must define ``design``: a `Design`, or a function of no arguments
    returning one.

    Raises
    ------
    DesignError
        A missing file, a file that fails to run, defines no design, defines a malformed one,
        or defines one named like a built-in design (up to '-' and '_', as in its C symbols).
    """
    if name_or_file in BUILTIN:
        return builtin(name_or_file)
    path = Path(name_or_file)
    if path.suffix != ".py" and not path.exists():
        raise DesignError(f"unknown design {name_or_file!r}: not a built-in ({', '.join(BUILTIN)}) "
                          "and not a design file")
    if not path.exists():
        raise DesignError(f"design file {name_or_file} does not exist")
    if not path.is_file():
        raise DesignError(f"design file {name_or_file} is not a file")
    try:
        ns = runpy.run_path(str(path), run_name="rbsteer_design")
    except RbsteerError as exc:
        raise DesignError(f"design file {path}: {exc}") from None
    except SyntaxError as exc:
        raise DesignError(f"design file {path}: syntax error at line {exc.lineno}: {exc.msg}") from None
    except Exception as exc:  # a user's file may raise anything; report it on one line
        raise DesignError(f"design file {path} raised {type(exc).__name__}: {exc}") from None
    if "design" not in ns:
        raise DesignError(f"design file {path} defines no `design` (a Design, or a function returning one)")
    value = ns["design"]
    if callable(value) and not isinstance(value, Design):
        try:
            value = value()
        except RbsteerError as exc:
            raise DesignError(f"design file {path}: {exc}") from None
        except Exception as exc:
            raise DesignError(f"design file {path}: design() raised {type(exc).__name__}: {exc}") from None
    if not isinstance(value, Design):
        raise DesignError(f"design file {path}: `design` is a {type(value).__name__}, not a Design")
    clash = value.name.replace("_", "-")  # '-' and '_' give the same C symbols (rbs_paper_known)
    if clash in BUILTIN:
        raise DesignError(f"design file {path}: name {value.name!r} clashes with the built-in design "
                          f"{clash}; give the design another name")
    object.__setattr__(value, "source", name_or_file)  # how the user named it, for headers and hints
    return value


def load_designs(names) -> list[Design]:
    """Each of ``names`` loaded; every built-in design when ``names`` is empty."""
    return [load_design(n) for n in (names or list(BUILTIN))]
