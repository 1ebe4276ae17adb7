/* The tick timer on the Cortex-M SysTick (ARMv7-M B3.3), processor clock, and the cost counter.
 *
 * mps2-an386 / an500 clock the core at 25 MHz (QEMU models it; the real FPGA boards too).
 * Under QEMU with -icount shift=0 every instruction advances the virtual clock by 1 ns, so
 * one SysTick count (40 ns at 25 MHz) is 40 instructions: cm_timer_cycles() returns
 * instructions with a 40-instruction resolution (the replay calibrates it at start). */
#include <stdint.h>

#include "cm_hostio.h"
#include "cm_regs.h"

#ifndef CM_CORE_HZ
#define CM_CORE_HZ 25000000u
#endif
/** Instructions per SysTick count under -icount shift=0: 1e9 / CM_CORE_HZ. */
#define CM_INSN_PER_COUNT (1000000000u / CM_CORE_HZ)

static volatile uint32_t s_ticks;
static uint32_t s_seen;
static uint32_t s_reload;

void cm_systick_isr(void)
{
    s_ticks = s_ticks + 1u;
}

int cm_timer_start(uint32_t period_us)
{
    s_reload = (uint32_t)(((uint64_t)CM_CORE_HZ * period_us) / 1000000u) - 1u;
    CM_SYST_CSR = 0u;
    CM_SYST_RVR = s_reload;
    CM_SYST_CVR = 0u;
    CM_SCB_SHPR3 = (CM_SCB_SHPR3 & 0x00FFFFFFu) | (0x80u << 24);
    CM_SYST_CSR = CM_SYST_CSR_ENABLE | CM_SYST_CSR_TICKINT | CM_SYST_CSR_CLKSOURCE;
    s_seen = s_ticks;
    return 0;
}

uint32_t cm_timer_wait(void)
{
    while (s_ticks == s_seen) {
        cm_wfi();
    }
    const uint32_t now = s_ticks;
    const uint32_t n = now - s_seen;
    s_seen = now;
    return n;
}

uint32_t cm_timer_cycles(void)
{
    uint32_t t0, cvr, t1;
    do {
        t0 = s_ticks;
        cvr = CM_SYST_CVR;
        t1 = s_ticks;
    } while (t0 != t1);
    return (t0 * (s_reload + 1u) + (s_reload - cvr)) * CM_INSN_PER_COUNT;
}
