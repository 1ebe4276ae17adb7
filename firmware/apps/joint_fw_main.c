/* cb_joint_fw: the 34 joint boards of CB (paper §IV-A), one jctl instance each, in one
 * process of the HIL.
 *
 *   cb_joint_fw --shm /NAME [--scenario FILE] [--run-dir DIR] [--short]
 *
 * Port layer for the HIL target: the lockstep wiring (firmware/port/hil) replaces the board's
 * ADCs, encoder interface and valve driver (sampled every 0.2 ms), and each limb's CAN bus is
 * a CAN port (firmware/port/cb_can_port.h; vbus or SocketCAN as configured). The boards of
 * one bus share one port here (one process); each board only consumes its own slot of the
 * bus command frame and sends its own state frame, as separate boards would.
 *
 * Per tick: drain CAN -> validated commands; jctl_step (L1-L4) on the wiring's sensors;
 * valve currents back to the wiring; every CB_WBC_DIVISOR ticks each board sends its state.
 * Exit: 0 when the emulator stops the run, 3 on a lockstep/CAN failure (message on stderr).
 */
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "can/cb_can_frames.h"
#include "can/cb_can_rx.h"
#include "joint/jboard.h"
#include "port/cb_can_port.h"
#include "port/hil/cb_lockstep.h"

static volatile sig_atomic_t s_stop;
static void on_signal(int sig)
{
    (void)sig;
    s_stop = 1;
}

/* All board state is file-scope static: static allocation, as on the boards. Each board runs
 * the same jboard logic (firmware/joint/jboard.h) as the bare-metal image (docs/mcu.md). */
static jboard_t s_board[CB_N_JOINTS];
static cb_can_port_t s_port[CB_CAN_N_BUSES];

static void drain_bus(int bus, int64_t now_us)
{
    cb_can_frame_t f;
    int64_t t_us;
    int r;
    while ((r = cb_can_port_recv(&s_port[bus], &f, &t_us)) == 1) {
        for (int slot = 0; slot < cb_can_bus_n_joints(bus); ++slot) {
            jboard_on_frame(&s_board[cb_can_joint_of_slot(bus, slot)], &f, t_us, now_us);
        }
    }
    if (r < 0) {
        s_stop = 1;
        fprintf(stderr, "cb_joint_fw: CAN receive failed on %s: %s\n", cb_can_bus_name(bus),
                s_port[bus].errmsg);
    }
}

static void send_states(int64_t now_us)
{
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        cb_can_frame_t f;
        if (jboard_state_frame(&s_board[j], &f) != CB_OK) {
            continue; /* out-of-range value: the codec refuses, the WBC sees a gap */
        }
        cb_can_port_send(&s_port[cb_can_bus_of_joint(j)], &f, now_us);
    }
}

int main(int argc, char **argv)
{
    const char *shm = NULL;
    int ideal_torque = 0;
    for (int i = 1; i < argc; ++i) {
        if (!strcmp(argv[i], "--shm") && i + 1 < argc) {
            shm = argv[++i];
        } else if (!strcmp(argv[i], "--ideal-torque")) {
            ideal_torque = 1;
        } else if ((!strcmp(argv[i], "--scenario") || !strcmp(argv[i], "--run-dir")) &&
                   i + 1 < argc) {
            ++i; /* accepted for a uniform command line; the boards need neither */
        } else if (!strcmp(argv[i], "--short")) {
        } else {
            fprintf(stderr, "usage: cb_joint_fw --shm /NAME [--ideal-torque]\n");
            return 2;
        }
    }
    if (shm == NULL) {
        fprintf(stderr, "usage: cb_joint_fw --shm /NAME [--ideal-torque]\n");
        return 2;
    }
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        if (jboard_init(&s_board[j], j) != CB_OK) {
            fprintf(stderr, "cb_joint_fw: jboard_init failed for %s\n", cb_joints[j].name);
            return 2;
        }
    }
    for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
        unsigned flags = b == 0 ? 0u : CB_CAN_PORT_QUIET; /* say the backend once */
        if (cb_can_port_open(&s_port[b], NULL, cb_can_bus_name(b), flags) != CB_OK) {
            fprintf(stderr, "cb_joint_fw: cannot open CAN bus %s: %s\n", cb_can_bus_name(b),
                    s_port[b].errmsg);
            return 3;
        }
    }
    cb_ls_t ls;
    if (cb_ls_attach(&ls, shm, CB_LS_ROLE_JOINT, 10000) != CB_OK) {
        fprintf(stderr, "cb_joint_fw: cannot attach to lockstep %s\n", shm);
        return 3;
    }
    fprintf(stderr, "cb_joint_fw: %d boards on %d buses, lockstep %s%s\n", CB_N_JOINTS,
            CB_CAN_N_BUSES, shm, ideal_torque ? ", IDEAL-TORQUE debugging path" : "");
    int rc = 0;
    while (!s_stop) {
        uint64_t tick;
        cb_status_t st = cb_ls_wait_go(&ls, CB_LS_ROLE_JOINT, &tick, 10000);
        if (st == CB_ERR_STATE) {
            break; /* the emulator ended the run */
        }
        if (st != CB_OK) {
            fprintf(stderr, "cb_joint_fw: emulator silent for 10 s, stopping\n");
            rc = 3;
            break;
        }
        const int64_t now_us = ls.shm->t_us;
        for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
            drain_bus(b, now_us);
        }
        for (int j = 0; j < CB_N_JOINTS; ++j) {
            const cb_wire_joint_sensor_t *w = &ls.shm->joint[j];
            const jboard_sensors_t sens = {
                .encoder_counts = w->encoder_counts,
                .rod_force_N = (float)w->rod_force_N,
                .p_a_Pa = (float)w->p_a_Pa,
                .p_b_Pa = (float)w->p_b_Pa,
                .has_pressure = w->p_a_Pa > 0.0,
            };
            jboard_step(&s_board[j], &sens, now_us, NULL);
            const jctl_command_t *c = &s_board[j].cmd;
            ls.shm->valve_current_A[j] = s_board[j].out.valve_current_A;
            ls.shm->tau_ideal_Nm[j] =
                (ideal_torque && c->mode == JCTL_MODE_TORQUE) ? c->tau_des_Nm : 0.0;
        }
        if (tick % CB_WBC_DIVISOR == 0) {
            send_states(now_us);
        }
        if (cb_ls_done(&ls, CB_LS_ROLE_JOINT, tick) != CB_OK) {
            rc = 3;
            break;
        }
    }
    uint32_t rej = 0;
    for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
        /* every board of a bus sees the same frames: count the bus's first board */
        rej += s_board[cb_can_joint_of_slot(b, 0)].rx.stats.rejected_total;
        cb_can_port_close(&s_port[b]);
    }
    fprintf(stderr, "cb_joint_fw: stopped (%u CAN frames rejected)\n", rej);
    cb_ls_close(&ls);
    return rc;
}
