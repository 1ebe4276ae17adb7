/* Online CoM offset and mass estimator from the legs' joint torques (issue 26). See
 * wbc_comest.h for the equations and the references, docs/wbc.md for the tuning. */
#include "wbc_comest.h"

#include <math.h>
#include <string.h>

void wbc_comest_config_default(wbc_comest_config_t *c)
{
    memset(c, 0, sizeof *c);
    c->enable = 0;
    c->method = WBC_COMEST_LS;
    c->adapt_mass = 1;
    c->mass_source = WBC_COMEST_MASS_DOB;
    /* the numbers and their meaning: wbc_comest_params.def (docs/parameters.md) */
#define COMEST_PARAM(field, def, lo, hi, lo_open, hi_open, unit, note) c->field = (def);
#include "wbc_comest_params.def"
#undef COMEST_PARAM
}

int wbc_comest_config_valid(const wbc_comest_config_t *c)
{
    if (c == NULL || (c->enable != 0 && c->enable != 1) ||
        (c->method != WBC_COMEST_LS && c->method != WBC_COMEST_COP_INTEGRAL) ||
        (c->adapt_mass != 0 && c->adapt_mass != 1) ||
        (c->mass_source != WBC_COMEST_MASS_PINS && c->mass_source != WBC_COMEST_MASS_DOB)) {
        return 0;
    }
    int ok = 1; /* every number of wbc_comest_params.def finite and inside its range */
#define COMEST_PARAM(field, def, lo, hi, lo_open, hi_open, unit, note)                             \
    ok = ok && isfinite(c->field) && ((lo_open) ? c->field > (lo) : c->field >= (lo)) &&           \
         ((hi_open) ? c->field < (hi) : c->field <= (hi));
#include "wbc_comest_params.def"
#undef COMEST_PARAM
    return ok;
}

void wbc_comest_reset(wbc_comest_t *e, double mass_model_kg)
{
    memset(e, 0, sizeof *e);
    e->mass_kg = mass_model_kg;
    e->mass_model_kg = mass_model_kg;
}

/* ---- measurement: the statics of each leg, least squares ------------------------------ */

/* The leg joints of sole s, from the pelvis to the foot (WBC_COMEST_LEG_JOINTS of them);
 * returns their number (the model's chain from the foot link up to the base). */
static int leg_joints(int sole, int j_out[WBC_COMEST_LEG_JOINTS])
{
    int l = cb_soles[sole].link, n = 0, tmp[CB_N_JOINTS];
    while (l > 0 && n < CB_N_JOINTS) {
        int j = cb_links[l].parent_joint;
        if (j < 0) {
            break;
        }
        tmp[n++] = j;
        l = cb_joints[j].parent_link;
    }
    if (n != WBC_COMEST_LEG_JOINTS) {
        return 0;
    }
    for (int i = 0; i < n; ++i) {
        j_out[i] = tmp[n - 1 - i];
    }
    return n;
}

/* Solves the 6 x 6 SPD system H x = r in place by Cholesky; 0 if not positive definite. */
static int chol6(double H[6][6], double r[6])
{
    double tr = 0.0;
    for (int i = 0; i < 6; ++i) {
        tr += H[i][i];
    }
    for (int i = 0; i < 6; ++i) {
        for (int j = 0; j <= i; ++j) {
            double s = H[i][j];
            for (int k = 0; k < j; ++k) {
                s -= H[i][k] * H[j][k];
            }
            if (i == j) {
                if (!(s > 1e-10 * tr)) {
                    return 0;
                }
                H[i][i] = sqrt(s);
            } else {
                H[i][j] = s / H[j][j];
            }
        }
    }
    for (int i = 0; i < 6; ++i) { /* L y = r */
        double s = r[i];
        for (int k = 0; k < i; ++k) {
            s -= H[i][k] * r[k];
        }
        r[i] = s / H[i][i];
    }
    for (int i = 5; i >= 0; --i) { /* L^T x = y */
        double s = r[i];
        for (int k = i + 1; k < 6; ++k) {
            s -= H[k][i] * r[k];
        }
        r[i] = s / H[i][i];
    }
    return 1;
}

