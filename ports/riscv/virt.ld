/* SPDX-License-Identifier: MIT */
/* qemu-system-riscv32 -M virt: DRAM at 0x80000000. The firmware keeps to what an ESP32-C3 class
 * part has: code and constants in a 4 MiB "flash" region, data and stack in 256 KiB of RAM
 * above it (both in qemu's DRAM). No heap. */
ENTRY(_start)

MEMORY
{
    FLASH (rx)  : ORIGIN = 0x80000000, LENGTH = 4M
    RAM   (rwx) : ORIGIN = 0x80400000, LENGTH = 256K
}
STACK_MIN_BYTES = 16K;

SECTIONS
{
    .text :
    {
        KEEP(*(.text.start))
        *(.text .text.*)
        *(.rodata .rodata.* .srodata .srodata.*)
        . = ALIGN(4);
    } > FLASH

    .data : ALIGN(4)
    {
        __data_start__ = .;
        *(.data .data.*)
        __global_pointer$ = . + 0x800;
        *(.sdata .sdata.*)
        . = ALIGN(4);
        __data_end__ = .;
    } > RAM AT > FLASH
    __data_load__ = LOADADDR(.data);

    .bss (NOLOAD) : ALIGN(4)
    {
        __bss_start__ = .;
        *(.sbss .sbss.* .bss .bss.* COMMON)
        . = ALIGN(4);
        __bss_end__ = .;
    } > RAM

    __stack_top__ = ORIGIN(RAM) + LENGTH(RAM);
    __stack_limit__ = __bss_end__;
    ASSERT(__stack_top__ - __bss_end__ >= STACK_MIN_BYTES, "less than STACK_MIN_BYTES left for the stack")

    /DISCARD/ : { *(.init) *(.fini) *(.init_array*) *(.fini_array*) *(.preinit_array*) *(.eh_frame*) }
}
