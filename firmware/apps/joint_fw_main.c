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
 *
 * Faults (issue 11, docs/faults.md), from the scenario's fault plan: board_dead (that board
 * stops: no state frames, valve current 0, frames ignored) and joint_fw_die (this process
 * SIGKILLs itself at t_s: the emulator notices and leaves every valve at 0 A). Guards: no
 * NaN/Inf reaches a valve (-> 0 A) or a state frame (-> 0 with the LATCHED fault bit), each
 * one counted and reported (DIR/faults_joint.jsonl, "nan_blocked" line at exit). A failed
 * CB_ASSERT stops the image from applying commands: every board's 3 ms watchdog puts it into
 * safe damping; reported the same way.
 *
 * --record-board JOINT (index or name): golden vectors for the bare-metal image (docs/mcu.md).
 * That board's inputs (wiring sample, frames delivered) and outputs per tick go into static
 * buffers in the replay format (firmware/replay/cm_replay.h), written to
 * <run-dir>/joint_<name>_in.bin and _hil.bin when the run ends (no file I/O in the loop).
 */
#include <fcntl.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "can/cb_can_frames.h"
#include "can/cb_can_guard.h"
#include "can/cb_can_rx.h"
#include "cb_assert.h"
#include "apps/joint_fw_pil.h"
#include "joint/jboard.h"
#include "port/can/cb_can_fault.h"
#include "port/cb_can_port.h"
#include "port/hil/cb_fault_plan.h"
#include "port/hil/cb_lockstep.h"
#include "replay/cm_replay.h"

static volatile sig_atomic_t s_stop;
static void on_signal(int sig)
{
    (void)sig;
    s_stop = 1;
}

/* All board state is file-scope static: static allocation, as on the boards. Each board runs
 * the same jboard logic (firmware/joint/jboard.h) as the bare-metal image (docs/mcu.md). */
static jboard_t s_board[CB_N_JOINTS];
/* --pil DIR --pil-board NAME: that board is the M4F image in QEMU (joint_fw_pil.c) */
static int s_pil_joint = -1;
static cb_can_frame_t s_pil_state;
static int s_pil_have_state;
static cb_can_port_t s_port[CB_CAN_N_BUSES];

/* ---- faults (issue 11): the plan, the guards' counters, the report file ---- */
static cb_fault_plan_t s_plan;
static uint32_t s_nan_valve, s_nan_can;
static uint8_t s_nan_reported[CB_N_JOINTS]; /* bit 0 valve, bit 1 CAN: first one reported */
static uint8_t s_dead[CB_N_JOINTS];         /* board_dead active */
static int s_fault_fd = -1;                 /* DIR/faults_joint.jsonl */
static volatile sig_atomic_t s_assert_failed;

static void on_assert(const char *file, int line, const char *expr)
{
    (void)file;
    (void)line;
    (void)expr;
    s_assert_failed = 1; /* acted on in the loop: no I/O here */
}

/* One detection line: rare events only (a NaN's first occurrence per board, an assert), one
 * write(2) each, so a SIGKILL right after loses nothing. */
static void fault_line_lat(int64_t t_us, const char *kind, const char *target, const char *reaction,
                           double latency_ms, const char *text)
{
    if (s_fault_fd < 0) {
        return;
    }
    char line[400];
    const int n = snprintf(line, sizeof line,
                           "{\"t_s\": %.6f, \"source\": \"joint_fw\", \"kind\": \"%s\", "
                           "\"target\": \"%s\", \"reaction\": \"%s\", \"latency_ms\": %.3f, "
                           "\"text\": \"%s\"}\n",
                           t_us * 1e-6, kind, target, reaction, latency_ms, text);
    if (n > 0 &&
        write(s_fault_fd, line, (size_t)(n < (int)sizeof line ? n : (int)sizeof line - 1)) < 0) {
        s_fault_fd = -1;
    }
}

static void fault_line(int64_t t_us, const char *kind, const char *target, const char *reaction,
                       const char *text)
{
    fault_line_lat(t_us, kind, target, reaction, 0.0, text);
}

/* Issue 21: a board's command watchdog (jctl cmd_timeout_us, 3 ms) firing and its end (a WBC
 * cleared the latched timeout: commands again), one line each, the first
 * CMD_LOSS_REPORT_MAX of each per board (a lossy bus may make a board time out often). The
 * latency is the age of the last command when the watchdog fired (board clock). */
