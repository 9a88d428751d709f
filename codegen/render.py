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
#: The one manifest: (template, output). Outputs with {prefix} are rendered once per design, by the
#: template its kind maps it to (`codegen.kinds.KindCodegen.templates`), with its kind's context; the
#: others once for the folder (codegen.context.global_context).
MANIFEST = (
    ("design.h.j2", DESIGN_HEADER),
    ("design.c.j2", DESIGN_SOURCE),
    ("rbsteer_common.h.j2", COMMON_HEADER),
    ("Makefile.j2", BUILD_FILE),
    ("CMakeLists.txt.j2", CMAKE_FILE),
    ("arm-none-eabi.cmake.j2", CMAKE_TOOLCHAIN),
)


class _PackageLoader(jinja2.BaseLoader):
    """Templates read with importlib.resources from codegen/templates."""

    def get_source(self, environment, template):
        path = resources.files("codegen").joinpath("templates", template)
        if not path.is_file():
            raise jinja2.TemplateNotFound(template)
        return path.read_text(encoding="utf-8"), None, lambda: True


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
