/* Whole-body compliant balance controller (paper §II-III). See wbc.h and docs/wbc.md. */
#include "wbc.h"

#include <math.h>
#include <string.h>

#include "wbc_dist.h"

#define TWO_PI 6.283185307179586

void wbc_config_default(wbc_config_t *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    cfg->n_contacts = CB_N_CONTACTS;
    for (int i = 0; i < CB_N_CONTACTS; ++i) {
        cfg->contact[i].link = cb_contacts[i].link;
        memcpy(cfg->contact[i].p_local_m, cb_contacts[i].pos_m, sizeof cfg->contact[i].p_local_m);
        cfg->contact_sole[i] = -1;
        for (int s = 0; s < CB_N_SOLES; ++s) {
            if (cb_soles[s].link == cb_contacts[i].link) {
                cfg->contact_sole[i] = s;
            }
        }
    }
    static const int task_frames[4] = {CB_F_R_HAND_POINT, CB_F_L_HAND_POINT, CB_F_R_SOLE_CENTER,
                                       CB_F_L_SOLE_CENTER};
    for (int t = 0; t < CB_MAX_TASKS && t < 4; ++t) {
        cfg->task[t].link = cb_frames[task_frames[t]].link;
        memcpy(cfg->task[t].p_local_m, cb_frames[task_frames[t]].pos_m, sizeof(double) * 3);
    }
    /* §III-D: (K_PC, K_DC) = (5000, 500) vertical, (100, 50) horizontal */
    cfg->kp_com_xy_N_m = 100.0;
    cfg->kd_com_xy_N_s_m = 50.0;
    cfg->kp_com_z_N_m = 5000.0;
    cfg->kd_com_z_N_s_m = 500.0;
    /* lower bound: the ground keeps at least 20 % of the weight; upper: at most 2 mg */
    cfg->fuz_min_N = -0.8 * CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2;
    cfg->fuz_max_N = 1.0 * CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2;
    cfg->cop_limit_x_m = 0.135; /* Fig. 10 */
    cfg->cop_limit_y_m = 0.15;
    cfg->hull_margin_m = 0.002;
    cfg->min_com_height_m = 0.2;
    cfg->kp_yaw_Nm_rad = 100.0;
    cfg->kd_yaw_Nm_s_rad = 10.0;
    cfg->kp_orient_Nm_rad = 200.0;
    cfg->kd_orient_Nm_s_rad = 20.0;
    cfg->orient_link = CB_L_PELVIS;
    cfg->kp_task_N_m = 300.0;
    cfg->kd_task_N_s_m = 30.0;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        double d = 2.0; /* (15), §III-D: legs 2, torso 8 */
        switch (cb_joints[j].cls) {
        case CB_JOINT_CLASS_LEG: d = 2.0; break;
        case CB_JOINT_CLASS_TORSO: d = 8.0; break;
        case CB_JOINT_CLASS_ARM: d = 1.0; break;  /* our choice: light limbs, docs/wbc.md */
        case CB_JOINT_CLASS_NECK: d = 0.5; break; /* our choice */
        }
        cfg->damping_Nm_s_rad[j] = d;
        cfg->tau_limit_Nm[j] = cb_joints[j].effort_Nm;
    }
    cfg->friction_mu = 0.8;
    cfg->est.kp_rad_s = 1.0;
    cfg->est.ki_rad_s2 = 0.05;
    cfg->est.accel_gate = 0.1;
    cfg->est.bias_max_rad_s = 0.1;
    cfg->com_vel_cutoff_hz = 30.0;
    cfg->com_vel_from_jacobian = 0;
    cfg->dt_max_s = 0.05;
}

static int task_limb_joints(int link, uint8_t out[CB_N_JOINTS])
{
    memset(out, 0, CB_N_JOINTS);
    if (link <= 0) {
        return 0;
    }
    cb_joint_class_t cls = cb_joints[link - 1].cls;
    int l = link, n = 0;
    while (l > 0 && cb_joints[l - 1].cls == cls) {
        out[l - 1] = 1;
        ++n;
        l = cb_joints[l - 1].parent_link;
    }
    return n;
}

cb_status_t wbc_init(wbc_t *self, const wbc_config_t *cfg)
{
    if (self == NULL || cfg == NULL) {
        return CB_ERR_ARG;
    }
    if (cfg->n_contacts < 0 || cfg->n_contacts > CB_MAX_CONTACTS) {
        return CB_ERR_ARG;
    }
    for (int i = 0; i < cfg->n_contacts; ++i) {
        if (cfg->contact[i].link < 0 || cfg->contact[i].link >= CB_N_LINKS ||
            cfg->contact_sole[i] < -1 || cfg->contact_sole[i] >= CB_N_SOLES) {
            return CB_ERR_ARG;
        }
    }
    for (int t = 0; t < CB_MAX_TASKS; ++t) {
        if (cfg->task[t].link < 0 || cfg->task[t].link >= CB_N_LINKS) {
            return CB_ERR_ARG;
        }
    }
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        if (!(cfg->damping_Nm_s_rad[j] >= 0.0) || !(cfg->tau_limit_Nm[j] >= 0.0) ||
            !(cfg->posture_kp_Nm_rad[j] >= 0.0)) {
            return CB_ERR_ARG;
        }
    }
    if (!(cfg->fuz_min_N <= cfg->fuz_max_N) || !(cfg->com_vel_cutoff_hz > 0.0) ||
        !(cfg->hull_margin_m >= 0.0) || !(cfg->friction_mu >= 0.0) || !(cfg->dt_max_s > 0.0) ||
        cfg->orient_link < 0 || cfg->orient_link >= CB_N_LINKS) {
        return CB_ERR_ARG;
    }
    memset(self, 0, sizeof *self);
    self->cfg = *cfg;
    wbc_est_reset(&self->est);
    for (int t = 0; t < CB_MAX_TASKS; ++t) {
        task_limb_joints(cfg->task[t].link, self->task_limb[t]);
    }
    return CB_OK;
}

