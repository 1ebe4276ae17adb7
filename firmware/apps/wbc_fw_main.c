/* cb_wbc_fw: the whole-body controller image (paper §II-III) on CB's central computer.
 *
 *   cb_wbc_fw --shm /NAME [--scenario FILE] [--short] [--run-dir DIR [--record-golden]]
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
 * Exit 0 when the emulator ends the run.
 *
 * Faults and graceful degradation (issue 11, docs/faults.md "Detection and responses"):
 *  - a board silent for CB_WBC_STATE_TIMEOUT_TICKS ms (3 consecutive state frames missing) or
 *    reporting a latched fault is "lost": an arm or neck joint becomes inactive at once (P4,
 *    paper §II-D: wbc_input_t.joint_active = 0, a damping command to its board) and the robot
 *    keeps balancing on the others; a leg or torso joint lost for CB_WBC_LEG_CONFIRM_TICKS ms
 *    (at once for a latched fault other than a command timeout), or more than CB_WBC_MAX_LOST
 *    boards lost, starts a controlled damped descent (mode DESCENT: joint-space damping on
 *    every healthy board, latched until IDLE). A board whose only latched fault is a command
 *    timeout (e.g. after a WBC overrun) gets CLEAR_FAULTS and comes back; a board back from
 *    silence is active again;
 *  - the manifold pressure sensor (lockstep wiring, supply_Pa) is low-pass filtered
 *    (CB_WBC_SUPPLY_TAU_S); below CB_WBC_SUPPLY_LOW_PA the torque limits are scaled by the
 *    available pressure, back above CB_WBC_SUPPLY_OK_PA they are restored;
 *  - no NaN reaches a CAN frame (cb_can_guard_cmd before every encode; counted);
 *  - a failed CB_ASSERT: DESCENT (the WBC's own torques are no longer trusted);
 *  - scripted compute faults of the plan: wbc_overrun (the tick's commands go out `ticks`
 *    ticks late, the ticks in between are missed) and wbc_die (SIGKILL at t_s).
 * Every detection is reported on CB_FAULT (cblcm.fault), on stderr and as one line of
 * DIR/faults_wbc.jsonl (one write(2) each, so a SIGKILL loses none of them).
 *
 * Telemetry (docs/lcm.md): CB_WBC and CB_STATE every tick, CB_JOINTS every
 * $CB_JOINTS_DIVISOR ticks (default 10 = 100 Hz). The time wbc_step takes is measured here
 * (CLOCK_MONOTONIC, app layer) into cycle_time_ns and a histogram written to DIR/timing.json
 * at exit.
 *
 * --record-golden: golden vectors for the bare-metal WBC images (docs/mcu.md). Every tick,
 * right after wbc_step, the whole wbc_input_t it received (operator commands and mode changes
 * reach it only through in.cmd) and the whole wbc_output_t are packed in the replay format
 * (firmware/port/mcu/cm_wbc_replay.h) straight into a wait-free ring; a writer thread
 * appends them to DIR/wbc_in.bin (header: the wbc_config_t given to wbc_init) and
 * DIR/wbc_hil.bin. A full ring holds the tick (bounded, lockstep time stands still); a
 * record lost anyway is counted and makes the image exit with status 4 (the run fails).
 */
#include <fcntl.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "apps/comest_app.h"
#include "apps/operator_faults.h"
#include "apps/operator_script.h"
#include "apps/robot_key.h"
#include "apps/posbal_app.h"
#include "can/cb_can_frames.h"
#include "can/cb_can_guard.h"
#include "can/cb_can_rx.h"
#include "cb_assert.h"
#include "command/cmd_auth.h"
#include "command/cmd_sm.h"
#include "port/can/cb_can_fault.h"
#include "port/cb_can_port.h"
#include "port/hil/cb_fault_plan.h"
#include "port/hil/cb_lockstep.h"
#include "port/linux/cb_rawrec.h"
#include "port/linux/cb_recorder.h"
#include "port/linux/tlm.h"
#include "port/mcu/cm_wbc_replay.h"
#include "wbc/wbc.h"

/** A board whose last state frame is this many WBC ticks old (3 consecutive frames missing:
 *  3 ms, the boards' own command timeout) is lost. Detection latency <= 3 ms from the first
 *  missing frame. */
#define CB_WBC_STATE_TIMEOUT_TICKS 3
/** A leg or torso board lost this long (ms) -> DESCENT (a short gap, e.g. a burst of lost
 *  frames, only holds its last state meanwhile). */
#define CB_WBC_LEG_CONFIRM_TICKS 10
/** More lost boards than this at once -> DESCENT. */
#define CB_WBC_MAX_LOST 3
/** Longest wait for a full flight-recorder ring (us) before a record is dropped. */
#define CB_WBC_REC_WAIT_US 200000
/** --record-golden: longest wait for a full ring (us) before a record is lost (counted). */
#define CB_WBC_GOLDEN_WAIT_US 2000000
/** wbc_step failing this many ticks in a row while actuating -> DESCENT. */
#define CB_WBC_STEP_FAIL_TICKS 3
/** CLEAR_FAULTS attempts per board for a latched command timeout. */
#define CB_WBC_CLEAR_TRIES 5
/** Supply pressure: filter time constant, low threshold, recovery threshold. */
#define CB_WBC_SUPPLY_TAU_S 0.005
#define CB_WBC_SUPPLY_LOW_PA 18.0e6
#define CB_WBC_SUPPLY_OK_PA 19.0e6
/** DESCENT: feed-forward fraction of the WBC's gravity torques on the boards' damping, from
 *  CB_WBC_DESCENT_FF0 at the start down to CB_WBC_DESCENT_FF1 over CB_WBC_DESCENT_S: the
 *  robot sinks at the speed the damping allows for the missing fraction. */
