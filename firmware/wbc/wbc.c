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
    /* the gains and their sources: wbc_params.def (docs/wbc.md, "Gains and defaults") */
#define WBC_PARAM(field, def, unit, note) cfg->field = (def);
#include "wbc_params.def"
#undef WBC_PARAM
#undef WBC_CLASS_DAMPING
    static const double class_damping[] = {
#define WBC_CLASS_DAMPING(cls, damping, note) [CB_JOINT_CLASS_##cls] = damping,
#include "wbc_params.def"
#undef WBC_PARAM
#undef WBC_CLASS_DAMPING
    };
    /* lower bound: the ground keeps at least 20 % of the weight; upper: at most 2 mg */
    cfg->fuz_min_N = -0.8 * CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2;
    cfg->fuz_max_N = 1.0 * CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2;
    cfg->orient_link = CB_L_PELVIS;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        cfg->damping_Nm_s_rad[j] = class_damping[cb_joints[j].cls];
        cfg->tau_limit_Nm[j] = cb_joints[j].effort_Nm;
    }
    for (int i = 0; i < CB_MAX_CONTACTS; ++i) {
        cfg->normal_weight[i] = 1.0; /* footnote 2: W = I, i.e. (22) */
    }
    cfg->cop_x_min_m = -cfg->cop_limit_x_m; /* §III-D's box: -0.05 .. +0.10 (scenario key) */
    cfg->cop_x_max_m = cfg->cop_limit_x_m;
    wbc_comest_config_default(&cfg->comest); /* issue 26: off */
    wbc_imuchk_config_default(&cfg->imuchk); /* issue 21: on */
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
            cfg->contact_sole[i] < -1 || cfg->contact_sole[i] >= CB_N_SOLES ||
            !(cfg->normal_weight[i] > 0.0) || !isfinite(cfg->normal_weight[i])) {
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
        cfg->orient_link < 0 || cfg->orient_link >= CB_N_LINKS ||
        !(cfg->cop_x_min_m < cfg->cop_x_max_m) || !isfinite(cfg->cop_x_min_m) ||
        !isfinite(cfg->cop_x_max_m) || !wbc_comest_config_valid(&cfg->comest) ||
        !wbc_imuchk_config_valid(&cfg->imuchk)) {
        return CB_ERR_ARG;
    }
    memset(self, 0, sizeof *self);
    self->cfg = *cfg;
    wbc_est_reset(&self->est);
    wbc_imuchk_reset(&self->imuchk);
    wbc_comest_reset(&self->comest, CB_TOTAL_MASS_KG);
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
/* M of (11), (29) and (31): the model's mass, or the estimate (issue 26, cfg.comest) */
static double ctl_mass(const wbc_t *self)
{
    return self->cfg.comest.enable ? self->comest.mass_kg : self->kin.msub_kg[0];
}

/* x - x is +0 for a finite x and NaN for an infinite or NaN one, and a sum with a NaN term is
 * NaN: one subtraction and one addition per value, no branch (two sums for parallelism) */
static int all_finite(const double *v, int n)
{
    double a0 = 0.0, a1 = 0.0;
    int i = 0;
    for (; i + 1 < n; i += 2) {
        a0 += v[i] - v[i];
        a1 += v[i + 1] - v[i + 1];
    }
    if (i < n) {
        a0 += v[i] - v[i];
    }
    return a0 + a1 == 0.0;
}

/* imu = 0: the IMU is not part of the check (the IMU cross-check judges it, wbc_imuchk.h) */
static int input_finite(const wbc_input_t *in, int imu)
{
    const wbc_command_t *c = &in->cmd;
    int ok = all_finite(in->q_rad, CB_N_JOINTS) && all_finite(in->dq_rad_s, CB_N_JOINTS) &&
             (!imu || (all_finite(in->gyro_rad_s, 3) && all_finite(in->accel_m_s2, 3))) &&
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
                 all_finite(k->ff_force_w_N, 3) && all_finite(k->ext_force_w_N, 3);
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
    const double *winv_normal; /* footnote 2: W^-1 diagonal for (22), NULL = identity */
    double winv[CB_MAX_CONTACTS];
} contact_set_t;

