/* cb_wbc_fw: the whole-body controller image (paper §II-III) on CB's central computer, the
 * Linux/HIL port of the WBC board (firmware/wbc_board, docs/architecture.md).
 *
 *   cb_wbc_fw --shm /NAME [--scenario FILE] [--short] [--run-dir DIR [--record-golden]]
 *             [--realtime [--rt-cpu N] [--rt-prio P]] [--restart]
 *
 * Port layer for the HIL target: the lockstep (firmware/port/hil) is the 1 kHz timer and the
 * gyro/accelerometer/supply/sole-F/T wiring; the five limb buses are CAN ports
 * (firmware/port/cb_can_port.h) behind cb_board_wbc.h (wbc_fw_port.c). Operator commands
 * arrive over LCM (CB_CMD) and, for scenario runs, from the scenario's command timeline
 * (operator_script.c), replayed at exact simulated times; both go through the board's
 * validator and mode state machine (firmware/command). Telemetry leaves through the
 * non-blocking LCM queue (firmware/telemetry/tlm), never on the control path (wbc_fw_tlm.c).
 *
 * Per WBC tick: wbc_board_sense (CAN drain, health, supply, IMU), commands, wbc_board_prepare
 * (setpoints), trajectory joints of the script, wbc_board_control (wbc_step), --record-golden,
 * wbc_board_actuate (one command frame per bus), telemetry; acknowledge the tick. Exit 0 when
 * the emulator ends the run. The board's faults and reactions: wbc_board.h; this port adds
 * the scripted compute faults of the plan: wbc_overrun (the tick's commands go out `ticks`
 * ticks late, the ticks in between are missed) and wbc_die (SIGKILL at t_s). Every detection
 * is reported on CB_FAULT (cblcm.fault), on stderr and as one line of DIR/faults_wbc.jsonl.
 *
 * Telemetry (docs/lcm.md): CB_WBC and CB_STATE every tick, CB_JOINTS every
 * $CB_JOINTS_DIVISOR ticks (default 10 = 100 Hz). The time wbc_board_control takes is
 * measured here (CLOCK_MONOTONIC) into cycle_time_ns and a histogram written to
 * DIR/timing.json at exit.
 *
 * --record-golden: golden vectors for the bare-metal WBC images (docs/mcu.md). Every tick,
 * right after wbc_step, the whole wbc_input_t it received (operator commands and mode changes
 * reach it only through in.cmd) and the whole wbc_output_t are packed in the replay format
 * (firmware/replay/cm_wbc_replay.h) straight into a wait-free ring; a writer thread
 * appends them to DIR/wbc_in.bin (header: the wbc_config_t given to wbc_init) and
 * DIR/wbc_hil.bin. A full ring holds the tick (bounded, lockstep time stands still); a
 * record lost anyway is counted and makes the image exit with status 4 (the run fails).
 *
 * --restart (issue 21, a scenario's wbc_die with restart_after_s): this WBC replaces one that
 * died. It attaches to the running lockstep as a new peer (cb_ls_attach's rejoin), ignores
 * the plan's wbc_die (the death it replaces) and the overruns already past, replays the
 * operator timeline's past commands at its first command tick (GCOMP then BALANCE at once:
 * the state the operator had put the robot in), appends to DIR/faults_wbc.jsonl and writes
 * its flight record to DIR/wbc.2.rec (tools/hil/records.py reads wbc.rec then wbc.2.rec).
 * It waits for a step on every board's state, then sets the base attitude from the feet
 * (restart_attitude_from_feet) before the replay. The boards it finds holding (their
 * command-loss fallback, only a command timeout latched) are cleared by the board-loss logic
 * (wbc_board.c) once it actuates; no blend from the hold is needed: the hold's feed-forward is
 * the dead WBC's last (28) torque τ = J_Sᵀ f̄_S + ζ, and this WBC's first (28) torques in the
 * same posture differ only by its (29) CoM term (measured ≤ 7.3 N m, docs/faults.md "A
 * restarted WBC").
 *
 * --realtime (REALTIME=1): the loop runs its own 1 ms tick, an absolute-deadline
 * clock_nanosleep, then the lockstep inputs and the tick; CPU affinity (--rt-cpu, default the
 * last CPU), mlockall, SCHED_FIFO (--rt-prio, default 80) when permitted; wake-up latency,
 * compute time and overruns measured and printed at exit as one "realtime {json}" line
 * (wbc_fw_rt.c). Without it the loop is driven by the lockstep alone, as before.
 */
