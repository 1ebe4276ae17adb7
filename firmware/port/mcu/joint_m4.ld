/* Joint board image, Cortex-M4F (issue budget: <= 64 KB flash, <= 16 KB RAM with the stack).
 * On QEMU mps2-an386 FLASH is the start of ZBT SSRAM1 (0x0) and RAM of SSRAM2/3 (0x20000000);
 * a real STM32F4 board changes the two ORIGINs (flash 0x08000000, SRAM 0x20000000). */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 64K
    RAM (rwx)  : ORIGIN = 0x20000000, LENGTH = 16K
}
__stack_size = 4K;
INCLUDE cm_sections.ld