void wbc_input_default(wbc_input_t *in, const wbc_config_t *cfg)
{
    memset(in, 0, sizeof *in);
    in->att_quat_wb[0] = 1.0;
    in->accel_m_s2[2] = CB_GRAVITY_M_S2;
    for (int i = 0; i < CB_MAX_CONTACTS; ++i) {
        in->contact_active[i] = (uint8_t)(i < cfg->n_contacts);
    }
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        in->joint_active[j] = 1;
    }
    wbc_command_t *c = &in->cmd;
    c->mode = WBC_MODE_IDLE;
    c->com_target_w_m[2] = 0.8;
    c->kp_com_xy_N_m = cfg->kp_com_xy_N_m;
    c->kd_com_xy_N_s_m = cfg->kd_com_xy_N_s_m;
    c->kp_com_z_N_m = cfg->kp_com_z_N_m;
    c->kd_com_z_N_s_m = cfg->kd_com_z_N_s_m;
    c->kp_yaw_Nm_rad = cfg->kp_yaw_Nm_rad;
    c->kd_yaw_Nm_s_rad = cfg->kd_yaw_Nm_s_rad;
    c->kp_orient_Nm_rad = cfg->kp_orient_Nm_rad;
    c->kd_orient_Nm_s_rad = cfg->kd_orient_Nm_s_rad;
    for (int t = 0; t < CB_MAX_TASKS; ++t) {
        for (int i = 0; i < 3; ++i) {
            c->task[t].kp_N_m[i] = cfg->kp_task_N_m;
            c->task[t].kd_N_s_m[i] = cfg->kd_task_N_s_m;
        }
    }
}

/* ---- helpers ------------------------------------------------------------------------- */
static int all_finite(const double *v, int n)
{
    for (int i = 0; i < n; ++i) {
        if (!isfinite(v[i])) {
            return 0;
        }
    }
    return 1;
}

static int input_finite(const wbc_input_t *in)
{
    const wbc_command_t *c = &in->cmd;
    int ok = all_finite(in->q_rad, CB_N_JOINTS) && all_finite(in->dq_rad_s, CB_N_JOINTS) &&
             all_finite(in->gyro_rad_s, 3) && all_finite(in->accel_m_s2, 3) &&
             all_finite(c->com_target_w_m, 3) && all_finite(c->com_vel_target_w_m_s, 3) &&
             all_finite(c->com_acc_target_w_m_s2, 3) && isfinite(c->kp_com_xy_N_m) &&
             isfinite(c->kd_com_xy_N_s_m) && isfinite(c->kp_com_z_N_m) &&
             isfinite(c->kd_com_z_N_s_m) && isfinite(c->heading_target_rad) &&
             isfinite(c->kp_yaw_Nm_rad) && isfinite(c->kd_yaw_Nm_s_rad) &&
             all_finite(c->orient_target_rp_rad, 2) && isfinite(c->kp_orient_Nm_rad) &&
             isfinite(c->kd_orient_Nm_s_rad) &&
             (!(c->flags & WBC_CMD_POSTURE) || all_finite(c->q_ref_rad, CB_N_JOINTS));
    if (in->att_override) {
        ok = ok && all_finite(in->att_quat_wb, 4) && all_finite(in->att_w_b_rad_s, 3);
    }
    for (int t = 0; ok && t < CB_MAX_TASKS; ++t) {
        const wbc_task_cmd_t *k = &c->task[t];
        if (k->active) {
            ok = all_finite(k->target_w_m, 3) && all_finite(k->target_vel_w_m_s, 3) &&
                 all_finite(k->kp_N_m, 3) && all_finite(k->kd_N_s_m, 3) &&
                 all_finite(k->ff_force_w_N, 3);
        }
    }
    return ok;
}

/* Safe output: pure damping (15) on joints with a finite velocity, zero elsewhere. */
static cb_status_t safe_output(const wbc_t *self, const wbc_input_t *in, wbc_output_t *out,
                               cb_status_t st)
{
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        double t = 0.0;
        if (in != NULL && isfinite(in->dq_rad_s[j]) && in->joint_active[j]) {
            t = -self->cfg.damping_Nm_s_rad[j] * in->dq_rad_s[j];
            double lim = self->cfg.tau_limit_Nm[j];
            if (t > lim || t < -lim) {
                t = t > 0 ? lim : -lim;
                out->tau_saturated[j] = 1;
                out->flags |= WBC_OUT_TAU_SATURATED;
            }
        }
        out->tau_Nm[j] = t;
    }
    out->status = st;
    out->mode = WBC_MODE_IDLE;
    return st;
}

static void rz_mul(double psi, const double R[9], double out[9])
{
    double c = cos(psi), s = sin(psi);
    for (int k = 0; k < 3; ++k) {
        double a = R[k], b = R[3 + k];
        out[k] = c * a - s * b;
        out[3 + k] = s * a + c * b;
        out[6 + k] = R[6 + k];
    }
}

