/**
 * @file fuzz_cmd_check.h
 * @brief The properties every cmd_sm_handle call must keep (firmware/command/cmd_sm.h),
 *        checked after each command by fuzz_lcm_cmd.c and fuzz_operator_script.c:
 *  - the result is consistent (accepted <=> CB_OK, reason/field in range, text terminated,
 *    mode_before/after are the machine's);
 *  - a rejected command changes nothing but the rejection counter;
 *  - an accepted one follows the transition table, arms only with the key, stores exactly
 *    the groups it set, and the accepted state has no NaN/Inf, a mode in range and every
 *    setpoint inside the limits (the CoM target inside the support hull).
 */
#ifndef FUZZ_CMD_CHECK_H
#define FUZZ_CMD_CHECK_H

#include "command/cmd_sm.h"
#include "fuzz_common.h"

/** Support polygons the harnesses pick from: none, the two feet of the standing robot
 *  (8 sole corners, m), a degenerate (collinear) one, one with a NaN point. */
static inline const cmd_support_t *fz_support(unsigned which)
{
    static cmd_support_t s[3];
    static int init;
    if (!init) {
        const double feet[8][2] = {{0.15, -0.05}, {0.15, -0.17}, {-0.08, -0.05}, {-0.08, -0.17},
                                   {0.15, 0.17},  {0.15, 0.05},  {-0.08, 0.17},  {-0.08, 0.05}};
        memset(s, 0, sizeof s);
        for (int i = 0; i < 8 && i < CB_MAX_CONTACTS; ++i) {
            s[0].xy_m[i][0] = feet[i][0];
            s[0].xy_m[i][1] = feet[i][1];
            s[1].xy_m[i][0] = 0.01 * i;
            s[1].xy_m[i][1] = 0.02 * i;
            s[2].xy_m[i][0] = feet[i][0];
            s[2].xy_m[i][1] = i == 3 ? NAN : feet[i][1];
        }
        s[0].n = s[1].n = s[2].n = 8 < CB_MAX_CONTACTS ? 8 : CB_MAX_CONTACTS;
        init = 1;
    }
    return (which & 3u) == 0 ? NULL : &s[(which & 3u) - 1u];
}

static inline void fz_all_finite(const double *x, int n, const char *what)
{
    for (int i = 0; i < n; ++i) {
        FUZZ_CHECK(isfinite(x[i]), "accepted state: %s[%d] = %g", what, i, x[i]);
    }
}

static inline void fz_all_in(const double *x, int n, double lo, double hi, const char *what)
{
    for (int i = 0; i < n; ++i) {
        FUZZ_CHECK(x[i] >= lo && x[i] <= hi, "accepted state: %s[%d] = %g outside [%g, %g]", what,
                   i, x[i], lo, hi);
    }
}

