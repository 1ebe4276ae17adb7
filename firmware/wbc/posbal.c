/* Position-based balancer, the §V-A baseline (issue 14). See posbal.h.
 *
 * References (paper's numbering):
 *  [12] Takanishi et al. 1990: compensatory trunk motion computed from a ZMP model, local
 *       position servos.
 *  [13] Hirai et al. 1998 (Honda): GRF measured by foot force sensors; the desired ZMP is
 *       modified from the state of the CoM ("model ZMP control") and the waist is
 *       accelerated so that the actual ZMP tracks it; waist compensation.
 *  [K10] Kajita, Morisawa, Miura, Nakaoka, Harada, Kaneko, Kanehiro, Yokoi, "Biped walking
 *       stabilization based on linear inverted pendulum tracking", IROS 2010 (not cited by
 *       the paper): the foot force difference and foot damping controls, a published form
 *       of [13]'s ground reaction force control.
 *  [33] Sugihara & Nakamura 2002: (43) q' = J_P#(-r'_P), weighted pseudo-inverse
 *       J_P# = W^-1 J_P^T (J_P W^-1 J_P^T)^-1 (the paper's §V-A notation).
 */
#include "posbal.h"

#include <math.h>
#include <string.h>

#include "cb_model.h"
#include "math/cb_math3.h"

#ifndef M_PI /* strict C11 (the bare-metal build) has no M_PI */
#define M_PI 3.14159265358979323846
#endif

#define POSBAL_G 9.81

void posbal_config_default(posbal_config_t *cfg)
{
    if (cfg == NULL) {
        return;
    }
    memset(cfg, 0, sizeof *cfg);
    /* the values and their reasons: posbal_params.def (docs/comparison.md, "Gains") */
#define POSBAL_PARAM(field, def, lo, hi, unit, scen, note) cfg->field = (def);
#include "posbal_params.def"
#undef POSBAL_PARAM
    cfg->weighting = POSBAL_WEIGHT_WAIST;
}

/* every number of posbal_params.def finite and in its [lo, hi] */
static int config_in_range(const posbal_config_t *c)
{
    int ok = 1;
#define POSBAL_PARAM(field, def, lo, hi, unit, scen, note)                                         \
    ok = ok && isfinite(c->field) && c->field >= (lo) && c->field <= (hi);
#include "posbal_params.def"
#undef POSBAL_PARAM
    return ok;
}

cb_status_t posbal_init(posbal_t *self, const posbal_config_t *cfg)
{
    if (self == NULL) {
        return CB_ERR_ARG;
    }
    posbal_config_t c;
    if (cfg == NULL) {
        posbal_config_default(&c);
    } else {
        c = *cfg;
    }
    if (!config_in_range(&c) ||
        (c.weighting != POSBAL_WEIGHT_WAIST && c.weighting != POSBAL_WEIGHT_TRUNK)) {
        return CB_ERR_ARG;
    }
    memset(self, 0, sizeof *self);
    self->cfg = c;
    return CB_OK;
}

void posbal_reset(posbal_t *self)
{
    if (self != NULL) {
        self->started = 0;
    }
}

int posbal_solve_index(int joint)
{
    if (joint >= CB_J_R_HIP_FLEX && joint <= CB_J_L_ANKLE_ABD) {
        return 3 + joint;
    }
    if (joint >= CB_J_TORSO_FLEX && joint <= CB_J_TORSO_ROT) {
        return 3 + 14 + (joint - CB_J_TORSO_FLEX);
    }
    return -1;
}

/* ---- small helpers ---------------------------------------------------------------------- */
static void rpy_to_R(const double rpy[3], double R[9])
{
    const double cr = cos(rpy[0]), sr = sin(rpy[0]), cp = cos(rpy[1]), sp = sin(rpy[1]);
    const double cy = cos(rpy[2]), sy = sin(rpy[2]);
    /* R = Rz(yaw) Ry(pitch) Rx(roll) */
    R[0] = cy * cp;
    R[1] = cy * sp * sr - sy * cr;
    R[2] = cy * sp * cr + sy * sr;
    R[3] = sy * cp;
    R[4] = sy * sp * sr + cy * cr;
    R[5] = sy * sp * cr - cy * sr;
    R[6] = -sp;
    R[7] = cp * sr;
    R[8] = cp * cr;
}

