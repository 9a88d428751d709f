"""rbsteer's symbolic core: plants, designs, and the checks of their claims."""

import importlib

#: Each public name -> its module, imported when the name is first asked for (PEP 562), so that a light
#: module of the package (``design.cache_folder``) is imported without SymPy.
_WHERE = {
    **dict.fromkeys(("DesignError", "InertiaError", "ParameterError", "PlantError", "RbsteerError"), ".errors"),
    **dict.fromkeys(("Derived", "Input", "Parameter", "Plant", "Signal"), ".plant"),
    **dict.fromkeys(("DEFAULT_INERTIA", "RigidBody", "rigid_body"), ".rigid_body"),
    **dict.fromkeys(("Rule", "positive"), ".rules"),
    **dict.fromkeys(("Design", "Gain", "Params"), ".spec"),
}


def __getattr__(name: str):
    if name not in _WHERE:
        raise AttributeError(f"module 'design' has no attribute {name!r}")
    value = getattr(importlib.import_module(_WHERE[name], __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted([*globals(), *_WHERE])


__all__ = [
    "DEFAULT_INERTIA",
    "Derived",
    "Design",
    "DesignError",
    "Gain",
    "InertiaError",
    "Input",
    "Parameter",
    "ParameterError",
    "Params",
    "Plant",
    "PlantError",
    "RbsteerError",
    "RigidBody",
    "Rule",
    "Signal",
    "positive",
    "rigid_body",
]
