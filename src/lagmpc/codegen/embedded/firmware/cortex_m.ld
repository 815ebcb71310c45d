/* cortex_m.ld -- linker script of lagmpc's firmware (lagmpc.codegen.embedded): code and
   constants in "flash" at 0 (mps2-an386's SSRAM1, 4 MiB; an STM32F405 has 1 MiB), data, bss
   and stack in "RAM" at 0x20000000 (4 MiB; an STM32F405 has 128 KiB SRAM + 64 KiB CCM). The
   emulated memories are larger than a chip's so that any design runs; the build reports
   whether it fits a given chip. The stack is the last STACK_SIZE bytes of RAM; nothing
   allocates from the rest (no heap). The PIL entry points sit in .pil_entries, kept. */
ENTRY(Reset_Handler)

MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

STACK_SIZE = DEFINED(STACK_SIZE) ? STACK_SIZE : 0x4000;

SECTIONS
{
    .text :
    {
        KEEP(*(.vectors))
        KEEP(*(.pil_entries))
        *(.text .text.*)
        *(.rodata .rodata.*)
        KEEP(*(.init))
        KEEP(*(.fini))
        . = ALIGN(4);
    } > FLASH

    .ARM.exidx :
    {
        *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    } > FLASH

    .init_array :
    {
        PROVIDE_HIDDEN(__init_array_start = .);
        KEEP(*(.init_array*))
        PROVIDE_HIDDEN(__init_array_end = .);
        PROVIDE_HIDDEN(__preinit_array_start = .);
        PROVIDE_HIDDEN(__preinit_array_end = .);
        PROVIDE_HIDDEN(__fini_array_start = .);
        PROVIDE_HIDDEN(__fini_array_end = .);
    } > FLASH

    .data :
    {
        . = ALIGN(4);
        __data_start = .;
        *(.data .data.*)
        . = ALIGN(4);
        __data_end = .;
    } > RAM AT > FLASH
    __data_load = LOADADDR(.data);

    .bss (NOLOAD) :
    {
        . = ALIGN(4);
        __bss_start = .;
        *(.bss .bss.*)
        *(COMMON)
        . = ALIGN(8);
        __bss_end = .;
    } > RAM

    end = .;
    __end__ = .;
    __stack_top = ORIGIN(RAM) + LENGTH(RAM);
    __stack_bottom = __stack_top - STACK_SIZE;
    ASSERT(end <= __stack_bottom, "RAM overflow: data + bss + stack")
}
