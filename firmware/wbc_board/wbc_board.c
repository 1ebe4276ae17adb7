/* The portable WBC board (wbc_board.h): the supervisor around wbc_step, shared by the HIL
 * image cb_wbc_fw and the bare-metal Cortex-M7 image. */
#include "wbc_board/wbc_board.h"

#include <math.h>
#include <string.h>

#include "can/cb_can_guard.h"
#include "cb_assert.h"

cb_status_t wbc_board_init(wbc_board_t *b, const wbc_board_config_t *cfg)
{
    if (b == NULL || cfg == NULL) {
        return CB_ERR_ARG;
    }
    memset(b, 0, sizeof *b);
    b->assert_base = cb_assert_count();
    b->cfg = cfg->wbc;
    if (wbc_init(&b->wbc, &b->cfg) != CB_OK || cmd_sm_init(&b->sm, NULL, 0) != CB_OK) {
        return CB_ERR_ARG;
    }
    wbc_input_default(&b->in, &b->cfg);
    b->in.cmd.flags = cfg->cmd_flags;
    cmd_auth_init(&b->auth, cfg->key, cfg->nonce, 0);
    b->pb_enabled = cfg->posbal;
    if (posbal_init(&b->pb, &cfg->posbal_cfg) != CB_OK) {
        return CB_ERR_RANGE;
    }
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        b->joint[j].t_us = -1;
    }
    for (int bus = 0; bus < CB_CAN_N_BUSES; ++bus) {
        cb_can_rx_config_t rc;
        cb_can_rx_default_config(&rc, bus, CB_CAN_ROLE_WBC);
        cb_can_rx_init(&b->rx[bus], &rc);
    }
    b->supply_f = -1.0;
    b->tau_scale = 1.0;
    b->sp_last_t_us = -1;
    b->sp_prev_t_us = -1;
    b->pb_status = CB_ERR_STATE;
    b->hb_timeout_us = cfg->heartbeat_timeout_us > 0 ? cfg->heartbeat_timeout_us : 0;
    b->hb_last_us = -1;
    return CB_OK;
}

/* A report with its explanation still to fill in (arguments zero). */
static cb_board_wbc_fault_t event(int64_t t_us, int kind, int target, const char *target_name,
                                  int reaction, int32_t latency_us, int32_t detail,
                                  cb_wbc_msg_t msg)
{
    cb_board_wbc_fault_t f;
    memset(&f, 0, sizeof f);
    f.t_us = t_us;
    f.kind = kind;
    f.target = target;
    f.target_name = target_name;
    f.reaction = reaction;
    f.latency_us = latency_us;
    f.detail = detail;
    f.msg = msg;
    return f;
}

/* seq and mode (after the reaction), then to the port */
static void report(wbc_board_t *b, cb_board_wbc_fault_t *f)
{
    f->seq = b->fault_seq++;
    f->mode = (int)cmd_sm_mode(&b->sm);
    cb_board_wbc_fault(f);
}

void wbc_board_fault(wbc_board_t *b, int64_t t_us, int kind, int target, const char *target_name,
                     int reaction, int32_t latency_us, int32_t detail, const char *text)
{
    cb_board_wbc_fault_t f =
        event(t_us, kind, target, target_name, reaction, latency_us, detail, CB_WBC_MSG_TEXT);
    f.text = text;
    report(b, &f);
}

static void protective_stop(wbc_board_t *b, int64_t t_us, int why);

static int joint_is_essential(int j)
{
    return cb_joints[j].cls == CB_JOINT_CLASS_LEG || cb_joints[j].cls == CB_JOINT_CLASS_TORSO;
}

static void drain_buses(wbc_board_t *b, int64_t now_us)
{
    for (int bus = 0; bus < CB_CAN_N_BUSES; ++bus) {
        cb_can_frame_t f;
        int64_t t_us;
        while (cb_board_wbc_can_recv(bus, &f, &t_us) == 1) {
            cb_can_msg_t msg;
            if (cb_can_rx_process(&b->rx[bus], &f, t_us, now_us, &msg, NULL) ==
                    CB_CAN_RX_ACCEPTED &&
                msg.kind == CB_CAN_MSG_STATE) {
                b->joint[msg.joint].t_us = now_us;
                b->joint[msg.joint].st = msg.state;
                b->joint[msg.joint].rx_frames++;
            }
        }
    }
}

