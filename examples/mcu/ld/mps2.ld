/* Arm MPS2 with the AN386 (Cortex-M4) or AN500 (Cortex-M7) FPGA image, as
 * QEMU models them (-M mps2-an386, -M mps2-an500): 4 MB of ZBT SSRAM1 at
 * 0 holds code and constants (QEMU loads the image into it; on the board it
 * is RAM too, but nothing writes it here), 4 MB of ZBT SSRAM2/3 at
 * 0x20000000 holds the 64 KB stack, then .data, .bss and the heap. */

MEMORY
{
  CODE (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

REGION_ALIAS("REGION_TEXT", CODE);
REGION_ALIAS("REGION_DATA", RAM);
REGION_ALIAS("REGION_HEAP", RAM);
REGION_ALIAS("REGION_STACK", RAM);
__stack_size = 64K;

INCLUDE sections.ld
