/* Cortex-M4/M7 start-up (ARMv7-M): vector table, reset (FPU on, .data copied from its load
 * address, .bss zeroed), fault handlers. Symbols come from the linker script (cm_sections.ld).
 * No C library start-up: main() is called directly; there are no constructors. */
#include <stdint.h>

#include "cm_hostio.h"
#include "cm_regs.h"

extern uint32_t __data_load[], __data_start[], __data_end[], __bss_start[], __bss_end[];
extern uint32_t __stack_top[];
int main(void);
void cm_systick_isr(void);
void cm_reset_handler(void);

static void fault(const char *what)
{
    cm_io_puts("mcu: FATAL: ");
    cm_io_puts(what);
    cm_io_puts(" (CFSR/HFSR in the debugger; -d int with QEMU)\n");
    cm_io_exit(70);
}

static void nmi_isr(void)
{
    fault("NMI");
}
static void hardfault_isr(void)
{
    fault("HardFault");
}
static void memmanage_isr(void)
{
    fault("MemManage fault");
}
static void busfault_isr(void)
{
    fault("BusFault");
}
static void usagefault_isr(void)
{
    fault("UsageFault");
}
static void unexpected_isr(void)
{
    fault("unexpected exception");
}

typedef void (*cm_vector_t)(void);
__attribute__((section(".isr_vector"), used)) const cm_vector_t cm_vectors[16] = {
    (cm_vector_t)(uintptr_t)__stack_top, /* initial SP */
    cm_reset_handler,
    nmi_isr,
    hardfault_isr,
    memmanage_isr,
    busfault_isr,
    usagefault_isr,
    0,
    0,
    0,
    0,
    unexpected_isr, /* SVC */
    unexpected_isr, /* DebugMon */
    0,
    unexpected_isr, /* PendSV */
    cm_systick_isr,
};

/* Runs before the FPU is enabled and before .data/.bss exist: integer code only, no library
 * calls (the loops must not become memcpy/memset). */
__attribute__((optimize("no-tree-loop-distribute-patterns"))) void cm_reset_handler(void)
{
    CM_SCB_CPACR |= 0xFu << 20; /* CP10, CP11 full access: the FPU */
    cm_dsb();
    cm_isb();
    CM_SCB_VTOR = (uint32_t)(uintptr_t)cm_vectors;
    /* linker symbols are addresses of different objects: compare them as integers */
    const uint32_t n_data = (uint32_t)((uintptr_t)__data_end - (uintptr_t)__data_start) / 4u;
    for (uint32_t k = 0; k < n_data; ++k) {
        __data_start[k] = __data_load[k];
    }
    const uint32_t n_bss = (uint32_t)((uintptr_t)__bss_end - (uintptr_t)__bss_start) / 4u;
    for (uint32_t k = 0; k < n_bss; ++k) {
        __bss_start[k] = 0u;
    }
    cm_io_exit(main());
}

/* errno of the math library (newlib's libm wrappers report domain errors through __errno()):
 * one plain int here instead of newlib's reentrancy structure (_impure_ptr, about 1 KB of
 * .data), so nothing of libc beyond string.h / math.h is linked (tools/mcu/check_image.py). */
int *__errno(void);
int *__errno(void)
{
    static int e;
    return &e;
}
