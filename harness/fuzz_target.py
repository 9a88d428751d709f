"""What a kind tells the fuzzer about one design: its libFuzzer program and what the oracle needs (harness/fuzz.py)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["FuzzTarget"]


@dataclass(frozen=True)
class FuzzTarget:
    """A kind's fuzz program for one design: the program in harness/ and what its oracle needs."""

    program: str                   # e.g. "fuzz_nmpc.c"
    dt: float                      # the usual sample period [s]: the default of the fuzzed dt
    tau_bound: str | None = None   # the parameter bounding every |tau_i| on RBSTEER_OK, if the header states one

    def defines(self) -> list[str]:
        return [f"-DRBS_FUZZ_DT={self.dt!r}"] + ([f"-DRBS_TAU_BOUND={self.tau_bound}"] if self.tau_bound else [])
