"""rbsteer's symbolic core: plants, designs, and the checks of their claims."""

import importlib
import sys
import types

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


class _Package(types.ModuleType):
    """The package, whose public name stays the function when a submodule of that name is imported
    (``design.rigid_body``, the module, sets the attribute ``rigid_body``, the factory), as eager imports did."""

    def __setattr__(self, name, value):
        if name in _WHERE and isinstance(value, types.ModuleType) and hasattr(value, name):
            value = getattr(value, name)
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package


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
