/**
 * @file wbc_est.h
 * @brief Base attitude estimator of the WBC (the paper has only a base gyro, §II-D note 1,
 *        §IV-A): gyro integration with accelerometer tilt correction and gyro-bias estimation
 *        (explicit complementary filter, Mahony et al., IEEE TAC 2008), optionally aided by
 *        the kinematic base acceleration of the stance legs.
 *
 * The estimator frame is gravity aligned (z up); its yaw is the integrated gyro yaw (drifts,
 * unobservable without a heading sensor). The controller removes yaw by aligning Σ_W with the
 * feet (wbc.h), so drift does not reach the control law. No heap, no I/O, time as argument.
 */
#ifndef WBC_EST_H
#define WBC_EST_H

#include "cb_status.h"

typedef struct {
    double kp_rad_s;       /**< tilt correction gain (1/s): time constant ~ 1/kp */
    double ki_rad_s2;      /**< bias integral gain (1/s^2) */
    double accel_gate;     /**< use the accelerometer only if | |a|/g - 1 | < gate */
    double bias_max_rad_s; /**< bias estimate clamp, per axis */
    /** kinematic base-acceleration aid (wbc_est_update_aided): cutoff of the two matched
     *  2nd-order low-pass filters, Hz; 0 = off (raw accelerometer, as without the aid) */
    double kin_acc_cutoff_hz;
} wbc_est_config_t;

typedef struct {
    double q_wb[4];       /**< attitude quaternion (w, x, y, z), base -> estimator frame */
    double bias_rad_s[3]; /**< gyro bias estimate, base frame */
    double w_b_rad_s[3];  /**< last bias-corrected angular velocity, base frame */
    int initialized;      /**< 0 until the first valid accelerometer sample */
    int accel_used;       /**< 1 if the last update used the accelerometer */
    /* kinematic aid: H(s) = w^2 / (s + w)^2 on the base position p and the specific force f,
     * both in the estimator frame (backward Euler, so the two filters match exactly) */
    int kin_on;           /**< 1 while the aid's filters run (stance contact) */
    double kin_p_prev[3]; /**< last base position from the kinematics */
    double kin_x[2][3];   /**< filter stages on p */
    double kin_y[2][3];   /**< filter stages on f */
    double kin_acc[3];    /**< last H s^2 p: filtered kinematic base acceleration (est. frame) */
} wbc_est_t;

/** Zeroes the state; the next update initialises roll/pitch from the accelerometer. */
void wbc_est_reset(wbc_est_t *e);

/**
 * One update with gyro (rad/s, base frame) and specific force (m/s^2, base frame: +g up at
 * rest), dt_s > 0. Returns CB_ERR_NAN / CB_ERR_ARG without touching the state on bad input.
 */
cb_status_t wbc_est_update(wbc_est_t *e, const wbc_est_config_t *cfg, const double gyro_rad_s[3],
                           const double accel_m_s2[3], double dt_s);

/**
 * The same update aided by the leg kinematics (legs in contact, feet not moving): stance_b is
 * the vector from the IMU (base origin) to a world-fixed point (the stance-feet centre), base
 * frame; the base position is then p = -R stance_b and its acceleration is known. The gravity
 * direction used for the tilt correction is H (R f - s^2 p) instead of f: the accelerometer
 * without the base's own acceleration, so a horizontal acceleration no longer tilts the
 * estimate (§II-D note 1 needs the base attitude; wbc_est.c). stance_b NULL (no stance
 * contact) or cfg->kin_acc_cutoff_hz = 0: plain wbc_est_update (filters restart when the
 * aid resumes). stance_changed = 1 when the world-fixed point moved (feet set changed): the
 * filters are shifted by the jump.
 */
cb_status_t wbc_est_update_aided(wbc_est_t *e, const wbc_est_config_t *cfg,
                                 const double gyro_rad_s[3], const double accel_m_s2[3],
                                 const double *stance_b_m, int stance_changed, double dt_s);

/** Sets the attitude directly (override path); keeps the bias. q is normalised. */
void wbc_est_set(wbc_est_t *e, const double q_wb[4], const double w_b_rad_s[3]);

#endif /* WBC_EST_H */