#include <fcntl.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "operator/comest_app.h"
#include "operator/imuchk_app.h"
#include "operator/posbal_app.h"
#include "apps/robot_key.h"
#include "apps/wbc_fw.h"
#include "apps/wbc_fw_pil.h"
#include "apps/wbc_pil.h"
#include "cb_assert.h"
#include "port/can/cb_can_fault.h"

static volatile sig_atomic_t s_stop;
static void on_signal(int sig)
{
    (void)sig;
    s_stop = 1;
}

typedef struct {
    const char *shm, *scenario, *run_dir;
    const char *pil; /* --pil DIR: the WBC board image in QEMU computes the ticks */
    int record_golden;
    int realtime, rt_cpu, rt_prio;
    int restart; /* --restart: replaces a WBC that died (issue 21) */
} args_t;

/* the loop's own state (ticks, scripted overruns, CB_JOINTS divisor) */
typedef struct {
    uint32_t seq;          /* ticks run */
    int overrun_busy;      /* ticks left of a scripted overrun (missed ticks) */
    int overrun_late;      /* ticks the current overrun has lasted */
    uint32_t overrun_done; /* bit per plan entry: that overrun happened */
    uint32_t n_missed;     /* ticks missed to overruns */
    int joints_div;        /* CB_JOINTS every 10 ticks = 100 Hz */
    int32_t joints_seq;
    int record_golden;
    int restart;   /* --restart: the first tick retires the plan's past compute faults */
    int replay_ok; /* --restart: 1 once a step ran on every board's state and the attitude
                      from the feet (-1: that step is the next): the timeline may replay */
} loop_t;

/* (33) as written (issue 18): a scripted task target carries its analytic velocity ṙ̄_F and is
 * held first-order until the next one (a live target: velocity 0, held); CoM-relative targets
 * and §IV-C's known external force (35) come from the scenario too. HIL-only (the scenario's
 * operator script), so here in the port, on top of the board's setpoints. */
static void script_task_targets(wbc_board_t *b, int64_t now_us)
{
    const cmd_setpoints_t *sp = cmd_sm_setpoints(&b->sm);
    if (!(sp->valid_mask & CMD_SET_TASKS)) {
        return;
    }
    for (int t = 0; t < CB_MAX_TASKS; ++t) {
        wbc_task_cmd_t *tc = &b->in.cmd.task[t];
        double vel[3] = {0.0, 0.0, 0.0}, age = 0.0;
        if (!op_script_task_velocity(&g_fw.script, t, sp->task_pos_w[t], now_us, vel, &age) ||
            age > 0.03) {
            vel[0] = vel[1] = vel[2] = 0.0;
            age = 0.0;
        }
        tc->com_relative = g_fw.script.task_com_relative[t] && g_fw.script.task_on[t];
        op_script_known_force(&g_fw.script, t, now_us, tc->ext_force_w_N); /* §IV-C, (35) */
        for (int k = 0; k < 3; ++k) {
            tc->target_w_m[k] = sp->task_pos_w[t][k] + vel[k] * age;
            tc->target_vel_w_m_s[k] = vel[k];
        }
    }
}

/* §III-C orientation tasks of the scenario ("orient_tasks", docs/scenarios.md): the target is
 * R̄_F = E(t) R_0, R_0 the link's orientation in Σ_W at the controller's last step when the
 * task starts, E and ω̄_F from the script. Set beside the board's input (wbc_set_orient_task);
 * off whenever the board does not actuate. HIL-only, like the above. */
static struct {
    int have_ref;
    double R0[9];
} g_orient[CB_MAX_TASKS];

static void script_orient_targets(wbc_board_t *b, int64_t now_us)
{
    for (int t = 0; t < CB_MAX_TASKS; ++t) {
        double E[9], w[3], kp = 0.0, kd = 0.0;
        int64_t t0 = 0;
        wbc_orient_task_cmd_t oc;
        memset(&oc, 0, sizeof oc);
        const int on = wbc_board_actuating(b) &&
                       op_script_orient_target(&g_fw.script, t, now_us, E, w, &kp, &kd, &t0);
        if (on && !g_orient[t].have_ref) {
            g_orient[t].have_ref =
                wbc_link_orientation_w(&b->wbc, b->wbc.cfg.task[t].link, g_orient[t].R0);
        }
        if (on && g_orient[t].have_ref) {
            double Rt[9];
            cb_m3_mul(E, g_orient[t].R0, Rt);
            cb_R_to_quat(Rt, oc.target_quat_w);
            oc.active = 1;
            for (int k = 0; k < 3; ++k) {
                oc.kp_Nm_rad[k] = kp;
                oc.kd_Nm_s_rad[k] = kd;
                oc.target_w_rad_s[k] = w[k];
            }
        }
        if (wbc_set_orient_task(&b->wbc, t, &oc) != CB_OK) { /* validated at load: not reached */
            fprintf(stderr, "cb_wbc_fw: orientation task %d refused at t=%.4f s\n", t,
                    now_us * 1e-6);
        }
    }
}