#define CMD_LOSS_REPORT_MAX 16
static uint8_t s_cmd_lost[CB_N_JOINTS], s_cmd_loss_n[CB_N_JOINTS];

static void report_cmd_loss(int j, int64_t now_us, const jboard_t *b)
{
    const int lost = (b->out.faults & JCTL_FAULT_CMD_TIMEOUT) != 0;
    if (lost == s_cmd_lost[j]) {
        return;
    }
    s_cmd_lost[j] = (uint8_t)lost;
    if (s_cmd_loss_n[j] >= 2 * CMD_LOSS_REPORT_MAX) {
        return;
    }
    s_cmd_loss_n[j]++;
    if (lost) {
        static const char *const fallback[] = {"off",       "torque", "position", "velocity",
                                               "safe_damp", "null",   "hold"};
        const char *r =
            b->out.active < sizeof fallback / sizeof fallback[0] ? fallback[b->out.active] : "?";
        fault_line_lat(now_us, "cmd_timeout", cb_joints[j].name, r,
                       (double)(now_us - b->cmd.t_us) * 1e-3,
                       "no command for the watchdog time: the board's own fallback");
    } else {
        fault_line_lat(now_us, "cmd_restored", cb_joints[j].name, "commanded", 0.0,
                       "timeout cleared by a command with clear_faults");
    }
}

/* --record-board: one board's replay streams, in memory until the end of the run */
#define REC_IN_MAX (16u << 20)
#define REC_OUT_MAX (8u << 20)
static struct {
    int joint; /* -1: off */
    int on;    /* recording (starts on a state-frame tick, stops when a buffer is full) */
    int truncated;
    cm_replay_in_t in;
    cb_can_frame_t state;
    int state_sent;
    cb_status_t status;
    uint32_t in_len, out_len, ticks;
    uint8_t in_buf[REC_IN_MAX];
    uint8_t out_buf[REC_OUT_MAX];
} s_rec = {.joint = -1};

static void rec_header(uint8_t *p, const char *magic, int joint)
{
    memset(p, 0, CM_REPLAY_HDR_LEN);
    memcpy(p, magic, 8);
    const uint32_t j = (uint32_t)joint;
    memcpy(p + 8, &j, 4);
}

static void rec_tick_end(cb_status_t st)
{
    if (!s_rec.on) {
        return;
    }
    if (s_rec.in_len + CM_REPLAY_IN_MAX > REC_IN_MAX ||
        s_rec.out_len + CM_REPLAY_OUT_LEN > REC_OUT_MAX) {
        s_rec.on = 0;
        s_rec.truncated = 1;
        return;
    }
    s_rec.in_len += cm_replay_pack_in(&s_rec.in, s_rec.in_buf + s_rec.in_len);
    cm_replay_out_t o;
    cm_replay_out_fill(&o, &s_board[s_rec.joint], st, s_rec.state_sent ? &s_rec.state : NULL);
    cm_replay_pack_out(&o, s_rec.out_buf + s_rec.out_len);
    s_rec.out_len += CM_REPLAY_OUT_LEN;
    s_rec.ticks++;
}

static int rec_write(const char *dir)
{
    if (s_rec.joint < 0 || dir == NULL) {
        return 0;
    }
    const char *name = cb_joints[s_rec.joint].name;
    char path[600];
    const char *suffix[2] = {"in", "hil"};
    const uint8_t *buf[2] = {s_rec.in_buf, s_rec.out_buf};
    const uint32_t len[2] = {s_rec.in_len, s_rec.out_len};
    for (int k = 0; k < 2; ++k) {
        snprintf(path, sizeof path, "%s/joint_%s_%s.bin", dir, name, suffix[k]);
        FILE *f = fopen(path, "wb");
        if (f == NULL || fwrite(buf[k], 1, len[k], f) != len[k] || fclose(f) != 0) {
            fprintf(stderr, "cb_joint_fw: cannot write %s\n", path);
            return -1;
        }
    }
    fprintf(stderr, "cb_joint_fw: recorded board %s: %u ticks%s -> %s/joint_%s_{in,hil}.bin\n",
            name, s_rec.ticks, s_rec.truncated ? " (buffer full: truncated)" : "", dir, name);
    return 0;
}

