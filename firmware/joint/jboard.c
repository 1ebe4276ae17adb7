/* One joint board's logic above the hardware (jboard.h). */
#include "jboard.h"

#include <string.h>

static jctl_mode_t mode_from_can(cb_can_mode_t m)
{
    switch (m) {
    case CB_CAN_MODE_TORQUE: return JCTL_MODE_TORQUE;
    case CB_CAN_MODE_POSITION: return JCTL_MODE_POSITION;
    case CB_CAN_MODE_VELOCITY: return JCTL_MODE_VELOCITY;
    default: return JCTL_MODE_OFF;
    }
}

cb_can_mode_t jboard_mode_to_can(uint8_t active)
{
    switch (active) {
    case JCTL_ACTIVE_TORQUE: return CB_CAN_MODE_TORQUE;
    case JCTL_ACTIVE_POSITION: return CB_CAN_MODE_POSITION;
    case JCTL_ACTIVE_VELOCITY: return CB_CAN_MODE_VELOCITY;
    default: return CB_CAN_MODE_OFF;
    }
}

uint16_t jboard_faults_to_can(uint32_t f)
{
    uint16_t c = 0;
    c |= (f & JCTL_FAULT_CMD_TIMEOUT) ? CB_CAN_FAULT_CMD_TIMEOUT : 0;
    c |= (f & JCTL_FAULT_ENCODER) ? CB_CAN_FAULT_ENCODER : 0;
    c |= (f & JCTL_FAULT_FORCE) ? CB_CAN_FAULT_FORCE_SENSOR : 0;
    c |= (f & JCTL_FAULT_PRESSURE) ? CB_CAN_FAULT_SUPPLY_PRESSURE : 0;
    c |= (f & JCTL_FAULT_CMD_INVALID) ? CB_CAN_FAULT_CMD_INVALID : 0;
    c |= (f & JCTL_FAULT_TIME) ? CB_CAN_FAULT_WATCHDOG : 0;
    c |= f ? CB_CAN_FAULT_LATCHED : 0;
    return c;
}

cb_status_t jboard_init(jboard_t *b, int joint)
{
    if (b == NULL || joint < 0 || joint >= CB_N_JOINTS) {
        return CB_ERR_ARG;
    }
    memset(b, 0, sizeof(*b));
    b->joint = joint;
    b->bus = cb_can_bus_of_joint(joint);
    b->slot = cb_can_slot_of_joint(joint);
    cb_status_t st = jctl_init(&b->ctl, joint, NULL);
    if (st != CB_OK) {
        return st;
    }
    /* 1.4 KB of limits: a static scratch, not a stack local (the M4F image's stack budget);
     * init is not reentrant, like every board's start-up */
    static cb_can_rx_config_t rc;
    if (cb_can_rx_default_config(&rc, b->bus, CB_CAN_ROLE_BOARD) != CB_OK ||
        cb_can_rx_init(&b->rx, &rc) != CB_OK) {
        return CB_ERR_ARG;
    }
    return CB_OK;
}

int jboard_on_frame(jboard_t *b, const cb_can_frame_t *f, int64_t frame_t_us, int64_t now_us)
{
    if (b == NULL || f == NULL) {
        return CB_ERR_ARG;
    }
    cb_can_msg_t msg;
    if (cb_can_rx_process(&b->rx, f, frame_t_us, now_us, &msg, NULL) != CB_CAN_RX_ACCEPTED ||
        msg.kind != CB_CAN_MSG_CMD) {
        return 0; /* rejected frames are counted by the validator, never applied */
    }
    const cb_can_joint_cmd_t *c = &msg.cmd.slot[b->slot];
    b->cmd.t_us = now_us; /* board clock: stamped on reception */
    b->cmd.clear_faults = c->mode == CB_CAN_MODE_CLEAR_FAULTS;
    b->cmd.mode = (uint8_t)mode_from_can(c->mode);
    b->cmd.tau_des_Nm = c->tau_des_Nm;
    b->cmd.q_des_rad = c->q_des_rad;
    b->cmd.dq_des_rad_s = c->dq_des_rad_s;
    return 1;
}

cb_status_t jboard_step(jboard_t *b, const jboard_sensors_t *s, int64_t now_us, jctl_output_t *out)
{
    if (b == NULL || s == NULL) {
        return CB_ERR_ARG;
    }
    const jctl_input_t in = {
        .t_us = now_us,
        .encoder_counts = s->encoder_counts,
        .rod_force_N = s->rod_force_N,
        .p_a_Pa = s->p_a_Pa,
        .p_b_Pa = s->p_b_Pa,
        .has_pressure = s->has_pressure,
        .cmd = b->cmd,
    };
    const cb_status_t st = jctl_step(&b->ctl, &in, &b->out);
    if (out != NULL) {
        *out = b->out;
    }
    return st;
}

void jboard_state_fields(jboard_t *b, cb_can_state_t *st)
{
    *st = (cb_can_state_t){
        .seq = b->state_seq++,
        .mode = jboard_mode_to_can(b->out.active),
        .faults = jboard_faults_to_can(b->out.faults),
        .q_rad = b->out.q_rad,
        .dq_rad_s = b->out.dq_rad_s,
        .tau_Nm = b->out.tau_meas_Nm,
        .rod_force_N = b->out.force_meas_N,
    };
}

int jboard_state_frame(jboard_t *b, cb_can_frame_t *f)
{
    if (b == NULL || f == NULL) {
        return CB_ERR_ARG;
    }
    cb_can_state_t st;
    jboard_state_fields(b, &st);
    return cb_can_encode_state(b->joint, &st, f);
}
