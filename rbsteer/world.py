"""Named worlds for `rbsteer sweep` and `rbsteer simulate`: the conditions a closed loop runs in, by one name.

A world is a value: the spread of the true body about the model, the gyros' noise and
sample period, the actuators' clip and lag, the run's length and what settled means. A
command's option given alone always wins over its world (``--world flight --noise 0`` is
the flight world without noise); an option not given takes the world's value, then the
command's own default.

``flight`` is what a spacecraft with two working torquers has (issue 18 §1): each principal
moment within ±10% of the model's (redrawn until the triangle rules hold), gyros with white
Gaussian noise of 1e-3 rad/s on each axis sampled at 1 kHz, torques clipped to 50 N m per
axis and applied one gyro sample (1 ms) late, 60 s runs, settled when the true |x| < 1e-3
rad/s from some time to the end. A closed-form law runs at the gyro rate and measures one
gyro sample late; an NMPC design runs at its own sample period, reads the latest gyro sample
and its torque reaches the body 1 ms into the sample. docs/worlds.md says what this world
leaves out and why.

Examples
--------
>>> resolve("flight", noise=None, tau_max=20.0)["noise"], resolve("flight", tau_max=20.0)["tau_max"]
(0.001, 20.0)
>>> resolve(None, noise=None)["noise"], resolve("flight")["gyro_dt"]
(0.0, 0.001)
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from design.errors import RbsteerError

__all__ = ["World", "WORLDS", "world", "resolve"]


@dataclass(frozen=True)
class World:
    """The conditions of a closed-loop run; each field is the option of the same name (``None``: the design's)."""

    name: str
    summary: str
    body_spread: float = 0.0  # each plant parameter x (1 + U(-s, s)), redrawn until the plant's rules hold
    noise: float = 0.0  # std of the white Gaussian noise on each measured state, at every gyro sample
    gyro_dt: float | None = None  # the gyros' sample period [s]: a closed-form law's --dt (None: DEFAULT_DT)
    tau_max: float | None = None  # the actuators' clip per axis (None: the plant's bounds)
    delay: int = 0  # the command reaches the body this many gyro samples late
    t_final: float | None = None  # the run's length [s] (None: the design's)
    tol: float = 1e-3  # settled: the true |x| < tol from some time to the end
    mode: str | None = None  # a closed-form law's simulate mode (None: continuous; noise and lag need sampled)


WORLDS = {
    "ideal": World("ideal", "the model's body, exact measurements, no clip beyond the plant's, no lag"),
    "flight": World("flight", "each moment within ±10% of the model's, gyro noise 1e-3 rad/s at 1 kHz, "
                              "|tau| <= 50 N m per axis applied 1 ms late, 60 s, settled at |x| < 1e-3",
                    body_spread=0.1, noise=1e-3, gyro_dt=1e-3, tau_max=50.0, delay=1, t_final=60.0, tol=1e-3,
                    mode="sampled"),
}

_OPTIONS = tuple(f.name for f in fields(World) if f.name not in ("name", "summary"))


def world(name: str | None) -> World:
    """The world named ``name`` (``None``: ideal), or one line naming the worlds there are."""
    if name is None:
        return WORLDS["ideal"]
    if name not in WORLDS:
        raise RbsteerError(f"unknown world {name!r} (choose from {', '.join(WORLDS)})")
    return WORLDS[name]


def resolve(name: str | None, **given) -> dict:
    """The world's options with those ``given`` (not None) in their place: {option: value} for every option."""
    unknown = set(given) - set(_OPTIONS)
    if unknown:
        raise ValueError(f"not options of a world: {', '.join(sorted(unknown))}")
    w = world(name)
    return {k: given[k] if given.get(k) is not None else getattr(w, k) for k in _OPTIONS}