/* A board newly lost (silent or latched): report; an arm/neck joint leaves the WBC at once. */
static void board_lost(wbc_board_t *b, int j, int64_t now_us, int silent, int timeout_only,
                       int actuating)
{
    wbc_board_health_t *h = &b->health[j];
    const wbc_board_joint_t *r = &b->joint[j];
    const int64_t age = r->t_us < 0 ? INT64_MAX : now_us - r->t_us;
    const uint16_t fl = r->st.faults;
    const char *name = cb_joints[j].name;
    h->lost = 1;
    h->since_us = now_us;
    h->faults = fl;
    const int essential = joint_is_essential(j);
    /* an arm/neck joint leaves the WBC at once; a leg/torso one holds (confirm) */
    h->inactive = (uint8_t)!essential;
    const int reaction = !actuating  ? CB_WBC_REACTION_NONE
                         : essential ? CB_WBC_REACTION_NONE
                                     : CB_WBC_REACTION_JOINT_INACTIVE;
    if (silent) {
        /* onset: the first missing frame, one WBC period after the last one */
        const int32_t lat = r->t_us < 0 ? -1 : (int32_t)(now_us - r->t_us - CB_WBC_PERIOD_US);
        cb_board_wbc_fault_t f =
            event(now_us, CB_WBC_FAULT_BOARD_SILENT, j, name, reaction, lat, 0, CB_WBC_MSG_SILENT);
        f.i[0] = r->t_us < 0 ? -1 : age;
        f.i[1] = essential && actuating;
        report(b, &f);
    } else {
        cb_board_wbc_fault_t f =
            event(now_us, CB_WBC_FAULT_BOARD_FAULT, j, name, reaction, -1, fl, CB_WBC_MSG_LATCHED);
        f.i[0] = fl;
        f.i[1] = timeout_only;
        report(b, &f);
    }
}

/* Balance-aware DESCENT (issue 21, WBC_BOARD_LOWER_*): possible when the WBC was balancing
 * with a working step (its torques are trusted) and the baseline is not driving. */
static void start_lowering(wbc_board_t *b)
{
    b->lower = b->in.cmd.mode == WBC_MODE_BALANCE && b->out.status == CB_OK && !b->pb_enabled;
    b->lower_z0_m = b->out.com_w_m[2];
    b->lower_xy_m[0] = b->in.cmd.com_target_w_m[0];
    b->lower_xy_m[1] = b->in.cmd.com_target_w_m[1];
}

/* The CoM target of the lowering: down at WBC_BOARD_LOWER_V_M_S from the height at the start
 * to WBC_BOARD_LOWER_DROP_M below it, with its velocity as the (29) feed-forward. */
static void lowering_target(wbc_board_t *b, int64_t now_us)
{
    const double t = (double)(now_us - b->sm.mode_since_us) * 1e-6;
    const double dz = WBC_BOARD_LOWER_V_M_S * (t > 0.0 ? t : 0.0);
    const int moving = dz < WBC_BOARD_LOWER_DROP_M;
    b->in.cmd.mode = WBC_MODE_BALANCE;
    b->in.cmd.com_target_w_m[0] = b->lower_xy_m[0];
    b->in.cmd.com_target_w_m[1] = b->lower_xy_m[1];
    b->in.cmd.com_target_w_m[2] = b->lower_z0_m - (moving ? dz : WBC_BOARD_LOWER_DROP_M);
    b->in.cmd.com_vel_target_w_m_s[0] = b->in.cmd.com_vel_target_w_m_s[1] = 0.0;
    b->in.cmd.com_vel_target_w_m_s[2] = moving ? -WBC_BOARD_LOWER_V_M_S : 0.0;
    b->in.cmd.kp_com_z_N_m = WBC_BOARD_LOWER_KP_Z_N_M;
    b->in.cmd.kd_com_z_N_s_m = WBC_BOARD_LOWER_KD_Z_N_S_M;
}