/* One leg: A w = b (wbc_comest.h), w = (F, N) in the base frame at the sole point p_b.
 * Columns scaled (forces by 1, moments by 1/ls) so the normal equations stay conditioned. */
static int leg_wrench(const wbc_kin_t *k, const double g_b[3], const double tau[CB_N_JOINTS],
                      int sole, const double p_b[3], double F_b[3], double N_b[3], double *resid)
{
    int jl[WBC_COMEST_LEG_JOINTS];
    if (leg_joints(sole, jl) != WBC_COMEST_LEG_JOINTS) {
        return 0;
    }
    const double ls = 0.1; /* m: moment columns in N * 0.1 m */
    double A[WBC_COMEST_LEG_JOINTS][6], b[WBC_COMEST_LEG_JOINTS];
    for (int r = 0; r < WBC_COMEST_LEG_JOINTS; ++r) {
        const int j = jl[r], l = j + 1;
        const double *a = k->a_b[j], *o = k->o_b_m[l];
        double rr[3] = {p_b[0] - o[0], p_b[1] - o[1], p_b[2] - o[2]}, axr[3], d[3], dxg[3];
        cb_v3_cross(a, rr, axr);
        for (int c = 0; c < 3; ++c) {
            A[r][c] = axr[c];
            A[r][3 + c] = a[c] * ls;
            d[c] = k->ssub_b[l][c] - k->msub_kg[l] * o[c];
        }
        cb_v3_cross(d, g_b, dxg);
        b[r] = -tau[j] - cb_v3_dot(a, dxg);
    }
    double H[6][6], x[6];
    for (int i = 0; i < 6; ++i) {
        double s = 0.0;
        for (int r = 0; r < WBC_COMEST_LEG_JOINTS; ++r) {
            s += A[r][i] * b[r];
        }
        x[i] = s;
        for (int j = 0; j <= i; ++j) {
            double h = 0.0;
            for (int r = 0; r < WBC_COMEST_LEG_JOINTS; ++r) {
                h += A[r][i] * A[r][j];
            }
            H[i][j] = H[j][i] = h;
        }
    }
    if (!chol6(H, x)) {
        return 0;
    }
    double e2 = 0.0;
    for (int r = 0; r < WBC_COMEST_LEG_JOINTS; ++r) {
        double e = b[r];
        for (int c = 0; c < 6; ++c) {
            e -= A[r][c] * x[c];
        }
        e2 += e * e;
    }
    for (int c = 0; c < 3; ++c) {
        F_b[c] = x[c];
        N_b[c] = x[3 + c] * ls;
    }
    *resid = sqrt(e2);
    return 1;
}

int wbc_comest_measure(const wbc_kin_t *k, const double R_wb[9], const double org_w[3],
                       const double tau_Nm[CB_N_JOINTS], wbc_comest_meas_t *m)
{
    memset(m, 0, sizeof *m);
    const double g_w[3] = {0.0, 0.0, -CB_GRAVITY_M_S2};
    double g_b[3];
    cb_m3t_mul_v(R_wb, g_w, g_b);
    double sx = 0.0, sy = 0.0, fz = 0.0;
    for (int s = 0; s < CB_N_SOLES; ++s) {
        const int fl = cb_soles[s].link;
        const double pl[3] = {cb_soles[s].center_m[0], cb_soles[s].center_m[1],
                              cb_soles[s].center_m[2] - 0.5 * cb_soles[s].size_m[2]};
        double p_b[3], F_b[3], N_b[3];
        wbc_kin_point_b(k, fl, pl, p_b);
        if (!leg_wrench(k, g_b, tau_Nm, s, p_b, F_b, N_b, &m->resid_Nm[s])) {
            return 0;
        }
        cb_m3_mul_v(R_wb, F_b, m->F_w[s]);
        cb_m3_mul_v(R_wb, N_b, m->N_w[s]);
        cb_m3_mul_v(R_wb, p_b, m->p_w[s]);
        for (int c = 0; c < 3; ++c) {
            m->p_w[s][c] -= org_w[c];
            m->F_tot_w[c] += m->F_w[s][c];
        }
        /* this foot's CoP on its sole plane, in the foot frame, then Σ_W */
        const double *Rf = k->R_b[fl];
        double Ff[3], Nf[3];
        cb_m3t_mul_v(Rf, F_b, Ff);
        cb_m3t_mul_v(Rf, N_b, Nf);
        if (Ff[2] > 1e-6) {
            const double cf[3] = {pl[0] - Nf[1] / Ff[2], pl[1] + Nf[0] / Ff[2], pl[2]};
            double cb[3], cw[3];
            wbc_kin_point_b(k, fl, cf, cb);
            cb_m3_mul_v(R_wb, cb, cw);
            m->cop_foot_w[s][0] = cw[0] - org_w[0];
            m->cop_foot_w[s][1] = cw[1] - org_w[1];
        }
        const double *p = m->p_w[s], *F = m->F_w[s], *N = m->N_w[s];
        sx += p[0] * F[2] - p[2] * F[0] - N[1];
        sy += p[1] * F[2] - p[2] * F[1] + N[0];
        fz += F[2];
    }
    if (!(fz > 1e-6)) {
        return 0;
    }
    m->cop_w[0] = sx / fz;
    m->cop_w[1] = sy / fz;
    for (int s = 0; s < CB_N_SOLES; ++s) {
        const double *p = m->p_w[s], *F = m->F_w[s], *N = m->N_w[s];
        m->Mz_Nm += N[2] + (p[0] - m->cop_w[0]) * F[1] - (p[1] - m->cop_w[1]) * F[0];
    }
    m->ok = 1;
    return 1;
}

