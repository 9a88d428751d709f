"""Shared fixtures: the built-in designs, and designs built to fail a check."""

from __future__ import annotations

import dataclasses
import shutil

import pytest

from design.library import BUILTIN, builtin

BUILTIN_NAMES = tuple(BUILTIN)


@pytest.fixture(params=BUILTIN_NAMES)
def any_design(request):
    return builtin(request.param)


def flip_update_sign(design, index: int, name: str | None = None):
    """A copy of ``design`` whose update law ``index`` has its sign flipped."""
    original = design.update

    def update(x, xi, p):
        out = list(original(x, xi, p))
        out[index] = -out[index]
        return tuple(out)

    return dataclasses.replace(design, update=update, name=name or f"{design.name}-flipped")


@pytest.fixture
def flipped():
    return flip_update_sign


requires_cc = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None,
                                 reason="no C compiler on PATH: the C tier cannot run here")