static void drain_bus(int bus, int64_t now_us)
{
    cb_can_frame_t f;
    int64_t t_us;
    int r;
    while ((r = cb_can_port_recv(&s_port[bus], &f, &t_us)) == 1) {
        if (s_rec.on && s_board[s_rec.joint].bus == bus) {
            if (s_rec.in.n_frames < CM_REPLAY_MAX_FRAMES) {
                s_rec.in.frame[s_rec.in.n_frames] = f;
                s_rec.in.frame_t_us[s_rec.in.n_frames++] = t_us;
            } else {
                s_rec.on = 0; /* more frames in one tick than the format holds */
                s_rec.truncated = 1;
            }
        }
        if (s_assert_failed) {
            continue; /* safe state: no command is applied, the watchdogs damp */
        }
        for (int slot = 0; slot < cb_can_bus_n_joints(bus); ++slot) {
            const int j = cb_can_joint_of_slot(bus, slot);
            if (s_dead[j]) {
                continue;
            }
            if (j == s_pil_joint) {
                joint_fw_pil_frame(&f, t_us); /* to the image with this tick */
            } else {
                jboard_on_frame(&s_board[j], &f, t_us, now_us);
            }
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
        if (s_dead[j]) {
            continue; /* board_dead: no frames */
        }
        jboard_t *b = &s_board[j];
        if (j == s_pil_joint) { /* the image's own state frame (jboard_state_frame) */
            if (s_pil_have_state) {
                cb_can_port_send(&s_port[cb_can_bus_of_joint(j)], &s_pil_state, now_us);
            }
            continue;
        }
        /* jboard_state_frame's fields, through the NaN guard before the encode */
        cb_can_state_t st;
        jboard_state_fields(b, &st);
        if (cb_can_guard_state(&st) > 0) {
            s_nan_can++;
            if (!(s_nan_reported[j] & 2u)) {
                s_nan_reported[j] |= 2u;
                fault_line(now_us, "nan_can", cb_joints[j].name, "safe_value",
                           "non-finite state value sent as 0 with the LATCHED fault bit");
            }
        }
        cb_can_frame_t f;
        if (cb_can_encode_state(j, &st, &f) != CB_OK) {
            continue; /* out-of-range value: the codec refuses, the WBC sees a gap */
        }
        if (j == s_rec.joint) {
            s_rec.state = f;
            s_rec.state_sent = 1;
        }
        cb_can_port_send(&s_port[cb_can_bus_of_joint(j)], &f, now_us);
    }
}

typedef struct {
    const char *shm, *run_dir, *scenario;
    int ideal_torque;
    /* --pos-gains kp0,kd0,..,kp3,kd3: position-mode gains per actuator class (issue 14's
     * position-based baseline runs its boards stiff; default: jctl_config_default) */
    float pos_gains[8];
    int have_pos_gains;
    /* --cmd-loss damp|hold|lock (or $CB_JOINT_CMD_LOSS): the boards' own fallback when the
     * WBC's commands stop (issue 21, docs/faults.md "Losing the WBC"; -1: jctl's default) */
    int cmd_loss;
    const char *pil_dir; /* --pil DIR (with --pil-board) */
} args_t;

/* The command line. @return 0, or the exit code (2) */
static int parse_args(int argc, char **argv, args_t *a)
{
    memset(a, 0, sizeof *a);
    const char *cmd_loss_arg = getenv("CB_JOINT_CMD_LOSS");
    for (int i = 1; i < argc; ++i) {
        if (!strcmp(argv[i], "--shm") && i + 1 < argc) {
            a->shm = argv[++i];
        } else if (!strcmp(argv[i], "--ideal-torque")) {
            a->ideal_torque = 1;
        } else if (!strcmp(argv[i], "--run-dir") && i + 1 < argc) {
            a->run_dir = argv[++i];
        } else if (!strcmp(argv[i], "--record-board") && i + 1 < argc) {
            const char *v_arg = argv[++i];
            char *end;
            const long v = strtol(v_arg, &end, 10);
            s_rec.joint = *v_arg && !*end ? (int)v : -1;
            for (int j = 0; j < CB_N_JOINTS && *end; ++j) {
                s_rec.joint = strcmp(cb_joints[j].name, v_arg) ? s_rec.joint : j;
            }
            if (s_rec.joint < 0 || s_rec.joint >= CB_N_JOINTS) {
                fprintf(stderr, "cb_joint_fw: --record-board %s: no such joint\n", v_arg);
                return 2;
            }
        } else if (!strcmp(argv[i], "--pos-gains") && i + 1 < argc) {
            const char *g = argv[++i];
            char *end = NULL;
            for (int k = 0; k < 8; ++k) {
                a->pos_gains[k] = strtof(g, &end);
                if (end == g || !(a->pos_gains[k] >= 0.0f) || (k < 7 && *end != ',')) {
                    fprintf(stderr, "cb_joint_fw: --pos-gains: expected 8 numbers >= 0\n");
                    return 2;
                }
                g = end + (k < 7);
            }
            a->have_pos_gains = 1;
        } else if (!strcmp(argv[i], "--cmd-loss") && i + 1 < argc) {
            cmd_loss_arg = argv[++i];
        } else if (!strcmp(argv[i], "--pil") && i + 1 < argc) {
            a->pil_dir = argv[++i];
        } else if (!strcmp(argv[i], "--pil-board") && i + 1 < argc) {
            const char *v_arg = argv[++i];
            for (int j = 0; j < CB_N_JOINTS; ++j) {
                s_pil_joint = strcmp(cb_joints[j].name, v_arg) ? s_pil_joint : j;
            }
            if (s_pil_joint < 0) {
                fprintf(stderr, "cb_joint_fw: --pil-board %s: no such joint\n", v_arg);
                return 2;
            }
        } else if (!strcmp(argv[i], "--scenario") && i + 1 < argc) {
            a->scenario = argv[++i]; /* the boards need only its fault plan */
        } else if (!strcmp(argv[i], "--short")) {
        } else {
            fprintf(stderr, "usage: cb_joint_fw --shm /NAME [--ideal-torque]\n");
            return 2;
        }
    }
    if (a->shm == NULL || (a->pil_dir != NULL) != (s_pil_joint >= 0)) {
        fprintf(stderr, "usage: cb_joint_fw --shm /NAME [--ideal-torque] [--pil DIR --pil-board "
                        "NAME]\n");
        return 2;
    }
    a->cmd_loss = -1;
    if (cmd_loss_arg != NULL && *cmd_loss_arg) {
        a->cmd_loss = !strcmp(cmd_loss_arg, "damp")   ? JCTL_LOSS_DAMP
                      : !strcmp(cmd_loss_arg, "hold") ? JCTL_LOSS_HOLD
                      : !strcmp(cmd_loss_arg, "lock") ? JCTL_LOSS_LOCK
                                                      : -2;
        if (a->cmd_loss == -2) {
            fprintf(stderr, "cb_joint_fw: --cmd-loss %s: expected damp, hold or lock\n",
                    cmd_loss_arg);
            return 2;
        }
    }
    return 0;
}

/* jboard_init for the 34 boards (and --pos-gains, --cmd-loss). @return 0, or the exit code (2) */
static int init_boards(const args_t *a)
{
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        if (jboard_init(&s_board[j], j) != CB_OK) {
            fprintf(stderr, "cb_joint_fw: jboard_init failed for %s\n", cb_joints[j].name);
            return 2;
        }
        if (a->have_pos_gains || a->cmd_loss >= 0) {
            jctl_config_t jc;
            const int c = cb_joint_hw[j].actuator_class;
            jctl_config_default(&jc, j);
            if (a->have_pos_gains) {
                jc.pos_kp_Nm_rad = a->pos_gains[2 * (c >= 0 && c < 4 ? c : 3)];
                jc.pos_kd_Nms_rad = a->pos_gains[2 * (c >= 0 && c < 4 ? c : 3) + 1];
            }
            if (a->cmd_loss >= 0) {
                jc.cmd_loss = a->cmd_loss;
            }
            if (jctl_init(&s_board[j].ctl, j, &jc) != CB_OK) {
                fprintf(stderr, "cb_joint_fw: --pos-gains / --cmd-loss rejected for %s\n",
                        cb_joints[j].name);
                return 2;
            }
        }
    }
    return 0;
}

