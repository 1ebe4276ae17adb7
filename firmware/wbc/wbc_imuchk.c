/* IMU cross-check against the leg kinematics (issue 21). See wbc_imuchk.h. */
#include "wbc_imuchk.h"

#include <math.h>
#include <string.h>

#include "cb_config.h"
#include "math/cb_math3.h"

void wbc_imuchk_config_default(wbc_imuchk_config_t *cfg)
{
    cfg->enable = 1;
    /* 2.9 deg/s through a 20 ms low-pass, held WBC_IMUCHK_PERSIST_S: the 5 deg/s bias
     * is seen in ~27 ms; both feet rocking together on their edges (a side push, a foot
     * landing) gave transient residuals up to 0.037 rad/s through 10 ms (docs/faults.md) */
    cfg->rate_thr_rad_s = 0.05;
    cfg->rate_tau_s = 0.020;
    cfg->foot_agree_rad_s = 0.05;
    cfg->frozen_ticks = 10;
    cfg->snap_period_s = 0.025;
}

int wbc_imuchk_config_valid(const wbc_imuchk_config_t *cfg)
{
    if (cfg == NULL) {
        return 0;
    }
    if (!cfg->enable) {
        return 1;
    }
    return cfg->rate_thr_rad_s > 0.0 && isfinite(cfg->rate_thr_rad_s) && cfg->rate_tau_s > 0.0 &&
           isfinite(cfg->rate_tau_s) && cfg->foot_agree_rad_s > 0.0 &&
           isfinite(cfg->foot_agree_rad_s) && cfg->frozen_ticks >= 2 && cfg->snap_period_s > 0.0 &&
           isfinite(cfg->snap_period_s);
}

void wbc_imuchk_reset(wbc_imuchk_t *c)
{
    memset(c, 0, sizeof *c);
    c->q_kin[0] = 1.0;
}

const char *wbc_imuchk_fault_name(wbc_imu_fault_t f)
{
    switch (f) {
    case WBC_IMU_OK: return "ok";
    case WBC_IMU_NAN: return "nan";
    case WBC_IMU_FROZEN: return "frozen";
    case WBC_IMU_RATE: return "rate";
    }
    return "?";
}

/* the foot's angular velocity relative to the base (base frame): sum of a_b,j dq_j over the
 * joints between the base and the foot link */
static void foot_rel_w(const wbc_kin_t *k, int link, const double dq[CB_N_JOINTS], double w[3])
{
    w[0] = w[1] = w[2] = 0.0;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        if (wbc_kin_is_ancestor(j, link)) {
            for (int i = 0; i < 3; ++i) {
                w[i] += k->a_b[j][i] * dq[j];
            }
        }
    }
}

static int finite6(const double g[3], const double a[3])
{
    return isfinite(g[0]) && isfinite(g[1]) && isfinite(g[2]) && isfinite(a[0]) && isfinite(a[1]) &&
           isfinite(a[2]);
}

wbc_imu_fault_t wbc_imuchk_check(wbc_imuchk_t *c, const wbc_imuchk_config_t *cfg,
                                 const wbc_kin_t *k, const double dq_rad_s[CB_N_JOINTS],
                                 const double gyro_rad_s[3], const double accel_m_s2[3], int stance,
                                 const wbc_est_t *est, double dt_s)
{
    double wr[2][3];
    for (int sl = 0; sl < CB_N_SOLES; ++sl) {
        foot_rel_w(k, cb_soles[sl].link, dq_rad_s, wr[sl]);
    }
    /* the feet's disagreement through the residual's low-pass (the joint rates' noise would
     * otherwise break the "flat" condition every few ticks) */
    const double al = dt_s / (dt_s + cfg->rate_tau_s);
    double dmax = 0.0;
    for (int i = 0; i < 3; ++i) {
        c->w_kin[i] = -0.5 * (wr[0][i] + wr[1][i]); /* w_b that keeps the feet still */
        const double d = wr[0][i] - wr[1][i];
        c->dfoot_f[i] = stance ? c->dfoot_f[i] + al * (d - c->dfoot_f[i]) : 0.0;
        dmax = fmax(dmax, fabs(c->dfoot_f[i]));
    }
    c->flat = stance && isfinite(dmax) && dmax < cfg->foot_agree_rad_s;
    c->flat_s = c->flat ? c->flat_s + dt_s : 0.0;
    c->armed = c->armed || c->flat_s >= WBC_IMUCHK_ARM_S;
    /* the residual, kept up to date after a detection too (diagnostics) */
    if (!c->flat ||
        !(isfinite(gyro_rad_s[0]) && isfinite(gyro_rad_s[1]) && isfinite(gyro_rad_s[2]))) {
        c->resid_on = 0; /* a rolling foot or single stance: no second sensor */
    } else {
        for (int i = 0; i < 3; ++i) {
            const double r = gyro_rad_s[i] - est->bias_rad_s[i] - c->w_kin[i];
            const double prev = c->resid_on ? c->resid_f[i] : 0.0; /* a restart from 0 */
            c->resid_f[i] = prev + al * (r - prev);
        }
        c->resid_on = 1;
    }
    if (c->fault != WBC_IMU_OK) {
        return c->fault;
    }
    if (!finite6(gyro_rad_s, accel_m_s2)) {
        /* before the check is armed a NaN is the old transient (no attitude this tick, the
         * caller's safe output); armed, it latches */
        c->fault = c->armed ? WBC_IMU_NAN : WBC_IMU_OK;
        return WBC_IMU_NAN;
    }
    const double smp[6] = {gyro_rad_s[0], gyro_rad_s[1], gyro_rad_s[2],
                           accel_m_s2[0], accel_m_s2[1], accel_m_s2[2]};
    double wk = 0.0;
    for (int i = 0; i < 3; ++i) {
        wk = fmax(wk, fabs(c->w_kin[i]));
    }
    if (c->have_prev && memcmp(smp, c->prev, sizeof smp) == 0) {
        /* frozen: the IMU repeats its sample bit for bit while the legs say the base turns
         * (a still, noiseless emulated IMU repeats itself legitimately: hung, or a test) */
        ++c->frozen_n;
        c->frozen_moved = c->frozen_moved || (c->flat && wk > WBC_IMUCHK_FROZEN_MOTION_RAD_S);
        if (c->armed && c->frozen_moved && c->frozen_n >= cfg->frozen_ticks - 1) {
            c->fault = WBC_IMU_FROZEN;
            return c->fault;
        }
    } else {
        c->frozen_n = 0;
        c->frozen_moved = 0;
    }
    memcpy(c->prev, smp, sizeof smp);
    c->have_prev = 1;
    if (!c->armed || !c->flat) {
        c->over_s = 0.0;
        return WBC_IMU_OK;
    }
    int over = 0;
    for (int i = 0; i < 3; ++i) {
        over |= fabs(c->resid_f[i]) > cfg->rate_thr_rad_s;
        c->resid_peak[i] = fmax(c->resid_peak[i], fabs(c->resid_f[i]));
    }
    c->over_s = over ? c->over_s + dt_s : 0.0; /* a bias persists, a rocking foot does not */
    if (c->over_s >= WBC_IMUCHK_PERSIST_S - 1e-9) {
        c->fault = WBC_IMU_RATE;
        return c->fault;
    }
    return WBC_IMU_OK;
}