/* a whole decimal integer in [lo, hi] -> *v; 0 on success */
static int parse_int(const char *s, long lo, long hi, int *v)
{
    char *end = NULL;
    const long x = strtol(s, &end, 10);
    if (end == s || *end != '\0' || x < lo || x > hi) {
        return -1;
    }
    *v = (int)x;
    return 0;
}

static int parse_args(int argc, char **argv, args_t *a)
{
    memset(a, 0, sizeof *a);
    const long n_cpu = sysconf(_SC_NPROCESSORS_ONLN);
    a->rt_cpu = n_cpu > 1 ? (int)n_cpu - 1 : 0;
    a->rt_prio = 80;
    int bad = 0;
    for (int i = 1; i < argc; ++i) {
        if (!strcmp(argv[i], "--shm") && i + 1 < argc) {
            a->shm = argv[++i];
        } else if (!strcmp(argv[i], "--scenario") && i + 1 < argc) {
            a->scenario = argv[++i];
        } else if (!strcmp(argv[i], "--run-dir") && i + 1 < argc) {
            a->run_dir = argv[++i];
        } else if (!strcmp(argv[i], "--short")) {
            /* the scenario's duration is the emulator's business */
        } else if (!strcmp(argv[i], "--pil") && i + 1 < argc) {
            a->pil = argv[++i];
        } else if (!strcmp(argv[i], "--record-golden")) {
            a->record_golden = 1;
        } else if (!strcmp(argv[i], "--realtime")) {
            a->realtime = 1;
        } else if (!strcmp(argv[i], "--restart")) {
            a->restart = 1;
        } else if (!strcmp(argv[i], "--rt-cpu") && i + 1 < argc) {
            bad |= parse_int(argv[++i], 0, n_cpu > 0 ? n_cpu - 1 : 0, &a->rt_cpu);
        } else if (!strcmp(argv[i], "--rt-prio") && i + 1 < argc) {
            bad |= parse_int(argv[++i], 1, 99, &a->rt_prio);
        } else {
            a->shm = NULL;
            break;
        }
    }
    if (a->shm == NULL || bad || (a->record_golden && (a->run_dir == NULL || a->restart)) ||
        (a->pil != NULL && (a->record_golden || a->realtime || a->restart))) {
        fprintf(stderr,
                "usage: cb_wbc_fw --shm /NAME [--scenario FILE] [--short] [--run-dir DIR "
                "[--record-golden]] [--realtime [--rt-cpu 0..%ld] [--rt-prio 1..99]] "
                "[--restart] | [--pil DIR] (--record-golden: not with --restart; --pil: not "
                "with --record-golden, --realtime or --restart)\n",
                n_cpu > 0 ? n_cpu - 1 : 0);
        return 2;
    }
    return 0;
}

