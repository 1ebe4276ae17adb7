/* NaN/Inf guards before a CAN encode and a valve write (cb_can_guard.h). */
#include "can/cb_can_guard.h"

#include <math.h>
#include <stddef.h>

static int finite_f(float x)
{
    return isfinite(x) != 0;
}

int cb_can_guard_cmd(cb_can_cmd_t *cmd, int n_slots)
{
    if (cmd == NULL) {
        return 0;
    }
    const int max_slots = (int)(sizeof cmd->slot / sizeof cmd->slot[0]);
    n_slots = n_slots < 0 ? 0 : (n_slots > max_slots ? max_slots : n_slots);
    int n = 0;
    for (int s = 0; s < n_slots; ++s) {
        cb_can_joint_cmd_t *c = &cmd->slot[s];
        if (!finite_f(c->tau_des_Nm) || !finite_f(c->q_des_rad) || !finite_f(c->dq_des_rad_s)) {
            c->mode = CB_CAN_MODE_VELOCITY;
            c->tau_des_Nm = 0.0f;
            c->q_des_rad = 0.0f;
            c->dq_des_rad_s = 0.0f;
            n++;
        }
    }
    return n;
}

int cb_can_guard_state(cb_can_state_t *st)
{
    if (st == NULL) {
        return 0;
    }
    float *v[4] = {&st->q_rad, &st->dq_rad_s, &st->tau_Nm, &st->rod_force_N};
    int n = 0;
    for (int k = 0; k < 4; ++k) {
        if (!finite_f(*v[k])) {
            *v[k] = 0.0f;
            n++;
        }
    }
    if (n > 0) {
        st->faults |= CB_CAN_FAULT_LATCHED;
    }
    return n;
}

int cb_guard_valve_current(float *i_A)
{
    if (i_A != NULL && !finite_f(*i_A)) {
        *i_A = 0.0f;
        return 1;
    }
    return 0;
}
