/* BBC micro:bit (nRF51822, Cortex-M0) as QEMU models it: 256 KB of flash at 0, 16 KB of RAM at 0x20000000. */
MEMORY
{
  FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 256K
  RAM (rwx) : ORIGIN = 0x20000000, LENGTH = 16K
}
INCLUDE sections.ld
