/**
 * @file cm_regs.h
 * @brief The few Cortex-M (ARMv7-M) system registers the bare-metal port uses: CPACR (FPU
 *        access), VTOR, SysTick, fault status. Architecture-defined addresses (ARMv7-M ARM
 *        B3.2), the same on every Cortex-M4/M7 board.
 */
#ifndef CM_REGS_H
#define CM_REGS_H

#include <stdint.h>

#define CM_REG(addr) (*(volatile uint32_t *)(addr))

#define CM_SCB_ICSR CM_REG(0xE000ED04u)
#define CM_SCB_ICSR_PENDSTSET (1u << 26) /**< SysTick exception pending */
#define CM_SCB_VTOR CM_REG(0xE000ED08u)
#define CM_SCB_SHPR3 CM_REG(0xE000ED20u) /**< SysTick priority in bits 31..24 */
#define CM_SCB_CFSR CM_REG(0xE000ED28u)
#define CM_SCB_HFSR CM_REG(0xE000ED2Cu)
#define CM_SCB_CPACR CM_REG(0xE000ED88u) /**< CP10/CP11 full access: bits 20..23 */
#define CM_FPU_FPCCR CM_REG(0xE000EF34u)

#define CM_SYST_CSR CM_REG(0xE000E010u)
#define CM_SYST_RVR CM_REG(0xE000E014u)
#define CM_SYST_CVR CM_REG(0xE000E018u)
#define CM_SYST_CSR_ENABLE 0x1u
#define CM_SYST_CSR_TICKINT 0x2u
#define CM_SYST_CSR_CLKSOURCE 0x4u       /**< 1: processor clock */
#define CM_SYST_CSR_COUNTFLAG (1u << 16) /**< counter reached 0 since the last read */

static inline void cm_dsb(void)
{
    __asm__ volatile("dsb" ::: "memory");
}
static inline void cm_isb(void)
{
    __asm__ volatile("isb" ::: "memory");
}
static inline void cm_wfi(void)
{
    __asm__ volatile("wfi" ::: "memory");
}
static inline void cm_irq_disable(void)
{
    __asm__ volatile("cpsid i" ::: "memory");
}
static inline void cm_irq_enable(void)
{
    __asm__ volatile("cpsie i" ::: "memory");
}

#endif /* CM_REGS_H */
