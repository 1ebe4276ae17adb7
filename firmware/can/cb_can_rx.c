/**
 * @file cb_can_rx.c
 * @brief Receive validator (rules in cb_can_rx.h).
 */
#include "can/cb_can_rx.h"

#include <math.h>
#include <string.h>

#define PI_F 3.14159265f

int cb_can_rx_default_config(cb_can_rx_config_t *cfg, int bus, cb_can_role_t role)
{
    if (cfg == NULL) {
        return CB_ERR_ARG;
    }
    memset(cfg, 0, sizeof(*cfg));
    cfg->bus = bus;
    cfg->role = role;
    cfg->max_age_us = CB_CAN_DEFAULT_MAX_AGE_US;
    cfg->resync_us = CB_CAN_DEFAULT_RESYNC_US;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        const cb_joint_desc_t *jd = &cb_joints[j];
        const float bore = (float)cb_actuators[j].bore_m;
        const float fmax =
            CB_CAN_STATE_FORCE_FACTOR * (float)CB_SUPPLY_PA * PI_F * bore * bore / 4.0f;
        cb_can_joint_limits_t *c = &cfg->cmd_limits[j];
        c->q_min_rad = (float)jd->lower_rad;
        c->q_max_rad = (float)jd->upper_rad;
        c->dq_max_rad_s = (float)jd->velocity_rad_s;
        c->tau_max_Nm = (float)jd->effort_Nm;
        c->rod_force_max_N = fmax;
        cb_can_joint_limits_t *s = &cfg->state_limits[j];
        s->q_min_rad = c->q_min_rad - CB_CAN_STATE_Q_MARGIN_RAD;
        s->q_max_rad = c->q_max_rad + CB_CAN_STATE_Q_MARGIN_RAD;
        s->dq_max_rad_s = c->dq_max_rad_s * CB_CAN_STATE_DQ_FACTOR;
        s->tau_max_Nm = c->tau_max_Nm * CB_CAN_STATE_TAU_FACTOR;
        s->rod_force_max_N = fmax;
    }
    return CB_OK;
}

static int limits_ok(const cb_can_joint_limits_t *l)
{
    return isfinite(l->q_min_rad) && isfinite(l->q_max_rad) && l->q_min_rad <= l->q_max_rad &&
           l->dq_max_rad_s >= 0.0f && l->tau_max_Nm >= 0.0f && l->rod_force_max_N >= 0.0f;
}

int cb_can_rx_init(cb_can_rx_t *rx, const cb_can_rx_config_t *cfg)
{
    if (rx == NULL || cfg == NULL || cfg->bus < 0 || cfg->bus >= CB_CAN_N_BUSES ||
        (cfg->role != CB_CAN_ROLE_WBC && cfg->role != CB_CAN_ROLE_BOARD)) {
        return CB_ERR_ARG;
    }
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        if (!limits_ok(&cfg->cmd_limits[j]) || !limits_ok(&cfg->state_limits[j])) {
            return CB_ERR_ARG;
        }
    }
    memset(rx, 0, sizeof(*rx));
    rx->cfg = *cfg;
    return CB_OK;
}

static int count_reject(cb_can_rx_t *rx, const cb_can_frame_t *f, int64_t now_us, cb_can_reject_t r,
                        cb_can_reject_t *why)
{
    rx->stats.rejected[r]++;
    rx->stats.rejected_total++;
    rx->stats.last_reason = r;
    rx->stats.last_reject_id = f->can_id;
    rx->stats.last_reject_t_us = now_us;
    if (why != NULL) {
        *why = r;
    }
    return CB_ERR_FRAME;
}

static int in_range(float v, float lo, float hi)
{
    return v >= lo && v <= hi; /* false for NaN */
}

static int cmd_values_ok(const cb_can_rx_config_t *cfg, const cb_can_cmd_t *c)
{
    for (int k = 0; k < CB_CAN_SLOTS_PER_BUS; ++k) {
        const int j = cb_can_joint_of_slot(cfg->bus, k);
        if (j < 0) {
            continue;
        }
        const cb_can_joint_limits_t *l = &cfg->cmd_limits[j];
        const cb_can_joint_cmd_t *s = &c->slot[k];
        if (!in_range(s->q_des_rad, l->q_min_rad, l->q_max_rad) ||
            !in_range(s->dq_des_rad_s, -l->dq_max_rad_s, l->dq_max_rad_s) ||
            !in_range(s->tau_des_Nm, -l->tau_max_Nm, l->tau_max_Nm)) {
            return 0;
        }
    }
    return 1;
}

static int state_values_ok(const cb_can_joint_limits_t *l, const cb_can_state_t *s)
{
    return in_range(s->q_rad, l->q_min_rad, l->q_max_rad) &&
           in_range(s->dq_rad_s, -l->dq_max_rad_s, l->dq_max_rad_s) &&
           in_range(s->tau_Nm, -l->tau_max_Nm, l->tau_max_Nm) &&
           in_range(s->rod_force_N, -l->rod_force_max_N, l->rod_force_max_N);
}

