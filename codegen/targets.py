"""The targets the generated C is built for, as one table: compiler and flags, QEMU board, CMake values.

`codegen.toolchain`, the generated build files (Makefile, CMake toolchain), `harness.target`
and the command line's ``--target`` choices all read `TARGETS`. A new board is one entry here
plus its linker script in ``harness/targets/cortex_m/``. This module imports nothing heavy, so
the command line reads it when it builds its parser.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Target", "TARGETS", "HOST", "CROSS", "CROSS_NAMES", "CMAKE_DEFAULT"]


@dataclass(frozen=True)
class Target:
    """One target: how to compile for it, and how the harness runs there.

    Parameters
    ----------
    name : str
        What ``--target`` takes.
    flags : tuple
        CPU and FPU flags, added to the common ones of `codegen.toolchain`.
    hardware_reals : tuple
        The precisions its FPU computes (the others in software routines).
    tool_prefix : str
        The cross tools' prefix (``arm-none-eabi-``: gcc, ar, nm, size); "" on the host.
    qemu, machine, linker_script : str
        The emulator, its board (``-M``) and the linker script in ``harness/targets/cortex_m/``
        that run the harness there; "" on the host, which runs its programs itself.
    cmake_processor : str
        ``CMAKE_SYSTEM_PROCESSOR`` of the generated CMake toolchain file.
    build_dir : str
        The build folder the generated build files' examples name for it.
    """

    name: str
    flags: tuple = ()
    hardware_reals: tuple = ("double", "float")
    tool_prefix: str = ""
    qemu: str = ""
    machine: str = ""
    linker_script: str = ""
    cmake_processor: str = ""
    build_dir: str = "build"

    def tool(self, name: str) -> str:
        """A tool of its toolchain: ``tool("gcc")`` is ``arm-none-eabi-gcc`` for a Cortex-M."""
        return f"{self.tool_prefix}{name}"

    @property
    def cc(self) -> str:
        return self.tool("gcc")

    @property
    def single_fpu(self) -> bool:
        """A single-precision FPU: its float build must contain no double arithmetic."""
        return self.hardware_reals == ("float",)

    @property
    def emulated(self) -> bool:
        return bool(self.machine)


HOST = Target("host")
TARGETS = {t.name: t for t in (
    HOST,
    Target("cortex-m4f", ("-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"), ("float",),
           "arm-none-eabi-", "qemu-system-arm", "mps2-an386", "mps2-an386.ld", "arm", "build-m4f"),
    Target("cortex-m0", ("-mcpu=cortex-m0", "-mthumb"), (), "arm-none-eabi-", "qemu-system-arm", "microbit",
           "microbit.ld", "arm", "build-m0"),
)}
#: The cross targets, in table order (the harness runs each on QEMU).
CROSS = tuple(t for t in TARGETS.values() if t.emulated)
#: What ``rbsteer harness --target`` takes.
CROSS_NAMES = tuple(t.name for t in CROSS)
#: The target whose flags the generated CMake toolchain file sets by default.
CMAKE_DEFAULT = TARGETS["cortex-m4f"]