/* Orientation error as a rotation vector (world), small-angle form: e = 1/2 sum_i r_i x rd_i
 * (Luh, Walker, Paul 1980), r_i the columns of the current R, rd_i of the desired. */
static void orient_err(const double R[9], const double Rd[9], double e[3])
{
    e[0] = e[1] = e[2] = 0.0;
    for (int i = 0; i < 3; ++i) {
        const double r[3] = {R[i], R[3 + i], R[6 + i]}, rd[3] = {Rd[i], Rd[3 + i], Rd[6 + i]};
        double c[3];
        cb_v3_cross(r, rd, c);
        for (int k = 0; k < 3; ++k) {
            e[k] += 0.5 * c[k];
        }
    }
}

/* R <- Rot(w) R, Rodrigues, w a rotation vector in the world frame */
static void rotate_world(double R[9], const double w[3])
{
    const double th = sqrt(cb_v3_dot(w, w));
    if (th < 1e-12) {
        return;
    }
    const double u[3] = {w[0] / th, w[1] / th, w[2] / th};
    double Q[9];
    cb_rot_axis_angle(u, th, Q);
    cb_m3_mul(Q, R, R);
}

/* In-place Cholesky solve of the SPD n x n system A x = b (A overwritten). 0 on success. */
static int chol_solve(double *A, int n, double *b)
{
    for (int j = 0; j < n; ++j) {
        double d = A[j * n + j];
        for (int k = 0; k < j; ++k) {
            d -= A[j * n + k] * A[j * n + k];
        }
        if (!(d > 1e-14)) {
            return -1;
        }
        d = sqrt(d);
        A[j * n + j] = d;
        for (int i = j + 1; i < n; ++i) {
            double s = A[i * n + j];
            for (int k = 0; k < j; ++k) {
                s -= A[i * n + k] * A[j * n + k];
            }
            A[i * n + j] = s / d;
        }
    }
    for (int i = 0; i < n; ++i) { /* L y = b */
        double s = b[i];
        for (int k = 0; k < i; ++k) {
            s -= A[i * n + k] * b[k];
        }
        b[i] = s / A[i * n + i];
    }
    for (int i = n - 1; i >= 0; --i) { /* L^T x = y */
        double s = b[i];
        for (int k = i + 1; k < n; ++k) {
            s -= A[k * n + i] * b[k];
        }
        b[i] = s / A[i * n + i];
    }
    return 0;
}

static void sole_local(int s, double p[3])
{
    const cb_sole_desc_t *sd = &cb_soles[s];
    p[0] = sd->center_m[0];
    p[1] = sd->center_m[1];
    p[2] = sd->center_m[2] - 0.5 * sd->size_m[2];
}

