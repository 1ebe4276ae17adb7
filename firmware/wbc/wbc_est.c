/* Base attitude estimator (explicit complementary filter). See wbc_est.h. */
#include "wbc_est.h"

#include "math/cb_math3.h"

#include <math.h>
#include <string.h>

#include "cb_config.h"

void wbc_est_reset(wbc_est_t *e)
{
    memset(e, 0, sizeof *e);
    e->q_wb[0] = 1.0;
}

static void quat_normalize(double q[4])
{
    double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (n > 0.0) {
        for (int i = 0; i < 4; ++i) {
            q[i] /= n;
        }
    } else {
        q[0] = 1.0;
        q[1] = q[2] = q[3] = 0.0;
    }
}

void wbc_est_set(wbc_est_t *e, const double q_wb[4], const double w_b_rad_s[3])
{
    memcpy(e->q_wb, q_wb, sizeof e->q_wb);
    quat_normalize(e->q_wb);
    memcpy(e->w_b_rad_s, w_b_rad_s, sizeof e->w_b_rad_s);
    e->initialized = 1;
    e->accel_used = 0;
}

cb_status_t wbc_est_update(wbc_est_t *e, const wbc_est_config_t *cfg, const double gyro_rad_s[3],
                           const double accel_m_s2[3], double dt_s)
{
    return wbc_est_update_aided(e, cfg, gyro_rad_s, accel_m_s2, NULL, 0, dt_s);
}

/* Kinematic aid: gravity ("up" specific force) seen from the base, g_b = R^T H (R f - s^2 p),
 * p = -R stance_b. H = (w / (s + w))^2 in backward Euler on p and on f alike, so
 * w^2 (p - 2 x1 + x2) is exactly H applied to the backward second difference of p: the two
 * filtered signals have the same delay, and a constant base acceleration cancels exactly. */
static void kin_gravity(wbc_est_t *e, const wbc_est_config_t *cfg, const double f_b[3],
                        const double stance_b[3], int stance_changed, double dt_s, double g_b[3])
{
    double R[9], p[3], f[3];
    cb_quat_to_R(e->q_wb, R); /* base -> estimator frame */
    for (int i = 0; i < 3; ++i) {
        p[i] = -(R[3 * i] * stance_b[0] + R[3 * i + 1] * stance_b[1] + R[3 * i + 2] * stance_b[2]);
        f[i] = R[3 * i] * f_b[0] + R[3 * i + 1] * f_b[1] + R[3 * i + 2] * f_b[2];
    }
    if (!e->kin_on) { /* start at rest: no acceleration, f filtered from its current value */
        for (int i = 0; i < 3; ++i) {
            e->kin_x[0][i] = e->kin_x[1][i] = p[i];
            e->kin_y[0][i] = e->kin_y[1][i] = f[i];
        }
        e->kin_on = 1;
    } else if (stance_changed) { /* the reference point jumped: shift the position filter */
        for (int i = 0; i < 3; ++i) {
            double d = p[i] - e->kin_p_prev[i];
            e->kin_x[0][i] += d;
            e->kin_x[1][i] += d;
        }
    }
    const double w = 6.283185307179586 * cfg->kin_acc_cutoff_hz;
    const double al = w * dt_s / (1.0 + w * dt_s);
    double gw[3];
    for (int i = 0; i < 3; ++i) {
        e->kin_x[0][i] += al * (p[i] - e->kin_x[0][i]);
        e->kin_x[1][i] += al * (e->kin_x[0][i] - e->kin_x[1][i]);
        e->kin_y[0][i] += al * (f[i] - e->kin_y[0][i]);
        e->kin_y[1][i] += al * (e->kin_y[0][i] - e->kin_y[1][i]);
        e->kin_acc[i] = w * w * (p[i] - 2.0 * e->kin_x[0][i] + e->kin_x[1][i]);
        gw[i] = e->kin_y[1][i] - e->kin_acc[i];
        e->kin_p_prev[i] = p[i];
    }
    for (int i = 0; i < 3; ++i) { /* back to the base frame with the same R */
        g_b[i] = R[i] * gw[0] + R[3 + i] * gw[1] + R[6 + i] * gw[2];
    }
}