static cb_status_t distribute(const contact_set_t *cs, double x_P, double y_P, const double f_P[3],
                              double T_z_com, int use_yaw, int weight_normal, double f[][3],
                              int *redistributed)
{
    double fz[CB_MAX_CONTACTS], fx[CB_MAX_CONTACTS], fy[CB_MAX_CONTACTS];
    cb_status_t st = wbc_dist_normal_unilateral_w(cs->n, cs->x, cs->y, cs->winv_normal, x_P, y_P,
                                                  f_P[2], fz, redistributed);
    if (st != CB_OK) {
        return st;
    }
    /* horizontal forces only where the contact pushes ((25)-(26) over the pushing set) */
    double winv[CB_MAX_CONTACTS];
    double fzmax = 0.0;
    for (int k = 0; k < cs->n; ++k) {
        fzmax = -fz[k] > fzmax ? -fz[k] : fzmax; /* fmax without the libm call */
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

/* (9): f_v = f_u + (J_P I^-1 J_P^T)^-1 M^-1 f_u, J_P the CoM->CoP Jacobian taken as the
 * normal-force weighted mean of the contact Jacobians, over the base attitude and the
 * active joints (P4). J_P I^-1 J_P^T by the tree-sparse factorization of wbc_kin.h (O(n),
 * no n x n matrix). Returns 0 if singular. */
static int inertia_correction(wbc_t *self, const double R_wb[9], const wbc_input_t *in,
                              const int *link_c, const double pc_b[][3], int n, const double f[][3],
                              const double f_u[3], double f_v[3])
{
    const wbc_kin_t *k = &self->kin;
    double w[CB_MAX_CONTACTS], JT[WBC_NDOF][3], Gb[9], T[9], G[3][3];
    double fzP = 0.0;
    for (int i = 0; i < n; ++i) {
        fzP += f[i][2];
    }
    if (!(fzP < 0.0)) {
        return 0;
    }
    for (int i = 0; i < n; ++i) {
        w[i] = f[i][2] / fzP;
    }
    wbc_kin_jacobian_sum_b(k, n, link_c, pc_b, w, 1, JT); /* J_P, base frame */
    if (!wbc_kin_inv_inertia_3(k, in->joint_active, (const double(*)[3])JT, Gb,
                               self->work_inertia)) {
        return 0;
    }
    for (int r = 0; r < 3; ++r) { /* world frame: G = R G_b R^T */
        for (int c = 0; c < 3; ++c) {
            T[3 * r + c] =
                R_wb[3 * r] * Gb[c] + R_wb[3 * r + 1] * Gb[3 + c] + R_wb[3 * r + 2] * Gb[6 + c];
        }
    }
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            G[r][c] = T[3 * r] * R_wb[3 * c] + T[3 * r + 1] * R_wb[3 * c + 1] +
                      T[3 * r + 2] * R_wb[3 * c + 2];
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

/* ---- the step: §II-D's procedure P1-P6 ---------------------------------------------------
 * wbc_step() calls, in this order:
 *   step_validate      input check, time step (a gap restarts the filters)
 *   p1_fk_stance       P1: forward kinematics; origin of Σ_W (§IV-B) = stance point
 *   step_attitude      base attitude: part of q (§II-D note 1), override or wbc_est
 *                      (aided by the stance-leg kinematics when standing)
 *   p1_kinematics      P1: velocities, Σ_W (§IV-B), CoM position and velocity
 *   p4_contacts        P4: active preset contact points, in Σ_W relative to the CoM
 *   tasks_33           (33) task forces (and their moment about the CoM, for (35))
 *   gcomp_hung         hung mode: G-comp with the base fixed (no P2-P5)
 *   p2_com_force       P2: (29) CoM force f_u, lower bound on f_uz (§III-A)
 *   p3_gaf             P3: (11) GAF f̄_P = M g - f_u, (35) task forces
 *   cop_and_moments    the CoP of that GAF and the moments about it:
 *     zmp_cop_31_32      (30)-(31) ZMP, (32) CoP clamp (horizontal GAF modified)
 *     moment_orient_42   (42) roll/pitch moment as a CoP shift
 *     moment_yaw_36_41   (36)-(41) yaw moment about the CoP (and about the CoM for (37))
 *   p5_distribute      P5: (22)-(27)/(39) unilateral distribution; with (8)-(9) the
 *                      corrected GAF gets its own CoP (cop_and_moments again) and is
 *                      distributed there
 *   p6_torques         P6: (28) + (34) tau = J_S^T f̄_S + J_F^T f̄_F; §III-B task joints
 *   step_output_15     (15) damping injection, posture springs, P4 inactive joints, limits
 * The intermediates of one tick live in step_t (the caller's stack, no heap). */
typedef struct {
    double dt;
    double R_est[9], R_wb[9]; /* estimator attitude; Σ_W attitude Rz(-psi) R_est */
    double org_b[3];          /* Σ_W origin (stance-feet centre), base frame */
    double sole_b[CB_N_SOLES][3];
    int use_sole[CB_N_SOLES], nsole, stance; /* stance: a foot has an active contact */
    double org_w[3];   /* Σ_W origin from the base origin, rotated into Σ_W */
    double org_v_b[3]; /* velocity of the Σ_W origin, base frame */
    uint32_t key;      /* feet in contact (bit per sole) defining Σ_W */
    double com_w[3];
    const double *gyro, *accel; /* the IMU, or the kinematic substitutes of its fallback */
    double gyro_kin[3], accel_kin[3];
    /* P4 and (33): the active contact points (rows 0..cs.n-1) and the active task points after
     * them (rows cs.n..cs.n+nt-1): links, base-frame positions and, in f (below), the forces
     * (world), so one J^T f pass takes them all */
    contact_set_t cs;
    int cidx[CB_MAX_CONTACTS], link_c[CB_MAX_CONTACTS + CB_MAX_TASKS];
    double pc_b[CB_MAX_CONTACTS + CB_MAX_TASKS][3];
    int nt;
    double ft_sum[3], mt_com[3];
    /* §III-C orientation tasks: links and moments m̄_F (world) of the active ones */
    int nto, link_o[CB_MAX_TASKS];
    double m_o[CB_MAX_TASKS][3];
    /* P2-P3 */
    double f_u[3], f_P[3];
    int comp35;
    double mFx, mFy; /* task moment about the CoM, balanced by the ZMP when (35) is on */
    double x_P, y_P, z_P;
    cb_hull_t hull;
    /* moments, P5 */
    int use_yaw;
    double T_cop, T_com;
    double f[CB_MAX_CONTACTS + CB_MAX_TASKS][3]; /* f̄_S of P5, then f̄_F of (33) */
    double tau[WBC_NDOF];
} step_t;

/* base-frame point -> Σ_W */
static void to_w(const step_t *s, const double pb[3], double pw[3])
{
    cb_m3_mul_v(s->R_wb, pb, pw);
    pw[0] -= s->org_w[0];
    pw[1] -= s->org_w[1];
    pw[2] -= s->org_w[2];
}

/* Input check and time step. Returns CB_OK or the status of the safe output written. */
static cb_status_t step_validate(wbc_t *self, const wbc_input_t *in, wbc_output_t *out, step_t *s)
{
    const wbc_config_t *cfg = &self->cfg;
    const wbc_command_t *cmd = &in->cmd;
    memcpy(out->quat_wb, self->est.q_wb, sizeof out->quat_wb);
    memcpy(out->gyro_bias_rad_s, self->est.bias_rad_s, sizeof out->gyro_bias_rad_s);
    if (!input_finite(in, !cfg->imuchk.enable || in->att_override)) {
        return safe_output(self, in, out, CB_ERR_NAN);
    }
    if (cmd->mode < WBC_MODE_IDLE || cmd->mode > WBC_MODE_BALANCE) {
        return safe_output(self, in, out, CB_ERR_ARG);
    }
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
    s->dt = dt;
    return CB_OK;
}

/* P1, first part (no attitude needed): forward kinematics in the base frame and the origin
 * of Σ_W (§IV-B) -- the mean sole centre of the feet with an active contact (both if none),
 * base frame. That point is also the world-fixed stance point of the estimator's kinematic
 * acceleration aid. */
static void p1_fk_stance(wbc_t *self, const wbc_input_t *in, step_t *s)
{
    const wbc_config_t *cfg = &self->cfg;
    wbc_kin_t *k = &self->kin;
    wbc_kin_fk(k, in->q_rad);
    int *use_sole = s->use_sole;
    for (int sl = 0; sl < CB_N_SOLES; ++sl) {
        use_sole[sl] = 0;
    }
    for (int i = 0; i < cfg->n_contacts; ++i) {
        if (in->contact_active[i] && cfg->contact_sole[i] >= 0) {
            use_sole[cfg->contact_sole[i]] = 1;
        }
    }
    uint32_t key = 0;
    int nsole = 0;
    for (int sl = 0; sl < CB_N_SOLES; ++sl) {
        key |= (uint32_t)use_sole[sl] << sl;
        nsole += use_sole[sl];
    }
    s->stance = nsole > 0;
    if (nsole == 0) {
        for (int sl = 0; sl < CB_N_SOLES; ++sl) {
            use_sole[sl] = 1;
        }
        nsole = CB_N_SOLES;
    }
    s->org_b[0] = s->org_b[1] = s->org_b[2] = 0.0;
    for (int sl = 0; sl < CB_N_SOLES; ++sl) {
        if (!use_sole[sl]) {
            continue;
        }
        int l = cb_soles[sl].link;
        double pl[3] = {cb_soles[sl].center_m[0], cb_soles[sl].center_m[1],
                        cb_soles[sl].center_m[2] - 0.5 * cb_soles[sl].size_m[2]};
        wbc_kin_point_b(k, l, pl, s->sole_b[sl]);
        for (int i = 0; i < 3; ++i) {
            s->org_b[i] += s->sole_b[sl][i] / nsole;
        }
    }
    s->key = key;
    s->nsole = nsole;
}

/* 1 when both soles have every preset contact point active (both feet flat: the IMU
 * cross-check's second sensor, wbc_imuchk.h) in GCOMP / BALANCE */
static int double_stance(const wbc_t *self, const wbc_input_t *in)
{
    if (in->cmd.mode != WBC_MODE_GCOMP && in->cmd.mode != WBC_MODE_BALANCE) {
        return 0;
    }
    int n[CB_N_SOLES] = {0}, act[CB_N_SOLES] = {0};
    for (int i = 0; i < self->cfg.n_contacts; ++i) {
        const int sl = self->cfg.contact_sole[i];
        if (sl >= 0) {
            ++n[sl];
            act[sl] += in->contact_active[i] != 0;
        }
    }
    for (int sl = 0; sl < CB_N_SOLES; ++sl) {
        if (n[sl] == 0 || act[sl] != n[sl]) {
            return 0;
        }
    }
    return 1;
}

/* Issue 21 (beyond the paper): the IMU judged against the leg kinematics (wbc_imuchk.h).
 * Returns 1 when the attitude must come from the kinematics this tick (fills q, w and the
 * step's substitute gyro / accelerometer), 0 when the IMU is trusted, -1 when it is not and
 * there is no double stance to replace it. */
static int imu_crosscheck(wbc_t *self, const wbc_input_t *in, wbc_output_t *out, step_t *s, int dbl,
                          double q[4], double w[3])
{
    wbc_imuchk_t *c = &self->imuchk;
    const wbc_imu_fault_t f =
        wbc_imuchk_check(c, &self->cfg.imuchk, &self->kin, in->dq_rad_s, in->gyro_rad_s,
                         in->accel_m_s2, dbl, &self->est, s->dt);
    out->imu_fault = (uint8_t)c->fault; /* latched (a NaN before the check is armed is not) */
    memcpy(out->imu_resid_rad_s, c->resid_f, sizeof out->imu_resid_rad_s);
    if (f == WBC_IMU_OK) {
        return 0;
    }
    if (!wbc_imuchk_attitude(c, &self->kin, dbl, q, w)) {
        return -1;
    }
    double R[9], up[3] = {0.0, 0.0, CB_GRAVITY_M_S2};
    cb_quat_to_R(q, R);
    cb_m3t_mul_v(R, up, s->accel_kin); /* a still base: gravity only */
    memcpy(s->gyro_kin, w, sizeof s->gyro_kin);
    s->gyro = s->gyro_kin;
    s->accel = s->accel_kin;
    return 1;
}

/* Base attitude (§II-D note 1: the base attitude is part of q): the override, or the
 * estimator (wbc_est.h). Standing (GCOMP / BALANCE with a foot in contact) the estimator is
 * aided by the stance-leg kinematics: the feet do not move, so the base acceleration is
 * known and is taken out of the accelerometer before it serves as the gravity direction.
 * With cfg.imuchk the IMU is cross-checked first and, if distrusted, replaced by the
 * kinematic attitude (issue 21). Fills R_est. */
static cb_status_t step_attitude(wbc_t *self, const wbc_input_t *in, wbc_output_t *out, step_t *s)
{
    s->gyro = in->gyro_rad_s;
    s->accel = in->accel_m_s2;
    if (in->att_override) {
        wbc_est_set(&self->est, in->att_quat_wb, in->att_w_b_rad_s);
        out->flags |= WBC_OUT_ATT_OVERRIDE;
    } else {
        const int dbl = self->cfg.imuchk.enable ? double_stance(self, in) : 0;
        double q_kin[4], w_kin[3];
        const int kin =
            self->cfg.imuchk.enable ? imu_crosscheck(self, in, out, s, dbl, q_kin, w_kin) : 0;
        if (kin < 0) {
            return safe_output(self, in, out, CB_ERR_NAN);
        }
        if (kin > 0) {
            wbc_est_set(&self->est, q_kin, w_kin);
            out->flags |= WBC_OUT_IMU_KIN;
        } else {
            int aid =
                s->stance && (in->cmd.mode == WBC_MODE_GCOMP || in->cmd.mode == WBC_MODE_BALANCE);
            cb_status_t est =
                wbc_est_update_aided(&self->est, &self->cfg.est, in->gyro_rad_s, in->accel_m_s2,
                                     aid ? s->org_b : NULL, s->key != self->est_key_prev, s->dt);
            self->est_key_prev = s->key;
            if (est != CB_OK) {
                return safe_output(self, in, out, CB_ERR_STATE);
            }
            if (!self->est.accel_used) {
                out->flags |= WBC_OUT_EST_NO_ACCEL;
            }
            if (self->cfg.imuchk.enable) {
                wbc_imuchk_track(&self->imuchk, &self->cfg.imuchk, &self->kin, dbl, &self->est,
                                 s->dt);
            }
        }
    }
    memcpy(out->quat_wb, self->est.q_wb, sizeof out->quat_wb);
    memcpy(out->gyro_bias_rad_s, self->est.bias_rad_s, sizeof out->gyro_bias_rad_s);
    cb_quat_to_R(self->est.q_wb, s->R_est);
    return CB_OK;
}

/* P1: all forward kinematics; Σ_W (§IV-B): centre between the feet in contact, heading of
 * those feet; CoM position in Σ_W and its velocity (filtered differences or filtered J ν). */
static void p1_kinematics(wbc_t *self, const wbc_input_t *in, wbc_output_t *out, step_t *s)
{
    const wbc_config_t *cfg = &self->cfg;
    wbc_kin_t *k = &self->kin;
    const double *R_est = s->R_est;
    const double *org_b = s->org_b;
    const uint32_t key = s->key;
    wbc_kin_vel(k, self->est.w_b_rad_s, in->dq_rad_s);

    double hx = 0.0, hy = 0.0;
    s->org_v_b[0] = s->org_v_b[1] = s->org_v_b[2] = 0.0;
    for (int sl = 0; sl < CB_N_SOLES; ++sl) {
        if (!s->use_sole[sl]) {
            continue;
        }
        int l = cb_soles[sl].link;
        double v[3], xa_b[3] = {k->R_b[l][0], k->R_b[l][3], k->R_b[l][6]}, xa[3];
        wbc_kin_point_vel_b(k, l, s->sole_b[sl], v);
        cb_m3_mul_v(R_est, xa_b, xa);
        hx += xa[0];
        hy += xa[1];
        for (int i = 0; i < 3; ++i) {
            s->org_v_b[i] += v[i] / s->nsole;
        }
    }
    double psi = (hx * hx + hy * hy > 1e-12) ? atan2(hy, hx) : atan2(R_est[3], R_est[0]);
    rz_mul(-psi, R_est, s->R_wb); /* R_wb = Rz(-psi) R_est */
    cb_m3_mul_v(s->R_wb, org_b, s->org_w);
    out->world_yaw_rad = psi;
    cb_m3_mul_v(R_est, org_b, out->origin_est_m);

    double *com_w = s->com_w, vcom_b[3], vrel_b[3], vjac_w[3];
    to_w(s, k->com_b_m, com_w);
    if (cfg->com_vel_from_jacobian || !self->com_prev_valid) { /* J nu only when used */
        wbc_kin_com_vel_b(k, vcom_b);
        for (int i = 0; i < 3; ++i) {
            vrel_b[i] = vcom_b[i] - s->org_v_b[i];
        }
        cb_m3_mul_v(s->R_wb, vrel_b, vjac_w);
    } else {
        vjac_w[0] = vjac_w[1] = vjac_w[2] = 0.0;
    }
    /* CoM velocity: filtered differentiation (or filtered J q̇) */
    double alpha = s->dt / (s->dt + 1.0 / (TWO_PI * cfg->com_vel_cutoff_hz));
    if (!self->com_prev_valid || key != self->origin_key_prev) {
        if (!self->com_prev_valid) {
            memcpy(self->com_vel_w_m_s, vjac_w, sizeof vjac_w);
        }
    } else {
        for (int i = 0; i < 3; ++i) {
            double raw =
                cfg->com_vel_from_jacobian ? vjac_w[i] : (com_w[i] - self->com_prev_w_m[i]) / s->dt;
            self->com_vel_w_m_s[i] += alpha * (raw - self->com_vel_w_m_s[i]);
        }
    }
    memcpy(self->com_prev_w_m, com_w, sizeof s->com_w);
    self->com_prev_valid = 1;
    self->origin_key_prev = key;
    memcpy(out->com_w_m, com_w, sizeof s->com_w);
    memcpy(out->com_vel_w_m_s, self->com_vel_w_m_s, sizeof s->com_w);
    const double *R_wb = s->R_wb;
    out->base_rpy_w_rad[0] = atan2(R_wb[7], R_wb[8]);
    out->base_rpy_w_rad[1] = asin(clampd(-R_wb[6], -1.0, 1.0));
    out->base_rpy_w_rad[2] = atan2(R_wb[3], R_wb[0]);
}

/* Issue 26 (beyond the paper, cfg.comest): the CoM offset / mass estimator (wbc_comest.h)
 * from the measured leg torques; its offset moves the model's CoM (and every link's), which
 * (28)-(32), P4 and the moments use (the CoM velocity stays the model's: the estimate's own
 * rate is not a CoM velocity). */
static void comest_step(wbc_t *self, const wbc_input_t *in, wbc_output_t *out, step_t *s)
{
    const wbc_config_t *cfg = &self->cfg;
    uint32_t key = 0, all = 0;
    for (int i = 0; i < cfg->n_contacts && i < 32; ++i) {
        key |= (uint32_t)(in->contact_active[i] != 0) << i;
        all |= cfg->contact_sole[i] >= 0 ? 1u << i : 0u;
    }
    const wbc_comest_in_t ci = {
        .dt_s = s->dt,
        .standing = (in->cmd.mode == WBC_MODE_GCOMP || in->cmd.mode == WBC_MODE_BALANCE) &&
                    (key & all) == all,
        .mode = (int)in->cmd.mode,
        .contact_key = key,
        .gyro_rad_s = s->gyro,
        .accel_m_s2 = s->accel,
        .dq_rad_s = in->dq_rad_s,
        .tau_meas_Nm = in->tau_meas_Nm,
        .tau_meas_valid = in->tau_meas_valid,
        .com_model_w_m = s->com_w,
        .com_vel_model_w_m_s = self->com_vel_w_m_s,
        .com_target_w_m = in->cmd.com_target_w_m,
    };
    wbc_comest_update(&self->comest, &cfg->comest, &self->kin, s->R_wb, s->org_w, &ci);
    /* the offset d, spread over the links in proportion to their mass (every link's CoM moved
     * by d: the whole-body CoM moves by d, and every subtree's, so the gravity torques of
     * (28) through J_C carry it at every joint, not only the CoM of (29)-(32)) */
    const double d_w[3] = {self->comest.d_w_m[0], self->comest.d_w_m[1], 0.0};
    double d_b[3];
    cb_m3t_mul_v(s->R_wb, d_w, d_b);
    wbc_kin_t *k = &self->kin;
    for (int l = 0; l < CB_N_LINKS; ++l) {
        for (int c = 0; c < 3; ++c) {
            k->c_b_m[l][c] += d_b[c];
            k->ssub_b[l][c] += k->msub_kg[l] * d_b[c];
        }
    }
    for (int c = 0; c < 3; ++c) {
        k->com_b_m[c] += d_b[c];
    }
    to_w(s, k->com_b_m, s->com_w);
    memcpy(out->com_w_m, s->com_w, sizeof s->com_w);
}

/* P4: the preset contact points r_Sj in Σ_W; the active ones form the contact set (rows of
 * A_z (21) relative to the CoM). Inactive joints are handled in step_output_15 and (8)-(9). */
static void p4_contacts(const wbc_t *self, const wbc_input_t *in, wbc_output_t *out, step_t *s)
{
    const wbc_config_t *cfg = &self->cfg;
    s->cs.n = 0;
    for (int i = 0; i < cfg->n_contacts; ++i) {
        double pb[3];
        wbc_kin_point_b(&self->kin, cfg->contact[i].link, cfg->contact[i].p_local_m, pb);
        to_w(s, pb, out->contact_w_m[i]);
        if (in->contact_active[i]) {
            int n = s->cs.n++;
            s->cidx[n] = i;
            s->link_c[n] = cfg->contact[i].link;
            memcpy(s->pc_b[n], pb, sizeof pb);
            s->cs.x[n] = out->contact_w_m[i][0] - s->com_w[0];
            s->cs.y[n] = out->contact_w_m[i][1] - s->com_w[1];
            s->cs.winv[n] = 1.0 / cfg->normal_weight[i];
        }
    }
    s->cs.winv_normal = (in->cmd.flags & WBC_CMD_NORMAL_WEIGHT) ? s->cs.winv : NULL;
    out->n_contacts_active = s->cs.n;
}

/* (33): task forces f̄_F = -K_PF (r_F - r̄_F) - K_DF (ṙ_F - ṙ̄_F) + f_ff, world frame; their
 * sum and moment about the CoM (for (35)). */
static void tasks_33(const wbc_t *self, const wbc_input_t *in, wbc_output_t *out, step_t *s)
{
    const wbc_command_t *cmd = &in->cmd;
    const wbc_kin_t *k = &self->kin;
    s->nt = 0;
    for (int i = 0; i < 3; ++i) {
        s->ft_sum[i] = 0.0;
        s->mt_com[i] = 0.0;
    }
    for (int t = 0; t < CB_MAX_TASKS; ++t) {
        const wbc_task_point_t *tp = &self->cfg.task[t];
        double pb[3], vb[3], vw[3], vrel[3];
        wbc_kin_point_b(k, tp->link, tp->p_local_m, pb);
        to_w(s, pb, out->task_w_m[t]);
        const wbc_task_cmd_t *tc = &cmd->task[t];
        if (!tc->active || cmd->mode == WBC_MODE_IDLE) {
            continue;
        }
        wbc_kin_point_vel_b(k, tp->link, pb, vb);
        for (int i = 0; i < 3; ++i) {
            vrel[i] = vb[i] - s->org_v_b[i];
        }
        cb_m3_mul_v(s->R_wb, vrel, vw);
        /* (33) as printed: r̄_F^W = r_C + r̄_F, ṙ̄_F^W = ṙ_C + ṙ̄_F when com_relative */
        const double rel = tc->com_relative ? 1.0 : 0.0;
        double f35[3]; /* what (35) subtracts: f̄_F, and -f_ext of a known external force */
        for (int i = 0; i < 3; ++i) {
            const double tgt = tc->target_w_m[i] + rel * s->com_w[i];
            const double tgt_v = tc->target_vel_w_m_s[i] + rel * self->com_vel_w_m_s[i];
            out->f_F_N[t][i] = -tc->kp_N_m[i] * (out->task_w_m[t][i] - tgt) -
                               tc->kd_N_s_m[i] * (vw[i] - tgt_v) + tc->ff_force_w_N[i];
            s->f[s->cs.n + s->nt][i] = out->f_F_N[t][i];
            f35[i] = out->f_F_N[t][i] - tc->ext_force_w_N[i];
            s->ft_sum[i] += f35[i];
        }
        double r[3], m[3];
        for (int i = 0; i < 3; ++i) {
            r[i] = out->task_w_m[t][i] - s->com_w[i];
        }
        cb_v3_cross(r, f35, m);
        for (int i = 0; i < 3; ++i) {
            s->mt_com[i] += m[i];
        }
        memcpy(s->pc_b[s->cs.n + s->nt], pb, sizeof pb);
        s->link_c[s->cs.n + s->nt] = tp->link;
        ++s->nt;
    }
}

/* §III-C orientation tasks "implemented similarly to (33)" (wbc.h wbc_orient_task_cmd_t):
 * e_F = log(R_F R̄_F^T), m̄_F = -K_PO e_F - K_DO (ω_F - ω̄_F) + m_ff (world); their moment joins
 * the task moment about the CoM that (35) balances. */
static void tasks_orient(wbc_t *self, const wbc_input_t *in, step_t *s)
{
    const wbc_kin_t *k = &self->kin;
    s->nto = 0;
    if (self->orient_dirty) { /* the last step wrote them: zero (not every tick: MCU cost) */
        memset(self->orient_err_rad, 0, sizeof self->orient_err_rad);
        memset(self->orient_m_Nm, 0, sizeof self->orient_m_Nm);
        self->orient_dirty = 0;
    }
    if (in->cmd.mode == WBC_MODE_IDLE) {
        return;
    }
    for (int t = 0; t < CB_MAX_TASKS; ++t) {
        const wbc_orient_task_cmd_t *oc = &self->orient_task[t];
        if (!oc->active) {
            continue;
        }
        const int link = self->cfg.task[t].link;
        double R[9], Rt[9], E[9], e[3], w[3];
        cb_m3_mul(s->R_wb, k->R_b[link], R);
        cb_quat_to_R(oc->target_quat_w, Rt); /* normalised by wbc_set_orient_task */
        cb_m3_mul_t(R, Rt, E);
        cb_m3_log(E, e);
        cb_m3_mul_v(s->R_wb, k->w_b_rad_s[link], w);
        double *m = s->m_o[s->nto];
        for (int i = 0; i < 3; ++i) {
            m[i] = -oc->kp_Nm_rad[i] * e[i] - oc->kd_Nm_s_rad[i] * (w[i] - oc->target_w_rad_s[i]) +
                   oc->ff_moment_w_Nm[i];
            s->mt_com[i] += m[i];
            self->orient_err_rad[t][i] = e[i];
            self->orient_m_Nm[t][i] = m[i];
        }
        s->link_o[s->nto] = link;
        ++s->nto;
        self->orient_dirty = 1;
    }
}

/* Hung mode (supplementary video 1): base fixed, tau_j = -(gravity torque of the subtree)
 * + J^T f̄_F with absolute Jacobians. */
static void gcomp_hung(wbc_t *self, wbc_output_t *out, step_t *s)
{
    const double gvec[3] = {0.0, 0.0, -CB_GRAVITY_M_S2};
    wbc_kin_gravity_comp(&self->kin, s->R_wb, gvec, s->tau);
    if (s->nt > 0) {
        const int n = s->cs.n;
        wbc_kin_jtf(&self->kin, s->R_wb, s->nt, s->link_c + n, (const double(*)[3])(s->pc_b + n),
                    (const double(*)[3])(s->f + n), 0, 1, s->tau);
    }
    if (s->nto > 0) {
        wbc_kin_jtm(&self->kin, s->R_wb, s->nto, s->link_o, (const double(*)[3])s->m_o, 1, s->tau);
    }
    memcpy(out->base_moment_Nm, s->tau, sizeof out->base_moment_Nm);
}

/* P2: (29) CoM PD f_u with separate horizontal / vertical gains (+ M r̈̄_C), 0 in GCOMP;
 * lower bound on f̄_uz (§III-A) so the feet keep pushing. */
static void p2_com_force(const wbc_t *self, const wbc_input_t *in, wbc_output_t *out, step_t *s)
{
    const wbc_config_t *cfg = &self->cfg;
    const wbc_command_t *cmd = &in->cmd;
    double mtot = ctl_mass(self);
    double *f_u = s->f_u;
    f_u[0] = f_u[1] = f_u[2] = 0.0;
    if (cmd->mode == WBC_MODE_BALANCE) {
        const double kp[3] = {cmd->kp_com_xy_N_m, cmd->kp_com_xy_N_m, cmd->kp_com_z_N_m};
        const double kd[3] = {cmd->kd_com_xy_N_s_m, cmd->kd_com_xy_N_s_m, cmd->kd_com_z_N_s_m};
        for (int i = 0; i < 3; ++i) {
            f_u[i] = -kp[i] * (s->com_w[i] - cmd->com_target_w_m[i]) -
                     kd[i] * (self->com_vel_w_m_s[i] - cmd->com_vel_target_w_m_s[i]);
            if (cmd->flags & WBC_CMD_COM_FEEDFORWARD) {
                f_u[i] += mtot * cmd->com_acc_target_w_m_s2[i];
            }
        }
    }
    if (f_u[2] < cfg->fuz_min_N || f_u[2] > cfg->fuz_max_N) {
        f_u[2] = clampd(f_u[2], cfg->fuz_min_N, cfg->fuz_max_N);
        out->flags |= WBC_OUT_FUZ_LIMITED;
    }
}

/* P3: (11) desired GAF f̄_P = M g - f_u ((35): minus the task forces and, for the ZMP,
 * their moment about the CoM). */
static void p3_gaf(const wbc_t *self, const wbc_input_t *in, step_t *s)
{
    const double Mg[3] = {0.0, 0.0, -ctl_mass(self) * CB_GRAVITY_M_S2};
    s->comp35 = (in->cmd.flags & WBC_CMD_TASK_GAF_COMP) && s->nt + s->nto > 0;
    for (int i = 0; i < 3; ++i) {
        s->f_P[i] = Mg[i] - s->f_u[i] - (s->comp35 ? s->ft_sum[i] : 0.0);
    }
    s->mFx = s->comp35 ? s->mt_com[0] : 0.0;
    s->mFy = s->comp35 ? s->mt_com[1] : 0.0;
}

/* (30)-(31): simple ZMP of the GAF s->f_P, z_P = -z_C (with (35) the task moment about the
 * CoM is balanced too); (32): clamp into the CoP box and the support hull and, if it moved,
 * modify the horizontal GAF so the clamped point is the ZMP (and report f_u accordingly
 * when update_fu). */
static void zmp_cop_31_32(const wbc_t *self, wbc_output_t *out, step_t *s, int update_fu)
{
    const wbc_config_t *cfg = &self->cfg;
    const double Mg[3] = {0.0, 0.0, -ctl_mass(self) * CB_GRAVITY_M_S2};
    const double *com_w = s->com_w;
    double *f_P = s->f_P, *f_u = s->f_u;
    const int comp35 = s->comp35;
    const double mFx = s->mFx, mFy = s->mFy;
    double z_P = -com_w[2];
    double x_P = (z_P * f_P[0] + mFy) / f_P[2];
    double y_P = (z_P * f_P[1] - mFx) / f_P[2];
    out->zmp_w_m[0] = com_w[0] + x_P;
    out->zmp_w_m[1] = com_w[1] + y_P;
    double cx = com_w[0] + x_P, cy = com_w[1] + y_P;
    int clamped = 0;
    /* the desired-CoP box: ±cop_limit (Fig. 10) ∩ [cop_x_min, cop_x_max] (§III-D) */
    const double x_lo =
        cfg->cop_x_min_m > -cfg->cop_limit_x_m ? cfg->cop_x_min_m : -cfg->cop_limit_x_m;
    const double x_hi =
        cfg->cop_x_max_m < cfg->cop_limit_x_m ? cfg->cop_x_max_m : cfg->cop_limit_x_m;
    if (cx < x_lo || cx > x_hi || fabs(cy) > cfg->cop_limit_y_m) {
        cx = clampd(cx, x_lo, x_hi);
        cy = clampd(cy, -cfg->cop_limit_y_m, cfg->cop_limit_y_m);
        clamped = 1;
    }
    x_P = cx - com_w[0];
    y_P = cy - com_w[1];
    clamped |= cb_hull_clamp(&s->hull, cfg->hull_margin_m, &x_P, &y_P);
    if (clamped) {
        out->flags |= WBC_OUT_COP_CLAMPED;
        f_P[0] = (x_P * f_P[2] - mFy) / z_P;
        f_P[1] = (y_P * f_P[2] + mFx) / z_P;
        if (update_fu) {
            f_u[0] = Mg[0] - f_P[0] - (comp35 ? s->ft_sum[0] : 0.0);
            f_u[1] = Mg[1] - f_P[1] - (comp35 ? s->ft_sum[1] : 0.0);
        }
    }
    s->x_P = x_P;
    s->y_P = y_P;
    s->z_P = z_P;
}

/* (42): roll/pitch of cfg.orient_link by a PD moment T_o realised as a CoP shift
 * (T_o,y, -T_o,x) / f_zP (adding A_z#[...] to f̄_S), re-clamped into the hull. */
static void moment_orient_42(const wbc_t *self, const wbc_input_t *in, wbc_output_t *out, step_t *s)
{
    const wbc_config_t *cfg = &self->cfg;
    const wbc_command_t *cmd = &in->cmd;
    const wbc_kin_t *k = &self->kin;
    const double *R_wb = s->R_wb;
    double Rl[9];
    const double *Rb = k->R_b[cfg->orient_link];
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            Rl[3 * r + c] =
                R_wb[3 * r] * Rb[c] + R_wb[3 * r + 1] * Rb[3 + c] + R_wb[3 * r + 2] * Rb[6 + c];
        }
    }
    double zc[3] = {Rl[2], Rl[5], Rl[8]};
    double yaw = atan2(Rl[3], Rl[0]);
    double rr = cmd->orient_target_rp_rad[0], pp = cmd->orient_target_rp_rad[1];
    /* target z axis of Rz(yaw) Ry(pp) Rx(rr) */
    double zt0[3] = {cos(rr) * sin(pp), -sin(rr), cos(rr) * cos(pp)};
    double zt[3] = {cos(yaw) * zt0[0] - sin(yaw) * zt0[1], sin(yaw) * zt0[0] + cos(yaw) * zt0[1],
                    zt0[2]};
    double e[3], wl_w[3];
    cb_v3_cross(zc, zt, e);
    cb_m3_mul_v(R_wb, k->w_b_rad_s[cfg->orient_link], wl_w);
    double To_x = cmd->kp_orient_Nm_rad * e[0] - cmd->kd_orient_Nm_s_rad * wl_w[0];
    double To_y = cmd->kp_orient_Nm_rad * e[1] - cmd->kd_orient_Nm_s_rad * wl_w[1];
    s->x_P += To_y / s->f_P[2];
    s->y_P += -To_x / s->f_P[2];
    if (cb_hull_clamp(&s->hull, cfg->hull_margin_m, &s->x_P, &s->y_P)) {
        out->flags |= WBC_OUT_COP_CLAMPED;
    }
}

/* (36)-(41): yaw moment applied to the ground about the CoP: (40) heading PD (acts on the
 * robot, the ground receives the opposite) and (41) minus the task forces' yaw moment.
 * T_com: the same about the CoM, the B row of (37)-(38). */
static void moment_yaw_36_41(const wbc_t *self, const wbc_input_t *in, wbc_output_t *out, step_t *s)
{
    const wbc_command_t *cmd = &in->cmd;
    s->use_yaw = (cmd->flags & (WBC_CMD_YAW_CONTROL | WBC_CMD_YAW_SWING_COMP)) != 0;
    double T_cop = 0.0;
    if (cmd->flags & WBC_CMD_YAW_CONTROL) {
        double wz_w[3];
        cb_m3_mul_v(s->R_wb, self->kin.w_b_rad_s[0], wz_w);
        double e3 = out->base_rpy_w_rad[2] - cmd->heading_target_rad;
        e3 = atan2(sin(e3), cos(e3));
        double Tz1 = -cmd->kp_yaw_Nm_rad * e3 - cmd->kd_yaw_Nm_s_rad * wz_w[2]; /* (40) */
        T_cop += -Tz1;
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
        for (int t = 0; t < s->nto; ++t) { /* (41) for the orientation tasks' moments */
            T_cop -= s->m_o[t][2];
        }
    }
    out->T_z_Nm = T_cop;
    s->T_cop = T_cop;
    s->T_com = T_cop + s->x_P * s->f_P[1] - s->y_P * s->f_P[0]; /* B of (37) is about the CoM */
}

/* The desired CoP of the GAF s->f_P and the moments about it: (31)-(32), (42), (36)-(41).
 * Run for the GAF of (11) and again for the corrected GAF of (8)-(9), so that the CoP the
 * contact forces are distributed at is always the ZMP of the GAF they sum to. */
static void cop_and_moments(const wbc_t *self, const wbc_input_t *in, wbc_output_t *out, step_t *s,
                            int update_fu)
{
    zmp_cop_31_32(self, out, s, update_fu);
    if (in->cmd.flags & WBC_CMD_ORIENT_CONTROL) {
        moment_orient_42(self, in, out, s);
    }
    out->cop_w_m[0] = s->com_w[0] + s->x_P;
    out->cop_w_m[1] = s->com_w[1] + s->y_P;
    out->cop_w_m[2] = 0.0;
    moment_yaw_36_41(self, in, out, s);
}

/* P5: (22)/(27) (unilateral) + (25)-(26)/(39) at the desired CoP; with (8)-(9) the GAF
 * M g - f_v is distributed again. Writes f̄_S, f̄_P, f_u and the contact flags. */
static cb_status_t p5_distribute(wbc_t *self, const wbc_input_t *in, wbc_output_t *out, step_t *s)
{
    const wbc_config_t *cfg = &self->cfg;
    const wbc_command_t *cmd = &in->cmd;
    const double Mg[3] = {0.0, 0.0, -ctl_mass(self) * CB_GRAVITY_M_S2};
    double *f_P = s->f_P;
    int redis = 0;
    int weight = (cmd->flags & WBC_CMD_HORIZ_WEIGHT_NORMAL) != 0;
    cb_status_t st =
        distribute(&s->cs, s->x_P, s->y_P, f_P, s->T_com, s->use_yaw, weight, s->f, &redis);
    if (st != CB_OK) {
        return safe_output(self, in, out, CB_ERR_SINGULAR);
    }
    if ((cmd->flags & WBC_CMD_INERTIA_CORRECTION) && cmd->mode == WBC_MODE_BALANCE) {
        double f_v[3];
        if (inertia_correction(self, s->R_wb, in, s->link_c, (const double(*)[3])s->pc_b, s->cs.n,
                               (const double(*)[3])s->f, s->f_u, f_v)) {
            double fzP_new = Mg[2] - f_v[2] - (s->comp35 ? s->ft_sum[2] : 0.0);
            if (fzP_new < 0.0) {
                for (int i = 0; i < 3; ++i) {
                    f_P[i] = Mg[i] - f_v[i] - (s->comp35 ? s->ft_sum[i] : 0.0);
                }
                /* (8)-(9) with the corrected GAF: its own ZMP (31), re-clamped (32), so that
                 * ZMP = CoP again (f_u keeps its (29)/(32) value) */
                cop_and_moments(self, in, out, s, 0);
                st = distribute(&s->cs, s->x_P, s->y_P, f_P, s->T_com, s->use_yaw, weight, s->f,
                                &redis);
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
    memcpy(out->f_u_N, s->f_u, sizeof s->f_u);
    memcpy(out->f_P_N, f_P, sizeof s->f_P);
    for (int n = 0; n < s->cs.n; ++n) {
        int i = s->cidx[n];
        const double *f = s->f[n];
        memcpy(out->f_S_N[i], f, sizeof s->f[n]);
        out->contact_pushing[i] = f[2] < 0.0;
        double fh = sqrt(f[0] * f[0] + f[1] * f[1]); /* hypot within an ulp, inline */
        out->contact_friction_ok[i] = fh <= cfg->friction_mu * (-f[2]) + 1e-9;
        if (!out->contact_friction_ok[i]) {
            out->flags |= WBC_OUT_FRICTION_VIOLATED;
        }
    }
    return CB_OK;
}

/* P6: (28) + (34) tau = J_S^T f̄_S + J_F^T f̄_F (O(n) products, CoM-relative Jacobians);
 * §III-B option: the limb joints of active tasks get the G-comp-only distribution. */
static void p6_torques(wbc_t *self, const wbc_input_t *in, wbc_output_t *out, step_t *s)
{
    const wbc_config_t *cfg = &self->cfg;
    const wbc_command_t *cmd = &in->cmd;
    const wbc_kin_t *k = &self->kin;
    const double Mg[3] = {0.0, 0.0, -ctl_mass(self) * CB_GRAVITY_M_S2};
    const int nt = s->nt, comp35 = s->comp35, n = s->cs.n;
    /* the contact and task points in one O(n) pass: J_S^T f_S + J_F^T f_F */
    wbc_kin_jtf(k, s->R_wb, n + nt, s->link_c, (const double(*)[3])s->pc_b,
                (const double(*)[3])s->f, 1, 0, s->tau);
    if (s->nto > 0) { /* §III-C orientation tasks: tau += J_w^T m̄_F */
        wbc_kin_jtm(k, s->R_wb, s->nto, s->link_o, (const double(*)[3])s->m_o, 1, s->tau);
    }
    memcpy(out->base_moment_Nm, s->tau, sizeof out->base_moment_Nm);
    if ((cmd->flags & WBC_CMD_TASK_NO_BALANCE) && nt + s->nto > 0 &&
        cmd->mode == WBC_MODE_BALANCE) {
        const double z_P = s->z_P, mFx = s->mFx, mFy = s->mFy;
        int weight = (cmd->flags & WBC_CMD_HORIZ_WEIGHT_NORMAL) != 0;
        double fg_P[3], tau_g[WBC_NDOF];
        for (int i = 0; i < 3; ++i) {
            fg_P[i] = Mg[i] - (comp35 ? s->ft_sum[i] : 0.0);
        }
        double gx = (z_P * fg_P[0] + mFy) / fg_P[2], gy = (z_P * fg_P[1] - mFx) / fg_P[2];
        cb_hull_clamp(&s->hull, cfg->hull_margin_m, &gx, &gy);
        fg_P[0] = (gx * fg_P[2] - mFy) / z_P;
        fg_P[1] = (gy * fg_P[2] + mFx) / z_P;
        int r2 = 0;
        /* G-comp-only contact forces replace f̄_S in the first n rows (out->f_S_N has it),
         * the task forces stay */
        if (distribute(&s->cs, gx, gy, fg_P, gx * fg_P[1] - gy * fg_P[0], 0, weight, s->f, &r2) ==
            CB_OK) {
            wbc_kin_jtf(k, s->R_wb, n + nt, s->link_c, (const double(*)[3])s->pc_b,
                        (const double(*)[3])s->f, 1, 0, tau_g);
            if (s->nto > 0) {
                wbc_kin_jtm(k, s->R_wb, s->nto, s->link_o, (const double(*)[3])s->m_o, 1, tau_g);
            }
            for (int t = 0; t < CB_MAX_TASKS; ++t) {
                if (!cmd->task[t].active && !self->orient_task[t].active) {
                    continue;
                }
                for (int j = 0; j < CB_N_JOINTS; ++j) {
                    if (self->task_limb[t][j]) {
                        s->tau[3 + j] = tau_g[3 + j];
                    }
                }
            }
        }
    }
}

/* (15) damping injection -D q̇, optional posture springs (neither on trajectory joints,
 * whose torque is a feed-forward to their boards' position loops), P4 inactive joints
 * (tau = 0), saturation at cfg.tau_limit_Nm; never emits NaN. */
static cb_status_t step_output_15(const wbc_t *self, const wbc_input_t *in, wbc_output_t *out,
                                  const step_t *s)
{
    const wbc_config_t *cfg = &self->cfg;
    const wbc_command_t *cmd = &in->cmd;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        double t = s->tau[3 + j];
        if (!in->joint_traj[j]) { /* trajectory joints: feed-forward (28)+(34) only */
            t -= cfg->damping_Nm_s_rad[j] * in->dq_rad_s[j];
            if (cmd->flags & WBC_CMD_POSTURE) {
                t -= cfg->posture_kp_Nm_rad[j] * (in->q_rad[j] - cmd->q_ref_rad[j]);
            }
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
}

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
    const wbc_command_t *cmd = &in->cmd;
    step_t s;
    cb_status_t st = step_validate(self, in, out, &s);
    if (st != CB_OK) {
        return st;
    }
    p1_fk_stance(self, in, &s);
    st = step_attitude(self, in, out, &s);
    if (st != CB_OK) {
        return st;
    }
    p1_kinematics(self, in, out, &s);
    if (self->cfg.comest.enable) {
        comest_step(self, in, out, &s);
    }
    p4_contacts(self, in, out, &s);
    tasks_33(self, in, out, &s);
    tasks_orient(self, in, &s);
    memcpy(self->R_wb_last, s.R_wb, sizeof self->R_wb_last);
    self->R_wb_valid = 1;
    memset(s.tau, 0, sizeof s.tau);
    if (cmd->mode == WBC_MODE_IDLE) {
        out->mode = WBC_MODE_IDLE;
        out->status = CB_OK;
        return CB_OK; /* zero torque */
    }
    if (cmd->mode == WBC_MODE_GCOMP_HUNG) {
        gcomp_hung(self, out, &s);
    } else { /* GCOMP / BALANCE: P2-P6 */
        if (s.cs.n < 3) {
            return safe_output(self, in, out, CB_ERR_SINGULAR);
        }
        cb_hull_build(&s.hull, s.cs.n, s.cs.x, s.cs.y);
        if (s.hull.n < 3 || s.hull.area_m2 < 1e-6) {
            return safe_output(self, in, out, CB_ERR_SINGULAR); /* collinear: A_z A_z^T */
        }
        if (!(s.com_w[2] > self->cfg.min_com_height_m)) {
            return safe_output(self, in, out, CB_ERR_RANGE); /* (31) undefined */
        }
        p2_com_force(self, in, out, &s);
        p3_gaf(self, in, &s);
        cop_and_moments(self, in, out, &s, 1);
        st = p5_distribute(self, in, out, &s);
        if (st != CB_OK) {
            return st;
        }
        p6_torques(self, in, out, &s);
    }
    st = step_output_15(self, in, out, &s);
    if (self->cfg.comest.enable) { /* the command its load-pin tracking check compares with */
        memcpy(self->comest.tau_cmd_prev_Nm, out->tau_Nm, sizeof out->tau_Nm);
        self->comest.tau_cmd_prev_valid = st == CB_OK && cmd->mode != WBC_MODE_IDLE;
        self->comest.fuz_prev_N = st == CB_OK ? out->f_u_N[2] : 0.0;
    }
    return st;
}

cb_status_t wbc_set_orient_task(wbc_t *self, int t, const wbc_orient_task_cmd_t *cmd)
{
    if (self == NULL || cmd == NULL || t < 0 || t >= CB_MAX_TASKS) {
        return CB_ERR_ARG;
    }
    if (!cmd->active) {
        memset(&self->orient_task[t], 0, sizeof self->orient_task[t]);
        return CB_OK;
    }
    if (!all_finite(cmd->target_quat_w, 4) || !all_finite(cmd->target_w_rad_s, 3) ||
        !all_finite(cmd->kp_Nm_rad, 3) || !all_finite(cmd->kd_Nm_s_rad, 3) ||
        !all_finite(cmd->ff_moment_w_Nm, 3)) {
        return CB_ERR_NAN;
    }
    const double *q = cmd->target_quat_w;
    const double qn = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    int ok = qn >= 0.9 && qn <= 1.1 && cb_v3_norm(cmd->target_w_rad_s) <= WBC_ORIENT_RATE_MAX &&
             cb_v3_norm(cmd->ff_moment_w_Nm) <= WBC_ORIENT_FF_MAX;
    for (int i = 0; i < 3; ++i) {
        ok = ok && cmd->kp_Nm_rad[i] >= 0.0 && cmd->kp_Nm_rad[i] <= WBC_ORIENT_GAIN_MAX &&
             cmd->kd_Nm_s_rad[i] >= 0.0 && cmd->kd_Nm_s_rad[i] <= WBC_ORIENT_GAIN_MAX;
    }
    if (!ok) {
        return CB_ERR_RANGE;
    }
    wbc_orient_task_cmd_t c = *cmd;
    c.active = 1;
    for (int i = 0; i < 4; ++i) {
        c.target_quat_w[i] = q[i] / qn;
    }
    self->orient_task[t] = c;
    return CB_OK;
}

void wbc_set_attitude(wbc_t *self, const double q_wb[4])
{
    static const double w0[3] = {0.0, 0.0, 0.0};
    wbc_est_set(&self->est, q_wb, w0);
    self->com_prev_valid = 0; /* the next step seeds the CoM velocity from J ν */
}

int wbc_link_orientation_w(const wbc_t *self, int link, double R[9])
{
    if (self == NULL || R == NULL || link < 0 || link >= CB_N_LINKS || !self->R_wb_valid) {
        return 0;
    }
    cb_m3_mul(self->R_wb_last, self->kin.R_b[link], R);
    return 1;
}