/* Board health after the CAN drain: detection, P4 deactivation, descent decisions. */
static void update_health(wbc_board_t *b, int64_t now_us, int startup_done)
{
    const int actuating = cmd_mode_actuates(cmd_sm_mode(&b->sm));
    const int64_t confirm_us = (int64_t)WBC_BOARD_LEG_CONFIRM_TICKS * CB_WBC_PERIOD_US;
    int n_lost = 0;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        wbc_board_health_t *h = &b->health[j];
        const wbc_board_joint_t *r = &b->joint[j];
        h->clear_now = 0;
        if (!startup_done) {
            continue;
        }
        const int64_t age = r->t_us < 0 ? INT64_MAX : now_us - r->t_us;
        const int silent = age >= (int64_t)WBC_BOARD_STATE_TIMEOUT_TICKS * CB_WBC_PERIOD_US;
        const uint16_t fl = r->st.faults;
        const int latched = !silent && (fl & CB_CAN_FAULT_LATCHED);
        const int timeout_only =
            latched && (fl & ~(CB_CAN_FAULT_LATCHED | CB_CAN_FAULT_CMD_TIMEOUT)) == 0;
        const char *name = cb_joints[j].name;
        if ((silent || latched) && !h->lost) {
            board_lost(b, j, now_us, silent, timeout_only, actuating);
        } else if (!silent && !latched && h->lost) {
            h->lost = 0;
            h->inactive = 0;
            h->clear_tries = 0;
            cb_board_wbc_fault_t f =
                event(now_us, CB_WBC_FAULT_BOARD_RECOVERED, j, name, CB_WBC_REACTION_JOINT_ACTIVE,
                      -1, 0, CB_WBC_MSG_RECOVERED);
            report(b, &f);
        }
        if (h->lost && timeout_only && h->clear_tries < WBC_BOARD_CLEAR_TRIES &&
            (actuating || cmd_mode_damps(cmd_sm_mode(&b->sm)))) {
            h->clear_now = 1; /* its only fault is a command timeout: clear it */
            h->clear_tries++;
        }
        if (h->lost && joint_is_essential(j)) {
            /* issue 21, the loss rule by role: a lost leg/torso board leaves its cylinder
             * locked (valve null: the board's own fallback or no current at all), so the
             * joint stays in the WBC as a rigid one (q held, dq 0, wbc_board_sense) and the
             * other joints balance. Counted once lost for the confirmation time (a short gap,
             * a burst of lost frames or a board being cleared, is expected back); more than
             * WBC_BOARD_MAX_LOCKED at once -> DESCENT. Arm and neck boards never count: the
             * robot needs no arm to stand (P4, inactive above). */
            h->locked = now_us - h->since_us >= confirm_us;
            n_lost += h->locked;
        }
        if (!h->lost) {
            h->locked = 0;
        }
    }
    if (n_lost > WBC_BOARD_MAX_LOCKED && cmd_mode_actuates(cmd_sm_mode(&b->sm))) {
        if (cmd_sm_descent(&b->sm, now_us) == 1) {
            start_lowering(b);
            cb_board_wbc_fault_t f =
                event(now_us, CB_WBC_FAULT_TOO_MANY_FAULTS, -1, "boards", CB_WBC_REACTION_DESCENT,
                      -1, n_lost, CB_WBC_MSG_TOO_MANY);
            f.i[0] = n_lost;
            f.i[1] = WBC_BOARD_MAX_LOCKED;
            report(b, &f);
        }
    }
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        b->in.joint_active[j] = (uint8_t)!b->health[j].inactive;
    }
}

/* Manifold pressure sensor -> filtered value -> torque-limit scale (reported on change). */
static void update_supply(wbc_board_t *b, int64_t now_us, double p_Pa)
{
    if (!isfinite(p_Pa) || p_Pa <= 0.0) {
        return; /* no usable sample (0: a run without hydraulics): keep the last value */
    }
    const double dt = CB_WBC_PERIOD_US * 1e-6;
    b->supply_f = b->supply_f < 0.0
                      ? p_Pa
                      : b->supply_f + dt / (WBC_BOARD_SUPPLY_TAU_S + dt) * (p_Pa - b->supply_f);
    if (!b->supply_low && b->supply_f < WBC_BOARD_SUPPLY_LOW_PA) {
        b->supply_low = 1;
        cb_board_wbc_fault_t f =
            event(now_us, CB_WBC_FAULT_SUPPLY_LOW, -1, "supply", CB_WBC_REACTION_TORQUE_SCALED, -1,
                  (int32_t)(b->supply_f * 1e-3), CB_WBC_MSG_SUPPLY_LOW);
        f.d[0] = b->supply_f * 1e-6;
        f.d[1] = WBC_BOARD_SUPPLY_LOW_PA * 1e-6;
        f.d[2] = fmax(WBC_BOARD_SUPPLY_SCALE_MIN, b->supply_f / CB_SUPPLY_PA);
        report(b, &f);
    } else if (b->supply_low && b->supply_f > WBC_BOARD_SUPPLY_OK_PA) {
        b->supply_low = 0;
        cb_board_wbc_fault_t f =
            event(now_us, CB_WBC_FAULT_SUPPLY_OK, -1, "supply", CB_WBC_REACTION_NONE, -1,
                  (int32_t)(b->supply_f * 1e-3), CB_WBC_MSG_SUPPLY_OK);
        report(b, &f);
    }
    b->tau_scale = b->supply_low
                       ? fmin(1.0, fmax(WBC_BOARD_SUPPLY_SCALE_MIN, b->supply_f / CB_SUPPLY_PA))
                       : 1.0;
}