#define FZ_SAME(a, b, field)                                                                       \
    FUZZ_CHECK(memcmp(&(a)->field, &(b)->field, sizeof(a)->field) == 0,                            \
               "rejected command changed " #field)

/** cmd_sm_handle(sm, c, sup, now) with every property checked. Returns out->accepted. */
static inline int fz_cmd_apply(cmd_sm_t *sm, const cb_command_t *c, const cmd_support_t *sup,
                               int64_t now_us, cmd_result_t *out)
{
    cmd_sm_t b;
    memcpy(&b, sm, sizeof b);
    memset(out, 0x5A, sizeof *out);
    const int st = cmd_sm_handle(sm, c, sup, now_us, out);
    const cmd_setpoints_t *sp = &sm->sp, *sp0 = &b.sp;
    const cmd_limits_t *L = &sm->lim;
    FUZZ_CHECK(st == out->status && (out->accepted == 0 || out->accepted == 1) &&
                   out->accepted == (st == CB_OK),
               "status %d accepted %d", st, out->accepted);
    FUZZ_CHECK(memchr(out->text, '\0', sizeof out->text) != NULL, "ack text not terminated");
    FUZZ_CHECK((unsigned)out->reason < CMD_REASON_COUNT && out->field >= CMD_F_NONE &&
                   out->field < CMD_FIELD_COUNT && out->seq == c->seq,
               "reason %d field %d", out->reason, out->field);
    FUZZ_CHECK(out->mode_before == b.mode && out->mode_after == sm->mode, "mode echo");
    FUZZ_CHECK(sm->mode >= CMD_MODE_IDLE && sm->mode <= CMD_MODE_FAULT, "mode %d", sm->mode);
    FZ_SAME(sm, &b, lim);
    if (!out->accepted) {
        FUZZ_CHECK(out->reason != CMD_OK && out->applied_mask == 0, "rejected with reason OK");
        FUZZ_CHECK(sm->n_rejected == b.n_rejected + 1 && sm->n_accepted == b.n_accepted,
                   "counters");
        FUZZ_CHECK(sm->mode == b.mode && sm->mode_since_us == b.mode_since_us &&
                       sm->have_seq == b.have_seq && sm->last_seq == b.last_seq,
                   "rejected command changed the mode machine");
        FZ_SAME(sp, sp0, valid_mask);
        FZ_SAME(sp, sp0, com_target_w);
        FZ_SAME(sp, sp0, kp_com_N_m);
        FZ_SAME(sp, sp0, kd_com_N_s_m);
        FZ_SAME(sp, sp0, kp_rot_Nm_rad);
        FZ_SAME(sp, sp0, kd_rot_Nm_s_rad);
        FZ_SAME(sp, sp0, damping_Nm_s_rad);
        FZ_SAME(sp, sp0, task_link);
        FZ_SAME(sp, sp0, task_pos_w);
        FZ_SAME(sp, sp0, task_kp_N_m);
        FZ_SAME(sp, sp0, task_kd_N_s_m);
        FZ_SAME(sp, sp0, task_force_N);
        return 0;
    }
    FUZZ_CHECK(out->reason == CMD_OK && sm->n_accepted == b.n_accepted + 1 &&
                   sm->n_rejected == b.n_rejected,
               "counters");
    FUZZ_CHECK(cmd_transition_allowed(b.mode, sm->mode), "transition %d -> %d", b.mode, sm->mode);
    if (!cmd_mode_actuates(b.mode) && cmd_mode_actuates(sm->mode)) {
        FUZZ_CHECK(c->arm_key == CMD_ARM_KEY, "actuation started without the arm key");
    }
    if (sm->mode == CMD_MODE_GCOMP || sm->mode == CMD_MODE_BALANCE) {
        FUZZ_CHECK(
            b.mode == sm->mode ||
                (sup != NULL && cmd_point_in_support(sup, 0, 0, 0, L->hull_min_area_m2) >= 0),
            "GCOMP/BALANCE entered without support");
    }
    /* the accepted state: no NaN anywhere, every group inside its limits */
    fz_all_finite(sp->com_target_w, 3, "com_target_w");
    fz_all_finite(sp->kp_com_N_m, 3, "kp_com");
    fz_all_finite(sp->kd_com_N_s_m, 3, "kd_com");
    fz_all_finite(sp->kp_rot_Nm_rad, 3, "kp_rot");
    fz_all_finite(sp->kd_rot_Nm_s_rad, 3, "kd_rot");
    fz_all_finite(sp->damping_Nm_s_rad, CB_N_JOINTS, "damping");
    fz_all_finite(&sp->task_pos_w[0][0], 3 * CB_MAX_TASKS, "task_pos");
    fz_all_finite(sp->task_kp_N_m, CB_MAX_TASKS, "task_kp");
    fz_all_finite(sp->task_kd_N_s_m, CB_MAX_TASKS, "task_kd");
    fz_all_finite(&sp->task_force_N[0][0], 3 * CB_MAX_TASKS, "task_force");
    fz_all_in(sp->kp_com_N_m, 3, 0.0, L->kp_com_max_N_m, "kp_com");
    fz_all_in(sp->kd_com_N_s_m, 3, 0.0, L->kd_com_max_N_s_m, "kd_com");
    fz_all_in(sp->kp_rot_Nm_rad, 3, 0.0, L->kp_rot_max_Nm_rad, "kp_rot");
    fz_all_in(sp->kd_rot_Nm_s_rad, 3, 0.0, L->kd_rot_max_Nm_s_rad, "kd_rot");
    fz_all_in(sp->damping_Nm_s_rad, CB_N_JOINTS, 0.0, L->damping_max_Nm_s_rad, "damping");
    FUZZ_CHECK(!(sp->valid_mask & ~CMD_SET_ALL), "valid_mask 0x%x", (unsigned)sp->valid_mask);
    if (sp->valid_mask & CMD_SET_COM) {
        fz_all_in(sp->com_target_w, 2, -L->com_xy_max_m, L->com_xy_max_m, "com_target_w");
        fz_all_in(sp->com_target_w + 2, 1, L->com_z_min_m, L->com_z_max_m, "com_target_w z");
        FUZZ_CHECK(cmd_mode_actuates(sm->mode), "CoM target kept outside actuation");
    }
    if (c->set_mask & CMD_SET_COM) {
        FUZZ_CHECK(memcmp(sp->com_target_w, c->com_target_w, sizeof sp->com_target_w) == 0,
                   "CoM target not stored as sent");
        FUZZ_CHECK(sup != NULL && cmd_point_in_support(sup, c->com_target_w[0], c->com_target_w[1],
                                                       L->hull_margin_m, L->hull_min_area_m2) == 1,
                   "CoM target accepted outside the support hull");
    }
    for (int j = 0; j < CB_MAX_TASKS; ++j) {
        FUZZ_CHECK(sp->task_link[j] >= -1 && sp->task_link[j] < CB_N_LINKS, "task_link[%d] = %d", j,
                   sp->task_link[j]);
        if (sp->task_link[j] >= 0) {
            fz_all_in(sp->task_pos_w[j], 3, -L->task_pos_max_m, L->task_pos_max_m, "task_pos");
            fz_all_in(&sp->task_kp_N_m[j], 1, 0.0, L->task_kp_max_N_m, "task_kp");
            fz_all_in(&sp->task_kd_N_s_m[j], 1, 0.0, L->task_kd_max_N_s_m, "task_kd");
            fz_all_in(sp->task_force_N[j], 3, -L->task_force_max_N, L->task_force_max_N,
                      "task_force");
        }
    }
    if (c->set_mask & CMD_SET_GAINS) {
        FUZZ_CHECK(
            memcmp(sp->kp_com_N_m, c->kp_com_N_m, sizeof sp->kp_com_N_m) == 0 &&
                memcmp(sp->kd_rot_Nm_s_rad, c->kd_rot_Nm_s_rad, sizeof sp->kd_rot_Nm_s_rad) == 0,
            "gains not stored as sent");
    }
    if (c->set_mask & CMD_SET_DAMPING) {
        FUZZ_CHECK(memcmp(sp->damping_Nm_s_rad, c->damping_Nm_s_rad, sizeof sp->damping_Nm_s_rad) ==
                       0,
                   "damping not stored as sent");
    }
    return 1;
}

#endif /* FUZZ_CMD_CHECK_H */
