/**
 * @file wbc_est.h
 * @brief Base attitude estimator of the WBC (the paper has only a base gyro, §II-D note 1,
 *        §IV-A): gyro integration with accelerometer tilt correction and gyro-bias estimation
 *        (explicit complementary filter, Mahony et al., IEEE TAC 2008).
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
} wbc_est_config_t;

typedef struct {
    double q_wb[4];       /**< attitude quaternion (w, x, y, z), base -> estimator frame */
    double bias_rad_s[3]; /**< gyro bias estimate, base frame */
    double w_b_rad_s[3];  /**< last bias-corrected angular velocity, base frame */
    int initialized;      /**< 0 until the first valid accelerometer sample */
    int accel_used;       /**< 1 if the last update used the accelerometer */
} wbc_est_t;

/** Zeroes the state; the next update initialises roll/pitch from the accelerometer. */
void wbc_est_reset(wbc_est_t *e);

/**
 * One update with gyro (rad/s, base frame) and specific force (m/s^2, base frame: +g up at
 * rest), dt_s > 0. Returns CB_ERR_NAN / CB_ERR_ARG without touching the state on bad input.
 */
cb_status_t wbc_est_update(wbc_est_t *e, const wbc_est_config_t *cfg, const double gyro_rad_s[3],
                           const double accel_m_s2[3], double dt_s);

/** Sets the attitude directly (override path); keeps the bias. q is normalised. */
void wbc_est_set(wbc_est_t *e, const double q_wb[4], const double w_b_rad_s[3]);

#endif /* WBC_EST_H */