/* A failed CB_ASSERT (the first one): DESCENT, the WBC's own torques are no longer trusted. */
static void check_assert(wbc_board_t *b, int64_t now_us)
{
    if (b->assert_seen || cb_assert_count() == b->assert_base) {
        return;
    }
    b->assert_seen = 1;
    b->lower = 0; /* the WBC's torques are no longer trusted: the damped hold */
    int line = 0;
    const char *file = cb_assert_last(&line);
    const int reaction =
        cmd_sm_descent(&b->sm, now_us) == 1 ? CB_WBC_REACTION_DESCENT : CB_WBC_REACTION_NONE;
    cb_board_wbc_fault_t f = event(now_us, CB_WBC_FAULT_ASSERT, -1, "wbc firmware", reaction, -1,
                                   (int32_t)cb_assert_count(), CB_WBC_MSG_ASSERT);
    f.s[0] = file ? file : "?";
    f.i[0] = line;
    f.s[1] = cb_assert_last_expr() ? cb_assert_last_expr() : "";
    report(b, &f);
}

void wbc_board_sense(wbc_board_t *b, int64_t now_us, int startup_done,
                     const cb_board_wbc_sensors_t *s)
{
    b->sens = *s;
    drain_buses(b, now_us);
    /* joint state -> controller input; board health (silent, latched) -> P4 / DESCENT */
    update_health(b, now_us, startup_done);
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        b->in.q_rad[j] = b->joint[j].st.q_rad;
        /* a lost leg/torso board: its cylinder is locked, the joint does not move */
        b->in.dq_rad_s[j] = b->health[j].locked ? 0.0 : b->joint[j].st.dq_rad_s;
    }
    /* operator heartbeat (opt-in): none for hb_timeout_us while actuating -> protective stop */
    if (b->hb_timeout_us > 0 && !b->pstop && b->hb_last_us >= 0 && wbc_board_actuating(b) &&
        now_us - b->hb_last_us > b->hb_timeout_us) {
        protective_stop(b, now_us, WBC_PSTOP_HEARTBEAT);
    }
    for (int j = 0; j < CB_N_JOINTS; ++j) { /* load-pin torques (issue 26 estimator) */
        b->in.tau_meas_Nm[j] = b->joint[j].st.tau_Nm;
        b->in.tau_meas_valid[j] = (uint8_t)(b->joint[j].t_us >= 0 && !b->health[j].lost);
    }
    update_supply(b, now_us, s->supply_Pa);
    check_assert(b, now_us);
    memcpy(b->in.gyro_rad_s, s->gyro_rad_s, sizeof b->in.gyro_rad_s);
    memcpy(b->in.accel_m_s2, s->accel_m_s2, sizeof b->in.accel_m_s2);
}

/* Protective stop (issue 21): the mode and setpoints stay, a streamed CoM target stops where
 * it is; reported once per stop. */
static void protective_stop(wbc_board_t *b, int64_t t_us, int why)
{
    if (b->pstop) {
        return;
    }
    b->pstop = 1;
    b->pstop_why = why;
    b->pstop_since_us = t_us;
    b->n_pstop++;
    b->sp_prev_t_us = -1; /* no velocity feed-forward: the target holds */
    cb_board_wbc_fault_t f = event(t_us, CB_WBC_FAULT_PROTECTIVE_STOP, -1, "operator",
                                   CB_WBC_REACTION_HOLD, -1, why, CB_WBC_MSG_PSTOP);
    f.i[0] = why;
    f.i[1] = b->hb_last_us < 0 ? -1 : (t_us - b->hb_last_us) / 1000;
    report(b, &f);
}

/* The ack of a command the board answers itself (heartbeat, re-arm, protective stop). */
static void board_result(const wbc_board_t *b, const cb_command_t *c, int accepted,
                         cmd_reason_t reason, const char *text, cmd_result_t *r)
{
    memset(r, 0, sizeof *r);
    r->accepted = accepted;
    r->status = accepted ? CB_OK : CB_ERR_STATE;
    r->reason = reason;
    r->field = accepted ? CMD_F_NONE : CMD_F_ARM_KEY;
    r->index = -1;
    r->seq = c->seq;
    r->mode_before = r->mode_after = cmd_sm_mode(&b->sm);
    r->n_accepted = b->sm.n_accepted;
    r->n_rejected = b->sm.n_rejected + (int32_t)b->auth.st.rejected;
    size_t i = 0;
    /* text is NUL-terminated: the loop stops there (cppcheck follows a shorter literal's
     * call past its NUL) */
    // cppcheck-suppress arrayIndexOutOfBoundsCond
    for (; i < CMD_TEXT_LEN - 1 && text[i] != '\0'; ++i) {
        r->text[i] = text[i];
    }
    r->text[i] = '\0';
}