/* ---- the update ---------------------------------------------------------------------- */

static double clampd(double v, double lo, double hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

/* 1 if foot s's CoP (Σ_W) lies inside its sole rectangle shrunk by margin (foot frame). */
static int foot_cop_inside(const wbc_kin_t *k, const double R_wb[9], const double org_w[3],
                           const wbc_comest_meas_t *m, int s, double margin)
{
    const int fl = cb_soles[s].link;
    double cw[3] = {m->cop_foot_w[s][0] + org_w[0], m->cop_foot_w[s][1] + org_w[1], 0.0}, cb[3];
    /* back to the base frame: only x, y of the foot frame matter; use the sole point's z */
    double pw[3] = {m->p_w[s][0] + org_w[0], m->p_w[s][1] + org_w[1], m->p_w[s][2] + org_w[2]};
    cw[2] = pw[2];
    cb_m3t_mul_v(R_wb, cw, cb);
    const double *Rf = k->R_b[fl], *of = k->o_b_m[fl];
    double dl[3] = {cb[0] - of[0], cb[1] - of[1], cb[2] - of[2]}, cf[3];
    cb_m3t_mul_v(Rf, dl, cf);
    const double *c = cb_soles[s].center_m, *sz = cb_soles[s].size_m;
    return fabs(cf[0] - c[0]) <= 0.5 * sz[0] - margin && fabs(cf[1] - c[1]) <= 0.5 * sz[1] - margin;
}

/* The legs' load pins: finite, valid (board not lost), in range. */
static uint32_t pins_invalid(const wbc_comest_in_t *in, int jl[CB_N_SOLES][WBC_COMEST_LEG_JOINTS],
                             int legs_ok)
{
    uint32_t now = 0;
    for (int s = 0; legs_ok && s < CB_N_SOLES; ++s) {
        for (int r = 0; r < WBC_COMEST_LEG_JOINTS; ++r) {
            const int j = jl[s][r];
            const double t = in->tau_meas_Nm[j];
            if (!in->tau_meas_valid[j] || !isfinite(t) || fabs(t) > 1.05 * cb_joints[j].effort_Nm) {
                now |= WBC_COMEST_F_INVALID;
            }
        }
    }
    return now;
}

/* The filters of one tick: specific force in the world (fast / slow), CoP, the LIPM term;
 * out: |f| (fa), its horizontal departure from the slow mean (dax, day), the CoP jump. */
static void filters_step(wbc_comest_t *e, const wbc_comest_config_t *cfg, const wbc_comest_in_t *in,
                         const double R_wb[9], int ok, int standing, double out[4])
{
    const double dt = in->dt_s;
    const wbc_comest_meas_t *m = &e->meas;
    double f_w[3];
    cb_m3_mul_v(R_wb, in->accel_m_s2, f_w);
    const double a_fast = dt / (dt + 0.05), a_slow = dt / (dt + 1.0), a_cop = dt / (dt + 0.2);
    const double a_tau = dt / (dt + cfg->tau_s);
    if (!e->started || !standing) {
        for (int c = 0; c < 3; ++c) {
            e->acc_lp_w[c] = e->acc_slow_w[c] = f_w[c];
        }
        if (ok) {
            e->cop_lp_w[0] = m->cop_w[0];
            e->cop_lp_w[1] = m->cop_w[1];
        }
        memset(e->track_lp_Nm, 0, sizeof e->track_lp_Nm);
        for (int c = 0; c < 3; ++c) {
            e->gyro_lp[c] = in->gyro_rad_s[c];
            e->vcom_lp_w[c] = in->com_vel_model_w_m_s[c];
        }
        for (int c = 0; c < 2 && ok; ++c) {
            e->r_lp_w[c] = e->r_lp1_w[c] = m->cop_w[c] - in->com_model_w_m[c];
            e->p_lp_w[c] = e->p_lp1_w[c] = m->cop_w[c];
            e->fh_lp_w[c] = e->fh_lp1_w[c] = 0.0;
            e->lipm_w[c] = 0.0;
        }
        e->resid_lp_Nm[0] = e->resid_lp_Nm[1] = 0.0;
        e->started = 1;
    }
    /* LIPM (x_C - x_P = z_C x''_C / g): the measured CoP plus z_C / g times the model CoM's
     * acceleration is the true CoM; x'' low-passed as (v - LP(v)) / tau (= s LP(s) v) */
    for (int c = 0; c < 2 && ok; ++c) {
        const double acc = (in->com_vel_model_w_m_s[c] - e->vcom_lp_w[c]) / cfg->tau_s;
        e->vcom_lp_w[c] += a_tau * (in->com_vel_model_w_m_s[c] - e->vcom_lp_w[c]);
        /* H(x'') passes the velocity's noise: every term goes through H once more (H^2) */
        e->lipm_w[c] += a_tau * (in->com_model_w_m[2] / CB_GRAVITY_M_S2 * acc - e->lipm_w[c]);
        /* the same filter on the CoP's lead over the model CoM and on the CoP alone */
        e->r_lp1_w[c] += a_tau * (m->cop_w[c] - in->com_model_w_m[c] - e->r_lp1_w[c]);
        e->p_lp1_w[c] += a_tau * (m->cop_w[c] - e->p_lp1_w[c]);
        e->r_lp_w[c] += a_tau * (e->r_lp1_w[c] - e->r_lp_w[c]);
        e->p_lp_w[c] += a_tau * (e->p_lp1_w[c] - e->p_lp_w[c]);
        /* the horizontal ground force through the same H^2: M H^2(x'') must match it */
        e->fh_lp1_w[c] += a_tau * (m->F_tot_w[c] - e->fh_lp1_w[c]);
        e->fh_lp_w[c] += a_tau * (e->fh_lp1_w[c] - e->fh_lp_w[c]);
    }
    for (int c = 0; c < 3; ++c) {
        e->gyro_lp[c] += a_fast * (in->gyro_rad_s[c] - e->gyro_lp[c]);
        e->acc_lp_w[c] += a_fast * (f_w[c] - e->acc_lp_w[c]);
        e->acc_slow_w[c] += a_slow * (f_w[c] - e->acc_slow_w[c]);
    }
    /* dynamic acceleration: the fast-filtered specific force against g (magnitude) and
     * against its slow mean (horizontal: a tilt error of the estimate cancels) */
    const double fa = sqrt(e->acc_lp_w[0] * e->acc_lp_w[0] + e->acc_lp_w[1] * e->acc_lp_w[1] +
                           e->acc_lp_w[2] * e->acc_lp_w[2]);
    const double dax = e->acc_lp_w[0] - e->acc_slow_w[0], day = e->acc_lp_w[1] - e->acc_slow_w[1];
    double cop_jump = 0.0;
    if (ok) {
        const double jx = m->cop_w[0] - e->cop_lp_w[0], jy = m->cop_w[1] - e->cop_lp_w[1];
        cop_jump = sqrt(jx * jx + jy * jy);
        e->cop_lp_w[0] += a_cop * jx;
        e->cop_lp_w[1] += a_cop * jy;
    }
    out[0] = fa;
    out[1] = dax;
    out[2] = day;
    out[3] = cop_jump;
}

/* Torque tracking of the leg boards (command vs load pin), filtered: a board that does not
 * follow its command makes the statics wrong. */
static uint32_t track_faults(wbc_comest_t *e, const wbc_comest_config_t *cfg,
                             const wbc_comest_in_t *in, int jl[CB_N_SOLES][WBC_COMEST_LEG_JOINTS],
                             int standing)
{
    const double a_trk = in->dt_s / (in->dt_s + 0.1);
    uint32_t now = 0;
    if (standing && e->tau_cmd_prev_valid) {
        for (int s = 0; s < CB_N_SOLES; ++s) {
            for (int r = 0; r < WBC_COMEST_LEG_JOINTS; ++r) {
                const int j = jl[s][r], i = s * WBC_COMEST_LEG_JOINTS + r;
                const double err = fabs(in->tau_meas_Nm[j] - e->tau_cmd_prev_Nm[j]);
                e->track_lp_Nm[i] += a_trk * (err - e->track_lp_Nm[i]);
                if (e->track_lp_Nm[i] > cfg->track_max_Nm) {
                    now |= WBC_COMEST_F_TRACK;
                }
            }
        }
    }
    return now;
}

/* The quasi-static gates (bits of gate_bits: which gate failed, diagnostics). */
static uint32_t gates_step(wbc_comest_t *e, const wbc_comest_config_t *cfg, const wbc_kin_t *k,
                           const double R_wb[9], const double org_w[3], const wbc_comest_in_t *in,
                           int ok, int standing, const double fv[4])
{
    const wbc_comest_meas_t *m = &e->meas;
    const double fa = fv[0], dax = fv[1], day = fv[2], cop_jump = fv[3];
    uint32_t g = 0;
    g |= !standing ? 1u : 0u;
    g |= in->contact_key != e->contact_key ? 2u : 0u;
    for (int c = 0; c < 3; ++c) {
        g |= fabs(e->gyro_lp[c]) < cfg->gyro_max_rad_s ? 0u : 4u;
    }
    g |= fabs(fa - CB_GRAVITY_M_S2) < cfg->acc_max_m_s2 ? 0u : 8u;
    (void)dax; /* (horizontal acceleration: reported, not gated; the LIPM term covers it) */
    (void)day;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        const int body =
            cb_joints[j].cls == CB_JOINT_CLASS_LEG || cb_joints[j].cls == CB_JOINT_CLASS_TORSO;
        g |= (!body || fabs(in->dq_rad_s[j]) < cfg->dq_max_rad_s) ? 0u : 32u;
    }
    g |= cop_jump < cfg->cop_jump_m ? 0u : 64u;
    /* slow: the CoM (kinematics of the measured q, dq, gyro) moves less than vcom_max_m_s;
     * while it moves faster the body's angular momentum biases the CoP (LIPM has none) */
    g |= hypot(e->vcom_lp_w[0], e->vcom_lp_w[1]) < cfg->vcom_max_m_s ? 0u : 512u;
    for (int s = 0; ok && s < CB_N_SOLES; ++s) {
        g |= m->F_w[s][2] >= cfg->min_foot_load * m->F_tot_w[2] ? 0u : 128u;
        g |= foot_cop_inside(k, R_wb, org_w, m, s, cfg->sole_margin_m) ? 0u : 256u;
    }
    e->gate_bits = g;
    double gm = 0.0, dqm = 0.0;
    for (int c = 0; c < 3; ++c) {
        gm = fabs(e->gyro_lp[c]) > gm ? fabs(e->gyro_lp[c]) : gm;
    }
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        if (cb_joints[j].cls == CB_JOINT_CLASS_LEG || cb_joints[j].cls == CB_JOINT_CLASS_TORSO) {
            dqm = fabs(in->dq_rad_s[j]) > dqm ? fabs(in->dq_rad_s[j]) : dqm;
        }
    }
    e->gate_val[0] = gm;
    e->gate_val[1] = fabs(fa - CB_GRAVITY_M_S2);
    e->gate_val[2] = sqrt(dax * dax + day * day);
    e->gate_val[3] = dqm;
    e->gate_val[4] = cop_jump;
    return g;
}

