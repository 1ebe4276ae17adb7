/* cb_wbc_fw's implementation of the WBC board's I/O (firmware/port/cb_board_wbc.h) on the HIL
 * target, and the operator command sources (wbc_fw.h). */
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "apps/wbc_fw.h"
#include "command/cmd_auth.h"

wbc_fw_t g_fw = {.fault_fd = -1};

/* the board's report values are the LCM ones (cblcm.fault) */
_Static_assert(CB_WBC_FAULT_BOARD_SILENT == CBLCM_FAULT_KIND_BOARD_SILENT &&
                   CB_WBC_FAULT_BOARD_FAULT == CBLCM_FAULT_KIND_BOARD_FAULT &&
                   CB_WBC_FAULT_BOARD_RECOVERED == CBLCM_FAULT_KIND_BOARD_RECOVERED &&
                   CB_WBC_FAULT_WBC_OVERRUN == CBLCM_FAULT_KIND_WBC_OVERRUN &&
                   CB_WBC_FAULT_SUPPLY_LOW == CBLCM_FAULT_KIND_SUPPLY_LOW &&
                   CB_WBC_FAULT_SUPPLY_OK == CBLCM_FAULT_KIND_SUPPLY_OK &&
                   CB_WBC_FAULT_NAN_CAN == CBLCM_FAULT_KIND_NAN_CAN &&
                   CB_WBC_FAULT_ASSERT == CBLCM_FAULT_KIND_ASSERT &&
                   CB_WBC_FAULT_CMD_REJECTED == CBLCM_FAULT_KIND_CMD_REJECTED &&
                   CB_WBC_FAULT_TOO_MANY_FAULTS == CBLCM_FAULT_KIND_TOO_MANY_FAULTS &&
                   CB_WBC_FAULT_WBC_STEP_FAILED == CBLCM_FAULT_KIND_WBC_STEP_FAILED &&
                   CB_WBC_FAULT_PROTECTIVE_STOP == CBLCM_FAULT_KIND_PROTECTIVE_STOP &&
                   CB_WBC_FAULT_IMU == CBLCM_FAULT_KIND_IMU_FAULT,
               "fault kinds = cblcm.fault KIND_*");
_Static_assert(CB_WBC_REACTION_NONE == CBLCM_FAULT_REACTION_NONE &&
                   CB_WBC_REACTION_JOINT_INACTIVE == CBLCM_FAULT_REACTION_JOINT_INACTIVE &&
                   CB_WBC_REACTION_DESCENT == CBLCM_FAULT_REACTION_DESCENT &&
                   CB_WBC_REACTION_TORQUE_SCALED == CBLCM_FAULT_REACTION_TORQUE_SCALED &&
                   CB_WBC_REACTION_SAFE_VALUE == CBLCM_FAULT_REACTION_SAFE_VALUE &&
                   CB_WBC_REACTION_REJECTED == CBLCM_FAULT_REACTION_REJECTED &&
                   CB_WBC_REACTION_JOINT_ACTIVE == CBLCM_FAULT_REACTION_JOINT_ACTIVE &&
                   CB_WBC_REACTION_HOLD == CBLCM_FAULT_REACTION_HOLD &&
                   CB_WBC_REACTION_REARMED == CBLCM_FAULT_REACTION_REARMED &&
                   CB_WBC_REACTION_KIN_ATTITUDE == CBLCM_FAULT_REACTION_KIN_ATTITUDE,
               "reactions = cblcm.fault REACTION_*");

void cb_board_wbc_sample(cb_board_wbc_sensors_t *s)
{
    const cb_ls_shm_t *w = g_fw.ls->shm;
    memcpy(s->gyro_rad_s, w->gyro_rad_s, sizeof s->gyro_rad_s);
    memcpy(s->accel_m_s2, w->accel_m_s2, sizeof s->accel_m_s2);
    s->supply_Pa = w->supply_Pa;
    memcpy(s->sole_force_N, w->sole_ft_force_N, sizeof s->sole_force_N);
    memcpy(s->sole_moment_Nm, w->sole_ft_moment_Nm, sizeof s->sole_moment_Nm);
}

int cb_board_wbc_can_recv(int bus, cb_can_frame_t *f, int64_t *t_us)
{
    return cb_can_port_recv(&g_fw.port[bus], f, t_us);
}

void cb_board_wbc_can_send(int bus, const cb_can_frame_t *f, int64_t now_us)
{
    if (g_fw.hold) { /* a scripted overrun: the frames go out when the late tick ends */
        g_fw.held[bus] = *f;
    } else {
        cb_can_port_send(&g_fw.port[bus], f, now_us);
    }
}

static const char *const s_reaction_names[] = {
    "none",          "joint_inactive", "descent",  "board_safe_damp", "valve_null",
    "torque_scaled", "safe_value",     "continue", "rejected",        "joint_active",
    "fault_stop",    "hold",           "rearmed",  "kin_attitude"};
