/* The WBC board image, bare metal (docs/mcu.md): the whole-body controller and its
 * supervisor (firmware/wbc_board: CAN drain and validation, board health, supply monitor,
 * DESCENT, commands, setpoints, the CAN schedule) on the WBC computer's 1 kHz tick -- the
 * same board code as the HIL image cb_wbc_fw.
 *
 * The 1 kHz loop, paced by the board's tick (SysTick on Cortex-M):
 *   sample IMU + supply, drain the five limb buses -> joint states, health, supply
 *   (wbc_board_sense) -> setpoints (wbc_board_prepare) -> wbc_step (wbc_board_control)
 *   -> one command frame per bus (wbc_board_actuate).
 * Everything below is firmware/port/cb_board.h + cb_board_wbc.h: the QEMU board
 * (firmware/port/mcu/board_wbc_qemu.c) here, a real WBC computer's file on hardware. No
 * operator link on this board yet: the robot stays IDLE (commands: wbc_board_command). */
#include <stddef.h>

#include "port/cb_board.h"
#include "wbc_board/wbc_board.h"

static wbc_board_t s_board; /* static allocation: the whole board state */
static wbc_board_config_t s_cfg;

int main(void)
{
    wbc_config_default(&s_cfg.wbc);
    posbal_config_default(&s_cfg.posbal_cfg);
    if (cb_board_init(CB_WBC_PERIOD_US) != CB_OK || wbc_board_init(&s_board, &s_cfg) != CB_OK) {
        cb_board_log("wbc board: init failed");
        cb_board_halt(3);
    }
    uint32_t tick = 0;
    while (cb_board_wait_tick() != 0) {
        const int64_t now_us = cb_board_now_us();
        uint32_t c0 = cb_board_cycles();
        cb_board_wbc_sensors_t sens;
        cb_board_wbc_sample(&sens);
        wbc_board_sense(&s_board, now_us, tick > 2, &sens);
        wbc_board_prepare(&s_board, now_us);
        const uint32_t d_sense = cb_board_cycles_since(c0);
        c0 = cb_board_cycles();
        wbc_board_control(&s_board, now_us);
        const uint32_t d_step = cb_board_cycles_since(c0);
        c0 = cb_board_cycles();
        wbc_board_actuate(&s_board, now_us);
        const uint32_t d_tx = cb_board_cycles_since(c0);
        cb_board_cost("sense", d_sense);
        cb_board_cost("wbc_step", d_step);
        cb_board_cost("can_tx", d_tx);
        cb_board_cost("tick", d_sense + d_step + d_tx);
        ++tick;
    }
    cb_board_halt(0);
}
