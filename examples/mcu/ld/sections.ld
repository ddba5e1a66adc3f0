/* Output sections shared by the board scripts, which define the memory
 * regions REGION_TEXT (code and constants: flash, or the RAM a board loads
 * code into), REGION_DATA (.data, .bss), REGION_HEAP (the heap fills the
 * rest of it) and REGION_STACK (a stack of __stack_size bytes at its start),
 * then INCLUDE this file.
 *
 * The symbols are read by runtime.cpp: flash = .text + .rodata (with the
 * unwind tables and constructor list) + the initial values of .data; RAM =
 * .data + .bss + what the heap used. */

ENTRY(Reset_Handler)

SECTIONS
{
  .text : ALIGN(4)
  {
    __text_start = .;
    KEEP(*(.vectors))          /* must be first: the core reads SP and PC from it */
    *(.text .text.*)
    *(.glue_7 .glue_7t .vfp11_veneer .v4_bx)
    . = ALIGN(4);
    __text_end = .;
  } > REGION_TEXT

  .rodata : ALIGN(4)
  {
    __rodata_start = .;
    *(.rodata .rodata.*)
    . = ALIGN(4);
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array))
    __init_array_end = .;
  } > REGION_TEXT

  .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > REGION_TEXT
  .ARM.exidx : ALIGN(4)
  {
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    . = ALIGN(4);
    __rodata_end = .;
  } > REGION_TEXT

  /* First in its region, so that on boards where it shares RAM with the
   * data an overflow runs off the bottom of the region, not into .bss. */
  .stack (NOLOAD) : ALIGN(8)
  {
    __stack_limit = .;
    . = . + __stack_size;
    . = ALIGN(8);
    __stack_top = .;
  } > REGION_STACK

  .data : ALIGN(4)
  {
    __data_start = .;
    *(.data .data.*)
    . = ALIGN(4);
    __data_end = .;
  } > REGION_DATA AT > REGION_TEXT
  __data_load_start = LOADADDR(.data);

  .bss (NOLOAD) : ALIGN(8)
  {
    __bss_start = .;
    *(.bss .bss.*)
    *(COMMON)
    . = ALIGN(8);
    __bss_end = .;
  } > REGION_DATA

  /* The heap runs from here to the end of its region. Only its start is
   * a section: when .bss alone overflows the region, ld reports that
   * overflow in bytes. */
  .heap (NOLOAD) : ALIGN(8)
  {
    __heap_start = .;
  } > REGION_HEAP
  __heap_end = ORIGIN(REGION_HEAP) + LENGTH(REGION_HEAP);

  /DISCARD/ : { *(.note.GNU-stack) *(.gnu_debuglink) }
}
