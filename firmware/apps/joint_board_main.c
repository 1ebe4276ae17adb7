/* The joint board image (paper §IV-A): one joint, bare metal (docs/mcu.md).
 *
 * The 5 kHz loop, paced by the board's tick (SysTick on Cortex-M):
 *   drain the CAN peripheral -> validated command (jboard_on_frame, cb_can_rx)
 *   sample the sensors -> jctl_step L1-L4 (jboard_step) -> valve
 *   every CB_WBC_DIVISOR ticks: the state frame to the WBC.
 * Everything below is firmware/port/cb_board.h + cb_board_joint.h: the QEMU replay board
 * (firmware/replay/board_replay.c) here, a real board's file on hardware. The same jboard
 * logic runs in the HIL process cb_joint_fw. */
#include <stddef.h>

#include "joint/jboard.h"
#include "port/cb_board_joint.h"

static jboard_t s_board; /* static allocation: the whole board state */

/* jboard's tick -> the board interface's output (valve current + diagnostic view) */
static void board_output(const jboard_t *b, cb_status_t st)
{
    const cb_board_joint_out_t o = {b->out.valve_current_A, b->out.q_rad,
                                    b->out.dq_rad_s,        b->out.tau_meas_Nm,
                                    b->out.force_des_N,     b->out.force_meas_N,
                                    b->out.faults,          b->out.flags,
                                    b->out.active,          (int8_t)st,
                                    b->rx.stats.accepted,   b->rx.stats.rejected_total,
                                    b->rx.stats.ignored};
    cb_board_joint_output(&o);
}

int main(void)
{
    if (cb_board_init(CB_JOINT_PERIOD_US) != CB_OK ||
        jboard_init(&s_board, cb_board_joint_id()) != CB_OK) {
        cb_board_log("joint board: init failed");
        cb_board_halt(3);
    }
    uint32_t tick = 0;
    while (cb_board_wait_tick() != 0) {
        cb_board_joint_sample_t smp;
        int64_t now_us;
        uint32_t c0 = cb_board_cycles();
        cb_can_frame_t f;
        int64_t t_us;
        const int64_t rx_now = cb_board_now_us();
        while (cb_board_can_recv(&f, &t_us) == 1) {
            (void)jboard_on_frame(&s_board, &f, t_us, rx_now);
        }
        const uint32_t d_rx = cb_board_cycles_since(c0);
        c0 = cb_board_cycles();
        cb_status_t st = CB_ERR_IO;
        if (cb_board_joint_sample(&smp, &now_us) == CB_OK) {
            const jboard_sensors_t sens = {smp.encoder_counts, smp.rod_force_N, smp.p_a_Pa,
                                           smp.p_b_Pa, smp.has_pressure};
            st = jboard_step(&s_board, &sens, now_us, NULL);
        }
        const uint32_t d_step = cb_board_cycles_since(c0);
        c0 = cb_board_cycles();
        if (tick % CB_WBC_DIVISOR == 0 && jboard_state_frame(&s_board, &f) == CB_OK) {
            (void)cb_board_can_send(&f);
        }
        const uint32_t d_tx = cb_board_cycles_since(c0);
        board_output(&s_board, st);
        cb_board_cost("can_rx", d_rx);
        cb_board_cost("jctl_step", d_step);
        cb_board_cost("state_tx", d_tx);
        cb_board_cost("tick", d_rx + d_step + d_tx);
        ++tick;
    }
    cb_board_halt(0);
}
