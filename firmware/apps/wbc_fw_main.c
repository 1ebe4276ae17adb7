/* cb_wbc_fw: the whole-body controller image (paper §II-III) on CB's central computer.
 *
 *   cb_wbc_fw --shm /NAME [--scenario FILE] [--short] [--run-dir DIR]
 *
 * Port layer for the HIL target: the lockstep (firmware/port/hil) is the 1 kHz timer and the
 * gyro/accelerometer wiring; the five limb buses are CAN ports (firmware/port/cb_can_port.h).
 * Operator commands arrive over LCM (CB_CMD) and, for scenario runs, from the scenario's
 * command timeline (operator_script.c), replayed at exact simulated times; both go through
 * the same validator and mode state machine (firmware/command). Telemetry leaves through the
 * non-blocking LCM queue (firmware/telemetry), never on the control path.
 *
 * Per WBC tick: drain CAN states (validated) -> joint q, dq; commands; wbc_step; one command
 * frame per bus (torque mode while actuating, OFF otherwise); telemetry; acknowledge the tick.
 * A joint board that reports a fault or stops reporting for CB_WBC_STATE_TIMEOUT_TICKS ticks
 * moves the mode machine to FAULT (all boards OFF). Exit 0 when the emulator ends the run.
 *
 * Telemetry (docs/lcm.md): CB_WBC and CB_STATE every tick, CB_JOINTS every
 * $CB_JOINTS_DIVISOR ticks (default 10 = 100 Hz). The time wbc_step takes is measured here
 * (CLOCK_MONOTONIC, app layer) into cycle_time_ns and a histogram written to DIR/timing.json
 * at exit.
 */
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "apps/operator_script.h"
#include "can/cb_can_frames.h"
#include "can/cb_can_rx.h"
#include "command/cmd_sm.h"
#include "port/can/cb_can_fault.h"
#include "port/cb_can_port.h"
#include "port/hil/cb_lockstep.h"
#include "port/linux/cb_recorder.h"
#include "port/linux/tlm.h"
#include "wbc/wbc.h"

/** A board silent for this many WBC ticks is a fault (3 ms, the boards' own timeout). */
#define CB_WBC_STATE_TIMEOUT_TICKS 3

static volatile sig_atomic_t s_stop;
static void on_signal(int sig)
{
    (void)sig;
    s_stop = 1;
}

/* Static allocation: every object of the image lives here. */
static wbc_t s_wbc;
static wbc_config_t s_cfg;
static wbc_input_t s_in;
static wbc_output_t s_out;
static cmd_sm_t s_sm;
static tlm_t s_tlm;
static op_script_t s_script;
static cb_can_port_t s_port[CB_CAN_N_BUSES];
static cb_can_rx_t s_rx[CB_CAN_N_BUSES];
static uint8_t s_cmd_seq[CB_CAN_N_BUSES];
static cb_rec_t s_rec; /* flight recorder (HIL port): writer thread, started if --run-dir */

typedef struct {
    int64_t t_us; /**< when the last valid state arrived (-1: never) */
    cb_can_state_t st;
    int32_t rx_frames; /**< accepted state frames (CB_JOINTS counter) */
    float tau_sent_Nm; /**< torque last commanded (CB_JOINTS) */
} joint_rx_t;
static joint_rx_t s_joint[CB_N_JOINTS];

static void drain_buses(int64_t now_us)
{
    for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
        cb_can_frame_t f;
        int64_t t_us;
        while (cb_can_port_recv(&s_port[b], &f, &t_us) == 1) {
            cb_can_msg_t msg;
            if (cb_can_rx_process(&s_rx[b], &f, t_us, now_us, &msg, NULL) == CB_CAN_RX_ACCEPTED &&
                msg.kind == CB_CAN_MSG_STATE) {
                s_joint[msg.joint].t_us = now_us;
                s_joint[msg.joint].st = msg.state;
                s_joint[msg.joint].rx_frames++;
            }
        }
    }
}

/* joints under trajectory control (operator script), position mode on their boards */
static uint8_t s_traj_active[CB_N_JOINTS];
static double s_traj_q[CB_N_JOINTS], s_traj_dq[CB_N_JOINTS];