/* The plan's process faults of this tick (joint_fw_die, board_dead) and a failed assert. */
static void tick_faults(int64_t now_us)
{
    if (cb_fault_active(&s_plan, CB_FAULT_JOINT_FW_DIE, -1, now_us) != NULL) {
        fprintf(stderr, "cb_joint_fw: t=%.4f s scripted fault joint_fw_die: SIGKILL\n",
                now_us * 1e-6);
        kill(getpid(), SIGKILL);
    }
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        const int dead = cb_fault_active(&s_plan, CB_FAULT_BOARD_DEAD, j, now_us) != NULL;
        if (dead && !s_dead[j]) {
            fprintf(stderr, "cb_joint_fw: t=%.4f s scripted fault board_dead: %s stops\n",
                    now_us * 1e-6, cb_joints[j].name);
        }
        s_dead[j] = (uint8_t)dead;
    }
    if (s_assert_failed == 1) {
        int line = 0;
        const char *file = cb_assert_last(&line);
        char text[96];
        snprintf(text, sizeof text, "%s:%d", file ? file : "?", line);
        fprintf(stderr,
                "cb_joint_fw: t=%.4f s CB_ASSERT failed (%s %s): commands ignored, "
                "boards to safe damping\n",
                now_us * 1e-6, text, cb_assert_last_expr());
        fault_line(now_us, "assert", "joint firmware", "board_safe_damp", text);
        s_assert_failed = 2;
    }
}

