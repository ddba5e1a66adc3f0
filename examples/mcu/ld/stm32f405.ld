/* STM32F405: 1 MB flash at 0x08000000, 128 KB SRAM at 0x20000000, 64 KB
 * CCM at 0x10000000.
 *
 * The stack takes the whole CCM: the core reaches it without wait states and
 * DMA cannot, which a stack never needs; on the chip an overflow runs off
 * the bottom of the CCM into unmapped space and faults instead of silently
 * overwriting data. .data, .bss and the heap share the SRAM, so DMA buffers
 * may be ordinary globals.
 *
 * QEMU's netduinoplus2 (an STM32F405 board) has no CCM: it maps 192 KB of
 * SRAM from 0x20000000 and nothing at 0x10000000. The image for it is linked
 * with --defsym=__ccm_origin=0x20020000, which moves the 64 KB CCM region onto
 * QEMU's extra SRAM; every size and limit stays the chip's. */

MEMORY
{
  FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 1024K
  SRAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
  CCM   (rw)  : ORIGIN = DEFINED(__ccm_origin) ? __ccm_origin : 0x10000000, LENGTH = 64K
}

REGION_ALIAS("REGION_TEXT", FLASH);
REGION_ALIAS("REGION_DATA", SRAM);
REGION_ALIAS("REGION_HEAP", SRAM);
REGION_ALIAS("REGION_STACK", CCM);
__stack_size = LENGTH(CCM);

INCLUDE sections.ld