static void send_commands(int actuate, int64_t now_us)
{
    for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
        cb_can_cmd_t c;
        memset(&c, 0, sizeof c);
        c.seq = s_cmd_seq[b]++;
        for (int slot = 0; slot < cb_can_bus_n_joints(b); ++slot) {
            int j = cb_can_joint_of_slot(b, slot);
            c.slot[slot].mode = actuate ? CB_CAN_MODE_TORQUE : CB_CAN_MODE_OFF;
            c.slot[slot].tau_des_Nm = actuate ? (float)s_out.tau_Nm[j] : 0.0f;
            s_joint[j].tau_sent_Nm = c.slot[slot].tau_des_Nm;
            if (actuate && s_traj_active[j]) { /* §II-D note 7: trajectory-controlled joint */
                /* position mode on the board, the WBC's G-comp torque as feed-forward */
                c.slot[slot].mode = CB_CAN_MODE_POSITION;
                c.slot[slot].q_des_rad = (float)s_traj_q[j];
                c.slot[slot].dq_des_rad_s = (float)s_traj_dq[j];
            }
        }
        cb_can_frame_t f;
        if (cb_can_encode_cmd(b, &c, &f) == CB_OK) {
            cb_can_port_send(&s_port[b], &f, now_us);
        }
    }
}

/* Setpoints accepted by the mode machine -> the controller's command. */
static void apply_setpoints(int64_t t_us)
{
    const cmd_setpoints_t *sp = cmd_sm_setpoints(&s_sm);
    static const wbc_mode_t map[] = {WBC_MODE_IDLE, WBC_MODE_GCOMP_HUNG, WBC_MODE_GCOMP,
                                     WBC_MODE_BALANCE};
    wbc_mode_t m = map[cmd_mode_to_wbc(cmd_sm_mode(&s_sm))];
    if (m == WBC_MODE_BALANCE && s_in.cmd.mode != WBC_MODE_BALANCE &&
        !(sp->valid_mask & CMD_SET_COM)) {
        /* entering BALANCE with no CoM target: hold over the support centre, current height */
        s_in.cmd.com_target_w_m[0] = 0.0;
        s_in.cmd.com_target_w_m[1] = 0.0;
        s_in.cmd.com_target_w_m[2] = s_out.com_w_m[2];
    }
    s_in.cmd.mode = m;
    if (sp->valid_mask & CMD_SET_COM) {
        /* A streamed CoM target (an operator trajectory, commands every few ms) also gives
         * the velocity feed-forward of (29): the slope between the last two targets, held
         * (first-order hold of the position) until the next one or for 30 ms at most. */
        static double last[3], slope[3];
        static int64_t last_t_us = -1, prev_t_us = -1;
        if (last_t_us < 0 || memcmp(last, sp->com_target_w, sizeof last) != 0) {
            double dt = last_t_us < 0 ? 0.0 : (double)(t_us - last_t_us) * 1e-6;
            for (int k = 0; k < 3; ++k) {
                slope[k] = (dt > 0.0 && dt < 0.05) ? (sp->com_target_w[k] - last[k]) / dt : 0.0;
                last[k] = sp->com_target_w[k];
            }
            prev_t_us = last_t_us;
            last_t_us = t_us;
        }
        const double age = (double)(t_us - last_t_us) * 1e-6;
        const int streaming = prev_t_us >= 0 && age <= 0.03;
        for (int k = 0; k < 3; ++k) {
            s_in.cmd.com_vel_target_w_m_s[k] = streaming ? slope[k] : 0.0;
            s_in.cmd.com_target_w_m[k] = last[k] + (streaming ? slope[k] * age : 0.0);
        }
    }
    if (sp->valid_mask & CMD_SET_GAINS) {
        s_in.cmd.kp_com_xy_N_m = sp->kp_com_N_m[0];
        s_in.cmd.kd_com_xy_N_s_m = sp->kd_com_N_s_m[0];
        s_in.cmd.kp_com_z_N_m = sp->kp_com_N_m[2];
        s_in.cmd.kd_com_z_N_s_m = sp->kd_com_N_s_m[2];
    }
    if (sp->valid_mask & CMD_SET_TASKS) {
        /* task slot t is the controller's task point t (wbc_config_t.task) */
        for (int t = 0; t < CB_MAX_TASKS; ++t) {
            wbc_task_cmd_t *tc = &s_in.cmd.task[t];
            tc->active = sp->task_link[t] >= 0 && sp->task_link[t] == s_cfg.task[t].link;
            for (int k = 0; k < 3; ++k) {
                tc->target_w_m[k] = sp->task_pos_w[t][k];
                tc->target_vel_w_m_s[k] = 0.0;
                tc->kp_N_m[k] = sp->task_kp_N_m[t];
                tc->kd_N_s_m[k] = sp->task_kd_N_s_m[t];
                tc->ff_force_w_N[k] = sp->task_force_N[t][k];
            }
        }
    }
    /* P4: a foot under a reaching task is a swing foot, its preset contacts are inactive */
    for (int i = 0; i < s_cfg.n_contacts; ++i) {
        int swing = 0;
        for (int t = 0; t < CB_MAX_TASKS; ++t) {
            swing |= s_in.cmd.task[t].active && s_cfg.task[t].link == s_cfg.contact[i].link;
        }
        s_in.contact_active[i] = !swing;
    }
    /* SET_DAMPING: not wired to the controller (its damping is configuration) */
}