/* The scenario's sections, the robot key and the boot nonce -> the board. 0 or exit code. */
static int setup_board(const args_t *a, const cb_scenario_t *sc)
{
    static wbc_board_config_t bc;
    wbc_config_default(&bc.wbc);
    char err[200];
    if (cb_fault_plan_from_scenario(&g_fw.plan, sc, err, sizeof err) != CB_OK) {
        fprintf(stderr, "cb_wbc_fw: scenario faults: %s\n", err);
        return 2;
    }
    if (a->run_dir != NULL) {
        char path[512];
        snprintf(path, sizeof path, "%s/faults_wbc.jsonl", a->run_dir);
        /* a restarted WBC appends to its predecessor's lines (one write(2) each: a SIGKILL
         * leaves no half line) */
        g_fw.fault_fd = open(
            path, O_WRONLY | O_CREAT | (a->restart ? 0 : O_TRUNC) | O_APPEND | O_CLOEXEC, 0644);
    }
    /* issue 11: the robot key (never printed), the boot nonce, the operator faults */
    char kpath[400];
    static uint8_t key[CMD_AUTH_KEY_LEN];
    if (robot_nonce_draw(&bc.nonce) != CB_OK) {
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
    bc.key = have_key ? key : NULL;
    int rc = 0;
    op_faults_init(&g_fw.opf, &g_fw.plan, bc.key);
    if (op_script_from_scenario(&g_fw.script, sc, err, sizeof err) != CB_OK ||
        posbal_app_from_scenario(sc, &bc.posbal, &bc.posbal_cfg, err, sizeof err) !=
            CB_OK) { /* "controller" (issue 14) */
        fprintf(stderr, "cb_wbc_fw: scenario: %s\n", err);
        rc = 2;
    }
    /* issue 26: the CoM / mass estimator ("com_estimator", off unless the scenario asks) */
    if (rc == 0 && comest_app_from_scenario(sc, &bc.wbc.comest, err, sizeof err) != CB_OK) {
        fprintf(stderr, "cb_wbc_fw: scenario: %s\n", err);
        rc = 2;
    }
    /* issue 21: the IMU cross-check ("imu_check", on unless the scenario turns it off) */
    if (rc == 0 && imuchk_app_from_scenario(sc, &bc.wbc.imuchk, err, sizeof err) != CB_OK) {
        fprintf(stderr, "cb_wbc_fw: scenario: %s\n", err);
        rc = 2;
    }
    bc.cmd_flags = g_fw.script.wbc_flags;
    bc.heartbeat_timeout_us = g_fw.script.heartbeat_timeout_us; /* issue 21, opt-in */
    /* the scenario's footnote-2 contact weights ("normal_weights") go into the config */
    memcpy(bc.wbc.normal_weight, g_fw.script.wbc_defaults.normal_weight,
           sizeof bc.wbc.normal_weight);
    bc.wbc.cop_x_min_m = g_fw.script.wbc_defaults.cop_x_min_m; /* "cop_box_x_m" (§III-D) */
    bc.wbc.cop_x_max_m = g_fw.script.wbc_defaults.cop_x_max_m;
    const cb_status_t st = rc ? CB_OK : wbc_board_init(&g_fw.b, &bc);
    if (rc == 0 && st == CB_OK && a->pil != NULL) { /* the image runs this configuration */
        wbc_fw_pil_keep_config(&bc);
        rc = wbc_fw_pil_check(bc.posbal);
    }
    memset(key, 0, sizeof key);
    if (st != CB_OK) {
        fprintf(stderr, st == CB_ERR_RANGE ? "cb_wbc_fw: scenario: posbal: inconsistent gains\n"
                                           : "cb_wbc_fw: controller init failed\n");
        rc = 2;
    }
    return rc;
}

/* CAN ports, LCM, flight recorder, golden recorder. 0 or exit code. */
static int setup_io(const args_t *a)
{
    for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
        if (cb_can_port_open(&g_fw.port[b], NULL, cb_can_bus_name(b), b ? CB_CAN_PORT_QUIET : 0u) !=
                CB_OK ||
            cb_can_port_set_faults(&g_fw.port[b], &g_fw.plan, CB_CAN_FAULT_NODE_WBC) != CB_OK) {
            fprintf(stderr, "cb_wbc_fw: cannot open CAN bus %s: %s\n", cb_can_bus_name(b),
                    g_fw.port[b].errmsg);
            return 3;
        }
    }
    tlm_start(&g_fw.tlm, NULL, TLM_RX_CMD | TLM_QUIET);
    /* Start only once LCM is connected, so the run's LCM log has every message. */
    for (int i = 0; i < 500; ++i) {
        tlm_stats_t ts0;
        tlm_stats(&g_fw.tlm, &ts0);
        if (ts0.connected) {
            break;
        }
        struct timespec ts10 = {0, 10000000};
        nanosleep(&ts10, NULL);
    }
    /* HIL flight recorder: every CB_WBC message, LCM-encoded, written in lockstep order
     * (deterministic, unlike the LCM log, which depends on the hub and logger). */
    if (a->run_dir != NULL) {
        char path[512];
        snprintf(path, sizeof path, "%s/%s", a->run_dir, a->restart ? "wbc.2.rec" : "wbc.rec");
        if (cb_rec_start(&g_fw.rec, path) != CB_OK) {
            fprintf(stderr, "cb_wbc_fw: cannot write %s\n", path);
            return 2;
        }
    }
    if (a->record_golden && wbc_fw_golden_start(a->run_dir) != CB_OK) {
        fprintf(stderr, "cb_wbc_fw: --record-golden: cannot record into %s\n", a->run_dir);
        return 2;
    }
    return 0;
}