/* Load-pin consistency, judged while quasi-static (dynamics break the statics). */
static uint32_t static_faults(wbc_comest_t *e, const wbc_comest_config_t *cfg, double dt, double M0,
                              double z_C)
{
    const wbc_comest_meas_t *m = &e->meas;
    const double a_trk = dt / (dt + 0.1);
    uint32_t now = 0;
    {
        for (int s = 0; s < CB_N_SOLES; ++s) {
            e->resid_lp_Nm[s] += a_trk * (m->resid_Nm[s] - e->resid_lp_Nm[s]);
            if (e->resid_lp_Nm[s] > cfg->resid_max_Nm) {
                now |= WBC_COMEST_F_RESID;
            }
        }
        const double Mg = M0 * CB_GRAVITY_M_S2;
        /* Newton on the horizontal: the ground's horizontal force is what accelerates the
         * CoM, F_h = M x''_C (no other horizontal force while quasi-static). Both through
         * H^2 (lipm_w = z_C / g H^2(x''_C)); what is left is a load-pin error (or a push,
         * which the gates catch first). A balancer recovering its CoM commands tens of N of
         * F_h legitimately: the bare |F_h| flickered across the bound then and blocked the
         * adaptation exactly when the CoM was on its way to the sole edge. */
        const double k_acc = M0 * CB_GRAVITY_M_S2 / (z_C > 0.1 ? z_C : 0.1);
        const double rx = e->fh_lp_w[0] - k_acc * e->lipm_w[0];
        const double ry = e->fh_lp_w[1] - k_acc * e->lipm_w[1];
        const double fh = sqrt(rx * rx + ry * ry);
        if (fh > cfg->fh_max_rel * Mg || fabs(m->F_tot_w[2] / Mg - 1.0) > cfg->fz_max_rel) {
            now |= WBC_COMEST_F_STATIC;
        }
    }
    return now;
}