#ifndef CB_WBC_DESCENT_FF0
#define CB_WBC_DESCENT_FF0 1.0
#endif
#ifndef CB_WBC_DESCENT_FF1
#define CB_WBC_DESCENT_FF1 1.0
#endif
#ifndef CB_WBC_DESCENT_S
#define CB_WBC_DESCENT_S 3.0
#endif
/** Lowest torque-limit scale with a low supply (the valves still give some force). */
#define CB_WBC_SUPPLY_SCALE_MIN 0.2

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
static cb_rec_t s_rec;       /* flight recorder (HIL port): writer thread, started if --run-dir */
static cb_rawrec_t s_golden; /* --record-golden: wbc_step inputs and outputs, writer thread */
_Static_assert(CM_WBC_IN_REC_LEN + CM_WBC_OUT_LEN <= CB_RAWREC_MAX_LEN, "golden record size");
/* issue 11: who may command the robot (cmd_auth.h) and the operator faults */
static cmd_auth_t s_auth;
static op_faults_t s_opf;

typedef struct {
    int64_t t_us; /**< when the last valid state arrived (-1: never) */
    cb_can_state_t st;
    int32_t rx_frames; /**< accepted state frames (CB_JOINTS counter) */
    float tau_sent_Nm; /**< torque last commanded (CB_JOINTS) */
} joint_rx_t;
static joint_rx_t s_joint[CB_N_JOINTS];

/* ---- faults: plan, health of each board, reports (issue 11) ---- */
static cb_fault_plan_t s_plan;
typedef struct {
    uint8_t lost;        /**< 1 while silent or latched-faulted */
    uint8_t inactive;    /**< 1: joint_active = 0 in the WBC (P4) */
    uint8_t clear_tries; /**< CLEAR_FAULTS attempts for a latched command timeout */
    uint8_t clear_now;   /**< send CLEAR_FAULTS in this tick's command */
    int64_t since_us;    /**< when it was lost */
    uint16_t faults;     /**< CAN fault bits at the detection */
} joint_health_t;
static joint_health_t s_health[CB_N_JOINTS];
static uint32_t s_nan_can;
static uint8_t s_nan_reported[CB_N_JOINTS];
static int s_fault_fd = -1; /* DIR/faults_wbc.jsonl */
static int32_t s_fault_seq;
static double s_supply_f = -1.0; /* filtered supply pressure (Pa), -1 before the first sample */
static int s_supply_low;
static double s_tau_scale = 1.0; /* torque-limit scale from the supply pressure */
static volatile sig_atomic_t s_assert_failed;

static void on_assert(const char *file, int line, const char *expr)
{
    (void)file;
    (void)line;
    (void)expr;
    s_assert_failed = 1; /* acted on in the loop: no I/O here */
}

static const char *const s_reaction_names[] = {
    "none",       "joint_inactive", "descent",  "board_safe_damp", "valve_null", "torque_scaled",
    "safe_value", "continue",       "rejected", "joint_active",    "fault_stop"};
static const char *const s_kind_names[] = {
    "?",           "board_silent", "board_fault",     "board_recovered", "peer_dead",
    "wbc_overrun", "supply_low",   "supply_ok",       "nan_valve",       "nan_can",
    "assert",      "cmd_rejected", "too_many_faults", "wbc_step_failed"};

/** Report one detection: CB_FAULT, stderr, DIR/faults_wbc.jsonl. latency_us < 0: unknown. */
static void fault_report(int64_t t_us, int kind, int target, const char *target_name, int reaction,
                         int32_t latency_us, int32_t detail, const char *text)
{
    static cblcm_fault m;
    memset(&m, 0, sizeof m);
    m.t_us = t_us;
    m.seq = s_fault_seq++;
    m.source = CBLCM_FAULT_SOURCE_WBC;
    m.kind = (int16_t)kind;
    m.target = (int16_t)target;
    m.reaction = (int8_t)reaction;
    m.mode = (int8_t)cmd_sm_mode(&s_sm);
    m.latency_us = latency_us;
    m.detail = detail;
    snprintf((char *)m.target_name, sizeof m.target_name, "%s", target_name);
    snprintf((char *)m.text, sizeof m.text, "%s", text);
    tlm_push(&s_tlm, TLM_FAULT, &m);
    const char *kn = kind >= 0 && kind < (int)(sizeof s_kind_names / sizeof s_kind_names[0])
                         ? s_kind_names[kind]
                         : "?";
    const char *rn =
        reaction >= 0 && reaction < (int)(sizeof s_reaction_names / sizeof s_reaction_names[0])
            ? s_reaction_names[reaction]
            : "?";
    fprintf(stderr, "cb_wbc_fw: t=%.4f s FAULT %s %s -> %s (%s)\n", t_us * 1e-6, kn, target_name,
            rn, text);
    if (s_fault_fd >= 0) {
        char line[512], lat[32];
        if (latency_us >= 0) {
            snprintf(lat, sizeof lat, "%.3f", latency_us * 1e-3);
        } else {
            snprintf(lat, sizeof lat, "null");
        }
        const int n = snprintf(line, sizeof line,
                               "{\"t_s\": %.6f, \"source\": \"wbc\", \"kind\": \"%s\", "
                               "\"target\": \"%s\", \"reaction\": \"%s\", \"latency_ms\": "
                               "%s, \"detail\": %d, \"mode\": \"%s\", \"text\": \"%s\"}\n",
                               t_us * 1e-6, kn, target_name, rn, lat, (int)detail,
                               cmd_mode_name(cmd_sm_mode(&s_sm)), text);
        if (n > 0 && write(s_fault_fd, line,
                           (size_t)(n < (int)sizeof line ? n : (int)sizeof line - 1)) < 0) {
            s_fault_fd = -1;
        }
    }
}