static void handle(const cb_command_t *c, int64_t t_us)
{
    cmd_support_t sup;
    memset(&sup, 0, sizeof sup);
    for (int i = 0; i < s_cfg.n_contacts && sup.n < CB_MAX_CONTACTS; ++i) {
        if (s_in.contact_active[i] && s_out.status == CB_OK) {
            sup.xy_m[sup.n][0] = s_out.contact_w_m[i][0];
            sup.xy_m[sup.n][1] = s_out.contact_w_m[i][1];
            sup.n++;
        }
    }
    cmd_result_t r;
    cmd_sm_handle(&s_sm, c, &sup, t_us, &r);
    tlm_push_result(&s_tlm, &r, t_us);
    fprintf(stderr, "cb_wbc_fw: t=%.3f s command seq %d: %s\n", t_us * 1e-6, (int)c->seq, r.text);
}

static void publish(int64_t t_us, uint32_t seq, int32_t cycle_time_ns)
{
    static cblcm_wbc_state w;
    memset(&w, 0, sizeof w);
    w.t_us = t_us;
    w.seq = (int32_t)seq;
    w.mode = (int8_t)cmd_sm_mode(&s_sm);
    w.status = s_out.status;
    w.flags = (int32_t)s_out.flags;
    for (int k = 0; k < 3; ++k) {
        w.com_w[k] = s_out.com_w_m[k];
        w.dcom_w[k] = s_out.com_vel_w_m_s[k];
        w.com_des_w[k] = s_in.cmd.com_target_w_m[k];
        w.cop_des_w[k] = s_out.cop_w_m[k];
        w.f_u_N[k] = s_out.f_u_N[k];
        w.f_P_des_N[k] = s_out.f_P_N[k];
    }
    for (int i = 0; i < CB_N_CONTACTS; ++i) {
        w.contact_active[i] = (int8_t)(s_in.contact_active[i] != 0);
        for (int k = 0; k < 3; ++k) {
            w.f_S_des_N[i][k] = s_out.f_S_N[i][k];
            w.contact_pos_w[i][k] = s_out.contact_w_m[i][k];
        }
    }
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        w.tau_cmd_Nm[j] = s_out.tau_Nm[j];
    }
    for (int t = 0; t < CB_MAX_TASKS && t < 4; ++t) {
        w.task_active[t] = (int8_t)s_in.cmd.task[t].active;
        for (int k = 0; k < 3; ++k) {
            w.task_pos_w[t][k] = s_out.task_w_m[t][k];
            w.task_des_w[t][k] = s_in.cmd.task[t].target_w_m[k];
        }
    }
    /* the flight recorder keeps cycle_time_ns = 0: wbc.rec stays bit-for-bit reproducible */
    w.cycle_time_ns = cycle_time_ns;
    tlm_push(&s_tlm, TLM_WBC, &w);
    w.cycle_time_ns = 0;
    if (s_rec.started) {
        cb_rec_push(&s_rec, TLM_WBC, &w); /* wait-free: the file write is on the writer thread */
    }
    static cblcm_robot_state rs;
    rs.t_us = t_us;
    rs.seq = (int32_t)seq;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        rs.q_rad[j] = s_in.q_rad[j];
        rs.dq_rad_s[j] = s_in.dq_rad_s[j];
        rs.tau_meas_Nm[j] = s_joint[j].st.tau_Nm;
    }
    memcpy(rs.base_quat_wb, s_out.quat_wb, sizeof rs.base_quat_wb);
    memcpy(rs.gyro_b_rad_s, s_in.gyro_rad_s, sizeof rs.gyro_b_rad_s);
    memcpy(rs.accel_b_m_s2, s_in.accel_m_s2, sizeof rs.accel_b_m_s2);
    tlm_push(&s_tlm, TLM_STATE, &rs);
}