/* A scripted overrun in progress at the start of a tick. @return 1: this tick is missed. */
static int overrun_pending(loop_t *L, int64_t now_us, int *late)
{
    if (L->overrun_busy <= 0) {
        return 0;
    }
    ++L->overrun_late; /* the late tick is still running */
    if (--L->overrun_busy != 0) {
        L->n_missed++;
        return 1;
    }
    for (int b = 0; b < g_fw.held_n; ++b) { /* the late tick finishes: its commands */
        cb_can_port_send(&g_fw.port[b], &g_fw.held[b], now_us);
    }
    g_fw.held_n = 0;
    /* the WBC sees its own overrun when the late tick ends (its clock): latency from the
     * missed deadline (one period after the tick started) */
    char text[96];
    snprintf(text, sizeof text,
             "tick of t=%.3f s finished %d ticks late (%d missed): commands late",
             (now_us - (int64_t)L->overrun_late * CB_WBC_PERIOD_US) * 1e-6, L->overrun_late,
             L->overrun_late - 1);
    wbc_board_fault(&g_fw.b, now_us, CB_WBC_FAULT_WBC_OVERRUN, -1, "wbc firmware",
                    CB_WBC_REACTION_NONE, (L->overrun_late - 1) * CB_WBC_PERIOD_US, L->overrun_late,
                    text);
    L->overrun_late = 0;
    *late = 1;
    return 0;
}

/* Ticks of a plan's wbc_overrun starting now (0: none). */
static int overrun_starting(loop_t *L, int64_t now_us)
{
    int ticks = 0;
    for (int i = 0; i < g_fw.plan.n && i < 32; ++i) {
        const cb_fault_t *f = &g_fw.plan.f[i];
        if (f->kind == CB_FAULT_WBC_OVERRUN && !(L->overrun_done & (1u << i)) &&
            now_us >= f->t0_us && now_us < f->t1_us) {
            L->overrun_done |= 1u << i;
            ticks = (int)lround(f->p[0]);
        }
    }
    return ticks;
}

/* --restart, first tick: the plan's wbc_die is the death this WBC replaces (the plan holds
 * only that one, cb_fault_plan.c check_restarts), and overruns that started before now
 * happened to the WBC that died: neither is injected again. */
static void retire_past_faults(loop_t *L, int64_t now_us)
{
    for (int i = 0; i < g_fw.plan.n; ++i) {
        cb_fault_t *f = &g_fw.plan.f[i];
        if (f->kind == CB_FAULT_WBC_DIE) {
            f->t1_us = f->t0_us; /* an empty window: never active */
        }
        if (f->kind == CB_FAULT_WBC_OVERRUN && f->t0_us < now_us && i < 32) {
            L->overrun_done |= 1u << i;
        }
    }
    fprintf(stderr,
            "cb_wbc_fw: t=%.4f s restarted: wbc_die retired, the operator timeline's past "
            "commands replayed at the first command tick\n",
            now_us * 1e-6);
}

/* --restart: 1 once the controller has run on a state from every board (the GCOMP / BALANCE
 * checks read its support hull and CoM). */
static int restart_state_known(const wbc_board_t *b)
{
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        if (b->joint[j].t_us < 0) {
            return 0;
        }
    }
    return b->out.status == CB_OK;
}

/* --restart: the base attitude (§II-D note 1: part of q) from the feet, flat on level ground
 * under the boards' hold: world "up" in the base frame is the soles' normal, the mean of
 * R_b(foot) e_z over both feet; roll and pitch from it, yaw 0 (the estimator's own
 * convention, wbc_est.c). The first WBC starts from a still robot and an exact first
 * accelerometer sample; a restarted one finds the robot standing on running hydraulics, whose
 * accelerometer samples scatter by up to 1-2 m/s^2: one of them as the initial gravity
 * direction put the attitude 2-3 degrees off (4-5 cm of CoM error, measured, decaying with the
 * estimator's 1 s time constant). The estimator goes on from this attitude. */
static void restart_attitude_from_feet(wbc_board_t *b)
{
    double up[3] = {0.0, 0.0, 0.0};
    for (int sl = 0; sl < CB_N_SOLES; ++sl) {
        const double *R = b->wbc.kin.R_b[cb_soles[sl].link];
        for (int i = 0; i < 3; ++i) {
            up[i] += R[3 * i + 2]; /* third column: the foot's z axis in the base frame */
        }
    }
    const double roll = atan2(up[1], up[2]);
    const double pitch = atan2(-up[0], hypot(up[1], up[2]));
    const double cr = cos(0.5 * roll), sr = sin(0.5 * roll);
    const double cp = cos(0.5 * pitch), sp = sin(0.5 * pitch);
    const double q[4] = {cr * cp, sr * cp, cr * sp, -sr * sp};
    wbc_set_attitude(&b->wbc, q); /* and the CoM-velocity filter from J ν */
    fprintf(stderr, "cb_wbc_fw: restarted: base attitude from the feet: roll %.2f pitch %.2f deg\n",
            roll * 57.29577951308232, pitch * 57.29577951308232);
}