static void enter_descent(int64_t t_us, int kind, int target, const char *target_name,
                          int32_t detail, const char *why)
{
    if (cmd_sm_descent(&s_sm, t_us) == 1) {
        fault_report(t_us, kind, target, target_name, CBLCM_FAULT_REACTION_DESCENT, -1, detail,
                     why);
    }
}

static int joint_is_essential(int j)
{
    return cb_joints[j].cls == CB_JOINT_CLASS_LEG || cb_joints[j].cls == CB_JOINT_CLASS_TORSO;
}

/* Board health after the CAN drain: detection, P4 deactivation, descent decisions. */
static void update_health(int64_t now_us, int startup_done)
{
    const int actuating = cmd_mode_actuates(cmd_sm_mode(&s_sm));
    int n_lost = 0;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        joint_health_t *h = &s_health[j];
        const joint_rx_t *r = &s_joint[j];
        h->clear_now = 0;
        if (!startup_done) {
            continue;
        }
        const int64_t age = r->t_us < 0 ? INT64_MAX : now_us - r->t_us;
        const int silent = age >= (int64_t)CB_WBC_STATE_TIMEOUT_TICKS * CB_WBC_PERIOD_US;
        const uint16_t fl = r->st.faults;
        const int latched = !silent && (fl & CB_CAN_FAULT_LATCHED);
        const int timeout_only =
            latched && (fl & ~(CB_CAN_FAULT_LATCHED | CB_CAN_FAULT_CMD_TIMEOUT)) == 0;
        const char *name = cb_joints[j].name;
        if ((silent || latched) && !h->lost) {
            h->lost = 1;
            h->since_us = now_us;
            h->faults = fl;
            const int essential = joint_is_essential(j);
            /* an arm/neck joint leaves the WBC at once; a leg/torso one holds (confirm) */
            h->inactive = (uint8_t)!essential;
            const int reaction = !actuating  ? CBLCM_FAULT_REACTION_NONE
                                 : essential ? CBLCM_FAULT_REACTION_NONE
                                             : CBLCM_FAULT_REACTION_JOINT_INACTIVE;
            char text[96];
            if (silent) {
                /* onset: the first missing frame, one WBC period after the last one */
                const int32_t lat =
                    r->t_us < 0 ? -1 : (int32_t)(now_us - r->t_us - CB_WBC_PERIOD_US);
                snprintf(text, sizeof text, "no state frame for %lld us%s",
                         r->t_us < 0 ? -1LL : (long long)age,
                         essential && actuating ? "; leg/torso: descent if it stays silent" : "");
                fault_report(now_us, CBLCM_FAULT_KIND_BOARD_SILENT, j, name, reaction, lat, 0,
                             text);
            } else {
                snprintf(text, sizeof text, "board reports latched faults 0x%03x%s", fl,
                         timeout_only ? " (command timeout: clearing)" : "");
                fault_report(now_us, CBLCM_FAULT_KIND_BOARD_FAULT, j, name, reaction, -1, fl, text);
            }
        } else if (!silent && !latched && h->lost) {
            h->lost = 0;
            h->inactive = 0;
            h->clear_tries = 0;
            fault_report(now_us, CBLCM_FAULT_KIND_BOARD_RECOVERED, j, name,
                         CBLCM_FAULT_REACTION_JOINT_ACTIVE, -1, 0,
                         "state frames again, no latched fault");
        }
        if (h->lost && timeout_only && h->clear_tries < CB_WBC_CLEAR_TRIES &&
            (actuating || cmd_mode_damps(cmd_sm_mode(&s_sm)))) {
            h->clear_now = 1; /* its only fault is a command timeout: clear it */
            h->clear_tries++;
        }
        if (h->lost) {
            /* counted once lost for the confirmation time (a short gap: a burst of lost or
             * late frames, a board being cleared of a command timeout, is expected back) */
            n_lost += now_us - h->since_us >= (int64_t)CB_WBC_LEG_CONFIRM_TICKS * CB_WBC_PERIOD_US;
            if (actuating && joint_is_essential(j)) {
                const int hard = latched && !timeout_only;
                if (hard ||
                    now_us - h->since_us >= (int64_t)CB_WBC_LEG_CONFIRM_TICKS * CB_WBC_PERIOD_US) {
                    enter_descent(
                        now_us, hard ? CBLCM_FAULT_KIND_BOARD_FAULT : CBLCM_FAULT_KIND_BOARD_SILENT,
                        j, name, fl,
                        hard ? "leg/torso board faulted: controlled descent"
                             : "leg/torso board lost: controlled descent");
                }
            }
        }
    }
    if (n_lost > CB_WBC_MAX_LOST && cmd_mode_actuates(cmd_sm_mode(&s_sm))) {
        char text[96];
        snprintf(text, sizeof text, "%d boards lost (> %d): controlled descent", n_lost,
                 CB_WBC_MAX_LOST);
        enter_descent(now_us, CBLCM_FAULT_KIND_TOO_MANY_FAULTS, -1, "boards", n_lost, text);
    }
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        s_in.joint_active[j] = (uint8_t)!s_health[j].inactive;
    }
}