/* A step down to safety (IDLE, FAULT, DESCENT with nothing set): allowed in a protective stop
 * without re-arming (cmd_sm still checks the transition). */
static int step_down(const cb_command_t *c)
{
    return c->set_mask == 0 &&
           (c->mode == CMD_MODE_IDLE || c->mode == CMD_MODE_FAULT || c->mode == CMD_MODE_DESCENT);
}

int wbc_board_command(wbc_board_t *b, const cb_command_t *c, int64_t t_us, cmd_result_t *r)
{
    cmd_support_t sup;
    memset(&sup, 0, sizeof sup);
    for (int i = 0; i < b->cfg.n_contacts && sup.n < CB_MAX_CONTACTS; ++i) {
        if (b->in.contact_active[i] && b->out.status == CB_OK) {
            sup.xy_m[sup.n][0] = b->out.contact_w_m[i][0];
            sup.xy_m[sup.n][1] = b->out.contact_w_m[i][1];
            sup.n++;
        }
    }
    /* issue 11: authentication before the mode machine (cmd_auth.h) */
    const int verdict = cmd_auth_check(&b->auth, c, t_us, &b->sm, r);
    if (verdict == CMD_AUTH_ESTOP) { /* the keyless stop: protective, held up (issue 21) */
        protective_stop(b, t_us, WBC_PSTOP_KEYLESS);
        board_result(b, c, 1, CMD_OK,
                     "accepted: protective stop (unauthenticated stop): held up, re-arm with a "
                     "signed arm_key",
                     r);
        return verdict;
    }
    if (verdict != CMD_AUTH_OK) {
        return verdict;
    }
    b->hb_last_us = t_us; /* any authenticated command is a heartbeat */
    if (b->pstop && c->arm_key == CMD_ARM_KEY) {
        b->pstop = 0;
        cb_board_wbc_fault_t f = event(t_us, CB_WBC_FAULT_PROTECTIVE_STOP, -1, "operator",
                                       CB_WBC_REACTION_REARMED, -1, 0, CB_WBC_MSG_REARMED);
        f.i[0] = (t_us - b->pstop_since_us) / 1000;
        report(b, &f);
        if (c->mode == CMD_MODE_KEEP && c->set_mask == 0) {
            board_result(b, c, 1, CMD_OK, "accepted: re-armed (protective stop cleared)", r);
            return verdict;
        }
    }
    if (c->mode == CMD_MODE_KEEP && c->set_mask == 0) {
        board_result(b, c, 1, CMD_OK,
                     b->pstop ? "accepted: heartbeat (protective stop: re-arm with arm_key)"
                              : "accepted: heartbeat",
                     r);
        return verdict;
    }
    if (b->pstop && !step_down(c)) {
        board_result(b, c, 0, CMD_REJ_PSTOP,
                     "rejected: protective stop: re-arm first (signed, arm_key)", r);
        return verdict;
    }
    cmd_sm_handle(&b->sm, c, &sup, t_us, r);
    return verdict;
}

/* A streamed CoM target (an operator trajectory, commands every few ms) also gives the
 * velocity feed-forward of (29): the slope between the last two targets, held (first-order
 * hold of the position) until the next one or for 30 ms at most. */
static void stream_com_target(wbc_board_t *b, const double target[3], int64_t t_us)
{
    if (b->sp_last_t_us < 0 || memcmp(b->sp_last, target, sizeof b->sp_last) != 0) {
        double dt = b->sp_last_t_us < 0 ? 0.0 : (double)(t_us - b->sp_last_t_us) * 1e-6;
        for (int k = 0; k < 3; ++k) {
            b->sp_slope[k] = (dt > 0.0 && dt < 0.05) ? (target[k] - b->sp_last[k]) / dt : 0.0;
            b->sp_last[k] = target[k];
        }
        b->sp_prev_t_us = b->sp_last_t_us;
        b->sp_last_t_us = t_us;
    }
    const double age = (double)(t_us - b->sp_last_t_us) * 1e-6;
    const int streaming = b->sp_prev_t_us >= 0 && age <= 0.03;
    for (int k = 0; k < 3; ++k) {
        b->in.cmd.com_vel_target_w_m_s[k] = streaming ? b->sp_slope[k] : 0.0;
        b->in.cmd.com_target_w_m[k] = b->sp_last[k] + (streaming ? b->sp_slope[k] * age : 0.0);
    }
}

