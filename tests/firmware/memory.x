/* QEMU mps2-an386 (Cortex-M4): code in ZBT SSRAM1, data and stack in ZBT SSRAM2. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM : ORIGIN = 0x20000000, LENGTH = 4M
}