static double clampd(double x, double lo, double hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

/* The reference posture's sole poses in the support frame (world-oriented, origin at the
 * base for now): position of the sole centre relative to the CoM and orientation. */
static void sole_pose(const posbal_t *self, int s, double rel_com_w[3], double Rs[9])
{
    const wbc_kin_t *k = &self->kin;
    double pl[3], pb[3], d[3];
    sole_local(s, pl);
    wbc_kin_point_b(k, cb_soles[s].link, pl, pb);
    for (int i = 0; i < 3; ++i) {
        d[i] = pb[i] - k->com_b_m[i];
    }
    cb_m3_mul_v(self->R, d, rel_com_w);
    cb_m3_mul(self->R, k->R_b[cb_soles[s].link], Rs);
}

static void start(posbal_t *self, const posbal_input_t *in)
{
    memcpy(self->q_ref, in->q_rad, sizeof self->q_ref);
    memcpy(self->q0, in->q_rad, sizeof self->q0);
    rpy_to_R(in->base_rpy_rad, self->R);
    memcpy(self->R0, self->R, sizeof self->R0);
    wbc_kin_fk(&self->kin, self->q_ref);
    double rel[2][3];
    for (int s = 0; s < 2; ++s) {
        sole_pose(self, s, rel[s], self->footR0[s]);
    }
    /* support frame: origin between the sole centres (§IV-B's choice), world-oriented;
     * the CoM is at -(mean of rel) */
    for (int i = 0; i < 3; ++i) {
        const double mid = 0.5 * (rel[0][i] + rel[1][i]);
        self->r_d[i] = -mid;
        self->v_d[i] = self->a_d[i] = 0.0;
        for (int s = 0; s < 2; ++s) {
            self->foot0_m[s][i] = rel[s][i] - mid;
        }
    }
    self->z_c = self->r_d[2];
    self->r_start[0] = self->r_d[0];
    self->r_start[1] = self->r_d[1];
    /* the soles' bounding box (support frame) from the preset corners, minus the margin */
    self->box_lo[0] = self->box_lo[1] = 1e9;
    self->box_hi[0] = self->box_hi[1] = -1e9;
    for (int c = 0; c < CB_N_CONTACTS; ++c) {
        for (int s = 0; s < 2; ++s) {
            if (cb_contacts[c].link != cb_soles[s].link) {
                continue;
            }
            double pl[3], d[3], dw[3];
            sole_local(s, pl);
            for (int i = 0; i < 3; ++i) {
                d[i] = cb_contacts[c].pos_m[i] - pl[i];
            }
            cb_m3_mul_v(self->footR0[s], d, dw);
            for (int i = 0; i < 2; ++i) {
                const double x = self->foot0_m[s][i] + dw[i];
                self->box_lo[i] = x < self->box_lo[i] ? x : self->box_lo[i];
                self->box_hi[i] = x > self->box_hi[i] ? x : self->box_hi[i];
            }
        }
    }
    for (int i = 0; i < 2; ++i) {
        self->box_lo[i] += self->cfg.support_margin_m;
        self->box_hi[i] -= self->cfg.support_margin_m;
        if (self->box_lo[i] > self->box_hi[i]) {
            self->box_lo[i] = self->box_hi[i] = 0.5 * (self->box_lo[i] + self->box_hi[i]);
        }
        self->d_f[i] = 0.0;
    }
    self->dz = 0.0;
    memset(self->th, 0, sizeof self->th);
    self->phi[0] = self->phi[1] = 0.0;
    self->started = 1;
}

/* Sensed ZMP (support frame) from the foot F/T sensors. Per sole, with the sensor at the
 * sole's bottom centre: p = (-M_y / F_z, M_x / F_z) in the foot frame (the CoP of the
 * ground force on a flat sole); the ZMP of both feet is their F_z-weighted mean (the GRF
 * measurement of [13]; e.g. Kajita et al., "Introduction to humanoid robotics", ch. 3). */
static int sensed_zmp(const posbal_t *self, const posbal_input_t *in, double p[2], double fz[2])
{
    double acc[2] = {0, 0}, fsum = 0.0;
    for (int s = 0; s < 2; ++s) {
        const double *F = in->ft_force_N[s], *M = in->ft_moment_Nm[s];
        fz[s] = F[2];
        if (!(F[2] > self->cfg.fz_min_N)) {
            continue;
        }
        const double cop_f[3] = {-M[1] / F[2], M[0] / F[2], 0.0};
        double cw[3];
        cb_m3_mul_v(self->footR0[s], cop_f, cw);
        for (int i = 0; i < 2; ++i) {
            acc[i] += F[2] * (self->foot0_m[s][i] + cw[i]);
        }
        fsum += F[2];
    }
    if (!(fsum > self->cfg.fz_min_N)) {
        return 0;
    }
    p[0] = acc[0] / fsum;
    p[1] = acc[1] / fsum;
    return 1;
}

/* posbal_step's input check: 1 if any input is not finite */
static int inputs_bad(const posbal_input_t *in)
{
    int bad = 0;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        bad |= !isfinite(in->q_rad[j]);
    }
    for (int s = 0; s < 2; ++s) {
        for (int i = 0; i < 3; ++i) {
            bad |= !isfinite(in->ft_force_N[s][i]) || !isfinite(in->ft_moment_Nm[s][i]);
            bad |= !isfinite(in->base_rpy_rad[i]);
        }
    }
    bad |= !isfinite(in->com_offset_m[0]) || !isfinite(in->com_offset_m[1]);
    return bad;
}