void wbc_imuchk_track(wbc_imuchk_t *c, const wbc_imuchk_config_t *cfg, const wbc_kin_t *k,
                      int stance, const wbc_est_t *est, double dt_s)
{
    if (c->fault != WBC_IMU_OK || !stance || !c->flat || !c->armed) {
        return;
    }
    c->snap_age_s += dt_s;
    if (c->n_snap > 0 && c->snap_age_s < cfg->snap_period_s) {
        return;
    }
    double R_est[9];
    cb_quat_to_R(est->q_wb, R_est);
    memcpy(c->R_ef[1], c->R_ef[0], sizeof c->R_ef[0]);
    for (int sl = 0; sl < CB_N_SOLES; ++sl) {
        cb_m3_mul(R_est, k->R_b[cb_soles[sl].link], c->R_ef[0][sl]);
    }
    if (c->n_snap < 2) {
        ++c->n_snap;
    }
    c->snap_age_s = 0.0;
}

/* rotation matrix (row-major) -> unit quaternion (w, x, y, z), Shepperd's method */
static void R_to_quat(const double R[9], double q[4])
{
    const double tr = R[0] + R[4] + R[8];
    if (tr > 0.0) {
        const double s = 2.0 * sqrt(1.0 + tr);
        q[0] = 0.25 * s;
        q[1] = (R[7] - R[5]) / s;
        q[2] = (R[2] - R[6]) / s;
        q[3] = (R[3] - R[1]) / s;
    } else if (R[0] > R[4] && R[0] > R[8]) {
        const double s = 2.0 * sqrt(1.0 + R[0] - R[4] - R[8]);
        q[0] = (R[7] - R[5]) / s;
        q[1] = 0.25 * s;
        q[2] = (R[1] + R[3]) / s;
        q[3] = (R[2] + R[6]) / s;
    } else if (R[4] > R[8]) {
        const double s = 2.0 * sqrt(1.0 + R[4] - R[0] - R[8]);
        q[0] = (R[2] - R[6]) / s;
        q[1] = (R[1] + R[3]) / s;
        q[2] = 0.25 * s;
        q[3] = (R[5] + R[7]) / s;
    } else {
        const double s = 2.0 * sqrt(1.0 + R[8] - R[0] - R[4]);
        q[0] = (R[3] - R[1]) / s;
        q[1] = (R[2] + R[6]) / s;
        q[2] = (R[5] + R[7]) / s;
        q[3] = 0.25 * s;
    }
}

int wbc_imuchk_attitude(wbc_imuchk_t *c, const wbc_kin_t *k, int stance, double q_wb[4],
                        double w_b_rad_s[3])
{
    if (!stance || c->n_snap == 0) {
        return 0;
    }
    const int old = c->n_snap >= 2 ? 1 : 0;
    double qs[2][4];
    for (int sl = 0; sl < CB_N_SOLES; ++sl) { /* R_wb = R_wf R_bf^T per foot */
        double Rbf_t[9], R[9];
        const double *Rbf = k->R_b[cb_soles[sl].link];
        for (int r = 0; r < 3; ++r) {
            for (int col = 0; col < 3; ++col) {
                Rbf_t[3 * r + col] = Rbf[3 * col + r];
            }
        }
        cb_m3_mul(c->R_ef[old][sl], Rbf_t, R);
        R_to_quat(R, qs[sl]);
    }
    const double sgn = (qs[0][0] * qs[1][0] + qs[0][1] * qs[1][1] + qs[0][2] * qs[1][2] +
                        qs[0][3] * qs[1][3]) < 0.0
                           ? -1.0
                           : 1.0;
    double n = 0.0;
    for (int i = 0; i < 4; ++i) { /* mean of the two feet (same hemisphere), normalised */
        c->q_kin[i] = 0.5 * (qs[0][i] + sgn * qs[1][i]);
        n += c->q_kin[i] * c->q_kin[i];
    }
    n = sqrt(n);
    if (!(n > 0.5)) {
        return 0;
    }
    for (int i = 0; i < 4; ++i) {
        q_wb[i] = c->q_kin[i] / n;
    }
    memcpy(w_b_rad_s, c->w_kin, sizeof c->w_kin);
    return 1;
}
