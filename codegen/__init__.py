"""Lowering of a design to C: CasADi Functions, CasADi's code generator, Jinja2 templates."""