/* 2. ZMP feedback on the CoM reference and the critically damped reference model */
static void zmp_feedback(posbal_t *self, const posbal_input_t *in, double dt, const double p_s[2],
                         double p_m[2], posbal_output_t *out)
{
    const posbal_config_t *c = &self->cfg;
    const double a_f = 1.0 - exp(-2.0 * M_PI * c->zmp_filter_hz * dt);
    double tgt[2];
    for (int i = 0; i < 2; ++i) {
        p_m[i] = self->r_d[i] - self->z_c / POSBAL_G * self->a_d[i];
        if (out->zmp_valid && in->balance) {
            self->d_f[i] += a_f * ((p_s[i] - p_m[i]) - self->d_f[i]);
        } else if (!in->balance) {
            self->d_f[i] = 0.0;
        }
        /* desired CoM moved against the ZMP error: at equilibrium the sensed ZMP sits at
         * r_bar (k_zmp = 1); clamped into the support */
        const double rbar = in->com_hold ? self->r_start[i] : in->com_offset_m[i];
        tgt[i] = in->balance ? rbar - c->k_zmp * self->d_f[i] : self->r_d[i];
        tgt[i] = clampd(tgt[i], self->box_lo[i], self->box_hi[i]);
        /* critically damped reference: r''_d = w_n^2 (r_tgt - r_d) - 2 zeta w_n r'_d */
        self->a_d[i] = c->omega_n_rad_s * c->omega_n_rad_s * (tgt[i] - self->r_d[i]) -
                       2.0 * c->zeta * c->omega_n_rad_s * self->v_d[i];
        self->v_d[i] += self->a_d[i] * dt;
        if (fabs(self->v_d[i]) > c->com_rate_max_m_s) {
            self->v_d[i] = copysign(c->com_rate_max_m_s, self->v_d[i]);
        }
        self->r_d[i] += self->v_d[i] * dt;
        out->zmp_sensed_m[i] = p_s[i];
        out->zmp_model_m[i] = p_m[i];
        out->zmp_err_f_m[i] = self->d_f[i];
        out->com_tgt_m[i] = tgt[i];
    }
}

/* 4. ground reaction force control: foot force difference and foot damping */
static void grf_control(posbal_t *self, const posbal_input_t *in, const double p_m[2], double dt,
                        posbal_output_t *out)
{
    const posbal_config_t *c = &self->cfg;
    const double fz_tot = out->fz_N[0] + out->fz_N[1];
    if (in->balance && fz_tot > 2.0 * c->fz_min_N) {
        const double yr = self->foot0_m[0][1], yl = self->foot0_m[1][1];
        const double alpha =
            fabs(yl - yr) > 1e-6 ? clampd((p_m[1] - yr) / (yl - yr), 0.0, 1.0) : 0.5;
        /* foot force difference control: dz' = K ((f_L - f_R) - (f_L,d - f_R,d)) - dz / T
         * (no leak here: a standing robot keeps the step it found) */
        const double dfd = (2.0 * alpha - 1.0) * fz_tot;
        self->dz += c->fz_diff_gain_m_Ns * ((out->fz_N[1] - out->fz_N[0]) - dfd) * dt;
        self->dz = clampd(self->dz, -c->fz_diff_max_m, c->fz_diff_max_m);
        /* foot damping control: theta' = (M_sensed - M_desired) / D - theta / T_leak, roll
         * about the sole's x, pitch about its y; M_desired puts the sole's CoP at
         * (p_model,x - sole_x, 0) in the sole frame: M_x = y F_z, M_y = -x F_z */
        for (int s = 0; s < 2; ++s) {
            const double F = in->ft_force_N[s][2];
            if (!(F > c->fz_min_N)) {
                self->th[s][0] -= self->th[s][0] / c->foot_leak_s * dt;
                self->th[s][1] -= self->th[s][1] / c->foot_leak_s * dt;
                continue;
            }
            const double md[2] = {0.0, -(p_m[0] - self->foot0_m[s][0]) * F};
            for (int a = 0; a < 2; ++a) {
                self->th[s][a] += ((in->ft_moment_Nm[s][a] - md[a]) / c->foot_damping_Nms_rad -
                                   self->th[s][a] / c->foot_leak_s) *
                                  dt;
                self->th[s][a] = clampd(self->th[s][a], -c->foot_rot_max_rad, c->foot_rot_max_rad);
            }
        }
    } else if (!in->balance) {
        self->dz = 0.0;
        memset(self->th, 0, sizeof self->th);
    }
}