/* Manifold pressure sensor -> filtered value -> torque-limit scale (reported on change). */
static void update_supply(int64_t now_us, double p_Pa)
{
    if (!isfinite(p_Pa) || p_Pa <= 0.0) {
        return; /* no usable sample (0: a run without hydraulics): keep the last value */
    }
    const double dt = CB_WBC_PERIOD_US * 1e-6;
    s_supply_f = s_supply_f < 0.0
                     ? p_Pa
                     : s_supply_f + dt / (CB_WBC_SUPPLY_TAU_S + dt) * (p_Pa - s_supply_f);
    if (!s_supply_low && s_supply_f < CB_WBC_SUPPLY_LOW_PA) {
        s_supply_low = 1;
        char text[96];
        snprintf(text, sizeof text, "supply %.1f MPa (filtered) < %.0f MPa: torque limits x %.2f",
                 s_supply_f * 1e-6, CB_WBC_SUPPLY_LOW_PA * 1e-6,
                 fmax(CB_WBC_SUPPLY_SCALE_MIN, s_supply_f / CB_SUPPLY_PA));
        fault_report(now_us, CBLCM_FAULT_KIND_SUPPLY_LOW, -1, "supply",
                     CBLCM_FAULT_REACTION_TORQUE_SCALED, -1, (int32_t)(s_supply_f * 1e-3), text);
    } else if (s_supply_low && s_supply_f > CB_WBC_SUPPLY_OK_PA) {
        s_supply_low = 0;
        fault_report(now_us, CBLCM_FAULT_KIND_SUPPLY_OK, -1, "supply", CBLCM_FAULT_REACTION_NONE,
                     -1, (int32_t)(s_supply_f * 1e-3), "supply pressure back: full torque limits");
    }
    s_tau_scale =
        s_supply_low ? fmin(1.0, fmax(CB_WBC_SUPPLY_SCALE_MIN, s_supply_f / CB_SUPPLY_PA)) : 1.0;
}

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

static double descent_ff(int64_t now_us)
{
    const double s = (double)(now_us - s_sm.mode_since_us) * 1e-6 / CB_WBC_DESCENT_S;
    const double a = s >= 1.0 ? 1.0 : (s <= 0.0 ? 0.0 : s);
    return CB_WBC_DESCENT_FF0 + a * (CB_WBC_DESCENT_FF1 - CB_WBC_DESCENT_FF0);
}

/* WBC overrun (scripted): the command frames of the late tick, sent when it "finishes" */
static cb_can_frame_t s_held[CB_CAN_N_BUSES];
static int s_held_n;

/* One command frame per bus. actuate: the WBC's torques; damp (DESCENT): joint-space damping
 * (velocity mode, dq_des = 0) on every healthy board; else OFF. hold: keep the frames in
 * s_held instead of sending them (overrun). */
static void send_commands(int actuate, int damp, int64_t now_us, int hold)
{
    for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
        cb_can_cmd_t c;
        memset(&c, 0, sizeof c);
        c.seq = s_cmd_seq[b]++;
        for (int slot = 0; slot < cb_can_bus_n_joints(b); ++slot) {
            int j = cb_can_joint_of_slot(b, slot);
            c.slot[slot].mode = actuate ? CB_CAN_MODE_TORQUE : CB_CAN_MODE_OFF;
            double tau = s_out.tau_Nm[j];
            if (s_tau_scale < 1.0) { /* low supply: limits scaled by the available pressure */
                const double lim = s_tau_scale * s_cfg.tau_limit_Nm[j];
                tau = tau > lim ? lim : (tau < -lim ? -lim : tau);
            }
            c.slot[slot].tau_des_Nm = actuate ? (float)tau : 0.0f;
            if (actuate && s_traj_active[j]) { /* §II-D note 7: trajectory-controlled joint */
                /* position mode on the board, the WBC's G-comp torque as feed-forward */
                c.slot[slot].mode = CB_CAN_MODE_POSITION;
                c.slot[slot].q_des_rad = (float)s_traj_q[j];
                c.slot[slot].dq_des_rad_s = (float)s_traj_dq[j];
            }
            if (actuate) { /* issue 14 baseline: position mode when the scenario selects it */
                (void)posbal_app_slot(j, &c.slot[slot]);
            }
            if ((actuate && s_health[j].inactive) || (damp && !s_health[j].lost)) {
                /* an inactive joint (P4) / DESCENT: the board damps its own joint; in DESCENT
                 * with a fading share of the gravity torque as feed-forward */
                c.slot[slot].mode = CB_CAN_MODE_VELOCITY;
                c.slot[slot].tau_des_Nm =
                    damp && s_out.status == CB_OK ? (float)(descent_ff(now_us) * tau) : 0.0f;
                c.slot[slot].q_des_rad = 0.0f;
                c.slot[slot].dq_des_rad_s = 0.0f;
            }
            if (s_health[j].clear_now) {
                c.slot[slot].mode = CB_CAN_MODE_CLEAR_FAULTS; /* then OFF until the next frame */
                c.slot[slot].tau_des_Nm = 0.0f;
                c.slot[slot].q_des_rad = 0.0f;
                c.slot[slot].dq_des_rad_s = 0.0f;
            }
        }
        for (int slot = 0; slot < cb_can_bus_n_joints(b); ++slot) {
            const cb_can_joint_cmd_t *sc = &c.slot[slot];
            const int j = cb_can_joint_of_slot(b, slot);
            if (!(isfinite(sc->tau_des_Nm) && isfinite(sc->q_des_rad) &&
                  isfinite(sc->dq_des_rad_s))) {
                s_nan_can++;
                if (!s_nan_reported[j]) {
                    s_nan_reported[j] = 1;
                    fault_report(now_us, CBLCM_FAULT_KIND_NAN_CAN, j, cb_joints[j].name,
                                 CBLCM_FAULT_REACTION_SAFE_VALUE, 0, 0,
                                 "non-finite command replaced by board damping");
                }
            }
        }
        cb_can_guard_cmd(&c, cb_can_bus_n_joints(b)); /* never a NaN on the bus */
        for (int slot = 0; slot < cb_can_bus_n_joints(b); ++slot) {
            s_joint[cb_can_joint_of_slot(b, slot)].tau_sent_Nm = c.slot[slot].tau_des_Nm;
        }
        cb_can_frame_t f;
        if (cb_can_encode_cmd(b, &c, &f) == CB_OK) {
            if (hold) {
                s_held[b] = f;
            } else {
                cb_can_port_send(&s_port[b], &f, now_us);
            }
        }
    }
    if (hold) {
        s_held_n = CB_CAN_N_BUSES;
    }
}