cb_status_t wbc_est_update_aided(wbc_est_t *e, const wbc_est_config_t *cfg,
                                 const double gyro_rad_s[3], const double accel_m_s2[3],
                                 const double *stance_b_m, int stance_changed, double dt_s)
{
    for (int i = 0; i < 3; ++i) {
        if (!isfinite(gyro_rad_s[i]) || !isfinite(accel_m_s2[i]) ||
            (stance_b_m != NULL && !isfinite(stance_b_m[i]))) {
            return CB_ERR_NAN;
        }
    }
    if (!(dt_s > 0.0) || !isfinite(dt_s)) {
        return CB_ERR_ARG;
    }
    double an = sqrt(accel_m_s2[0] * accel_m_s2[0] + accel_m_s2[1] * accel_m_s2[1] +
                     accel_m_s2[2] * accel_m_s2[2]);
    int accel_ok = an > 0.0 && fabs(an / CB_GRAVITY_M_S2 - 1.0) < cfg->accel_gate;
    if (!e->initialized) {
        if (!accel_ok) {
            return CB_ERR_STATE; /* wait for a usable gravity sample */
        }
        /* roll/pitch from the gravity direction, yaw 0 */
        double roll = atan2(accel_m_s2[1], accel_m_s2[2]);
        double pitch = atan2(-accel_m_s2[0], hypot(accel_m_s2[1], accel_m_s2[2]));
        double cr = cos(0.5 * roll), sr = sin(0.5 * roll);
        double cp = cos(0.5 * pitch), sp = sin(0.5 * pitch);
        e->q_wb[0] = cr * cp;
        e->q_wb[1] = sr * cp;
        e->q_wb[2] = cr * sp;
        e->q_wb[3] = -sr * sp;
        e->initialized = 1;
    }
    const double *q = e->q_wb;
    double g_b[3] = {accel_m_s2[0], accel_m_s2[1], accel_m_s2[2]}; /* measured "up" */
    if (stance_b_m != NULL && cfg->kin_acc_cutoff_hz > 0.0) {
        kin_gravity(e, cfg, accel_m_s2, stance_b_m, stance_changed, dt_s, g_b);
        an = sqrt(g_b[0] * g_b[0] + g_b[1] * g_b[1] + g_b[2] * g_b[2]);
        accel_ok = an > 0.0 && fabs(an / CB_GRAVITY_M_S2 - 1.0) < cfg->accel_gate;
    } else {
        e->kin_on = 0;
    }
    /* estimated "up" in the base frame: v = R^T e_z (third row of R) */
    double v[3] = {2 * (q[1] * q[3] - q[0] * q[2]), 2 * (q[2] * q[3] + q[0] * q[1]),
                   1 - 2 * (q[1] * q[1] + q[2] * q[2])};
    double err[3] = {0, 0, 0};
    e->accel_used = accel_ok;
    if (accel_ok) {
        double a[3] = {g_b[0] / an, g_b[1] / an, g_b[2] / an};
        err[0] = a[1] * v[2] - a[2] * v[1]; /* err = a_meas x v_est */
        err[1] = a[2] * v[0] - a[0] * v[2];
        err[2] = a[0] * v[1] - a[1] * v[0];
    }
    double w[3];
    for (int i = 0; i < 3; ++i) {
        e->bias_rad_s[i] -= cfg->ki_rad_s2 * err[i] * dt_s;
        if (e->bias_rad_s[i] > cfg->bias_max_rad_s) {
            e->bias_rad_s[i] = cfg->bias_max_rad_s;
        } else if (e->bias_rad_s[i] < -cfg->bias_max_rad_s) {
            e->bias_rad_s[i] = -cfg->bias_max_rad_s;
        }
        e->w_b_rad_s[i] = gyro_rad_s[i] - e->bias_rad_s[i];
        w[i] = e->w_b_rad_s[i] + cfg->kp_rad_s * err[i];
    }
    /* q <- q * exp(w dt / 2) (exact for constant w over the step) */
    double wn = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    double h = 0.5 * wn * dt_s;
    double s = wn > 1e-300 ? sin(h) / wn : 0.5 * dt_s;
    double dq[4] = {cos(h), w[0] * s, w[1] * s, w[2] * s};
    double r[4] = {q[0] * dq[0] - q[1] * dq[1] - q[2] * dq[2] - q[3] * dq[3],
                   q[0] * dq[1] + q[1] * dq[0] + q[2] * dq[3] - q[3] * dq[2],
                   q[0] * dq[2] - q[1] * dq[3] + q[2] * dq[0] + q[3] * dq[1],
                   q[0] * dq[3] + q[1] * dq[2] - q[2] * dq[1] + q[3] * dq[0]};
    memcpy(e->q_wb, r, sizeof r);
    quat_normalize(e->q_wb);
    return CB_OK;
}