/* 5. body inclination control; Rb_des: the pelvis target */
static void body_inclination(posbal_t *self, const posbal_input_t *in, double dt,
                             posbal_output_t *out, double Rb_des[9])
{
    const posbal_config_t *c = &self->cfg;
    if (in->balance) {
        const double ref_rp[2] = {atan2(self->R[7], self->R[8]), -asin(clampd(self->R[6], -1, 1))};
        for (int a = 0; a < 2; ++a) {
            self->phi[a] += (-c->body_kp_1_s * (in->base_rpy_rad[a] - ref_rp[a]) -
                             self->phi[a] / c->body_leak_s) *
                            dt;
            self->phi[a] = clampd(self->phi[a], -c->body_rot_max_rad, c->body_rot_max_rad);
        }
    } else {
        self->phi[0] = self->phi[1] = 0.0;
    }
    out->body_rot_rad[0] = self->phi[0];
    out->body_rot_rad[1] = self->phi[1];
    {
        /* pelvis target: R0 turned by phi about the world x (roll) and y (pitch) axes */
        const double w[3] = {self->phi[0], self->phi[1], 0.0};
        memcpy(Rb_des, self->R0, sizeof self->R0);
        rotate_world(Rb_des, w);
    }
}

/* the sole targets of (43) from the force control's dz and foot rotations */
static void sole_targets(const posbal_t *self, posbal_output_t *out, double foot_des[2][3],
                         double footR_des[2][9])
{
    out->foot_dz_m = self->dz;
    memcpy(out->foot_rot_rad, self->th, sizeof out->foot_rot_rad);
    /* the sole targets of (43): heights apart by dz, orientations rotated in the sole frame */
    for (int s = 0; s < 2; ++s) {
        memcpy(foot_des[s], self->foot0_m[s], sizeof foot_des[s]);
        foot_des[s][2] += (s == 1 ? 0.5 : -0.5) * self->dz;
        const double cr = cos(self->th[s][0]), sr = sin(self->th[s][0]);
        const double cp = cos(self->th[s][1]), sp = sin(self->th[s][1]);
        const double Rl[9] = {cp, 0.0, sp, sr * sp, cr, -sr * cp, -cr * sp, sr, cr * cp};
        cb_m3_mul(self->footR0[s], Rl, footR_des[s]); /* Rx(roll) Ry(pitch), sole frame */
    }
}

/* 3. (43)'s task rows x' and J on the reference model. @return the largest task error */
static double task_rows(posbal_t *self, double foot_des[2][3], double footR_des[2][9],
                        const double Rb_des[9], double xdot[POSBAL_N_ROWS])
{
    const posbal_config_t *c = &self->cfg;
    wbc_kin_fk(&self->kin, self->q_ref);
    double *J = self->J;
    memset(J, 0, sizeof self->J);
    double emax = 0.0;
    for (int s = 0; s < 2; ++s) {
        double rel[3], Rs[9], pl[3], e[3];
        sole_pose(self, s, rel, Rs);
        sole_local(s, pl);
        wbc_kin_jacobian(&self->kin, self->R, cb_soles[s].link, pl, 1, self->Jfull);
        for (int r = 0; r < 3; ++r) {
            const double des = foot_des[s][r] - self->r_d[r];
            const double err = des - rel[r];
            emax = fabs(err) > emax ? fabs(err) : emax;
            xdot[3 * s + r] = -self->v_d[r] + c->clik_1_s * err;
            for (int col = 0; col < 3; ++col) {
                J[(3 * s + r) * POSBAL_N_SOLVE + col] = self->Jfull[r * WBC_NDOF + col];
            }
            for (int j = 0; j < CB_N_JOINTS; ++j) {
                const int u = posbal_solve_index(j);
                if (u >= 0) {
                    J[(3 * s + r) * POSBAL_N_SOLVE + u] = self->Jfull[r * WBC_NDOF + 3 + j];
                }
            }
        }
        /* sole angular velocity = w_base + sum over its ancestors of R a_j q'_j */
        orient_err(Rs, footR_des[s], e);
        for (int r = 0; r < 3; ++r) {
            emax = fabs(e[r]) > emax ? fabs(e[r]) : emax;
            xdot[6 + 3 * s + r] = c->clik_1_s * e[r];
            J[(6 + 3 * s + r) * POSBAL_N_SOLVE + r] = 1.0;
        }
        for (int j = 0; j < CB_N_JOINTS; ++j) {
            const int u = posbal_solve_index(j);
            if (u < 0 || !wbc_kin_is_ancestor(j, cb_soles[s].link)) {
                continue;
            }
            double aw[3];
            cb_m3_mul_v(self->R, self->kin.a_b[j], aw);
            for (int r = 0; r < 3; ++r) {
                J[(6 + 3 * s + r) * POSBAL_N_SOLVE + u] = aw[r];
            }
        }
    }
    {
        double e[3];
        orient_err(self->R, Rb_des, e);
        for (int r = 0; r < 3; ++r) {
            emax = fabs(e[r]) > emax ? fabs(e[r]) : emax;
            xdot[12 + r] = c->clik_1_s * e[r];
            J[(12 + r) * POSBAL_N_SOLVE + r] = 1.0;
        }
    }
    return emax;
}