static const char *const s_kind_names[] = {
    "?",           "board_silent", "board_fault",     "board_recovered", "peer_dead",
    "wbc_overrun", "supply_low",   "supply_ok",       "nan_valve",       "nan_can",
    "assert",      "cmd_rejected", "too_many_faults", "wbc_step_failed", "protective_stop",
    "imu_fault"};

/** One detection: CB_FAULT, stderr, DIR/faults_wbc.jsonl (one write(2) each, so a SIGKILL
 *  loses none of them). */
void cb_board_wbc_fault(const cb_board_wbc_fault_t *f)
{
    char text[96]; /* = cblcm.fault.text */
    wbc_board_fault_text(f, text, sizeof text);
    static cblcm_fault m;
    memset(&m, 0, sizeof m);
    m.t_us = f->t_us;
    m.seq = f->seq;
    m.source = CBLCM_FAULT_SOURCE_WBC;
    m.kind = (int16_t)f->kind;
    m.target = (int16_t)f->target;
    m.reaction = (int8_t)f->reaction;
    m.mode = (int8_t)f->mode;
    m.latency_us = f->latency_us;
    m.detail = f->detail;
    snprintf((char *)m.target_name, sizeof m.target_name, "%s", f->target_name);
    snprintf((char *)m.text, sizeof m.text, "%s", text);
    tlm_push(&g_fw.tlm, TLM_FAULT, &m);
    const int kind = f->kind, reaction = f->reaction;
    const char *kn = kind >= 0 && kind < (int)(sizeof s_kind_names / sizeof s_kind_names[0])
                         ? s_kind_names[kind]
                         : "?";
    const char *rn =
        reaction >= 0 && reaction < (int)(sizeof s_reaction_names / sizeof s_reaction_names[0])
            ? s_reaction_names[reaction]
            : "?";
    fprintf(stderr, "cb_wbc_fw: t=%.4f s FAULT %s %s -> %s (%s)\n", f->t_us * 1e-6, kn,
            f->target_name, rn, text);
    if (g_fw.fault_fd >= 0) {
        char line[512], lat[32];
        if (f->latency_us >= 0) {
            snprintf(lat, sizeof lat, "%.3f", f->latency_us * 1e-3);
        } else {
            snprintf(lat, sizeof lat, "null");
        }
        const int n = snprintf(line, sizeof line,
                               "{\"t_s\": %.6f, \"source\": \"wbc\", \"kind\": \"%s\", "
                               "\"target\": \"%s\", \"reaction\": \"%s\", \"latency_ms\": "
                               "%s, \"detail\": %d, \"mode\": \"%s\", \"text\": \"%s\"}\n",
                               f->t_us * 1e-6, kn, f->target_name, rn, lat, (int)f->detail,
                               cmd_mode_name(f->mode), text);
        if (n > 0 && write(g_fw.fault_fd, line,
                           (size_t)(n < (int)sizeof line ? n : (int)sizeof line - 1)) < 0) {
            g_fw.fault_fd = -1;
        }
    }
}

/* Accepted-command log lines (issue 21: a stream of 4 commands per tick is ~1 GB/h of log):
 * every mode change, the first 50, then at most one per second of simulated time with the
 * count of lines left out. */
static int log_accepted(const cmd_result_t *r, int64_t t_us)
{
    static int64_t last_us = INT64_MIN;
    static uint32_t n_lines, n_quiet;
    if (r->mode_before != r->mode_after || n_lines < 50 || t_us - last_us >= 1000000) {
        n_lines++;
        last_us = t_us;
        const uint32_t q = n_quiet;
        n_quiet = 0;
        return q == 0 ? 1 : (int)(q + 1u);
    }
    n_quiet++;
    return 0;
}

int wbc_fw_handle(const cb_command_t *c, int64_t t_us)
{
    wbc_board_t *b = &g_fw.b;
    cmd_result_t r;
    const int verdict = wbc_board_command(b, c, t_us, &r);
    op_faults_observe(&g_fw.opf, c, &r); /* issue 11: replay source, range-edge expectations */
    if (wbc_fw_ack(c->seq, verdict, &r, t_us)) {
        /* CB_FAULT too, as rate-limited as the log (detail: the cmd_auth verdict) */
        char text[96];
        snprintf(text, sizeof text, "command seq %d %s (%u rejected so far)", (int)c->seq,
                 cmd_auth_verdict_name(verdict), b->auth.st.rejected);
        wbc_board_fault(b, t_us, CB_WBC_FAULT_CMD_REJECTED, -1, "operator",
                        CB_WBC_REACTION_REJECTED, -1, verdict, text);
    }
    return verdict;
}