/* Every live board: sensors from the wiring, jboard_step, the valve current to the wiring. */
static int s_pil_failed;
static void step_boards(cb_ls_t *ls, uint64_t tick, int64_t now_us, int ideal_torque)
{
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        const cb_wire_joint_sensor_t *w = &ls->shm->joint[j];
        const jboard_sensors_t sens = {
            .encoder_counts = w->encoder_counts,
            .rod_force_N = (float)w->rod_force_N,
            .p_a_Pa = (float)w->p_a_Pa,
            .p_b_Pa = (float)w->p_b_Pa,
            .has_pressure = w->p_a_Pa > 0.0,
        };
        if (s_dead[j]) {
            ls->shm->valve_current_A[j] = 0.0; /* board_dead: the valve driver is off */
            ls->shm->tau_ideal_Nm[j] = 0.0;
            continue;
        }
        cb_status_t jst;
        if (j == s_pil_joint) {
            s_pil_have_state = 0;
            if (joint_fw_pil_tick(&s_board[j], tick, now_us, &sens, &s_pil_state,
                                  &s_pil_have_state) != 0) {
                s_stop = 1;
                s_pil_failed = 1;
            }
            jst = CB_OK;
        } else {
            jst = jboard_step(&s_board[j], &sens, now_us, NULL);
        }
        if (j == s_rec.joint) {
            s_rec.in.t_us = now_us;
            s_rec.in.encoder_counts = sens.encoder_counts;
            s_rec.in.rod_force_N = sens.rod_force_N;
            s_rec.in.p_a_Pa = sens.p_a_Pa;
            s_rec.in.p_b_Pa = sens.p_b_Pa;
            s_rec.in.has_pressure = sens.has_pressure;
            s_rec.status = jst;
        }
        report_cmd_loss(j, now_us, &s_board[j]);
        const jctl_command_t *c = &s_board[j].cmd;
        float i_valve = s_board[j].out.valve_current_A;
        if (cb_guard_valve_current(&i_valve)) { /* never a NaN to the valve driver */
            s_nan_valve++;
            if (!(s_nan_reported[j] & 1u)) {
                s_nan_reported[j] |= 1u;
                fault_line(now_us, "nan_valve", cb_joints[j].name, "safe_value",
                           "non-finite valve current replaced by 0 A");
            }
        }
        ls->shm->valve_current_A[j] = i_valve;
        ls->shm->tau_ideal_Nm[j] =
            (ideal_torque && c->mode == JCTL_MODE_TORQUE) ? c->tau_des_Nm : 0.0;
    }
}