/* The end of every tick, host-computed or PIL: telemetry, the lockstep status words, the
 * tick's timing, the acknowledgement. */
static int tick_end(cb_ls_t *ls, uint64_t tick, loop_t *L, int64_t now_us, int32_t cycle_time,
                    int64_t t_tick0)
{
    const wbc_board_t *b = &g_fw.b;
    wbc_fw_publish(now_us, L->seq++, cycle_time);
    if (L->joints_div > 0 && (L->seq - 1) % (uint32_t)L->joints_div == 0) {
        wbc_fw_publish_joints(ls, now_us, L->joints_seq++);
    }
    ls->shm->wbc_mode = (int32_t)cmd_sm_mode(&b->sm);
    /* horizontal and height apart: with the height only damped (K_PC,z = 0, Fig. 10) the
     * robot sinks a few cm, which is not a balance error */
    ls->shm->wbc_com_err_xy_m = hypot(b->out.com_w_m[0] - b->in.cmd.com_target_w_m[0],
                                      b->out.com_w_m[1] - b->in.cmd.com_target_w_m[1]);
    ls->shm->wbc_com_err_z_m = b->out.com_w_m[2] - b->in.cmd.com_target_w_m[2];
    ls->shm->wbc_height_ctrl = b->in.cmd.kp_com_z_N_m > 0.0;
    wbc_fw_timing_add(&g_fw.t_tick, wbc_fw_mono_ns() - t_tick0);
    return cb_ls_done(ls, CB_LS_ROLE_WBC, tick) != CB_OK ? 3 : 0;
}

/* One WBC tick. @return 0, or the exit code when the loop must end. */
static int tick_once(cb_ls_t *ls, uint64_t tick, loop_t *L)
{
    wbc_board_t *b = &g_fw.b;
    const int64_t now_us = ls->shm->t_us;
    int late = 0; /* the first tick after an overrun (--record-golden tick flag) */
    if (L->restart && L->seq == 0) {
        retire_past_faults(L, now_us);
    }
    if (cb_fault_active(&g_fw.plan, CB_FAULT_WBC_DIE, -1, now_us) != NULL) {
        fprintf(stderr, "cb_wbc_fw: t=%.4f s scripted fault wbc_die: SIGKILL\n", now_us * 1e-6);
        kill(getpid(), SIGKILL);
    }
    if (overrun_pending(L, now_us, &late)) {
        return cb_ls_done(ls, CB_LS_ROLE_WBC, tick) != CB_OK ? 3 : 0;
    }
    const int overrun_ticks = overrun_starting(L, now_us);
    const int64_t t_tick0 = wbc_fw_mono_ns();
    for (int k = 0; k < CB_CAN_N_BUSES; ++k) {
        cb_can_port_poll(&g_fw.port[k], now_us); /* faults: held frames due */
    }
    cb_board_wbc_sensors_t sens;
    cb_board_wbc_sample(&sens);
    wbc_board_sense(b, now_us, L->seq > 2, &sens); /* its own 3rd tick (also when restarted) */
    const int accepted0 = b->sm.n_accepted;        /* --record-golden: commands of this tick */
    if (L->seq > 0 && (!L->restart || L->replay_ok > 0)) {
        wbc_fw_commands(now_us);
    }
    wbc_board_prepare(b, now_us);
    script_task_targets(b, now_us);
    script_orient_targets(b, now_us);
    if (wbc_board_actuating(b)) {
        op_script_joint_targets(&g_fw.script, now_us, b->in.q_rad, b->traj_active, b->traj_q,
                                b->traj_dq);
    }
    const int64_t t_step0 = wbc_fw_mono_ns();
    wbc_board_control(b, now_us);
    const int64_t step_ns = wbc_fw_mono_ns() - t_step0;
    wbc_fw_timing_add(&g_fw.t_step, step_ns);
    if (L->restart && !L->replay_ok && restart_state_known(b)) {
        restart_attitude_from_feet(b); /* the next step runs on it, then the replay */
        L->replay_ok = -1;
    } else if (L->replay_ok < 0) {
        L->replay_ok = 1;
    }
    if (L->record_golden) {
        const int actuate = wbc_board_actuating(b);
        const cm_wbc_tick_t gt = {
            L->seq, (int32_t)tick, (int32_t)cmd_sm_mode(&b->sm),
            (uint16_t)(b->sm.n_accepted - accepted0),
            (uint16_t)((actuate ? CM_WBC_TICK_ACTUATING : 0u) | (late ? CM_WBC_TICK_LATE : 0u))};
        wbc_fw_golden_record(&gt);
    }
    g_fw.hold = overrun_ticks > 0; /* the frames wait for the late tick's end */
    wbc_board_actuate(b, now_us);
    if (g_fw.hold) {
        g_fw.held_n = CB_CAN_N_BUSES;
        g_fw.hold = 0;
        L->overrun_busy = overrun_ticks; /* reported when it finishes */
    }
    posbal_app_log(b, now_us);
    comest_app_log(now_us, &b->wbc, &b->out); /* issue 26: comest.csv (only when on) */
    imuchk_app_log(now_us, &b->wbc, &b->out); /* issue 21: imuchk.csv (only with "log") */
    return tick_end(ls, tick, L, now_us, (int32_t)(step_ns < INT32_MAX ? step_ns : INT32_MAX),
                    t_tick0);
}