int cb_can_rx_process(cb_can_rx_t *rx, const cb_can_frame_t *f, int64_t frame_t_us, int64_t now_us,
                      cb_can_msg_t *out, cb_can_reject_t *why)
{
    if (rx == NULL || f == NULL || out == NULL) {
        return CB_ERR_ARG;
    }
    const cb_can_rx_config_t *cfg = &rx->cfg;
    /* 1. classify the ID for this bus and role */
    const uint32_t id = f->can_id & CB_CAN_SFF_MASK;
    /* extended, or a standard ID with bits above its 11 bits set: not a CB ID */
    const int ext = (f->can_id & (CB_CAN_EFF_FLAG | (CB_CAN_EFF_MASK & ~CB_CAN_SFF_MASK))) != 0;
    const int is_cmd = !ext && id == cb_can_cmd_id(cfg->bus);
    int joint = -1;
    if (!ext && id >= CB_CAN_STATE_ID_BASE && id < CB_CAN_STATE_ID_BASE + CB_N_JOINTS &&
        cb_can_bus_of_joint((int)(id - CB_CAN_STATE_ID_BASE)) == cfg->bus) {
        joint = (int)(id - CB_CAN_STATE_ID_BASE);
    }
    const int consumed = cfg->role == CB_CAN_ROLE_WBC ? joint >= 0 : is_cmd;
    const int seen = cfg->role == CB_CAN_ROLE_WBC ? is_cmd : joint >= 0;
    if (!consumed) {
        if (seen && !(f->can_id & (CB_CAN_RTR_FLAG | CB_CAN_ERR_FLAG))) {
            rx->stats.ignored++;
            return CB_CAN_RX_IGNORED;
        }
        return count_reject(rx, f, now_us, CB_CAN_REJ_UNKNOWN_ID, why);
    }

    /* 2. structure (decode into a temporary) */
    cb_can_msg_t m;
    memset(&m, 0, sizeof(m));
    cb_can_reject_t r = CB_CAN_REJ_FORMAT;
    int bus_or_joint = -1;
    int rc;
    if (is_cmd) {
        rc = cb_can_decode_cmd(f, &bus_or_joint, &m.cmd, &r);
    } else {
        rc = cb_can_decode_state(f, &bus_or_joint, &m.state, &r);
    }
    /* NaN / mode range are reported after time and sequence (rule order in the header). */
    const int late_reason = rc != CB_OK && (r == CB_CAN_REJ_NAN || r == CB_CAN_REJ_RANGE);
    if (rc != CB_OK && !late_reason) {
        return count_reject(rx, f, now_us, r, why);
    }

    /* 3. age */
    /* in unsigned arithmetic: frame_t_us comes off the bus and may be anything */
    if (cfg->max_age_us > 0 && frame_t_us < now_us &&
        (uint64_t)now_us - (uint64_t)frame_t_us > (uint64_t)cfg->max_age_us) {
        return count_reject(rx, f, now_us, CB_CAN_REJ_STALE, why);
    }

    /* 4. sequence counter of this source (E2E Profile 5 counter, MaxDeltaCounter) */
    const uint8_t seq = f->data[CB_CAN_E2E_SEQ_BYTE];
    cb_can_rx_source_t *src = &rx->src[is_cmd ? 0 : cb_can_slot_of_joint(joint)];
    int restart = !src->valid || (cfg->resync_us > 0 && now_us - src->t_us > cfg->resync_us);
    uint8_t delta = 0;
    int jump = 0;
    if (!restart) {
        delta = (uint8_t)(seq - src->seq);
        if (delta == 0) {
            return count_reject(rx, f, now_us, CB_CAN_REJ_DUPLICATE, why);
        }
        if (delta > CB_CAN_E2E_MAX_DELTA) {
            /* a jump: committed only if this frame follows a pending jump frame closely (the
             * sender really restarted or a long gap); otherwise it becomes the pending one */
            const uint8_t dp = (uint8_t)(seq - src->pending_seq);
            if (src->pending && dp >= 1 && dp <= CB_CAN_E2E_MAX_DELTA) {
                restart = 1;
            } else {
                jump = 1;
            }
        }
    }

    /* 5. values */
    const int ok = !late_reason && (is_cmd ? cmd_values_ok(cfg, &m.cmd)
                                           : state_values_ok(&cfg->state_limits[joint], &m.state));
    if (jump) {
        /* remembered only when the rest of the frame is valid; never applied */
        src->pending = (uint8_t)ok;
        src->pending_seq = seq;
        return count_reject(rx, f, now_us, CB_CAN_REJ_OUT_OF_ORDER, why);
    }
    if (late_reason) {
        return count_reject(rx, f, now_us, r, why);
    }
    if (!ok) {
        return count_reject(rx, f, now_us, CB_CAN_REJ_RANGE, why);
    }

    /* whole frame valid: commit */
    if (restart) {
        rx->stats.resyncs++;
    } else {
        rx->stats.lost += (uint32_t)(delta - 1u);
    }
    src->valid = 1;
    src->pending = 0;
    src->seq = seq;
    src->t_us = now_us;
    rx->stats.accepted++;
    m.kind = is_cmd ? CB_CAN_MSG_CMD : CB_CAN_MSG_STATE;
    m.bus = cfg->bus;
    m.joint = is_cmd ? -1 : joint;
    m.t_us = frame_t_us;
    *out = m;
    return CB_CAN_RX_ACCEPTED;
}