/* ---- telemetry: CB_JOINTS and loop timing (app layer; separate from the control path) ---- */

/** CB_JOINTS: what the WBC knows of each board. HIL port: valve current and chamber pressures
 *  are not in the CAN state frame, so they come from the lockstep wiring (the emulator's
 *  sensor values / the boards' outputs), as a board's diagnostic frame would carry them. */
static void publish_joints(const cb_ls_t *ls, int64_t now_us, int32_t seq)
{
    static cblcm_joint_status m;
    memset(&m, 0, sizeof m);
    m.t_us = now_us;
    m.seq = seq;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        const joint_rx_t *r = &s_joint[j];
        const int seen = r->t_us >= 0;
        const int run = r->st.mode == CB_CAN_MODE_TORQUE || r->st.mode == CB_CAN_MODE_POSITION ||
                        r->st.mode == CB_CAN_MODE_VELOCITY;
        m.state[j] = !seen                                   ? CBLCM_JOINT_STATUS_STATE_OFF
                     : (r->st.faults & CB_CAN_FAULT_LATCHED) ? CBLCM_JOINT_STATUS_STATE_FAULT
                     : run                                   ? CBLCM_JOINT_STATUS_STATE_RUN
                                                             : CBLCM_JOINT_STATUS_STATE_IDLE;
        m.fault_flags[j] = (int32_t)r->st.faults;
        m.tau_des_Nm[j] = r->tau_sent_Nm;
        m.tau_meas_Nm[j] = r->st.tau_Nm;
        m.valve_current_A[j] = (float)ls->shm->valve_current_A[j];
        m.p_a_Pa[j] = (float)ls->shm->joint[j].p_a_Pa;
        m.p_b_Pa[j] = (float)ls->shm->joint[j].p_b_Pa;
        m.rx_frames[j] = r->rx_frames;
        const int b = cb_can_bus_of_joint(j);
        m.bad_frames[j] = b >= 0 ? (int32_t)s_rx[b].stats.rejected_total : 0;
        m.age_us[j] = seen ? (int32_t)(now_us - r->t_us) : -1;
    }
    tlm_push(&s_tlm, TLM_JOINTS, &m);
}

/** Histogram of a loop time, 1 us bins up to TIMING_BINS us (the rest counted as overflow). */
#define TIMING_BINS 20000
typedef struct {
    uint32_t bin[TIMING_BINS];
    uint64_t n, overflow, overruns;
    int64_t max_ns;
    double sum_ns;
} timing_hist_t;
static timing_hist_t s_t_step; /* wbc_step alone */
static timing_hist_t s_t_tick; /* whole tick: go -> done (drain, commands, step, send, publish) */

static int64_t mono_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static void timing_add(timing_hist_t *h, int64_t ns)
{
    const int64_t us = ns / 1000;
    if (us < TIMING_BINS) {
        h->bin[us]++;
    } else {
        h->overflow++;
    }
    h->n++;
    h->overruns += ns > (int64_t)CB_WBC_PERIOD_US * 1000;
    h->max_ns = ns > h->max_ns ? ns : h->max_ns;
    h->sum_ns += (double)ns;
}

/* upper edge (us) of the bin holding quantile q */
static double timing_quantile_us(const timing_hist_t *h, double q)
{
    const uint64_t want = (uint64_t)ceil(q * (double)h->n);
    uint64_t acc = 0;
    for (int i = 0; i < TIMING_BINS; ++i) {
        acc += h->bin[i];
        if (acc >= want && want > 0) {
            return i + 1.0;
        }
    }
    return h->max_ns * 1e-3;
}