void wbc_comest_update(wbc_comest_t *e, const wbc_comest_config_t *cfg, const wbc_kin_t *k,
                       const double R_wb[9], const double org_w[3], const wbc_comest_in_t *in)
{
    const double dt = in->dt_s;
    const double M0 = e->mass_model_kg;
    int jl[CB_N_SOLES][WBC_COMEST_LEG_JOINTS];
    int legs_ok = 1;
    for (int s = 0; s < CB_N_SOLES; ++s) {
        legs_ok &= leg_joints(s, jl[s]) == WBC_COMEST_LEG_JOINTS;
    }
    uint32_t now = pins_invalid(in, jl, legs_ok);
    /* a usable measurement carries at least half the model weight (not yet / no longer on
     * the ground otherwise: the filters restart from the first loaded sample) */
    int ok = legs_ok && !(now & WBC_COMEST_F_INVALID) &&
             wbc_comest_measure(k, R_wb, org_w, in->tau_meas_Nm, &e->meas) &&
             e->meas.F_tot_w[2] > 0.5 * M0 * CB_GRAVITY_M_S2;
    const wbc_comest_meas_t *m = &e->meas;
    const int standing = in->standing && ok;
    double fv[4];
    filters_step(e, cfg, in, R_wb, ok, standing, fv);
    now |= track_faults(e, cfg, in, jl, standing);
    const uint32_t g = gates_step(e, cfg, k, R_wb, org_w, in, ok, standing, fv);
    int qs = g == 0;
    if (qs) {
        now |= static_faults(e, cfg, dt, M0, in->com_model_w_m[2]);
    }
    e->fault_now = now;
    if (now && in->standing) {
        e->fault_time_s += dt;
        if (e->fault_time_s >= cfg->fault_s && e->state != WBC_COMEST_FAULT) {
            e->state = WBC_COMEST_FAULT;
            e->fault_bits |= now;
        }
    } else {
        e->fault_time_s = 0.0;
    }
    qs = qs && !now;
    /* once the estimate is established (adapted for 0.5 s), a disturbance (a push) holds it
     * for push_hold_s: the recovery that follows is not quasi-static either (its angular
     * momentum biases the CoP), even when the gates pass again */
    if (!qs && e->qs_time_s > 0.0 && e->adapt_time_s >= 0.5) {
        e->long_hold = 1;
    }
    e->qs_time_s = qs ? e->qs_time_s + dt : 0.0;
    e->mode_prev = in->mode;
    e->contact_key = in->contact_key;
    const double dstep = cfg->d_rate_m_s * dt, mstep = cfg->m_rate_rel_s * M0 * dt;
    if (e->state == WBC_COMEST_FAULT) { /* back to the model, at the rate limits */
        for (int c = 0; c < 2; ++c) {
            e->d_w_m[c] -= clampd(e->d_w_m[c], -dstep, dstep);
        }
        e->mass_kg -= clampd(e->mass_kg - M0, -mstep, mstep);
        return;
    }
    if (!in->standing) {
        e->state = WBC_COMEST_OFF;
        return;
    }
    /* the sample that enters the estimate is WBC_COMEST_DELAY_N x 10 ms old: a push is seen
     * by the gates some 10-100 ms after it begins, and the samples of that interval must not
     * count. Delay line of the measurements (LS: d; COP_INTEGRAL: its integrand; mass). */
    double cur[3] = {0.0, 0.0, 0.0};
    for (int c = 0; c < 2; ++c) {
        cur[c] = cfg->method == WBC_COMEST_COP_INTEGRAL
                     ? e->p_lp_w[c] + e->lipm_w[c] - in->com_target_w_m[c]
                     : e->r_lp_w[c] + e->lipm_w[c];
    }
    /* load pins: F_z / g; DOB on the vertical of (29): statically the ground carries
     * M_hat g + f_uz (P3), which is the true weight, so M = M_hat + f_uz / g */
    cur[2] = cfg->mass_source == WBC_COMEST_MASS_DOB ? e->fuz_prev_N / CB_GRAVITY_M_S2
                                                     : m->F_tot_w[2] / CB_GRAVITY_M_S2 - e->mass_kg;
    e->dl_acc_t += dt;
    if (e->dl_acc_t >= 0.01 - 1e-9) {
        e->dl_acc_t = 0.0;
        e->dl_head = (e->dl_head + 1) % WBC_COMEST_DELAY_N;
        memcpy(e->dl[e->dl_head], cur, sizeof cur);
    }
    const double delay_s = 0.01 * (WBC_COMEST_DELAY_N - 1);
    const double need = (e->long_hold ? cfg->push_hold_s : cfg->hold_s) + delay_s;
    if (!qs || e->qs_time_s < need) {
        e->state = WBC_COMEST_FROZEN;
        return;
    }
    const double *old = e->dl[(e->dl_head + 1) % WBC_COMEST_DELAY_N];
    e->state = WBC_COMEST_ADAPT;
    e->long_hold = 0;
    e->adapt_time_s += dt;
    const double a = dt / (dt + 0.1); /* the smoothing is in the tau_s filters above */
    for (int c = 0; c < 2; ++c) {
        const double step = cfg->method == WBC_COMEST_COP_INTEGRAL
                                ? cfg->ki_1_s * dt * old[c]   /* true CoM (LIPM) vs target */
                                : a * (old[c] - e->d_w_m[c]); /* LS: H(x_P - x_C) + z/g H(x'') */
        e->d_w_m[c] =
            clampd(e->d_w_m[c] + clampd(step, -dstep, dstep), -cfg->d_max_m, cfg->d_max_m);
    }
    if (cfg->adapt_mass) {
        const double am = dt / (dt + cfg->tau_mass_s);
        e->mass_kg = clampd(e->mass_kg + clampd(am * old[2], -mstep, mstep),
                            (1.0 - cfg->m_max_rel) * M0, (1.0 + cfg->m_max_rel) * M0);
    }
}
