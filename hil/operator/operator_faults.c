/* Operator side of CB_CMD in the WBC image: scripted-command signing and the operator faults
 * of the scenario's fault plan (operator_faults.h). Host port code, static allocation. */
#include "operator/operator_faults.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

cb_status_t op_faults_load(op_faults_t *f, const char *scenario, const uint8_t *key, char *err,
                           int err_len)
{
    static cb_fault_plan_t plan;
    memset(f, 0, sizeof *f);
    const cb_status_t st = cb_fault_plan_load(&plan, scenario, err, err_len);
    if (st != CB_OK) {
        return st;
    }
    op_faults_init(f, &plan, key);
    return CB_OK;
}

void op_faults_init(op_faults_t *f, const cb_fault_plan_t *plan, const uint8_t *key)
{
    memset(f, 0, sizeof *f);
    if (key != NULL) {
        cmd_hmac_key(&f->key, key, CMD_AUTH_KEY_LEN);
        f->have_key = 1;
    }
    f->plan = *plan;
    for (int i = 0; i < f->plan.n; ++i) {
        const cb_fault_kind_info_t *k = cb_fault_kind_info(f->plan.f[i].kind);
        if (k != NULL && k->layer == CB_FAULT_LAYER_OPERATOR) {
            f->n_ops++;
            f->next_us[i] = f->plan.f[i].t0_us;
        }
    }
}

void op_faults_sign(const op_faults_t *f, const cmd_auth_t *auth, cb_command_t *c)
{
    if (auth->have_seq && !cmd_seq_newer(c->seq, auth->last_seq)) {
        c->seq = cmd_seq_next(auth->last_seq); /* newer than CB_WBC's cmd_seq (RFC 1982) */
    }
    c->nonce = auth->nonce;
    memset(c->sig, 0, sizeof c->sig);
    if (f->have_key) {
        cmd_auth_sign(&f->key, auth->nonce, c);
    }
}

/* A valid, harmless command: KEEP + SET_DAMPING with the damping already in force (the
 * controller does not use commanded damping: wbc_board_prepare in firmware/wbc_board/wbc_board.c).
 */
static void harmless(const cmd_sm_t *sm, int64_t t_us, cb_command_t *c)
{
    memset(c, 0, sizeof *c);
    c->t_us = t_us;
    c->mode = CMD_MODE_KEEP;
    c->set_mask = CMD_SET_DAMPING;
    memcpy(c->damping_Nm_s_rad, cmd_sm_setpoints(sm)->damping_Nm_s_rad, sizeof c->damping_Nm_s_rad);
    for (int t = 0; t < CB_MAX_TASKS; ++t) {
        c->task_link[t] = -1;
    }
}

/* The setpoints in force, as one command of the given groups (what a probe must restore). The
 * gains come from the controller's command when the mode machine never set them (its defaults
 * are not the controller's). */
static void current(const cmd_sm_t *sm, const wbc_input_t *in, int32_t mask, int64_t t_us,
                    cb_command_t *c)
{
    const cmd_setpoints_t *sp = cmd_sm_setpoints(sm);
    memset(c, 0, sizeof *c);
    c->t_us = t_us;
    c->mode = CMD_MODE_KEEP;
    c->set_mask = mask;
    memcpy(c->com_target_w, sp->com_target_w, sizeof c->com_target_w);
    if (sp->valid_mask & CMD_SET_GAINS) {
        memcpy(c->kp_com_N_m, sp->kp_com_N_m, sizeof c->kp_com_N_m);
        memcpy(c->kd_com_N_s_m, sp->kd_com_N_s_m, sizeof c->kd_com_N_s_m);
    } else {
        c->kp_com_N_m[0] = c->kp_com_N_m[1] = in->cmd.kp_com_xy_N_m;
        c->kp_com_N_m[2] = in->cmd.kp_com_z_N_m;
        c->kd_com_N_s_m[0] = c->kd_com_N_s_m[1] = in->cmd.kd_com_xy_N_s_m;
        c->kd_com_N_s_m[2] = in->cmd.kd_com_z_N_s_m;
    }
    memcpy(c->kp_rot_Nm_rad, sp->kp_rot_Nm_rad, sizeof c->kp_rot_Nm_rad);
    memcpy(c->kd_rot_Nm_s_rad, sp->kd_rot_Nm_s_rad, sizeof c->kd_rot_Nm_s_rad);
    memcpy(c->damping_Nm_s_rad, sp->damping_Nm_s_rad, sizeof c->damping_Nm_s_rad);
    memcpy(c->task_link, sp->task_link, sizeof c->task_link);
    memcpy(c->task_pos_w, sp->task_pos_w, sizeof c->task_pos_w);
    memcpy(c->task_kp_N_m, sp->task_kp_N_m, sizeof c->task_kp_N_m);
    memcpy(c->task_kd_N_s_m, sp->task_kd_N_s_m, sizeof c->task_kd_N_s_m);
    memcpy(c->task_force_N, sp->task_force_N, sizeof c->task_force_N);
}