/* (43): q' = J_P# x' + (I - J_P# J_P) z, weighted, damped; *scale_out: the rate limit */
static cb_status_t solve_rates(posbal_t *self, const double xdot[POSBAL_N_ROWS],
                               double qd[POSBAL_N_SOLVE], double *scale_out, posbal_output_t *out)
{
    const posbal_config_t *c = &self->cfg;
    const double *J = self->J;
    /* W: (43)'s weighting. waist ([13]): legs cheap, torso expensive; trunk ([12]): reverse */
    double winv[POSBAL_N_SOLVE];
    for (int u = 0; u < POSBAL_N_SOLVE; ++u) {
        const int leg = u >= 3 && u < 17, torso = u >= 17;
        const double w = u < 3 ? c->w_base
                         : leg ? (c->weighting == POSBAL_WEIGHT_WAIST ? c->w_cheap : c->w_expensive)
                         : torso
                             ? (c->weighting == POSBAL_WEIGHT_WAIST ? c->w_expensive : c->w_cheap)
                             : c->w_cheap;
        winv[u] = 1.0 / w;
    }
    /* null-space motion z: back toward the initial posture (joints only) */
    double z[POSBAL_N_SOLVE] = {0};
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        const int u = posbal_solve_index(j);
        if (u >= 0) {
            z[u] = c->null_kp_1_s * (self->q0[j] - self->q_ref[j]);
        }
    }
    /* q' = z + W^-1 J^T (J W^-1 J^T + lambda^2 I)^-1 (x' - J z) = J_P# x' + (I - J_P# J_P) z */
    double y[POSBAL_N_ROWS];
    for (int r = 0; r < POSBAL_N_ROWS; ++r) {
        double s = xdot[r];
        for (int u = 0; u < POSBAL_N_SOLVE; ++u) {
            s -= J[r * POSBAL_N_SOLVE + u] * z[u];
        }
        y[r] = s;
        for (int r2 = 0; r2 <= r; ++r2) {
            double a = 0.0;
            for (int u = 0; u < POSBAL_N_SOLVE; ++u) {
                a += J[r * POSBAL_N_SOLVE + u] * winv[u] * J[r2 * POSBAL_N_SOLVE + u];
            }
            self->A[r * POSBAL_N_ROWS + r2] = self->A[r2 * POSBAL_N_ROWS + r] = a;
        }
        self->A[r * POSBAL_N_ROWS + r] += c->lambda * c->lambda;
    }
    if (chol_solve(self->A, POSBAL_N_ROWS, y) != 0) {
        out->status = CB_ERR_SINGULAR;
        memcpy(out->q_des_rad, self->q_ref, sizeof out->q_des_rad);
        return out->status;
    }
    double scale = 1.0;
    for (int u = 0; u < POSBAL_N_SOLVE; ++u) {
        double s = z[u];
        for (int r = 0; r < POSBAL_N_ROWS; ++r) {
            s += winv[u] * J[r * POSBAL_N_SOLVE + u] * y[r];
        }
        qd[u] = s;
        if (u >= 3 && fabs(s) * scale > c->dq_max_rad_s) {
            scale = c->dq_max_rad_s / fabs(s);
        }
    }
    *scale_out = scale;
    return CB_OK;
}