/* Setpoints accepted by the mode machine -> the controller's command. */
static void apply_setpoints(int64_t t_us)
{
    const cmd_setpoints_t *sp = cmd_sm_setpoints(&s_sm);
    static const wbc_mode_t map[] = {WBC_MODE_IDLE, WBC_MODE_GCOMP_HUNG, WBC_MODE_GCOMP,
                                     WBC_MODE_BALANCE};
    wbc_mode_t m = map[cmd_mode_to_wbc(cmd_sm_mode(&s_sm))];
    if (cmd_mode_damps(cmd_sm_mode(&s_sm))) {
        m = WBC_MODE_GCOMP; /* DESCENT: the gravity torques (28) of the healthy joints, as a
                               fading feed-forward to the boards' damping */
    }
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
    /* ---- issue 11: authentication before the mode machine (cmd_auth.h) ---- */
    const int verdict = cmd_auth_check(&s_auth, c, t_us, &s_sm, &r);
    if (!cmd_auth_passes(verdict)) {
        tlm_push_result(&s_tlm, &r, t_us);
        op_faults_observe(&s_opf, c, &r);
        const uint32_t n = s_auth.st.rejected; /* a flood must not flood the log */
        if (n <= 20 || n % 1000 == 0) {
            fprintf(stderr, "cb_wbc_fw: t=%.3f s command seq %d: %s (%u so far)\n", t_us * 1e-6,
                    (int)c->seq, r.text, n);
            /* CB_FAULT too, as rate-limited as the log (detail: the cmd_auth verdict) */
            char text[96];
            snprintf(text, sizeof text, "command seq %d %s (%u rejected so far)", (int)c->seq,
                     cmd_auth_verdict_name(verdict), n);
            fault_report(t_us, CBLCM_FAULT_KIND_CMD_REJECTED, -1, "operator",
                         CBLCM_FAULT_REACTION_REJECTED, -1, verdict, text);
        }
        return;
    }
    /* ---- end issue 11 ---- */
    cmd_sm_handle(&s_sm, c, &sup, t_us, &r);
    tlm_push_result(&s_tlm, &r, t_us);
    op_faults_observe(&s_opf, c, &r); /* issue 11: replay source, range-edge expectations */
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
    w.boot_nonce = s_auth.nonce; /* issue 11: what a signed command must carry (public) */
    w.cmd_seq = s_auth.last_seq;
    tlm_push(&s_tlm, TLM_WBC, &w);
    w.cycle_time_ns = 0;
    w.boot_nonce = 0; /* random per boot: kept out of the reproducible wbc.rec */
    w.cmd_seq = 0;
    if (s_rec.started) {
        /* wait-free while the writer thread keeps up (the file write is on that thread). A
         * full ring means the writer is starved (a loaded machine): the HIL port waits for it,
         * bounded (CB_WBC_REC_WAIT_US), so a run loses no record (issue 11: "logs are never
         * lost"; lockstep time does not move meanwhile); only then is a record dropped and
         * counted. */
        int ok = tlm_queue_push(&s_rec.q, TLM_WBC, &w) == CB_OK;
        for (int i = 0; !ok && i < CB_WBC_REC_WAIT_US / 100; ++i) {
            struct timespec ts100 = {0, 100000};
            nanosleep(&ts100, NULL);
            ok = tlm_queue_push(&s_rec.q, TLM_WBC, &w) == CB_OK;
        }
        if (!ok) {
            cb_rec_push(&s_rec, TLM_WBC, &w); /* counts the drop */
        }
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
    timing_json(f, "wbc_tick", &s_t_tick, 0);
    /* issue 11: command authentication and operator-fault counters (never the key) */
    const cmd_auth_stats_t *as = cmd_auth_stats(&s_auth);
    fprintf(f, "  \"commands\": {\"key\": %s, \"max_per_tick\": %d, \"window_us\": %lld, ",
            s_auth.have_key ? "true" : "false", CMD_AUTH_MAX_PER_TICK, (long long)s_auth.window_us);
    for (int v = 0; v < CMD_AUTH_VERDICT_COUNT; ++v) {
        fprintf(f, "\"%s\": %u, ", cmd_auth_verdict_name(v), as->n[v]);
    }
    fprintf(f, "\"auth_rejected\": %u, \"shed\": %u, \"accepted\": %d, \"rejected\": %d, ",
            as->rejected, as->shed, s_sm.n_accepted, s_sm.n_rejected);
    fprintf(f,
            "\"injected\": {\"cmd_flood\": %u, \"cmd_stale\": %u, \"cmd_replay\": %u, "
            "\"cmd_range_edge\": %u}, \"edge_probes\": %u, \"edge_mismatch\": %u}\n",
            s_opf.injected[CB_FAULT_CMD_FLOOD], s_opf.injected[CB_FAULT_CMD_STALE],
            s_opf.injected[CB_FAULT_CMD_REPLAY], s_opf.injected[CB_FAULT_CMD_RANGE_EDGE],
            s_opf.edge_probes, s_opf.edge_mismatch);
    fprintf(f, "}\n");
    fclose(f);
}

/* ---- --record-golden: wbc_step's inputs and outputs every tick (docs/mcu.md) ---- */
static int golden_start(const char *run_dir)
{
    static uint8_t hdr_in[CM_WBC_IN_HDR_LEN], hdr_out[CM_WBC_OUT_HDR_LEN];
    if (cm_wbc_pack_in_hdr(&s_cfg, hdr_in) != 0) {
        fprintf(stderr, "cb_wbc_fw: golden record format: packed config length mismatch\n");
        return CB_ERR_STATE;
    }
    memcpy(hdr_out, CM_WBC_MAGIC_OUT, CM_WBC_OUT_HDR_LEN);
    char p_in[512], p_out[512];
    snprintf(p_in, sizeof p_in, "%s/wbc_in.bin", run_dir);
    snprintf(p_out, sizeof p_out, "%s/wbc_hil.bin", run_dir);
    return cb_rawrec_start(&s_golden, p_in, hdr_in, sizeof hdr_in, CM_WBC_IN_REC_LEN, p_out,
                           hdr_out, sizeof hdr_out, CM_WBC_OUT_LEN);
}

/** One record: what wbc_step received (s_in: const in the step) and returned (s_out). Packed
 *  into the ring slot; no file I/O here. */
static void golden_record(const cm_wbc_tick_t *t)
{
    if (!s_golden.started) {
        return;
    }
    uint8_t *p = cb_rawrec_reserve(&s_golden);
    for (int i = 0; p == NULL && i < CB_WBC_GOLDEN_WAIT_US / 100; ++i) {
        struct timespec ts100 = {0, 100000}; /* the writer is starved: hold the tick */
        nanosleep(&ts100, NULL);
        p = cb_rawrec_reserve(&s_golden);
    }
    if (p == NULL) {
        cb_rawrec_drop(&s_golden);
        return;
    }
    (void)cm_wbc_pack_tick(t, &s_in, p);
    cm_wbc_pack_out(&s_out, p + CM_WBC_IN_REC_LEN);
    cb_rawrec_commit(&s_golden);
}

int main(int argc, char **argv)
{
    const char *shm = NULL, *scenario = NULL, *run_dir = NULL;
    int short_run = 0, record_golden = 0;
    for (int i = 1; i < argc; ++i) {
        if (!strcmp(argv[i], "--shm") && i + 1 < argc) {
            shm = argv[++i];
        } else if (!strcmp(argv[i], "--scenario") && i + 1 < argc) {
            scenario = argv[++i];
        } else if (!strcmp(argv[i], "--run-dir") && i + 1 < argc) {
            run_dir = argv[++i];
        } else if (!strcmp(argv[i], "--short")) {
            short_run = 1;
        } else if (!strcmp(argv[i], "--record-golden")) {
            record_golden = 1;
        } else {
            shm = NULL;
            break;
        }
    }
    (void)short_run;
    if (shm == NULL || (record_golden && run_dir == NULL)) {
        fprintf(stderr, "usage: cb_wbc_fw --shm /NAME [--scenario FILE] [--short] [--run-dir DIR "
                        "[--record-golden]]\n");
        return 2;
    }
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);

    wbc_config_default(&s_cfg);
    char err[200];
    if (cb_fault_plan_load(&s_plan, scenario, err, sizeof err) != CB_OK) {
        fprintf(stderr, "cb_wbc_fw: scenario faults: %s\n", err);
        return 2;
    }
    cb_assert_set_handler(on_assert);
    if (run_dir != NULL) {
        char path[512];
        snprintf(path, sizeof path, "%s/faults_wbc.jsonl", run_dir);
        s_fault_fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC, 0644);
    }
    if (wbc_init(&s_wbc, &s_cfg) != CB_OK || cmd_sm_init(&s_sm, NULL, 0) != CB_OK) {
        fprintf(stderr, "cb_wbc_fw: controller init failed\n");
        return 2;
    }
    wbc_input_default(&s_in, &s_cfg);
    /* ---- issue 11: the robot key (never printed), the boot nonce, the operator faults ---- */
    {
        char kpath[400];
        uint8_t key[CMD_AUTH_KEY_LEN];
        int64_t nonce = 0;
        if (robot_nonce_draw(&nonce) != CB_OK) {
            fprintf(stderr, "cb_wbc_fw: getrandom() failed: no boot nonce\n");
            return 2;
        }
        const int have_key =
            robot_key_load(robot_key_path(kpath, sizeof kpath), key, err, sizeof err) == CB_OK;
        if (have_key) {
            fprintf(stderr, "cb_wbc_fw: robot key %s loaded: signed commands accepted\n", kpath);
        } else {
            fprintf(stderr,
                    "cb_wbc_fw: ERROR: no robot key: %s. Only a plain stop (mode FAULT) will be "
                    "accepted; every other command is rejected\n",
                    err);
        }
        cmd_auth_init(&s_auth, have_key ? key : NULL, nonce, 0);
        if (op_faults_load(&s_opf, scenario, have_key ? key : NULL, err, sizeof err) != CB_OK) {
            fprintf(stderr, "cb_wbc_fw: scenario faults: %s\n", err);
            return 2;
        }
        memset(key, 0, sizeof key);
    }
    /* ---- end issue 11 ---- */
    if (op_script_load(&s_script, scenario, err, sizeof err) != CB_OK) {
        fprintf(stderr, "cb_wbc_fw: scenario: %s\n", err);
        return 2;
    }
    s_in.cmd.flags = s_script.wbc_flags;
    if (posbal_app_load(scenario, err, sizeof err) != CB_OK) { /* "controller" (issue 14) */
        fprintf(stderr, "cb_wbc_fw: scenario: %s\n", err);
        return 2;
    }
    /* issue 26: the CoM / mass estimator ("com_estimator", off unless the scenario asks) */
    if (comest_app_load(scenario, &s_cfg.comest, err, sizeof err) != CB_OK) {
        fprintf(stderr, "cb_wbc_fw: scenario: %s\n", err);
        return 2;
    }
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
        if (cb_can_port_open(&s_port[b], NULL, cb_can_bus_name(b), b ? CB_CAN_PORT_QUIET : 0u) !=
                CB_OK ||
            cb_can_port_set_faults(&s_port[b], &s_plan, CB_CAN_FAULT_NODE_WBC) != CB_OK) {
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
    if (record_golden && golden_start(run_dir) != CB_OK) {
        fprintf(stderr, "cb_wbc_fw: --record-golden: cannot record into %s\n", run_dir);
        return 2;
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
    int overrun_busy = 0;      /* ticks left of a scripted overrun (missed ticks) */
    int overrun_late = 0;      /* ticks the current overrun has lasted */
    int step_fail = 0;         /* consecutive failed wbc_step ticks while actuating */
    uint32_t overrun_done = 0; /* bit per plan entry: that overrun happened */
    uint32_t n_missed = 0;     /* ticks missed to overruns */
    int joints_div = 10;       /* CB_JOINTS every 10 ticks = 100 Hz */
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
        int late = 0; /* the first tick after an overrun (--record-golden tick flag) */
        /* scripted compute faults (issue 11) */
        if (cb_fault_active(&s_plan, CB_FAULT_WBC_DIE, -1, now_us) != NULL) {
            fprintf(stderr, "cb_wbc_fw: t=%.4f s scripted fault wbc_die: SIGKILL\n", now_us * 1e-6);
            kill(getpid(), SIGKILL);
        }
        if (overrun_busy > 0) { /* the late tick is still running: this tick is missed */
            ++overrun_late;
            if (--overrun_busy == 0) {
                for (int b = 0; b < s_held_n; ++b) { /* the late tick finishes: its commands */
                    cb_can_port_send(&s_port[b], &s_held[b], now_us);
                }
                s_held_n = 0;
                /* the WBC sees its own overrun when the late tick ends (its clock): latency
                 * from the missed deadline (one period after the tick started) */
                char text[96];
                snprintf(text, sizeof text,
                         "tick of t=%.3f s finished %d ticks late (%d missed): commands late",
                         (now_us - (int64_t)overrun_late * CB_WBC_PERIOD_US) * 1e-6, overrun_late,
                         overrun_late - 1);
                fault_report(now_us, CBLCM_FAULT_KIND_WBC_OVERRUN, -1, "wbc firmware",
                             CBLCM_FAULT_REACTION_NONE, (overrun_late - 1) * CB_WBC_PERIOD_US,
                             overrun_late, text);
                overrun_late = 0;
                late = 1;
            } else {
                n_missed++;
                if (cb_ls_done(&ls, CB_LS_ROLE_WBC, tick) != CB_OK) {
                    rc = 3;
                    break;
                }
                continue;
            }
        }
        int overrun_ticks = 0;
        for (int i = 0; i < s_plan.n && i < 32; ++i) {
            const cb_fault_t *f = &s_plan.f[i];
            if (f->kind == CB_FAULT_WBC_OVERRUN && !(overrun_done & (1u << i)) &&
                now_us >= f->t0_us && now_us < f->t1_us) {
                overrun_done |= 1u << i;
                overrun_ticks = (int)lround(f->p[0]);
            }
        }
        const int64_t t_tick0 = mono_ns();
        for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
            cb_can_port_poll(&s_port[b], now_us); /* faults: held frames due */
        }
        drain_buses(now_us);
        /* joint state -> controller input; board health (silent, latched) -> P4 / DESCENT */
        for (int j = 0; j < CB_N_JOINTS; ++j) {
            s_in.q_rad[j] = s_joint[j].st.q_rad;
            s_in.dq_rad_s[j] = s_joint[j].st.dq_rad_s;
        }
        update_health(now_us, tick > 2 * CB_WBC_DIVISOR);
        for (int j = 0; j < CB_N_JOINTS; ++j) { /* load-pin torques (issue 26 estimator) */
            s_in.tau_meas_Nm[j] = s_joint[j].st.tau_Nm;
            s_in.tau_meas_valid[j] = (uint8_t)(s_joint[j].t_us >= 0 && !s_health[j].lost);
        }
        update_supply(now_us, ls.shm->supply_Pa);
        if (s_assert_failed == 1) {
            s_assert_failed = 2;
            int line = 0;
            const char *file = cb_assert_last(&line);
            char text[96];
            snprintf(text, sizeof text, "CB_ASSERT %s:%d %s", file ? file : "?", line,
                     cb_assert_last_expr() ? cb_assert_last_expr() : "");
            if (cmd_sm_descent(&s_sm, now_us) == 1) {
                fault_report(now_us, CBLCM_FAULT_KIND_ASSERT, -1, "wbc firmware",
                             CBLCM_FAULT_REACTION_DESCENT, -1, (int32_t)cb_assert_count(), text);
            } else {
                fault_report(now_us, CBLCM_FAULT_KIND_ASSERT, -1, "wbc firmware",
                             CBLCM_FAULT_REACTION_NONE, -1, (int32_t)cb_assert_count(), text);
            }
        }
        memcpy(s_in.gyro_rad_s, ls.shm->gyro_rad_s, sizeof s_in.gyro_rad_s);
        memcpy(s_in.accel_m_s2, ls.shm->accel_m_s2, sizeof s_in.accel_m_s2);
        const int accepted0 = s_sm.n_accepted; /* --record-golden: commands of this tick */
        /* operator: scripted timeline first (deterministic), then live LCM commands */
        if (seq > 0) {
            cb_command_t c;
            while (op_script_due(&s_script, now_us, &s_out, &c)) {
                op_faults_sign(&s_opf, &s_auth, &c); /* issue 11: signed with the run's key */
                handle(&c, now_us);
            }
            /* issue 11: at most CMD_AUTH_MAX_PER_TICK commands from the network (and the
             * injected operator faults) per tick; the rest of the backlog is shed and counted,
             * except the tick's first plain stop, which is always handled */
            int budget = CMD_AUTH_MAX_PER_TICK, stops = 0;
            while (op_faults_due(&s_opf, now_us, budget, &s_auth, &s_sm, &s_in, &c)) {
                handle(&c, now_us);
                budget--;
            }
            for (int k = 0; k < TLM_QUEUE_LEN && tlm_poll_cmd(&s_tlm, &c); ++k) {
                if (budget > 0 || (cmd_auth_is_plain_stop(&c) && stops == 0)) {
                    stops += cmd_auth_is_plain_stop(&c);
                    handle(&c, now_us);
                    budget--;
                } else {
                    s_auth.st.shed++;
                }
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
        comest_app_log(now_us, &s_wbc, &s_out); /* issue 26: comest.csv (only when on) */
        timing_add(&s_t_step, step_ns);
        /* a WBC whose step keeps failing while actuating (its output is the safe damping) */
        step_fail =
            (s_out.status != CB_OK && cmd_mode_actuates(cmd_sm_mode(&s_sm))) ? step_fail + 1 : 0;
        if (step_fail == CB_WBC_STEP_FAIL_TICKS) {
            char text[96];
            snprintf(text, sizeof text,
                     "wbc_step failed %d ticks in a row (%s): controlled descent", step_fail,
                     cb_status_str(s_out.status));
            if (cmd_sm_descent(&s_sm, now_us) == 1) {
                fault_report(now_us, CBLCM_FAULT_KIND_WBC_STEP_FAILED, -1, "wbc firmware",
                             CBLCM_FAULT_REACTION_DESCENT, (step_fail - 1) * CB_WBC_PERIOD_US,
                             s_out.status, text);
            }
        }
        /* while actuating, a failed step still sends its documented safe output (damping) */
        int actuate = cmd_mode_actuates(cmd_sm_mode(&s_sm));
        if (record_golden) {
            const cm_wbc_tick_t gt = {seq, (int32_t)tick, (int32_t)cmd_sm_mode(&s_sm),
                                      (uint16_t)(s_sm.n_accepted - accepted0),
                                      (uint16_t)((actuate ? CM_WBC_TICK_ACTUATING : 0u) |
                                                 (late ? CM_WBC_TICK_LATE : 0u))};
            golden_record(&gt);
        }
        /* --- issue 14: the position-based baseline, when the scenario selects it: joint
         * references from posbal (measured q, the estimator's attitude, the SENSED foot F/T
         * wrenches of the wiring); send_commands puts the boards in position mode --- */
        posbal_app_step(actuate && s_out.status != CB_ERR_STATE,
                        cmd_sm_mode(&s_sm) == CMD_MODE_BALANCE, now_us, s_in.q_rad,
                        s_out.base_rpy_w_rad, s_in.cmd.com_target_w_m,
                        (const double(*)[3])ls.shm->sole_ft_force_N,
                        (const double(*)[3])ls.shm->sole_ft_moment_Nm);
        send_commands(actuate, cmd_mode_damps(cmd_sm_mode(&s_sm)), now_us, overrun_ticks > 0);
        if (overrun_ticks > 0) {
            overrun_busy = overrun_ticks; /* reported when it finishes, above */
        }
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
    fprintf(stderr, "cb_wbc_fw: nan_blocked can=%u asserts=%u missed_ticks=%u\n", s_nan_can,
            cb_assert_count(), n_missed);
    if (s_fault_fd >= 0) {
        close(s_fault_fd);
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
    if (record_golden) {
        cb_rawrec_stats_t gs = {0, 0, 0};
        const int grc = cb_rawrec_stop(&s_golden, &gs);
        if (grc != CB_OK || gs.dropped || gs.errors || gs.written != seq) {
            fprintf(stderr,
                    "cb_wbc_fw: ERROR: --record-golden: %u of %u ticks recorded (%u lost to a "
                    "full ring, %u write errors): %s/wbc_in.bin is incomplete\n",
                    gs.written, seq, gs.dropped, gs.errors, run_dir);
            rc = rc ? rc : 4;
        } else {
            fprintf(stderr, "cb_wbc_fw: --record-golden: %u ticks in %s/wbc_in.bin, wbc_hil.bin\n",
                    gs.written, run_dir);
        }
    }
    timing_write(run_dir);
    comest_app_close();
    fprintf(stderr, "cb_wbc_fw: cpu_s=%.3f\n", cb_ls_cpu_s());
    fprintf(stderr,
            "cb_wbc_fw: stopped after %u cycles; LCM pushed %u dropped %u published %u; "
            "%u CAN frames rejected; commands %d accepted %d rejected\n",
            seq, ts.pushed, ts.dropped, ts.published, rej, s_sm.n_accepted, s_sm.n_rejected);
    /* issue 11: cmd_auth_stats() is the hook for a CB_FAULT / summary reporter */
    const cmd_auth_stats_t *as = cmd_auth_stats(&s_auth);
    fprintf(stderr,
            "cb_wbc_fw: command auth: %u authenticated, %u plain stops, %u rejected (unsigned %u, "
            "no key %u, bad signature %u, wrong nonce %u, replayed %u, stale %u), %u shed over "
            "%d/tick; range-edge probes %u, %u not as expected\n",
            as->n[CMD_AUTH_OK], as->n[CMD_AUTH_ESTOP], as->rejected, as->n[CMD_AUTH_UNSIGNED],
            as->n[CMD_AUTH_NO_KEY], as->n[CMD_AUTH_BAD_SIG], as->n[CMD_AUTH_NONCE],
            as->n[CMD_AUTH_REPLAY], as->n[CMD_AUTH_STALE], as->shed, CMD_AUTH_MAX_PER_TICK,
            s_opf.edge_probes, s_opf.edge_mismatch);
    cb_ls_close(&ls);
    return rc;
}