void wbc_board_prepare(wbc_board_t *b, int64_t now_us)
{
    const cmd_setpoints_t *sp = cmd_sm_setpoints(&b->sm);
    static const wbc_mode_t map[] = {WBC_MODE_IDLE, WBC_MODE_GCOMP_HUNG, WBC_MODE_GCOMP,
                                     WBC_MODE_BALANCE};
    wbc_mode_t m = map[cmd_mode_to_wbc(cmd_sm_mode(&b->sm))];
    if (cmd_mode_damps(cmd_sm_mode(&b->sm))) {
        m = WBC_MODE_GCOMP; /* DESCENT: the gravity torques (28) of the healthy joints, as a
                               fading feed-forward to the boards' damping */
    }
    if (m == WBC_MODE_BALANCE && b->in.cmd.mode != WBC_MODE_BALANCE &&
        !(sp->valid_mask & CMD_SET_COM)) {
        /* entering BALANCE with no CoM target: hold over the support centre, current height */
        b->in.cmd.com_target_w_m[0] = 0.0;
        b->in.cmd.com_target_w_m[1] = 0.0;
        b->in.cmd.com_target_w_m[2] = b->out.com_w_m[2];
    }
    b->in.cmd.mode = m;
    if (sp->valid_mask & CMD_SET_COM) {
        stream_com_target(b, sp->com_target_w, now_us);
    }
    if (sp->valid_mask & CMD_SET_GAINS) {
        b->in.cmd.kp_com_xy_N_m = sp->kp_com_N_m[0];
        b->in.cmd.kd_com_xy_N_s_m = sp->kd_com_N_s_m[0];
        b->in.cmd.kp_com_z_N_m = sp->kp_com_N_m[2];
        b->in.cmd.kd_com_z_N_s_m = sp->kd_com_N_s_m[2];
    }
    if (sp->valid_mask & CMD_SET_TASKS) {
        /* task slot t is the controller's task point t (wbc_config_t.task) */
        for (int t = 0; t < CB_MAX_TASKS; ++t) {
            wbc_task_cmd_t *tc = &b->in.cmd.task[t];
            tc->active = sp->task_link[t] >= 0 && sp->task_link[t] == b->cfg.task[t].link;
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
    for (int i = 0; i < b->cfg.n_contacts; ++i) {
        int swing = 0;
        for (int t = 0; t < CB_MAX_TASKS; ++t) {
            swing |= b->in.cmd.task[t].active && b->cfg.task[t].link == b->cfg.contact[i].link;
        }
        b->in.contact_active[i] = !swing;
    }
    /* SET_DAMPING: not wired to the controller (its damping is configuration) */
    if (!cmd_mode_damps(cmd_sm_mode(&b->sm))) {
        b->lower = 0;
    } else if (b->lower) {
        lowering_target(b, now_us); /* issue 21: DESCENT balances while it lowers */
    }
}

int wbc_board_actuating(const wbc_board_t *b)
{
    return cmd_mode_actuates(cmd_sm_mode(&b->sm));
}

void wbc_board_control(wbc_board_t *b, int64_t now_us)
{
    /* A trajectory joint keeps its column in J_S (P4 would remove it, note 7): the torque (28)
     * computes for it is the static torque holding what lies beyond it, which the board adds
     * as feed-forward to its position loop -- without the (15) damping -D q̇, which would
     * fight the commanded motion (joint_traj). */
    memcpy(b->in.joint_traj, b->traj_active, sizeof b->in.joint_traj);
    b->in.t_us = now_us + 1; /* strictly increasing from tick 0 */
    wbc_step(&b->wbc, &b->in, &b->out);
    if (b->lower && b->out.status != CB_OK) {
        b->lower = 0; /* the lowering's step failed: the damped hold from the next tick */
    }
    if (b->out.imu_fault != b->imu_fault_reported) { /* issue 21: the IMU cross-check */
        b->imu_fault_reported = b->out.imu_fault;
        const int kin = (b->out.flags & WBC_OUT_IMU_KIN) != 0;
        cb_board_wbc_fault_t f = event(now_us, CB_WBC_FAULT_IMU, -1, "imu",
                                       kin ? CB_WBC_REACTION_KIN_ATTITUDE : CB_WBC_REACTION_NONE,
                                       -1, b->out.imu_fault, CB_WBC_MSG_IMU);
        f.i[0] = b->out.imu_fault;
        f.i[1] = kin;
        memcpy(f.d, b->out.imu_resid_rad_s, sizeof b->out.imu_resid_rad_s);
        report(b, &f);
    }
    /* a WBC whose step keeps failing while actuating (its output is the safe damping) */
    b->step_fail = (b->out.status != CB_OK && wbc_board_actuating(b)) ? b->step_fail + 1 : 0;
    if (b->step_fail == WBC_BOARD_STEP_FAIL_TICKS) {
        if (cmd_sm_descent(&b->sm, now_us) == 1) {
            cb_board_wbc_fault_t f = event(
                now_us, CB_WBC_FAULT_WBC_STEP_FAILED, -1, "wbc firmware", CB_WBC_REACTION_DESCENT,
                (b->step_fail - 1) * CB_WBC_PERIOD_US, b->out.status, CB_WBC_MSG_STEP_FAILED);
            f.i[0] = b->step_fail;
            f.s[0] = cb_status_str(b->out.status);
            report(b, &f);
        }
    }
}

/* issue 14, the position-based baseline: joint references from posbal (measured q, the
 * estimator's attitude, the SENSED foot F/T wrenches); the boards go to position mode. */
static void posbal_tick(wbc_board_t *b, int actuating, int balance, int64_t t_us)
{
    b->pb_stepped = 0;
    if (!b->pb_enabled) {
        return;
    }
    if (!actuating) {
        posbal_reset(&b->pb); /* the next actuating tick holds the posture it finds */
        b->pb_have_out = 0;
        return;
    }
    posbal_input_t *in = &b->pb_in;
    in->t_us = t_us;
    memcpy(in->q_rad, b->in.q_rad, sizeof in->q_rad);
    memcpy(in->base_rpy_rad, b->out.base_rpy_w_rad, sizeof in->base_rpy_rad);
    memcpy(in->ft_force_N, b->sens.sole_force_N, sizeof in->ft_force_N);
    memcpy(in->ft_moment_Nm, b->sens.sole_moment_Nm, sizeof in->ft_moment_Nm);
    in->com_offset_m[0] = b->in.cmd.com_target_w_m[0];
    in->com_offset_m[1] = b->in.cmd.com_target_w_m[1];
    /* the stabilizer runs whenever the robot is actuated; GCOMP holds the CoM where it was
     * found (as the compliant controller's GCOMP does not move it), BALANCE takes the CoM
     * target of the command layer */
    in->balance = 1;
    in->com_hold = (uint8_t)(balance == 0);
    b->pb_status = posbal_step(&b->pb, in, &b->pb_out);
    b->pb_have_out = b->pb_have_out || b->pb_status == CB_OK;
    b->pb_stepped = 1;
}

static void posbal_slot(const wbc_board_t *b, int joint, cb_can_joint_cmd_t *slot)
{
    if (!b->pb_enabled) {
        return;
    }
    if (!b->pb_have_out) {
        slot->mode = CB_CAN_MODE_OFF; /* no reference yet: do not command a position */
        slot->tau_des_Nm = 0.0f;
        return;
    }
    slot->mode = CB_CAN_MODE_POSITION;
    slot->tau_des_Nm = 0.0f; /* pure position servo, as on [12]/[13]'s robots */
    slot->q_des_rad = (float)b->pb_out.q_des_rad[joint];
    slot->dq_des_rad_s = (float)b->pb_out.dq_des_rad_s[joint];
}

static double descent_ff(const wbc_board_t *b, int64_t now_us)
{
    const double s = (double)(now_us - b->sm.mode_since_us) * 1e-6 / WBC_BOARD_DESCENT_S;
    const double a = s >= 1.0 ? 1.0 : (s <= 0.0 ? 0.0 : s);
    return WBC_BOARD_DESCENT_FF0 + a * (WBC_BOARD_DESCENT_FF1 - WBC_BOARD_DESCENT_FF0);
}

/* The command of joint j in this tick's frame. actuate: the WBC's torques; damp (DESCENT):
 * joint-space damping (velocity mode, dq_des = 0) on every healthy board; else OFF. */
static void joint_slot(const wbc_board_t *b, int j, int actuate, int damp, int64_t now_us,
                       cb_can_joint_cmd_t *s)
{
    s->mode = actuate ? CB_CAN_MODE_TORQUE : CB_CAN_MODE_OFF;
    double tau = b->out.tau_Nm[j];
    if (b->tau_scale < 1.0) { /* low supply: limits scaled by the available pressure */
        const double lim = b->tau_scale * b->cfg.tau_limit_Nm[j];
        tau = tau > lim ? lim : (tau < -lim ? -lim : tau);
    }
    s->tau_des_Nm = actuate ? (float)tau : 0.0f;
    if (actuate && b->traj_active[j]) { /* §II-D note 7: trajectory-controlled joint */
        /* position mode on the board, the WBC's G-comp torque as feed-forward */
        s->mode = CB_CAN_MODE_POSITION;
        s->q_des_rad = (float)b->traj_q[j];
        s->dq_des_rad_s = (float)b->traj_dq[j];
    }
    if (actuate) { /* issue 14 baseline: position mode when the scenario selects it */
        posbal_slot(b, j, s);
    }
    if ((actuate && b->health[j].inactive) || (damp && !b->health[j].lost)) {
        /* an inactive joint (P4) / DESCENT: the board damps its own joint; in DESCENT with a
         * fading share of the gravity torque as feed-forward */
        s->mode = CB_CAN_MODE_VELOCITY;
        s->tau_des_Nm =
            damp && b->out.status == CB_OK ? (float)(descent_ff(b, now_us) * tau) : 0.0f;
        s->q_des_rad = 0.0f;
        s->dq_des_rad_s = 0.0f;
    }
    if (actuate && b->health[j].locked) {
        /* issue 21: a lost leg/torso joint is locked: valve null (a board that is only silent
         * may still hear us; a dead one has no current anyway), the WBC treats it as rigid */
        s->mode = CB_CAN_MODE_OFF;
        s->tau_des_Nm = 0.0f;
        s->q_des_rad = 0.0f;
        s->dq_des_rad_s = 0.0f;
    }
    if (b->health[j].clear_now) {
        s->mode = CB_CAN_MODE_CLEAR_FAULTS; /* then OFF until the next frame */
        s->tau_des_Nm = 0.0f;
        s->q_des_rad = 0.0f;
        s->dq_des_rad_s = 0.0f;
    }
}

/* One command frame per bus (the CAN schedule). */
static void send_commands(wbc_board_t *b, int actuate, int damp, int64_t now_us)
{
    for (int bus = 0; bus < CB_CAN_N_BUSES; ++bus) {
        const int n = cb_can_bus_n_joints(bus);
        cb_can_cmd_t c;
        memset(&c, 0, sizeof c);
        c.seq = b->cmd_seq[bus]++;
        for (int slot = 0; slot < n; ++slot) {
            joint_slot(b, cb_can_joint_of_slot(bus, slot), actuate, damp, now_us, &c.slot[slot]);
        }
        for (int slot = 0; slot < n; ++slot) {
            const cb_can_joint_cmd_t *sc = &c.slot[slot];
            const int j = cb_can_joint_of_slot(bus, slot);
            if (!(isfinite(sc->tau_des_Nm) && isfinite(sc->q_des_rad) &&
                  isfinite(sc->dq_des_rad_s))) {
                b->nan_can++;
                if (!b->nan_reported[j]) {
                    b->nan_reported[j] = 1;
                    cb_board_wbc_fault_t f =
                        event(now_us, CB_WBC_FAULT_NAN_CAN, j, cb_joints[j].name,
                              CB_WBC_REACTION_SAFE_VALUE, 0, 0, CB_WBC_MSG_NAN_CAN);
                    report(b, &f);
                }
            }
        }
        cb_can_guard_cmd(&c, n); /* never a NaN on the bus */
        for (int slot = 0; slot < n; ++slot) {
            b->joint[cb_can_joint_of_slot(bus, slot)].tau_sent_Nm = c.slot[slot].tau_des_Nm;
        }
        cb_can_frame_t f;
        if (cb_can_encode_cmd(bus, &c, &f) == CB_OK) {
            cb_board_wbc_can_send(bus, &f, now_us);
        }
    }
}

void wbc_board_actuate(wbc_board_t *b, int64_t now_us)
{
    /* while actuating, a failed step still sends its documented safe output (damping) */
    const int lowering = b->lower && cmd_mode_damps(cmd_sm_mode(&b->sm));
    const int actuate = wbc_board_actuating(b) || lowering;
    posbal_tick(b, actuate && b->out.status != CB_ERR_STATE,
                cmd_sm_mode(&b->sm) == CMD_MODE_BALANCE, now_us);
    /* balance-aware DESCENT: the WBC's torques (locked joints OFF, inactive ones damped) */
    send_commands(b, actuate, cmd_mode_damps(cmd_sm_mode(&b->sm)) && !lowering, now_us);
}
