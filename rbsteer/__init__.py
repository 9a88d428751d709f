"""rbsteer: from a rigid-body steering paper to verified embedded C."""

__version__ = "0.1.0"
