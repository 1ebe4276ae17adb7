/* WBC image, Cortex-M7 with the double-precision FPU (QEMU mps2-an500: FLASH at the start of
 * ZBT SSRAM1, RAM in SSRAM2/3). Stack budget of the issue: 8 KB. */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 512K
    RAM (rwx)  : ORIGIN = 0x20000000, LENGTH = 256K
}
__stack_size = 8K;
INCLUDE cm_sections.ld