/* integrate the reference (joints within their limits, the pelvis attitude) */
static void integrate(posbal_t *self, const double qd[POSBAL_N_SOLVE], double scale, double dt,
                      posbal_output_t *out)
{
    /* integrate the reference: joints, and the pelvis attitude the feet constraints imply */
    double w[3];
    for (int r = 0; r < 3; ++r) {
        w[r] = qd[r] * scale * dt;
    }
    rotate_world(self->R, w);
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        const int u = posbal_solve_index(j);
        double dq = 0.0;
        if (u >= 0) {
            dq = qd[u] * scale;
            const double lo = cb_joints[j].lower_rad + 0.02, hi = cb_joints[j].upper_rad - 0.02;
            self->q_ref[j] = clampd(self->q_ref[j] + dq * dt, lo, hi);
        }
        out->q_des_rad[j] = self->q_ref[j];
        out->dq_des_rad_s[j] = dq;
    }
    for (int i = 0; i < 3; ++i) {
        out->com_ref_m[i] = self->r_d[i];
    }
}

cb_status_t posbal_step(posbal_t *self, const posbal_input_t *in, posbal_output_t *out)
{
    if (self == NULL || in == NULL || out == NULL) {
        return CB_ERR_ARG;
    }
    const int bad = inputs_bad(in);
    if (!self->started && bad) {
        memset(out, 0, sizeof *out);
        out->status = CB_ERR_NAN;
        return CB_ERR_NAN; /* nothing to hold yet: the caller keeps the boards off */
    }
    if (!self->started) {
        start(self, in);
        self->t_prev_us = in->t_us - CB_WBC_PERIOD_US;
    }
    memset(out, 0, sizeof *out);
    double dt = (double)(in->t_us - self->t_prev_us) * 1e-6;
    if (bad || !(dt > 0.0)) {
        out->status = bad ? CB_ERR_NAN : CB_ERR_ARG; /* hold the references */
        memcpy(out->q_des_rad, self->q_ref, sizeof out->q_des_rad);
        return out->status;
    }
    self->t_prev_us = in->t_us;
    dt = dt > 0.01 ? 0.01 : dt;

    /* 1. sensed ZMP (foot F/T sensors) */
    double p_s[2] = {0, 0};
    out->zmp_valid = (uint8_t)sensed_zmp(self, in, p_s, out->fz_N);

    /* 2. ZMP feedback on the CoM reference ([13] as described in §V-A). The ZMP that the
     * reference motion produces by itself, cart-table model of [12]/[13]:
     *     p_model = r_d - (z_c / g) r''_d,
     * so d = p_sensed - p_model is the part of the ZMP the reference does not explain
     * (external force, model error, servo sag). */
    double p_m[2];
    zmp_feedback(self, in, dt, p_s, p_m, out);
    self->v_d[2] = self->a_d[2] = 0.0; /* height held */

    /* 4. ground reaction force control ([13]; [K10]'s discrete form), while balancing and
     * while the sensors see the robot standing. It tracks the model's ZMP p_model (the
     * desired ZMP of [13]; ZMP feedback above moves the model): p_model's lateral position
     * between the sole centres shares the sensed total normal force between the soles
     * (alpha: share of the left sole), its x is each sole's own CoP target. */
    grf_control(self, in, p_m, dt, out);
    /* 5. body inclination control: measured pelvis roll/pitch (IMU) against the reference's
     * (R = Rz Ry Rx: pitch = -asin R31, roll = atan2(R32, R33)) */
    double Rb_des[9];
    body_inclination(self, in, dt, out, Rb_des);
    double foot_des[2][3], footR_des[2][9];
    sole_targets(self, out, foot_des, footR_des);

    /* 3. (43) on the reference model: rows = sole positions relative to the CoM (their
     * desired rate is -r'_d, [33]'s "-r'_P"), sole orientations and pelvis orientation held;
     * each with the closed-loop IK error term clik * (desired - current). */
    double xdot[POSBAL_N_ROWS];
    out->task_err_max = task_rows(self, foot_des, footR_des, Rb_des, xdot);
    double qd[POSBAL_N_SOLVE], scale = 1.0;
    const cb_status_t st = solve_rates(self, xdot, qd, &scale, out);
    if (st != CB_OK) {
        return st;
    }
    out->rate_limited = scale < 1.0;
    integrate(self, qd, scale, dt, out);
    out->status = CB_OK;
    return CB_OK;
}