/* ---- range edge --------------------------------------------------------------------------- */

typedef struct {
    double *p; /**< element in the at-limit command */
    double beyond;
    cmd_field_t field;
} edge_elem_t;

static int queue(op_faults_t *f, const cb_command_t *c, int expect, cmd_field_t field)
{
    if (f->n_probe >= OPF_MAX_PROBES) {
        return 0;
    }
    f->probe[f->n_probe] = *c;
    f->probe_expect[f->n_probe] = (int8_t)expect;
    f->probe_field[f->n_probe] = (int8_t)field;
    f->n_probe++;
    return 1;
}

/* One at-limit command (accepted) and, for each listed element, a copy of it with that element
 * one ulp beyond its limit (rejected whole). */
static void at_and_beyond(op_faults_t *f, cb_command_t *at, edge_elem_t *e, int n)
{
    queue(f, at, 1, CMD_F_NONE);
    for (int i = 0; i < n; ++i) {
        const double keep = *e[i].p;
        *e[i].p = e[i].beyond;
        queue(f, at, 0, e[i].field);
        *e[i].p = keep;
    }
}

#define EDGE(arr, n, lo_or_hi, dir, fld)                                                           \
    do {                                                                                           \
        for (int i_ = 0; i_ < (n); ++i_) {                                                         \
            (arr)[i_] = (lo_or_hi);                                                                \
            e[ne].p = &(arr)[i_];                                                                  \
            e[ne].beyond = nextafter((lo_or_hi), (dir));                                           \
            e[ne].field = (fld);                                                                   \
            ne++;                                                                                  \
        }                                                                                          \
    } while (0)