/* End of the run: counters, CAN ports, the recorder. @return rc, or 3 if the record failed */
static int shutdown_run(const char *run_dir, int rc)
{
    cb_can_fault_print(stderr, "cb_joint_fw", s_port, CB_CAN_N_BUSES);
    uint32_t rej = 0;
    for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
        /* every board of a bus sees the same frames: count the bus's first board */
        rej += s_board[cb_can_joint_of_slot(b, 0)].rx.stats.rejected_total;
        cb_can_port_close(&s_port[b]);
    }
    fprintf(stderr, "cb_joint_fw: cpu_s=%.3f\n", cb_ls_cpu_s());
    fprintf(stderr, "cb_joint_fw: stopped (%u CAN frames rejected)\n", rej);
    fprintf(stderr, "cb_joint_fw: nan_blocked valve=%u can=%u asserts=%u\n", s_nan_valve, s_nan_can,
            cb_assert_count());
    if (s_fault_fd >= 0) {
        close(s_fault_fd);
    }
    if (rec_write(run_dir) != 0) {
        rc = 3;
    }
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
    char err[200];
    if (cb_fault_plan_load(&s_plan, a.scenario, err, sizeof err) != CB_OK) {
        fprintf(stderr, "cb_joint_fw: scenario faults: %s\n", err);
        return 2;
    }
    cb_assert_set_handler(on_assert);
    if (a.run_dir != NULL) {
        char path[600];
        snprintf(path, sizeof path, "%s/faults_joint.jsonl", a.run_dir);
        s_fault_fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC, 0644);
    }
    if ((rc = init_boards(&a)) != 0) {
        return rc;
    }
    if (a.pil_dir != NULL &&
        (a.have_pos_gains || a.cmd_loss >= 0 || a.ideal_torque || s_rec.joint >= 0)) {
        fprintf(stderr, "cb_joint_fw: --pil: the joint image runs jctl's defaults: no "
                        "--pos-gains, --cmd-loss, --ideal-torque or --record-board with it\n");
        return 2;
    }
    if (a.pil_dir != NULL && joint_fw_pil_open(a.pil_dir, s_pil_joint) != 0) {
        return 3;
    }
    for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
        unsigned flags = b == 0 ? 0u : CB_CAN_PORT_QUIET; /* say the backend once */
        if (cb_can_port_open(&s_port[b], NULL, cb_can_bus_name(b), flags) != CB_OK ||
            cb_can_port_set_faults(&s_port[b], &s_plan, CB_CAN_FAULT_NODE_BOARDS) != CB_OK) {
            fprintf(stderr, "cb_joint_fw: cannot open CAN bus %s: %s\n", cb_can_bus_name(b),
                    s_port[b].errmsg);
            return 3;
        }
    }
    cb_ls_t ls;
    if (cb_ls_attach(&ls, a.shm, CB_LS_ROLE_JOINT, 10000) != CB_OK) {
        fprintf(stderr, "cb_joint_fw: cannot attach to lockstep %s\n", a.shm);
        return 3;
    }
    fprintf(stderr, "cb_joint_fw: %d boards on %d buses, lockstep %s%s\n", CB_N_JOINTS,
            CB_CAN_N_BUSES, a.shm, a.ideal_torque ? ", IDEAL-TORQUE debugging path" : "");
    while (!s_stop) {
        uint64_t tick;
        cb_status_t st = cb_ls_wait_go(&ls, CB_LS_ROLE_JOINT, &tick, 60000);
        if (st == CB_ERR_STATE) {
            break; /* the emulator ended the run */
        }
        if (st != CB_OK) {
            fprintf(stderr, "cb_joint_fw: emulator silent for 10 s, stopping\n");
            rc = 3;
            break;
        }
        const int64_t now_us = ls.shm->t_us;
        tick_faults(now_us);
        if (s_rec.joint >= 0 && !s_rec.on && !s_rec.truncated && tick % CB_WBC_DIVISOR == 0) {
            s_rec.on = 1; /* the replay app sends states on its ticks 0, 5, 10, ... */
            rec_header(s_rec.in_buf, CM_REPLAY_MAGIC_IN, s_rec.joint);
            rec_header(s_rec.out_buf, CM_REPLAY_MAGIC_OUT, s_rec.joint);
            s_rec.in_len = s_rec.out_len = CM_REPLAY_HDR_LEN;
        }
        memset(&s_rec.in, 0, sizeof s_rec.in);
        s_rec.state_sent = 0;
        for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
            cb_can_port_poll(&s_port[b], now_us); /* faults: held frames due, junk */
            drain_bus(b, now_us);
        }
        step_boards(&ls, tick, now_us, a.ideal_torque);
        if (s_pil_failed) {
            rc = 3;
            break;
        }
        if (tick % CB_WBC_DIVISOR == 0) {
            send_states(now_us);
        }
        rec_tick_end(s_rec.status);
        if (cb_ls_done(&ls, CB_LS_ROLE_JOINT, tick) != CB_OK) {
            rc = 3;
            break;
        }
    }
    if (a.pil_dir != NULL) {
        joint_fw_pil_close(a.run_dir);
    }
    rc = shutdown_run(a.run_dir, rc);
    cb_ls_close(&ls);
    return rc;
}