/* One WBC tick computed by the image in QEMU (--pil, wbc_fw_pil.c): the port's inputs go to
 * it, its frames, reports and state come back; then the same telemetry as tick_once. */
static int pil_tick_once(cb_ls_t *ls, uint64_t tick, loop_t *L)
{
    const int64_t now_us = ls->shm->t_us;
    const int64_t t_tick0 = wbc_fw_mono_ns();
    for (int k = 0; k < CB_CAN_N_BUSES; ++k) {
        cb_can_port_poll(&g_fw.port[k], now_us);
    }
    const uint32_t flags = (tick > 2 * CB_WBC_DIVISOR ? CM_PIL_TICK_STARTUP_DONE : 0u) |
                           (L->seq > 0 ? CM_PIL_TICK_COMMANDS : 0u);
    uint32_t step_insn = 0;
    if (wbc_fw_pil_tick(now_us, tick, L->seq, flags, &step_insn) != 0) {
        return 3;
    }
    /* cycle_time_ns: the image's wbc_step in instructions = ns of its clock (-icount shift=0) */
    return tick_end(ls, tick, L, now_us, (int32_t)step_insn, t_tick0);
}

/* End of the run: closes everything, prints the counters. @return the exit code. */
static int shutdown_run(cb_ls_t *ls, const loop_t *L, const args_t *a, int rc)
{
    const wbc_board_t *b = &g_fw.b;
    if (a->pil != NULL) {
        wbc_fw_pil_close(a->run_dir);
    }
    fprintf(stderr, "cb_wbc_fw: nan_blocked can=%u asserts=%u missed_ticks=%u\n", b->nan_can,
            cb_assert_count(), L->n_missed);
    if (g_fw.fault_fd >= 0) {
        close(g_fw.fault_fd);
    }
    cb_can_fault_print(stderr, "cb_wbc_fw", g_fw.port, CB_CAN_N_BUSES);
    uint32_t rej = 0;
    for (int k = 0; k < CB_CAN_N_BUSES; ++k) {
        rej += b->rx[k].stats.rejected_total;
        cb_can_port_close(&g_fw.port[k]);
    }
    tlm_stop(&g_fw.tlm); /* flushes the ring first */
    /* the counts after the flush, as the emulator reads its own: read before it, a side thread
     * behind on a loaded machine (soak, load 15) left 8 messages "pushed, not published" that
     * it published a moment later, and test_live_push failed on the mismatch */
    tlm_stats_t ts;
    tlm_stats(&g_fw.tlm, &ts);
    cb_rec_stats_t rec_st = {0, 0, 0};
    if (cb_rec_stop(&g_fw.rec, &rec_st) != CB_OK || rec_st.dropped) {
        fprintf(stderr, "cb_wbc_fw: flight recorder: %u records, %u dropped, %u errors\n",
                rec_st.written, rec_st.dropped, rec_st.errors);
    }
    if (a->record_golden) {
        cb_rawrec_stats_t gs = {0, 0, 0};
        const int grc = cb_rawrec_stop(&g_fw.golden, &gs);
        if (grc != CB_OK || gs.dropped || gs.errors || gs.written != L->seq) {
            fprintf(stderr,
                    "cb_wbc_fw: ERROR: --record-golden: %u of %u ticks recorded (%u lost to a "
                    "full ring, %u write errors): %s/wbc_in.bin is incomplete\n",
                    gs.written, L->seq, gs.dropped, gs.errors, a->run_dir);
            rc = rc ? rc : 4;
        } else {
            fprintf(stderr, "cb_wbc_fw: --record-golden: %u ticks in %s/wbc_in.bin, wbc_hil.bin\n",
                    gs.written, a->run_dir);
        }
    }
    wbc_fw_timing_write(a->run_dir);
    wbc_rt_report(&g_rt); /* --realtime: the loop's histograms (nothing without it) */
    comest_app_close();
    imuchk_app_close();
    fprintf(stderr, "cb_wbc_fw: cpu_s=%.3f\n", cb_ls_cpu_s());
    fprintf(stderr,
            "cb_wbc_fw: stopped after %u cycles; LCM pushed %u dropped %u published %u; "
            "%u CAN frames rejected; commands %d accepted %d rejected\n",
            L->seq, ts.pushed, ts.dropped, ts.published, rej, b->sm.n_accepted, b->sm.n_rejected);
    /* issue 11: cmd_auth_stats() is the hook for a CB_FAULT / summary reporter */
    const cmd_auth_stats_t *as = cmd_auth_stats(&b->auth);
    fprintf(stderr,
            "cb_wbc_fw: command auth: %u authenticated, %u plain stops, %u rejected (unsigned %u, "
            "no key %u, bad signature %u, wrong nonce %u, replayed %u, stale %u), %u shed over "
            "%d/tick; range-edge probes %u, %u not as expected\n",
            as->n[CMD_AUTH_OK], as->n[CMD_AUTH_ESTOP], as->rejected, as->n[CMD_AUTH_UNSIGNED],
            as->n[CMD_AUTH_NO_KEY], as->n[CMD_AUTH_BAD_SIG], as->n[CMD_AUTH_NONCE],
            as->n[CMD_AUTH_REPLAY], as->n[CMD_AUTH_STALE], as->shed, CMD_AUTH_MAX_PER_TICK,
            g_fw.opf.edge_probes, g_fw.opf.edge_mismatch);
    cb_ls_close(ls);
    return rc;
}

