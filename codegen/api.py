"""The C API's contract, shared by the generator and the harness: return codes and check order."""

from __future__ import annotations

__all__ = ["RETURN_CODES", "CODE", "NAME_OF"]

#: (name, value, meaning), in the order the checks run after the null-pointer check.
RETURN_CODES = (
    ("RBSTEER_OK", 0, "success"),
    ("RBSTEER_ERR_NULL", 1, "a required pointer is null"),
    ("RBSTEER_ERR_X", 2, "x has a NaN or an infinity"),
    ("RBSTEER_ERR_DT", 3, "dt is not finite or not > 0; or, checked after the parameters, dt breaks a "
                          "sampling rule the header states"),
    ("RBSTEER_ERR_PARAM", 4, "a parameter is not finite or breaks a validity rule of the plant or "
                             "the gains (listed in each controller's header)"),
    ("RBSTEER_ERR_STATE", 5, "the controller state has a NaN or an infinity"),
    ("RBSTEER_ERR_RESULT", 6, "the result would not be finite (overflow, or a division by zero such as "
                              "J12 = 0 in a law that divides by it)"),
)
CODE = {name.removeprefix("RBSTEER_"): value for name, value, _ in RETURN_CODES}
NAME_OF = {value: name for name, value, _ in RETURN_CODES}
