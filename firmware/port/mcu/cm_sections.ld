/* Sections of the bare-metal images (included by joint_m4.ld / wbc_m7.ld, which define the
 * FLASH and RAM regions and __stack_size). Code, constants and the .data image in FLASH;
 * .data copied and .bss zeroed by cm_reset_handler (cm_startup.c); the stack at the top of
 * RAM. The linker fails with "region ... overflowed" when an image exceeds its budget. */
ENTRY(cm_reset_handler)
SECTIONS
{
    .text : {
        KEEP(*(.isr_vector))
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > FLASH
    .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH
    .data : {
        . = ALIGN(4);
        __data_start = .;
        *(.data .data.*)
        . = ALIGN(4);
        __data_end = .;
    } > RAM AT > FLASH
    __data_load = LOADADDR(.data);
    .bss (NOLOAD) : {
        . = ALIGN(4);
        __bss_start = .;
        *(.bss .bss.*)
        *(COMMON)
        . = ALIGN(4);
        __bss_end = .;
    } > RAM
    .stack (NOLOAD) : {
        . = ALIGN(8);
        __stack_bottom = .;
        . = . + __stack_size;
        . = ALIGN(8);
        __stack_top = .;
    } > RAM
    /DISCARD/ : { *(.ARM.attributes.discard) }
}
