/* Arm MPS2 AN386 (Cortex-M4F) as QEMU models it: 4 MB of code memory at 0, 4 MB of SRAM at 0x20000000. */
MEMORY
{
  FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 4M
  RAM (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}
INCLUDE sections.ld
