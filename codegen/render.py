"""Jinja2 rendering of the C API: the environment and the one manifest of (template, output)."""

from __future__ import annotations

from importlib import resources

import jinja2

__all__ = ["COMMON_HEADER", "BUILD_FILE", "CMAKE_FILE", "CMAKE_TOOLCHAIN", "DESIGN_HEADER", "DESIGN_SOURCE",
           "MANIFEST", "environment", "render"]

COMMON_HEADER = "rbsteer_common.h"
BUILD_FILE = "Makefile"
CMAKE_FILE = "CMakeLists.txt"
CMAKE_TOOLCHAIN = "arm-none-eabi.cmake"
DESIGN_HEADER = "{prefix}.h"
DESIGN_SOURCE = "{prefix}.c"
#: The folder's manifest: (template, output), rendered once for the folder (codegen.context.global_context).
#: Each design's own files come from its kind's list (`codegen.kinds.KindCodegen.templates`: outputs
#: with {prefix}, such as `DESIGN_HEADER` and `DESIGN_SOURCE`), with its kind's context.
MANIFEST = (
    ("rbsteer_common.h.j2", COMMON_HEADER),
    ("Makefile.j2", BUILD_FILE),
    ("CMakeLists.txt.j2", CMAKE_FILE),
    ("arm-none-eabi.cmake.j2", CMAKE_TOOLCHAIN),
)


def _folders() -> list:
    """Where templates are found: codegen/templates (the shared ones: the contract, the build files),
    then each kind's own, codegen/kinds/<kind>/templates (a kind is a folder)."""
    root = resources.files("codegen")
    kinds = sorted((k for k in root.joinpath("kinds").iterdir() if k.joinpath("templates").is_dir()),
                   key=lambda k: k.name)
    return [root.joinpath("templates"), *(k.joinpath("templates") for k in kinds)]


class _PackageLoader(jinja2.BaseLoader):
    """Templates read with importlib.resources from `_folders` (a name is looked up in that order)."""

    def get_source(self, environment, template):
        for folder in _folders():
            path = folder.joinpath(template)
            if path.is_file():
                return path.read_text(encoding="utf-8"), None, lambda: True
        raise jinja2.TemplateNotFound(template)


def environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=_PackageLoader(),
        undefined=jinja2.StrictUndefined,
        autoescape=False,  # C, not HTML
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
    )


def render(template: str, context: dict) -> str:
    return environment().get_template(template).render(**context)
