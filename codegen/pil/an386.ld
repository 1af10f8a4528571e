/* Linker script of the PIL harness for the Arm MPS2 AN386 image (Cortex-M4 with FPU), as QEMU's
 * mps2-an386 machine maps it: ZBT SSRAM1 (4 MiB at 0x00000000) holds the vector table, code and the
 * load image of .data; ZBT SSRAM2/3 (4 MiB at 0x20000000) holds .data, .bss, the heap and the stack.
 * The reset handler (startup.c) copies .data and clears .bss. */
ENTRY(pil_reset_handler)

MEMORY
{
    SSRAM1 (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    SSRAM23 (rw) : ORIGIN = 0x20000000, LENGTH = 4M
}

STACK_SIZE = 64K;

SECTIONS
{
    .vectors : ALIGN(4)
    {
        KEEP(*(.vectors))
    } > SSRAM1

    .text : ALIGN(4)
    {
        *(.text .text.*)
        *(.rodata .rodata.*)
        KEEP(*(.init))
        KEEP(*(.fini))
        . = ALIGN(4);
    } > SSRAM1

    .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > SSRAM1
    .ARM.exidx :
    {
        __exidx_start = .;
        *(.ARM.exidx* .gnu.linkonce.armexidx.*)
        __exidx_end = .;
    } > SSRAM1

    .data : ALIGN(4)
    {
        __data_start__ = .;
        *(.data .data.*)
        . = ALIGN(4);
        __data_end__ = .;
    } > SSRAM23 AT > SSRAM1
    __data_load__ = LOADADDR(.data);

    .bss (NOLOAD) : ALIGN(4)
    {
        __bss_start__ = .;
        *(.bss .bss.*)
        *(COMMON)
        . = ALIGN(4);
        __bss_end__ = .;
    } > SSRAM23

    /* newlib's _sbrk grows the heap from `end` */
    . = ALIGN(8);
    end = .;
    __end__ = .;
    __stack_top__ = ORIGIN(SSRAM23) + LENGTH(SSRAM23);
    __stack_limit__ = __stack_top__ - STACK_SIZE;
    __heap_limit = __stack_limit__;
    ASSERT(end <= __stack_limit__, "PIL harness: .data + .bss overlap the stack")
}