int wbc_fw_ack(int32_t seq, int verdict, const cmd_result_t *rp, int64_t t_us)
{
    const wbc_board_t *b = &g_fw.b;
    const cmd_result_t r = *rp;
    if (cmd_auth_passes(verdict)) {
        tlm_push_result(&g_fw.tlm, &r, t_us);
        const int lg = log_accepted(&r, t_us);
        if (lg == 1) {
            fprintf(stderr, "cb_wbc_fw: t=%.3f s command seq %d: %s\n", t_us * 1e-6, (int)seq,
                    r.text);
        } else if (lg > 1) {
            fprintf(stderr, "cb_wbc_fw: t=%.3f s command seq %d: %s (%d lines left out)\n",
                    t_us * 1e-6, (int)seq, r.text, lg - 1);
        }
        return 0;
    }
    const uint32_t n = b->auth.st.rejected; /* a flood must not flood the log nor the acks */
    /* acks: always for a command whose MAC holds (stale, replayed, other boot: the operator
     * needs them to re-stamp); for junk (unsigned, bad MAC) the first 64, then 1 per 1000 */
    const int junk =
        verdict == CMD_AUTH_UNSIGNED || verdict == CMD_AUTH_BAD_SIG || verdict == CMD_AUTH_NO_KEY;
    const uint32_t nj = b->auth.st.n[CMD_AUTH_UNSIGNED] + b->auth.st.n[CMD_AUTH_BAD_SIG] +
                        b->auth.st.n[CMD_AUTH_NO_KEY];
    if (!junk || nj <= 64 || nj % 1000 == 0) {
        tlm_push_result(&g_fw.tlm, &r, t_us);
    }
    if (n <= 20 || n % 1000 == 0) {
        fprintf(stderr, "cb_wbc_fw: t=%.3f s command seq %d: %s (%u so far)\n", t_us * 1e-6,
                (int)seq, r.text, n);
        return 1;
    }
    return 0;
}

/* An authenticated command over this tick's budget: shed, and told so (issue 21). */
void wbc_fw_shed_ack(const cb_command_t *c, int64_t now_us)
{
    wbc_board_t *b = &g_fw.b;
    cmd_result_t r;
    memset(&r, 0, sizeof r);
    r.status = CB_ERR_STATE;
    r.reason = CMD_REJ_SHED;
    r.field = CMD_F_NONE;
    r.index = -1;
    r.seq = c->seq;
    r.mode_before = r.mode_after = cmd_sm_mode(&b->sm);
    r.n_accepted = b->sm.n_accepted;
    r.n_rejected = b->sm.n_rejected + (int32_t)b->auth.st.rejected;
    snprintf(r.text, sizeof r.text, "rejected: shed: over %d commands this tick, send again",
             CMD_AUTH_MAX_PER_TICK);
    tlm_push_result(&g_fw.tlm, &r, now_us);
}

void wbc_fw_commands(int64_t now_us)
{
    wbc_board_t *b = &g_fw.b;
    cb_command_t c;
    /* scripted timeline first (deterministic), then live LCM commands */
    while (op_script_due(&g_fw.script, now_us, &b->out, &c)) {
        op_faults_sign(&g_fw.opf, &b->auth, &c); /* issue 11: signed with the run's key */
        wbc_fw_handle(&c, now_us);
    }
    /* issue 11/21: at most CMD_AUTH_MAX_PER_TICK authenticated commands from the network (and
     * the injected operator faults) per tick, and at most CMD_AUTH_MAX_VERIFY_PER_TICK
     * signature checks; a message failing its MAC uses only the latter. Beyond the budget an
     * authenticated command is shed with a CMD_REJ_SHED ack (while checks are left), the rest
     * is dropped unread; all counted as shed. The tick's first plain stop is always handled. */
    int budget = CMD_AUTH_MAX_PER_TICK, verify = CMD_AUTH_MAX_VERIFY_PER_TICK, stops = 0;
    while (op_faults_due(&g_fw.opf, now_us, budget > 0 && verify > 0 ? budget : 0, &b->auth, &b->sm,
                         &b->in, &c)) {
        verify--;
        budget -= cmd_auth_passes(wbc_fw_handle(&c, now_us));
    }
    for (int k = 0; k < TLM_QUEUE_LEN && tlm_poll_cmd(&g_fw.tlm, &c); ++k) {
        if (cmd_auth_is_plain_stop(&c) && stops == 0) {
            stops++;
            verify--;
            wbc_fw_handle(&c, now_us);
        } else if (budget > 0 && verify > 0) {
            verify--;
            budget -= cmd_auth_passes(wbc_fw_handle(&c, now_us));
        } else if (verify > 0 && !cmd_auth_is_plain_stop(&c)) {
            verify--;
            b->auth.st.shed++;
            if (cmd_auth_peek(&b->auth, &c, now_us) == CMD_AUTH_OK) {
                wbc_fw_shed_ack(&c, now_us);
            }
        } else {
            b->auth.st.shed++;
        }
    }
}