static void timing_json(FILE *f, const char *name, const timing_hist_t *h, int last)
{
    fprintf(f,
            "  \"%s\": {\"n\": %llu, \"mean_us\": %.3f, \"p50_us\": %.0f, \"p99_us\": %.0f, "
            "\"p999_us\": %.0f, \"max_us\": %.3f, \"overruns\": %llu, \"budget_us\": %d}%s\n",
            name, (unsigned long long)h->n, h->n ? h->sum_ns * 1e-3 / (double)h->n : 0.0,
            timing_quantile_us(h, 0.5), timing_quantile_us(h, 0.99), timing_quantile_us(h, 0.999),
            h->max_ns * 1e-3, (unsigned long long)h->overruns, CB_WBC_PERIOD_US, last ? "" : ",");
}

static void timing_write(const char *run_dir)
{
    if (run_dir == NULL) {
        return;
    }
    char path[512];
    snprintf(path, sizeof path, "%s/timing.json", run_dir);
    FILE *f = fopen(path, "w");
    if (f == NULL) {
        fprintf(stderr, "cb_wbc_fw: cannot write %s\n", path);
        return;
    }
    fprintf(f, "{\n  \"clock\": \"CLOCK_MONOTONIC, 1 us bins (p = upper bin edge)\",\n");
    timing_json(f, "wbc_step", &s_t_step, 0);
    timing_json(f, "wbc_tick", &s_t_tick, 1);
    fprintf(f, "}\n");
    fclose(f);
}