static double clampd(double v, double lo, double hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

/* Distribution of one GAF (P5, (22)-(27), (36)-(39), unilateral): inputs relative to CoM. */
typedef struct {
    int n;
    double x[CB_MAX_CONTACTS], y[CB_MAX_CONTACTS];
} contact_set_t;

static cb_status_t distribute(const contact_set_t *cs, double x_P, double y_P, const double f_P[3],
                              double T_z_com, int use_yaw, int weight_normal,
                              double f[CB_MAX_CONTACTS][3], int *redistributed)
{
    double fz[CB_MAX_CONTACTS], fx[CB_MAX_CONTACTS], fy[CB_MAX_CONTACTS];
    cb_status_t st =
        wbc_dist_normal_unilateral(cs->n, cs->x, cs->y, x_P, y_P, f_P[2], fz, redistributed);
    if (st != CB_OK) {
        return st;
    }
    /* horizontal forces only where the contact pushes ((25)-(26) over the pushing set) */
    double winv[CB_MAX_CONTACTS];
    double fzmax = 0.0;
    for (int k = 0; k < cs->n; ++k) {
        fzmax = fmax(fzmax, -fz[k]);
    }
    for (int k = 0; k < cs->n; ++k) {
        int push = -fz[k] > 1e-9 * fzmax;
        winv[k] = push ? (weight_normal ? -fz[k] / fzmax : 1.0) : 0.0;
    }
    if (use_yaw) {
        st = wbc_dist_yaw(cs->n, cs->x, cs->y, winv, x_P, y_P, f_P[0], f_P[1], T_z_com, fx, fy);
    } else {
        st = wbc_dist_horizontal(cs->n, cs->x, cs->y, winv, x_P, y_P, f_P[0], f_P[1], fx, fy);
    }
    if (st != CB_OK) {
        /* the loaded contacts cannot carry (23)-(24) by min-norm (e.g. all share one x):
         * horizontal force in proportion to the normal force satisfies (23)-(24) exactly
         * (sum x f_x = f_xP sum x f_z / f_zP = x_P f_xP); no yaw moment then */
        double fzP = 0.0;
        for (int k = 0; k < cs->n; ++k) {
            fzP += fz[k];
        }
        for (int k = 0; k < cs->n; ++k) {
            fx[k] = f_P[0] * fz[k] / fzP;
            fy[k] = f_P[1] * fz[k] / fzP;
        }
    }
    for (int k = 0; k < cs->n; ++k) {
        f[k][0] = fx[k];
        f[k][1] = fy[k];
        f[k][2] = fz[k];
    }
    return CB_OK;
}

/* Cholesky solve of the SPD system I X = B (m x m, 3 right-hand sides), in place. */
static int chol_solve3(int m, double *A, int lda, double (*B)[3])
{
    for (int j = 0; j < m; ++j) {
        double d = A[j * lda + j];
        for (int k = 0; k < j; ++k) {
            d -= A[j * lda + k] * A[j * lda + k];
        }
        if (!(d > 1e-12)) {
            return 0;
        }
        d = sqrt(d);
        A[j * lda + j] = d;
        for (int i = j + 1; i < m; ++i) {
            double s = A[i * lda + j];
            for (int k = 0; k < j; ++k) {
                s -= A[i * lda + k] * A[j * lda + k];
            }
            A[i * lda + j] = s / d;
        }
    }
    for (int c = 0; c < 3; ++c) {
        for (int i = 0; i < m; ++i) {
            double s = B[i][c];
            for (int k = 0; k < i; ++k) {
                s -= A[i * lda + k] * B[k][c];
            }
            B[i][c] = s / A[i * lda + i];
        }
        for (int i = m - 1; i >= 0; --i) {
            double s = B[i][c];
            for (int k = i + 1; k < m; ++k) {
                s -= A[k * lda + i] * B[k][c];
            }
            B[i][c] = s / A[i * lda + i];
        }
    }
    return 1;
}

/* (9): f_v = f_u + (J_P I^-1 J_P^T)^-1 M^-1 f_u, J_P the CoM->CoP Jacobian taken as the
 * normal-force weighted mean of the contact Jacobians, over the base attitude and the
 * active joints (P4). Returns 0 if singular. */
static int inertia_correction(wbc_t *self, const double R_wb[9], const wbc_input_t *in,
                              const int *cidx, int n, const double f[CB_MAX_CONTACTS][3],
                              const double f_u[3], double f_v[3])
{
    double *Ifull = self->work_H, *I = self->work_I;
    double Jc[3 * WBC_NDOF];
    double JP[3][WBC_NDOF];
    const wbc_kin_t *k = &self->kin;
    memset(JP, 0, sizeof JP);
    double fzP = 0.0;
    for (int i = 0; i < n; ++i) {
        fzP += f[i][2];
    }
    if (!(fzP < 0.0)) {
        return 0;
    }
    for (int i = 0; i < n; ++i) {
        double w = f[i][2] / fzP;
        if (w == 0.0) {
            continue;
        }
        const wbc_task_point_t *cp = &self->cfg.contact[cidx[i]];
        wbc_kin_jacobian(k, R_wb, cp->link, cp->p_local_m, 1, Jc);
        for (int r = 0; r < 3; ++r) {
            for (int c = 0; c < WBC_NDOF; ++c) {
                JP[r][c] += w * Jc[r * WBC_NDOF + c];
            }
        }
    }
    wbc_kin_inertia(k, R_wb, 1, Ifull, I); /* work_I is free until the reduction below */
    int map[WBC_NDOF], m = 0;
    for (int d = 0; d < WBC_NDOF; ++d) {
        if (d < 3 || in->joint_active[d - 3]) {
            map[m++] = d;
        }
    }
    double X[WBC_NDOF][3];
    for (int a = 0; a < m; ++a) {
        for (int b = 0; b < m; ++b) {
            I[a * m + b] = Ifull[map[a] * WBC_NDOF + map[b]];
        }
        for (int r = 0; r < 3; ++r) {
            X[a][r] = JP[r][map[a]];
        }
    }
    if (!chol_solve3(m, I, m, X)) {
        return 0;
    }
    double G[3][3];
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            double s = 0.0;
            for (int a = 0; a < m; ++a) {
                s += JP[r][map[a]] * X[a][c];
            }
            G[r][c] = s;
        }
    }
    /* solve G y = f_u / M by Cramer's rule (3x3 SPD) */
    double det = G[0][0] * (G[1][1] * G[2][2] - G[1][2] * G[2][1]) -
                 G[0][1] * (G[1][0] * G[2][2] - G[1][2] * G[2][0]) +
                 G[0][2] * (G[1][0] * G[2][1] - G[1][1] * G[2][0]);
    double tr = G[0][0] + G[1][1] + G[2][2];
    if (!(fabs(det) > 1e-12 * tr * tr * tr)) {
        return 0;
    }
    double b[3] = {f_u[0] / k->msub_kg[0], f_u[1] / k->msub_kg[0], f_u[2] / k->msub_kg[0]};
    double inv[3][3] = {
        {G[1][1] * G[2][2] - G[1][2] * G[2][1], G[0][2] * G[2][1] - G[0][1] * G[2][2],
         G[0][1] * G[1][2] - G[0][2] * G[1][1]},
        {G[1][2] * G[2][0] - G[1][0] * G[2][2], G[0][0] * G[2][2] - G[0][2] * G[2][0],
         G[0][2] * G[1][0] - G[0][0] * G[1][2]},
        {G[1][0] * G[2][1] - G[1][1] * G[2][0], G[0][1] * G[2][0] - G[0][0] * G[2][1],
         G[0][0] * G[1][1] - G[0][1] * G[1][0]}};
    for (int r = 0; r < 3; ++r) {
        f_v[r] = f_u[r] + (inv[r][0] * b[0] + inv[r][1] * b[1] + inv[r][2] * b[2]) / det;
    }
    return 1;
}

