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
    /* start on a tick edge (QEMU raises the first SysTick right at enable, when the counter
     * loads from 0: without this the first period would be short and miscounted) */
    s_seen = s_ticks;
    (void)cm_timer_wait();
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

/* The position inside the current tick period, in instructions. QEMU takes the SysTick
 * interrupt only at the end of a translation block, so a tick count read next to the counter
 * can be one period stale; elapsed times therefore use only the down-counter, modulo one
 * period (every measured section is shorter than a period: a tick overrun is counted apart). */
uint32_t cm_timer_cycles(void)
{
    return (s_reload - CM_SYST_CVR) * CM_INSN_PER_COUNT;
}

uint32_t cm_timer_since(uint32_t start)
{
    const uint32_t period = (s_reload + 1u) * CM_INSN_PER_COUNT;
    const uint32_t now = cm_timer_cycles();
    return now >= start ? now - start : now + period - start;
}
