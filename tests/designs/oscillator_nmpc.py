"""A user NMPC on a two-state oscillator whose closed loop meets CasADi 3.8.2's qrqp out-of-bounds write.

The Duffing oscillator of tests/plants/duffing.py, force bound 5 N, horizon 20 (a
QP of nz = 21 bounds, qrqp's integer work 105 ints). From x0 below, the 69th QP of
the closed-loop claim's run has every one of its 21 bound multipliers change sign
in one dual line search: casadi_qrqp_dual_breakpoints lists 22 breakpoints and
writes iw[105] (docs/findings.md). The QP itself is tests/data/qrqp_nz_plus_1.json.

Run it with ``rbsteer verify --design tests/designs/oscillator_nmpc.py``.
"""

import dataclasses
import importlib.util
from pathlib import Path

from design.library.nmpc_detumble import GAINS
from design.nmpc import Nmpc


def _duffing():
    path = Path(__file__).resolve().parents[1] / "plants" / "duffing.py"
    spec = importlib.util.spec_from_file_location("duffing_plant", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.plant


design = Nmpc(
    name="oscillator-nmpc",
    description="Minimum-time NMPC of a Duffing oscillator, force bound 5 N",
    horizon=20,
    gains=tuple(dataclasses.replace(g, default=5.0, unit="N") if g.name == "tau_max" else g for g in GAINS),
    plant=_duffing(),
    x0=(2.296786459909467, -2.0850444560563828),
    time_scale=lambda x, q, tau_max: 20.0,  # the cold plan's 20 s (t_guess) of the run that meets the write
)