/* ---- the step ---------------------------------------------------------------------------- */
cb_status_t wbc_step(wbc_t *self, const wbc_input_t *in, wbc_output_t *out)
{
    if (out == NULL) {
        return CB_ERR_ARG;
    }
    memset(out, 0, sizeof *out);
    out->quat_wb[0] = 1.0;
    if (self == NULL || in == NULL) {
        out->status = CB_ERR_ARG;
        return CB_ERR_ARG;
    }
    const wbc_config_t *cfg = &self->cfg;
    const wbc_command_t *cmd = &in->cmd;
    memcpy(out->quat_wb, self->est.q_wb, sizeof out->quat_wb);
    memcpy(out->gyro_bias_rad_s, self->est.bias_rad_s, sizeof out->gyro_bias_rad_s);
    if (!input_finite(in)) {
        return safe_output(self, in, out, CB_ERR_NAN);
    }
    if (cmd->mode < WBC_MODE_IDLE || cmd->mode > WBC_MODE_BALANCE) {
        return safe_output(self, in, out, CB_ERR_ARG);
    }
    /* time */
    double dt = CB_WBC_DT_S;
    int restart = !self->started;
    if (self->started) {
        if (in->t_us <= self->last_t_us) {
            return safe_output(self, in, out, CB_ERR_ARG);
        }
        dt = (double)(in->t_us - self->last_t_us) * 1e-6;
        if (dt > cfg->dt_max_s) {
            restart = 1;
            dt = CB_WBC_DT_S;
            out->flags |= WBC_OUT_TIME_RESET;
            if (!in->att_override) {
                wbc_est_reset(&self->est);
            }
        }
    }
    self->started = 1;
    self->last_t_us = in->t_us;
    if (restart) {
        self->com_prev_valid = 0;
    }

    /* attitude (§II-D note 1: the base attitude is part of q) */
    if (in->att_override) {
        wbc_est_set(&self->est, in->att_quat_wb, in->att_w_b_rad_s);
        out->flags |= WBC_OUT_ATT_OVERRIDE;
    } else {
        cb_status_t est = wbc_est_update(&self->est, &cfg->est, in->gyro_rad_s, in->accel_m_s2, dt);
        if (est != CB_OK) {
            return safe_output(self, in, out, CB_ERR_STATE);
        }
        if (!self->est.accel_used) {
            out->flags |= WBC_OUT_EST_NO_ACCEL;
        }
    }
    memcpy(out->quat_wb, self->est.q_wb, sizeof out->quat_wb);
    memcpy(out->gyro_bias_rad_s, self->est.bias_rad_s, sizeof out->gyro_bias_rad_s);
    double R_est[9], R_wb[9];
    wbc_quat_to_R(self->est.q_wb, R_est);

    /* P1: forward kinematics, CoM */
    wbc_kin_t *k = &self->kin;
    wbc_kin_fk(k, in->q_rad);
    wbc_kin_vel(k, self->est.w_b_rad_s, in->dq_rad_s);

    /* Σ_W (§IV-B): centre between the feet in contact, heading of those feet */
    int use_sole[CB_N_SOLES] = {0};
    for (int i = 0; i < cfg->n_contacts; ++i) {
        if (in->contact_active[i] && cfg->contact_sole[i] >= 0) {
            use_sole[cfg->contact_sole[i]] = 1;
        }
    }
    uint32_t key = 0;
    int nsole = 0;
    for (int s = 0; s < CB_N_SOLES; ++s) {
        key |= (uint32_t)use_sole[s] << s;
        nsole += use_sole[s];
    }
    if (nsole == 0) {
        for (int s = 0; s < CB_N_SOLES; ++s) {
            use_sole[s] = 1;
        }
        nsole = CB_N_SOLES;
    }
    double org_b[3] = {0, 0, 0}, org_v_b[3] = {0, 0, 0}, hx = 0.0, hy = 0.0;
    for (int s = 0; s < CB_N_SOLES; ++s) {
        if (!use_sole[s]) {
            continue;
        }
        int l = cb_soles[s].link;
        double pl[3] = {cb_soles[s].center_m[0], cb_soles[s].center_m[1],
                        cb_soles[s].center_m[2] - 0.5 * cb_soles[s].size_m[2]};
        double p[3], v[3], xa_b[3] = {k->R_b[l][0], k->R_b[l][3], k->R_b[l][6]}, xa[3];
        wbc_kin_point_b(k, l, pl, p);
        wbc_kin_point_vel_b(k, l, p, v);
        wbc_m3_mul_v(R_est, xa_b, xa);
        hx += xa[0];
        hy += xa[1];
        for (int i = 0; i < 3; ++i) {
            org_b[i] += p[i] / nsole;
            org_v_b[i] += v[i] / nsole;
        }
    }
    double psi = (hypot(hx, hy) > 1e-6) ? atan2(hy, hx) : atan2(R_est[3], R_est[0]);
    rz_mul(-psi, R_est, R_wb); /* R_wb = Rz(-psi) R_est */
    double org_w[3];
    wbc_m3_mul_v(R_wb, org_b, org_w);
    out->world_yaw_rad = psi;
    wbc_m3_mul_v(R_est, org_b, out->origin_est_m);
#define TO_W(pb, pw)                                                                               \
    do {                                                                                           \
        wbc_m3_mul_v(R_wb, (pb), (pw));                                                            \
        (pw)[0] -= org_w[0];                                                                       \
        (pw)[1] -= org_w[1];                                                                       \
        (pw)[2] -= org_w[2];                                                                       \
    } while (0)

    double com_w[3], vcom_b[3], vrel_b[3], vjac_w[3];
    TO_W(k->com_b_m, com_w);
    if (cfg->com_vel_from_jacobian || !self->com_prev_valid) { /* J nu only when used */
        wbc_kin_com_vel_b(k, vcom_b);
        for (int i = 0; i < 3; ++i) {
            vrel_b[i] = vcom_b[i] - org_v_b[i];
        }
        wbc_m3_mul_v(R_wb, vrel_b, vjac_w);
    } else {
        vjac_w[0] = vjac_w[1] = vjac_w[2] = 0.0;
    }
    /* CoM velocity: filtered differentiation (or filtered J q̇) */
    double alpha = dt / (dt + 1.0 / (TWO_PI * cfg->com_vel_cutoff_hz));
    if (!self->com_prev_valid || key != self->origin_key_prev) {
        if (!self->com_prev_valid) {
            memcpy(self->com_vel_w_m_s, vjac_w, sizeof vjac_w);
        }
    } else {
        for (int i = 0; i < 3; ++i) {
            double raw =
                cfg->com_vel_from_jacobian ? vjac_w[i] : (com_w[i] - self->com_prev_w_m[i]) / dt;
            self->com_vel_w_m_s[i] += alpha * (raw - self->com_vel_w_m_s[i]);
        }
    }
    memcpy(self->com_prev_w_m, com_w, sizeof com_w);
    self->com_prev_valid = 1;
    self->origin_key_prev = key;
    memcpy(out->com_w_m, com_w, sizeof com_w);
    memcpy(out->com_vel_w_m_s, self->com_vel_w_m_s, sizeof com_w);
    out->base_rpy_w_rad[0] = atan2(R_wb[7], R_wb[8]);
    out->base_rpy_w_rad[1] = asin(clampd(-R_wb[6], -1.0, 1.0));
    out->base_rpy_w_rad[2] = atan2(R_wb[3], R_wb[0]);

    /* contact points in Σ_W */
    int cidx[CB_MAX_CONTACTS], link_c[CB_MAX_CONTACTS];
    double pc_b[CB_MAX_CONTACTS][3];
    contact_set_t cs;
    cs.n = 0;
    for (int i = 0; i < cfg->n_contacts; ++i) {
        double pb[3];
        wbc_kin_point_b(k, cfg->contact[i].link, cfg->contact[i].p_local_m, pb);
        TO_W(pb, out->contact_w_m[i]);
        if (in->contact_active[i]) {
            int n = cs.n++;
            cidx[n] = i;
            link_c[n] = cfg->contact[i].link;
            memcpy(pc_b[n], pb, sizeof pb);
            cs.x[n] = out->contact_w_m[i][0] - com_w[0];
            cs.y[n] = out->contact_w_m[i][1] - com_w[1];
        }
    }
    out->n_contacts_active = cs.n;

    /* tasks (33): PD in the world frame */
    int link_t[CB_MAX_TASKS], nt = 0;
    double pt_b[CB_MAX_TASKS][3], ft_w[CB_MAX_TASKS][3], ft_sum[3] = {0, 0, 0};
    double mt_com[3] = {0, 0, 0};
    for (int t = 0; t < CB_MAX_TASKS; ++t) {
        const wbc_task_point_t *tp = &cfg->task[t];
        double pb[3], vb[3], vw[3], vrel[3];
        wbc_kin_point_b(k, tp->link, tp->p_local_m, pb);
        TO_W(pb, out->task_w_m[t]);
        const wbc_task_cmd_t *tc = &cmd->task[t];
        if (!tc->active || cmd->mode == WBC_MODE_IDLE) {
            continue;
        }
        wbc_kin_point_vel_b(k, tp->link, pb, vb);
        for (int i = 0; i < 3; ++i) {
            vrel[i] = vb[i] - org_v_b[i];
        }
        wbc_m3_mul_v(R_wb, vrel, vw);
        for (int i = 0; i < 3; ++i) {
            out->f_F_N[t][i] = -tc->kp_N_m[i] * (out->task_w_m[t][i] - tc->target_w_m[i]) -
                               tc->kd_N_s_m[i] * (vw[i] - tc->target_vel_w_m_s[i]) +
                               tc->ff_force_w_N[i];
            ft_w[nt][i] = out->f_F_N[t][i];
            ft_sum[i] += out->f_F_N[t][i];
        }
        double r[3], m[3];
        for (int i = 0; i < 3; ++i) {
            r[i] = out->task_w_m[t][i] - com_w[i];
        }
        wbc_v3_cross(r, out->f_F_N[t], m);
        for (int i = 0; i < 3; ++i) {
            mt_com[i] += m[i];
        }
        memcpy(pt_b[nt], pb, sizeof pb);
        link_t[nt] = tp->link;
        ++nt;
    }

    double tau[WBC_NDOF];
    memset(tau, 0, sizeof tau);
    const double Mg[3] = {0.0, 0.0, -k->msub_kg[0] * CB_GRAVITY_M_S2};
    const double gvec[3] = {0.0, 0.0, -CB_GRAVITY_M_S2};
    if (cmd->mode == WBC_MODE_IDLE) {
        out->mode = WBC_MODE_IDLE;
        out->status = CB_OK;
        return CB_OK; /* zero torque */
    }
    if (cmd->mode == WBC_MODE_GCOMP_HUNG) {
        /* base fixed: tau_j = -(gravity torque of the subtree) + J^T f_F (absolute) */
        wbc_kin_gravity_comp(k, R_wb, gvec, tau);
        if (nt > 0) {
            wbc_kin_jtf(k, R_wb, nt, link_t, (const double(*)[3])pt_b, (const double(*)[3])ft_w, 0,
                        1, tau);
        }
        memcpy(out->base_moment_Nm, tau, sizeof out->base_moment_Nm);
    } else {
        /* GCOMP / BALANCE: P2-P6 */
        double mtot = k->msub_kg[0];
        double z_C = com_w[2];
        if (cs.n < 3) {
            return safe_output(self, in, out, CB_ERR_SINGULAR);
        }
        wbc_hull_t hull;
        wbc_hull_build(&hull, cs.n, cs.x, cs.y);
        if (hull.n < 3 || hull.area_m2 < 1e-6) {
            return safe_output(self, in, out, CB_ERR_SINGULAR); /* collinear: A_z A_z^T */
        }
        if (!(z_C > cfg->min_com_height_m)) {
            return safe_output(self, in, out, CB_ERR_RANGE);
        }
        /* P2: (29) CoM PD with separate horizontal / vertical gains (+ M r̈̄_C) */
        double f_u[3] = {0, 0, 0};
        if (cmd->mode == WBC_MODE_BALANCE) {
            const double kp[3] = {cmd->kp_com_xy_N_m, cmd->kp_com_xy_N_m, cmd->kp_com_z_N_m};
            const double kd[3] = {cmd->kd_com_xy_N_s_m, cmd->kd_com_xy_N_s_m, cmd->kd_com_z_N_s_m};
            for (int i = 0; i < 3; ++i) {
                f_u[i] = -kp[i] * (com_w[i] - cmd->com_target_w_m[i]) -
                         kd[i] * (self->com_vel_w_m_s[i] - cmd->com_vel_target_w_m_s[i]);
                if (cmd->flags & WBC_CMD_COM_FEEDFORWARD) {
                    f_u[i] += mtot * cmd->com_acc_target_w_m_s2[i];
                }
            }
        }
        /* lower bound on f̄_uz (§III-A) so the feet keep pushing */
        if (f_u[2] < cfg->fuz_min_N || f_u[2] > cfg->fuz_max_N) {
            f_u[2] = clampd(f_u[2], cfg->fuz_min_N, cfg->fuz_max_N);
            out->flags |= WBC_OUT_FUZ_LIMITED;
        }
        int comp35 = (cmd->flags & WBC_CMD_TASK_GAF_COMP) && nt > 0;
        /* P3 (11): f̄_P = M g - f_u; (35): minus the task forces */
        double f_P[3];
        for (int i = 0; i < 3; ++i) {
            f_P[i] = Mg[i] - f_u[i] - (comp35 ? ft_sum[i] : 0.0);
        }
        const double mFx = comp35 ? mt_com[0] : 0.0, mFy = comp35 ? mt_com[1] : 0.0;
        /* (30)-(31): simple ZMP, z_P = -z_C; with (35) the task moment is balanced too */
        double z_P = -z_C;
        double x_P = (z_P * f_P[0] + mFy) / f_P[2];
        double y_P = (z_P * f_P[1] - mFx) / f_P[2];
        out->zmp_w_m[0] = com_w[0] + x_P;
        out->zmp_w_m[1] = com_w[1] + y_P;
        /* (32): clamp into the CoP box and the support hull, modify the horizontal GAF */
        double cx = com_w[0] + x_P, cy = com_w[1] + y_P;
        int clamped = 0;
        if (fabs(cx) > cfg->cop_limit_x_m || fabs(cy) > cfg->cop_limit_y_m) {
            cx = clampd(cx, -cfg->cop_limit_x_m, cfg->cop_limit_x_m);
            cy = clampd(cy, -cfg->cop_limit_y_m, cfg->cop_limit_y_m);
            clamped = 1;
        }
        x_P = cx - com_w[0];
        y_P = cy - com_w[1];
        clamped |= wbc_hull_clamp(&hull, cfg->hull_margin_m, &x_P, &y_P);
        if (clamped) {
            out->flags |= WBC_OUT_COP_CLAMPED;
            f_P[0] = (x_P * f_P[2] - mFy) / z_P;
            f_P[1] = (y_P * f_P[2] + mFx) / z_P;
            f_u[0] = Mg[0] - f_P[0] - (comp35 ? ft_sum[0] : 0.0);
            f_u[1] = Mg[1] - f_P[1] - (comp35 ? ft_sum[1] : 0.0);
        }
        /* (42): roll/pitch of the base (or chest) by shifting the CoP, saturated by the hull */
        if (cmd->flags & WBC_CMD_ORIENT_CONTROL) {
            double Rl[9];
            const double *Rb = k->R_b[cfg->orient_link];
            for (int r = 0; r < 3; ++r) {
                for (int c = 0; c < 3; ++c) {
                    Rl[3 * r + c] = R_wb[3 * r] * Rb[c] + R_wb[3 * r + 1] * Rb[3 + c] +
                                    R_wb[3 * r + 2] * Rb[6 + c];
                }
            }
            double zc[3] = {Rl[2], Rl[5], Rl[8]};
            double yaw = atan2(Rl[3], Rl[0]);
            double rr = cmd->orient_target_rp_rad[0], pp = cmd->orient_target_rp_rad[1];
            /* target z axis of Rz(yaw) Ry(pp) Rx(rr) */
            double zt0[3] = {cos(rr) * sin(pp), -sin(rr), cos(rr) * cos(pp)};
            double zt[3] = {cos(yaw) * zt0[0] - sin(yaw) * zt0[1],
                            sin(yaw) * zt0[0] + cos(yaw) * zt0[1], zt0[2]};
            double e[3], wl_w[3];
            wbc_v3_cross(zc, zt, e);
            wbc_m3_mul_v(R_wb, k->w_b_rad_s[cfg->orient_link], wl_w);
            double To_x = cmd->kp_orient_Nm_rad * e[0] - cmd->kd_orient_Nm_s_rad * wl_w[0];
            double To_y = cmd->kp_orient_Nm_rad * e[1] - cmd->kd_orient_Nm_s_rad * wl_w[1];
            /* moment on the robot T_o <=> CoP shift (T_o,y, -T_o,x) / f_zP */
            x_P += To_y / f_P[2];
            y_P += -To_x / f_P[2];
            if (wbc_hull_clamp(&hull, cfg->hull_margin_m, &x_P, &y_P)) {
                out->flags |= WBC_OUT_COP_CLAMPED;
            }
        }
        out->cop_w_m[0] = com_w[0] + x_P;
        out->cop_w_m[1] = com_w[1] + y_P;
        out->cop_w_m[2] = 0.0;
        /* yaw moment (36)-(41), applied about the CoP */
        int use_yaw = (cmd->flags & (WBC_CMD_YAW_CONTROL | WBC_CMD_YAW_SWING_COMP)) != 0;
        double T_cop = 0.0;
        if (cmd->flags & WBC_CMD_YAW_CONTROL) {
            double wz_w[3];
            wbc_m3_mul_v(R_wb, k->w_b_rad_s[0], wz_w);
            double e3 = out->base_rpy_w_rad[2] - cmd->heading_target_rad;
            e3 = atan2(sin(e3), cos(e3));
            double Tz1 = -cmd->kp_yaw_Nm_rad * e3 - cmd->kd_yaw_Nm_s_rad * wz_w[2]; /* (40) */
            T_cop += -Tz1; /* (40) acts on the robot; the ground receives the opposite */
        }
        if (cmd->flags & WBC_CMD_YAW_SWING_COMP) {
            for (int t = 0; t < CB_MAX_TASKS; ++t) { /* (41) */
                if (!cmd->task[t].active) {
                    continue;
                }
                double dx = out->task_w_m[t][0] - out->cop_w_m[0];
                double dy = out->task_w_m[t][1] - out->cop_w_m[1];
                T_cop -= dx * out->f_F_N[t][1] - dy * out->f_F_N[t][0];
            }
        }
        out->T_z_Nm = T_cop;
        double T_com = T_cop + x_P * f_P[1] - y_P * f_P[0]; /* B of (37) is about the CoM */

        /* (8)-(9) or (11), then P5: (27)/(39) with unilateral redistribution */
        double f[CB_MAX_CONTACTS][3];
        int redis = 0;
        int weight = (cmd->flags & WBC_CMD_HORIZ_WEIGHT_NORMAL) != 0;
        cb_status_t st = distribute(&cs, x_P, y_P, f_P, T_com, use_yaw, weight, f, &redis);
        if (st != CB_OK) {
            return safe_output(self, in, out, CB_ERR_SINGULAR);
        }
        if ((cmd->flags & WBC_CMD_INERTIA_CORRECTION) && cmd->mode == WBC_MODE_BALANCE) {
            double f_v[3];
            if (inertia_correction(self, R_wb, in, cidx, cs.n, (const double(*)[3])f, f_u, f_v)) {
                double fzP_new = Mg[2] - f_v[2] - (comp35 ? ft_sum[2] : 0.0);
                if (fzP_new < 0.0) {
                    for (int i = 0; i < 3; ++i) {
                        f_P[i] = Mg[i] - f_v[i] - (comp35 ? ft_sum[i] : 0.0);
                    }
                    T_com = T_cop + x_P * f_P[1] - y_P * f_P[0];
                    st = distribute(&cs, x_P, y_P, f_P, T_com, use_yaw, weight, f, &redis);
                    if (st != CB_OK) {
                        return safe_output(self, in, out, CB_ERR_SINGULAR);
                    }
                } else {
                    out->flags |= WBC_OUT_INERTIA_FALLBACK;
                }
            } else {
                out->flags |= WBC_OUT_INERTIA_FALLBACK;
            }
        }
        if (redis) {
            out->flags |= WBC_OUT_REDISTRIBUTED;
        }
        memcpy(out->f_u_N, f_u, sizeof f_u);
        memcpy(out->f_P_N, f_P, sizeof f_P);
        for (int n = 0; n < cs.n; ++n) {
            int i = cidx[n];
            memcpy(out->f_S_N[i], f[n], sizeof f[n]);
            out->contact_pushing[i] = f[n][2] < 0.0;
            double fh = hypot(f[n][0], f[n][1]);
            out->contact_friction_ok[i] = fh <= cfg->friction_mu * (-f[n][2]) + 1e-9;
            if (!out->contact_friction_ok[i]) {
                out->flags |= WBC_OUT_FRICTION_VIOLATED;
            }
        }
        /* P6 (28) + (34): tau = J_S^T f̄_S + J_F^T f̄_F (O(n) products, CoM-relative) */
        wbc_kin_jtf(k, R_wb, cs.n, link_c, (const double(*)[3])pc_b, (const double(*)[3])f, 1, 0,
                    tau);
        if (nt > 0) {
            wbc_kin_jtf(k, R_wb, nt, link_t, (const double(*)[3])pt_b, (const double(*)[3])ft_w, 1,
                        1, tau);
        }
        memcpy(out->base_moment_Nm, tau, sizeof out->base_moment_Nm);
        /* §III-B: remove the balance contribution f_u from the limb joints of the tasks */
        if ((cmd->flags & WBC_CMD_TASK_NO_BALANCE) && nt > 0 && cmd->mode == WBC_MODE_BALANCE) {
            double fg_P[3], fg[CB_MAX_CONTACTS][3], tau_g[WBC_NDOF];
            for (int i = 0; i < 3; ++i) {
                fg_P[i] = Mg[i] - (comp35 ? ft_sum[i] : 0.0);
            }
            double gx = (z_P * fg_P[0] + mFy) / fg_P[2], gy = (z_P * fg_P[1] - mFx) / fg_P[2];
            wbc_hull_clamp(&hull, cfg->hull_margin_m, &gx, &gy);
            fg_P[0] = (gx * fg_P[2] - mFy) / z_P;
            fg_P[1] = (gy * fg_P[2] + mFx) / z_P;
            int r2 = 0;
            if (distribute(&cs, gx, gy, fg_P, gx * fg_P[1] - gy * fg_P[0], 0, weight, fg, &r2) ==
                CB_OK) {
                wbc_kin_jtf(k, R_wb, cs.n, link_c, (const double(*)[3])pc_b, (const double(*)[3])fg,
                            1, 0, tau_g);
                wbc_kin_jtf(k, R_wb, nt, link_t, (const double(*)[3])pt_b, (const double(*)[3])ft_w,
                            1, 1, tau_g);
                for (int t = 0; t < CB_MAX_TASKS; ++t) {
                    if (!cmd->task[t].active) {
                        continue;
                    }
                    for (int j = 0; j < CB_N_JOINTS; ++j) {
                        if (self->task_limb[t][j]) {
                            tau[3 + j] = tau_g[3 + j];
                        }
                    }
                }
            }
        }
    }
    /* (15) damping injection, P4 inactive joints, saturation */
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        double t = tau[3 + j] - cfg->damping_Nm_s_rad[j] * in->dq_rad_s[j];
        if (cmd->flags & WBC_CMD_POSTURE) {
            t -= cfg->posture_kp_Nm_rad[j] * (in->q_rad[j] - cmd->q_ref_rad[j]);
        }
        if (!in->joint_active[j]) {
            t = 0.0;
        }
        double lim = cfg->tau_limit_Nm[j];
        if (t > lim || t < -lim) {
            t = t > 0.0 ? lim : -lim;
            out->tau_saturated[j] = 1;
            out->flags |= WBC_OUT_TAU_SATURATED;
        }
        out->tau_Nm[j] = t;
    }
    if (!all_finite(out->tau_Nm, CB_N_JOINTS)) { /* defensive: never emit NaN */
        memset(out->tau_saturated, 0, sizeof out->tau_saturated);
        return safe_output(self, in, out, CB_ERR_NAN);
    }
    out->mode = cmd->mode;
    out->status = CB_OK;
    return CB_OK;
#undef TO_W
}