int main(int argc, char **argv)
{
    const char *shm = NULL, *scenario = NULL, *run_dir = NULL;
    int short_run = 0;
    for (int i = 1; i < argc; ++i) {
        if (!strcmp(argv[i], "--shm") && i + 1 < argc) {
            shm = argv[++i];
        } else if (!strcmp(argv[i], "--scenario") && i + 1 < argc) {
            scenario = argv[++i];
        } else if (!strcmp(argv[i], "--run-dir") && i + 1 < argc) {
            run_dir = argv[++i];
        } else if (!strcmp(argv[i], "--short")) {
            short_run = 1;
        } else {
            fprintf(stderr, "usage: cb_wbc_fw --shm /NAME [--scenario FILE] [--short]\n");
            return 2;
        }
    }
    (void)short_run;
    if (shm == NULL) {
        fprintf(stderr, "usage: cb_wbc_fw --shm /NAME [--scenario FILE] [--short]\n");
        return 2;
    }
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);

    wbc_config_default(&s_cfg);
    if (wbc_init(&s_wbc, &s_cfg) != CB_OK || cmd_sm_init(&s_sm, NULL, 0) != CB_OK) {
        fprintf(stderr, "cb_wbc_fw: controller init failed\n");
        return 2;
    }
    wbc_input_default(&s_in, &s_cfg);
    char err[200];
    if (op_script_load(&s_script, scenario, err, sizeof err) != CB_OK) {
        fprintf(stderr, "cb_wbc_fw: scenario: %s\n", err);
        return 2;
    }
    s_in.cmd.flags = s_script.wbc_flags;
    /* the scenario's footnote-2 contact weights ("normal_weights") go into the config */
    memcpy(s_cfg.normal_weight, s_script.wbc_defaults.normal_weight, sizeof s_cfg.normal_weight);
    if (wbc_init(&s_wbc, &s_cfg) != CB_OK) {
        fprintf(stderr, "cb_wbc_fw: controller init failed (normal_weights)\n");
        return 2;
    }
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        s_joint[j].t_us = -1;
    }
    for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
        cb_can_rx_config_t rc;
        cb_can_rx_default_config(&rc, b, CB_CAN_ROLE_WBC);
        cb_can_rx_init(&s_rx[b], &rc);
        static cb_fault_plan_t plan; /* the scenario's faults (CAN ones injected by the ports) */
        if (cb_can_port_open(&s_port[b], NULL, cb_can_bus_name(b), b ? CB_CAN_PORT_QUIET : 0u) !=
                CB_OK ||
            cb_fault_plan_load(&plan, scenario, s_port[b].errmsg, CB_CAN_PORT_TEXT_MAX) != CB_OK ||
            cb_can_port_set_faults(&s_port[b], &plan, CB_CAN_FAULT_NODE_WBC) != CB_OK) {
            fprintf(stderr, "cb_wbc_fw: cannot open CAN bus %s: %s\n", cb_can_bus_name(b),
                    s_port[b].errmsg);
            return 3;
        }
    }
    tlm_start(&s_tlm, NULL, TLM_RX_CMD | TLM_QUIET);
    /* Start only once LCM is connected, so the run's LCM log has every message. */
    for (int i = 0; i < 500; ++i) {
        tlm_stats_t ts0;
        tlm_stats(&s_tlm, &ts0);
        if (ts0.connected) {
            break;
        }
        struct timespec ts10 = {0, 10000000};
        nanosleep(&ts10, NULL);
    }
    /* HIL flight recorder: every CB_WBC message, LCM-encoded, written in lockstep order
     * (deterministic, unlike the LCM log, which depends on the hub and logger). */
    if (run_dir != NULL) {
        char path[512];
        snprintf(path, sizeof path, "%s/wbc.rec", run_dir);
        if (cb_rec_start(&s_rec, path) != CB_OK) {
            fprintf(stderr, "cb_wbc_fw: cannot write %s\n", path);
            return 2;
        }
    }
    cb_ls_t ls;
    if (cb_ls_attach(&ls, shm, CB_LS_ROLE_WBC, 10000) != CB_OK) {
        fprintf(stderr, "cb_wbc_fw: cannot attach to lockstep %s\n", shm);
        tlm_stop(&s_tlm);
        return 3;
    }
    fprintf(stderr, "cb_wbc_fw: WBC at %d Hz, LCM %s, lockstep %s, %d scripted commands\n",
            1000000 / CB_WBC_PERIOD_US, tlm_default_url(), shm, s_script.n_cmds);
    int rc = 0;
    uint32_t seq = 0;
    int fault_reported = 0;
    int joints_div = 10; /* CB_JOINTS every 10 ticks = 100 Hz */
    const char *jd = getenv("CB_JOINTS_DIVISOR");
    if (jd != NULL && *jd) {
        char *end = NULL;
        long v = strtol(jd, &end, 10);
        if (*end != '\0' || v < 0 || v > 100000) {
            fprintf(stderr, "cb_wbc_fw: CB_JOINTS_DIVISOR: expected 0 (off) .. 100000, got '%s'\n",
                    jd);
            return 2;
        }
        joints_div = (int)v;
    }
    int32_t joints_seq = 0;
    while (!s_stop) {
        uint64_t tick;
        cb_status_t st = cb_ls_wait_go(&ls, CB_LS_ROLE_WBC, &tick, 10000);
        if (st == CB_ERR_STATE) {
            break;
        }
        if (st != CB_OK) {
            fprintf(stderr, "cb_wbc_fw: emulator silent for 10 s, stopping\n");
            rc = 3;
            break;
        }
        const int64_t now_us = ls.shm->t_us;
        const int64_t t_tick0 = mono_ns();
        for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
            cb_can_port_poll(&s_port[b], now_us); /* faults: held frames due */
        }
        drain_buses(now_us);
        /* joint state -> controller input; a silent or faulted board stops actuation */
        int bad_joint = -1;
        for (int j = 0; j < CB_N_JOINTS; ++j) {
            if (s_joint[j].t_us < 0 ||
                now_us - s_joint[j].t_us > CB_WBC_STATE_TIMEOUT_TICKS * CB_WBC_PERIOD_US ||
                (s_joint[j].st.faults & CB_CAN_FAULT_LATCHED)) {
                bad_joint = bad_joint < 0 ? j : bad_joint;
            }
            s_in.q_rad[j] = s_joint[j].st.q_rad;
            s_in.dq_rad_s[j] = s_joint[j].st.dq_rad_s;
        }
        if (bad_joint >= 0 && tick > 2 * CB_WBC_DIVISOR && cmd_mode_actuates(cmd_sm_mode(&s_sm))) {
            cmd_sm_fault(&s_sm, now_us);
            if (!fault_reported) {
                fprintf(stderr, "cb_wbc_fw: t=%.3f s joint board %s %s: FAULT, boards OFF\n",
                        now_us * 1e-6, cb_joints[bad_joint].name,
                        s_joint[bad_joint].t_us < 0 ? "never reported" : "silent or faulted");
                fault_reported = 1;
            }
        }
        memcpy(s_in.gyro_rad_s, ls.shm->gyro_rad_s, sizeof s_in.gyro_rad_s);
        memcpy(s_in.accel_m_s2, ls.shm->accel_m_s2, sizeof s_in.accel_m_s2);
        /* operator: scripted timeline first (deterministic), then live LCM commands */
        if (seq > 0) {
            cb_command_t c;
            while (op_script_due(&s_script, now_us, &s_out, &c)) {
                handle(&c, now_us);
            }
            while (tlm_poll_cmd(&s_tlm, &c)) {
                handle(&c, now_us);
            }
        }
        apply_setpoints(now_us);
        if (cmd_mode_actuates(cmd_sm_mode(&s_sm))) {
            op_script_joint_targets(&s_script, now_us, s_in.q_rad, s_traj_active, s_traj_q,
                                    s_traj_dq);
        }
        /* A trajectory joint keeps its column in J_S (P4 would remove it, note 7): the
         * torque (28) computes for it is the static torque holding what lies beyond it,
         * which the board adds as feed-forward to its position loop -- without the (15)
         * damping -D q̇, which would fight the commanded motion (joint_traj). */
        memcpy(s_in.joint_traj, s_traj_active, sizeof s_in.joint_traj);
        s_in.t_us = now_us + 1; /* strictly increasing from tick 0 */
        const int64_t t_step0 = mono_ns();
        wbc_step(&s_wbc, &s_in, &s_out);
        const int64_t step_ns = mono_ns() - t_step0;
        timing_add(&s_t_step, step_ns);
        /* while actuating, a failed step still sends its documented safe output (damping) */
        int actuate = cmd_mode_actuates(cmd_sm_mode(&s_sm));
        send_commands(actuate, now_us);
        publish(now_us, seq++, (int32_t)(step_ns < INT32_MAX ? step_ns : INT32_MAX));
        if (joints_div > 0 && (seq - 1) % (uint32_t)joints_div == 0) {
            publish_joints(&ls, now_us, joints_seq++);
        }
        ls.shm->wbc_mode = (int32_t)cmd_sm_mode(&s_sm);
        /* horizontal and height apart: with the height only damped (K_PC,z = 0, Fig. 10) the
         * robot sinks a few cm, which is not a balance error */
        ls.shm->wbc_com_err_xy_m = hypot(s_out.com_w_m[0] - s_in.cmd.com_target_w_m[0],
                                         s_out.com_w_m[1] - s_in.cmd.com_target_w_m[1]);
        ls.shm->wbc_com_err_z_m = s_out.com_w_m[2] - s_in.cmd.com_target_w_m[2];
        ls.shm->wbc_height_ctrl = s_in.cmd.kp_com_z_N_m > 0.0;
        timing_add(&s_t_tick, mono_ns() - t_tick0);
        if (cb_ls_done(&ls, CB_LS_ROLE_WBC, tick) != CB_OK) {
            rc = 3;
            break;
        }
    }
    tlm_stats_t ts;
    tlm_stats(&s_tlm, &ts);
    cb_can_fault_print(stderr, "cb_wbc_fw", s_port, CB_CAN_N_BUSES);
    uint32_t rej = 0;
    for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
        rej += s_rx[b].stats.rejected_total;
        cb_can_port_close(&s_port[b]);
    }
    tlm_stop(&s_tlm);
    cb_rec_stats_t rec_st = {0, 0, 0};
    if (cb_rec_stop(&s_rec, &rec_st) != CB_OK || rec_st.dropped) {
        fprintf(stderr, "cb_wbc_fw: flight recorder: %u records, %u dropped, %u errors\n",
                rec_st.written, rec_st.dropped, rec_st.errors);
    }
    timing_write(run_dir);
    fprintf(stderr, "cb_wbc_fw: cpu_s=%.3f\n", cb_ls_cpu_s());
    fprintf(stderr,
            "cb_wbc_fw: stopped after %u cycles; LCM pushed %u dropped %u published %u; "
            "%u CAN frames rejected; commands %d accepted %d rejected\n",
            seq, ts.pushed, ts.dropped, ts.published, rej, s_sm.n_accepted, s_sm.n_rejected);
    cb_ls_close(&ls);
    return rc;
}
