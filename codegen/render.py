"""Jinja2 rendering of the C API: the environment and the one manifest of (template, output)."""

from __future__ import annotations

from importlib import resources

import jinja2

__all__ = ["COMMON_HEADER", "BUILD_FILE", "CMAKE_FILE", "CMAKE_TOOLCHAIN", "DESIGN_HEADER", "DESIGN_SOURCE",
           "MANIFEST", "TEMPLATES_BY_KIND", "environment", "render", "template_for"]

COMMON_HEADER = "rbsteer_common.h"
BUILD_FILE = "Makefile"
CMAKE_FILE = "CMakeLists.txt"
CMAKE_TOOLCHAIN = "arm-none-eabi.cmake"
DESIGN_HEADER = "{prefix}.h"
DESIGN_SOURCE = "{prefix}.c"
#: The one manifest: (template, output). Outputs with {prefix} are rendered once per design
#: (context: codegen.context.design_context); the others once for the folder (global_context).
MANIFEST = (
    ("design.h.j2", DESIGN_HEADER),
    ("design.c.j2", DESIGN_SOURCE),
    ("rbsteer_common.h.j2", COMMON_HEADER),
    ("Makefile.j2", BUILD_FILE),
    ("CMakeLists.txt.j2", CMAKE_FILE),
    ("arm-none-eabi.cmake.j2", CMAKE_TOOLCHAIN),
)


#: A kind of design whose per-design files come from other templates: kind -> {template: its template}.
TEMPLATES_BY_KIND = {"nmpc": {"design.h.j2": "nmpc.h.j2", "design.c.j2": "nmpc.c.j2"}}


def template_for(kind: str, template: str) -> str:
    """The template that renders ``template``'s output for a design of ``kind``."""
    return TEMPLATES_BY_KIND.get(kind, {}).get(template, template)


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