int main(int argc, char **argv)
{
    args_t a;
    int rc = parse_args(argc, argv, &a);
    if (rc != 0) {
        return rc;
    }
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    /* the scenario, read once: its sections to the fault plan, the operator, the baseline */
    cb_scenario_t sc;
    char err[200];
    if (cb_scenario_open(&sc, a.scenario, err, sizeof err) != CB_OK) {
        fprintf(stderr, "cb_wbc_fw: scenario: %s\n", err);
        return 2;
    }
    rc = setup_board(&a, &sc);
    cb_scenario_close(&sc);
    if (rc != 0 || (rc = setup_io(&a)) != 0) {
        return rc;
    }
    if (a.pil != NULL && (rc = wbc_fw_pil_open(a.pil)) != 0) {
        tlm_stop(&g_fw.tlm);
        return rc;
    }
    cb_ls_t ls;
    if (cb_ls_attach(&ls, a.shm, CB_LS_ROLE_WBC, 10000) != CB_OK) {
        fprintf(stderr, "cb_wbc_fw: cannot attach to lockstep %s\n", a.shm);
        tlm_stop(&g_fw.tlm);
        return 3;
    }
    g_fw.ls = &ls;
    fprintf(stderr, "cb_wbc_fw: WBC at %d Hz, LCM %s, lockstep %s, %d scripted commands\n",
            1000000 / CB_WBC_PERIOD_US, tlm_default_url(), a.shm, g_fw.script.n_cmds);
    loop_t L;
    memset(&L, 0, sizeof L);
    L.joints_div = 10;
    L.record_golden = a.record_golden;
    L.restart = a.restart;
    const char *jd = getenv("CB_JOINTS_DIVISOR");
    if (jd != NULL && *jd) {
        char *end = NULL;
        long v = strtol(jd, &end, 10);
        if (*end != '\0' || v < 0 || v > 100000) {
            fprintf(stderr, "cb_wbc_fw: CB_JOINTS_DIVISOR: expected 0 (off) .. 100000, got '%s'\n",
                    jd);
            return 2;
        }
        L.joints_div = (int)v;
    }
    if (a.realtime) {
        wbc_rt_setup(&g_rt, a.rt_cpu, a.rt_prio);
    }
    while (!s_stop && rc == 0) {
        uint64_t tick;
        if (a.realtime) {
            wbc_rt_sleep(&g_rt, &s_stop); /* own clock: to the absolute deadline */
        }
        cb_status_t st = cb_ls_wait_go(&ls, CB_LS_ROLE_WBC, &tick, 60000);
        if (st == CB_ERR_STATE) {
            break;
        }
        if (st != CB_OK) {
            fprintf(stderr, "cb_wbc_fw: emulator silent for 10 s, stopping\n");
            rc = 3;
            break;
        }
        if (a.realtime) {
            wbc_rt_inputs(&g_rt);
        }
        rc = a.pil != NULL ? pil_tick_once(&ls, tick, &L) : tick_once(&ls, tick, &L);
        if (a.realtime) {
            wbc_rt_done(&g_rt);
        }
    }
    return shutdown_run(&ls, &L, &a, rc);
}