int op_faults_build_edge_probe(op_faults_t *f, const cmd_sm_t *sm, const wbc_input_t *in,
                               int64_t now_us)
{
    const cmd_limits_t *L = &sm->lim;
    const cmd_mode_t mode = cmd_sm_mode(sm);
    const cmd_setpoints_t *sp = cmd_sm_setpoints(sm);
    f->n_probe = f->next_probe = 0;
    f->have_restore = 0;
    if (mode == CMD_MODE_FAULT) {
        return 0; /* FAULT takes no setpoint group */
    }
    static edge_elem_t e[CB_N_JOINTS + 4 * 9 + 16];
    cb_command_t c;
    for (int side = 0; side < 2; ++side) { /* 0: upper limits, 1: lower limits */
        const double inf = side == 0 ? INFINITY : -INFINITY;
        int ne = 0;
        current(sm, in, CMD_SET_GAINS, now_us, &c);
        EDGE(c.kp_com_N_m, 3, side == 0 ? L->kp_com_max_N_m : 0.0, inf, CMD_F_KP_COM);
        EDGE(c.kd_com_N_s_m, 3, side == 0 ? L->kd_com_max_N_s_m : 0.0, inf, CMD_F_KD_COM);
        EDGE(c.kp_rot_Nm_rad, 3, side == 0 ? L->kp_rot_max_Nm_rad : 0.0, inf, CMD_F_KP_ROT);
        EDGE(c.kd_rot_Nm_s_rad, 3, side == 0 ? L->kd_rot_max_Nm_s_rad : 0.0, inf, CMD_F_KD_ROT);
        at_and_beyond(f, &c, e, ne);

        ne = 0;
        current(sm, in, CMD_SET_DAMPING, now_us, &c);
        EDGE(c.damping_Nm_s_rad, CB_N_JOINTS, side == 0 ? L->damping_max_Nm_s_rad : 0.0, inf,
             CMD_F_DAMPING);
        at_and_beyond(f, &c, e, ne);

        if (mode != CMD_MODE_BALANCE) {
            continue; /* IDLE, GCOMP*: gains and damping only (cmd_sm.h) */
        }
        if (sp->valid_mask & CMD_SET_COM) {
            /* the height; |x|, |y| <= com_xy_max_m is tighter bounded by the support hull,
             * whose edge tests/command/test_cmd_sm.c covers */
            ne = 0;
            current(sm, in, CMD_SET_COM, now_us, &c);
            EDGE(&c.com_target_w[2], 1, side == 0 ? L->com_z_max_m : L->com_z_min_m, inf,
                 CMD_F_COM_TARGET);
            at_and_beyond(f, &c, e, ne);
        }
        ne = 0;
        current(sm, in, CMD_SET_TASKS, now_us, &c);
        for (int t = 0; t < CB_MAX_TASKS; ++t) {
            c.task_link[t] = (int16_t)(side == 0 ? CB_N_LINKS - 1 : 0);
            EDGE(c.task_pos_w[t], 3, side == 0 ? L->task_pos_max_m : -L->task_pos_max_m, inf,
                 CMD_F_TASK_POS);
            EDGE(&c.task_kp_N_m[t], 1, side == 0 ? L->task_kp_max_N_m : 0.0, inf, CMD_F_TASK_KP);
            EDGE(&c.task_kd_N_s_m[t], 1, side == 0 ? L->task_kd_max_N_s_m : 0.0, inf,
                 CMD_F_TASK_KD);
            EDGE(c.task_force_N[t], 3, side == 0 ? L->task_force_max_N : -L->task_force_max_N, inf,
                 CMD_F_TASK_FORCE);
        }
        at_and_beyond(f, &c, e, ne);
        /* task_link: an integer, its edges -1 (unused) and CB_N_LINKS - 1; beyond: -2, N */
        for (int t = 0; t < CB_MAX_TASKS; ++t) {
            const int16_t keep = c.task_link[t];
            c.task_link[t] = (int16_t)(side == 0 ? CB_N_LINKS : -2);
            queue(f, &c, 0, CMD_F_TASK_LINK);
            c.task_link[t] = keep;
        }
        if (side == 1) {
            for (int t = 0; t < CB_MAX_TASKS; ++t) {
                c.task_link[t] = -1; /* lower edge of the link: every slot unused */
            }
            queue(f, &c, 1, CMD_F_NONE);
        }
    }
    return f->n_probe;
}

/* ---- injection ---------------------------------------------------------------------------- */

static int hand_out(op_faults_t *f, const cb_command_t *c, cmd_auth_t *auth, cb_command_t *out,
                    int expect, int field, int is_probe)
{
    *out = *c;
    op_faults_sign(f, auth, out);
    f->pending = is_probe;
    f->pending_seq = out->seq;
    f->pending_expect = (int8_t)expect;
    f->pending_field = (int8_t)field;
    return 1;
}

int op_faults_due(op_faults_t *f, int64_t now_us, int budget, cmd_auth_t *auth, const cmd_sm_t *sm,
                  const wbc_input_t *in, cb_command_t *c)
{
    if (f->n_ops == 0) {
        return 0;
    }
    /* a range-edge restore goes out right after its at-limit command, in the same tick */
    if (f->have_restore) {
        f->have_restore = 0;
        return hand_out(f, &f->restore, auth, c, -1, CMD_F_NONE, 0);
    }
    int32_t seq_hint = auth->have_seq ? cmd_seq_next(auth->last_seq) : 1;
    for (int i = 0; i < f->plan.n; ++i) {
        const cb_fault_t *ft = &f->plan.f[i];
        if (now_us < ft->t0_us || now_us >= ft->t1_us) {
            continue;
        }
        switch (ft->kind) {
        case CB_FAULT_CMD_FLOOD: {
            const uint64_t due =
                (uint64_t)floor((double)(now_us - ft->t0_us) * ft->p[0] * 1e-6) + 1u;
            if (f->n_sent[i] >= due) {
                break;
            }
            if (budget <= 0) { /* the rest of this tick's flood is shed unread */
                auth->st.shed += (uint32_t)(due - f->n_sent[i]);
                f->injected[ft->kind] += (uint32_t)(due - f->n_sent[i]);
                f->n_sent[i] = due;
                break;
            }
            const uint64_t k = f->n_sent[i]++;
            f->injected[ft->kind]++;
            harmless(sm, now_us, c);
            c->seq = seq_hint;
            if (cb_fault_rand(ft, k) < 0.5) { /* forged: a tag nobody computed */
                c->nonce = auth->nonce;
                for (int b = 0; b < CMD_AUTH_SIG_LEN; ++b) {
                    c->sig[b] = (uint8_t)(0xA5u + 7u * (unsigned)b + (unsigned)k);
                }
                c->sig[0] |= 1u; /* never all zero */
                f->pending = 0;
                return 1;
            }
            cb_command_t h = *c;
            return hand_out(f, &h, auth, c, -1, CMD_F_NONE, 0);
        }
        case CB_FAULT_CMD_STALE:
        case CB_FAULT_CMD_REPLAY:
            if (now_us < f->next_us[i] || budget <= 0) {
                break;
            }
            f->next_us[i] = now_us + 100000; /* 10 Hz */
            if (ft->kind == CB_FAULT_CMD_REPLAY) {
                if (!f->have_last) {
                    break; /* nothing accepted yet to replay */
                }
                f->injected[ft->kind]++;
                *c = f->last_ok; /* verbatim: same seq, nonce, t_us and tag */
                f->pending = 0;
                return 1;
            }
            f->injected[ft->kind]++;
            harmless(sm, now_us - llround(ft->p[0] * 1000.0), c);
            c->seq = seq_hint;
            {
                cb_command_t h = *c;
                return hand_out(f, &h, auth, c, -1, CMD_F_NONE, 0);
            }
        case CB_FAULT_CMD_RANGE_EDGE:
            if (!f->edge_done[i]) {
                f->edge_done[i] = 1;
                f->injected[ft->kind]++;
                int n = op_faults_build_edge_probe(f, sm, in, now_us);
                fprintf(stderr,
                        "cb_wbc_fw: t=%.3f s operator fault cmd_range_edge: %d probes in "
                        "mode %s\n",
                        now_us * 1e-6, n, cmd_mode_name(cmd_sm_mode(sm)));
            }
            if (f->next_probe >= f->n_probe) {
                break;
            }
            {
                const int j = f->next_probe;
                const int expect = f->probe_expect[j];
                /* an at-limit command and its restore must be handled in the same tick */
                if (budget < (expect == 1 ? 2 : 1)) {
                    break;
                }
                f->next_probe++;
                f->edge_probes++;
                cb_command_t p = f->probe[j];
                p.t_us = now_us;
                p.seq = seq_hint;
                if (expect == 1) {
                    current(sm, in, p.set_mask, now_us, &f->restore);
                    f->restore.seq = cmd_seq_next(seq_hint);
                    f->have_restore = 1;
                }
                return hand_out(f, &p, auth, c, expect, f->probe_field[j], 1);
            }
        default: break;
        }
    }
    return 0;
}

void op_faults_observe(op_faults_t *f, const cb_command_t *c, const cmd_result_t *r)
{
    if (r->accepted && !cmd_auth_is_plain_stop(c)) {
        f->last_ok = *c;
        f->have_last = 1;
    }
    if (!f->pending || c->seq != f->pending_seq) {
        return;
    }
    f->pending = 0;
    const int ok = f->pending_expect == 1 ? r->accepted
                                          : (!r->accepted && r->reason == CMD_REJ_RANGE &&
                                             (int)r->field == f->pending_field);
    if (!ok) {
        f->edge_mismatch++;
        fprintf(stderr, "cb_wbc_fw: range-edge probe seq %d: expected %s, got: %s\n", (int)c->seq,
                f->pending_expect == 1 ? "accepted" : "rejected (out of range)", r->text);
    }
}
