/**
 * @file wbc_imuchk.h
 * @brief IMU cross-check against the leg kinematics (issue 21, beyond the paper): with both
 *        feet flat on the ground, the measured joint angles give the base attitude and the
 *        joint rates give the base angular velocity, a second sensor for the pelvis IMU the
 *        paper's estimator relies on alone (§II-D note 1: the base attitude is part of q;
 *        §IV-A: a base gyro).
 *
 * Kinematics with the feet fixed (each foot's orientation in the world does not change):
 *   R_wb = R_wf R_bf(q)^T            (attitude: foot in world, foot in base from FK, P1),
 *   w_b  = -sum_{j in leg} a_b,j dq_j (the base angular velocity that keeps the foot still:
 *                                      the foot's is w_b + sum a_b,j dq_j = 0).
 * The world orientation of each foot, R_wf, is taken from the IMU estimate while the IMU is
 * trusted (a snapshot every snap_period_s, the older of two kept, so the few milliseconds
 * before a detection never feed the fallback), so ground slope needs no assumption.
 *
 * Detection (armed after WBC_IMUCHK_ARM_S of flat double stance; each latched until
 * wbc_imuchk_reset, i.e. a WBC restart; before arming a NaN only costs its tick, as without
 * the check):
 *  - NAN:    a gyro or accelerometer reading is NaN / Inf (one tick);
 *  - FROZEN: gyro and accelerometer repeat their previous sample bit for bit frozen_ticks
 *            ticks in a row (a live MEMS IMU's noise changes its LSBs every sample) while
 *            the leg kinematics show the base turning (> WBC_IMUCHK_FROZEN_MOTION_RAD_S; a
 *            noiseless emulated IMU on a still or hung robot repeats itself legitimately);
 *  - RATE:   in double stance, with both feet agreeing on w_b (|w_R - w_L| <
 *            foot_agree_rad_s: neither foot rolling), the residual gyro - bias - w_b through
 *            a first-order low-pass (rate_tau_s) exceeds rate_thr_rad_s on an axis for
 *            WBC_IMUCHK_PERSIST_S: a biased or stuck gyro, or a frozen one while the robot
 *            moves (a transient of both feet rocking together on their edges is not).
 * Reaction: the attitude and base angular velocity come from the kinematics (wbc_est_set)
 * while both feet are in contact; without double stance there is no second sensor and the
 * caller falls back on its safe output as before. No heap, no I/O.
 */
#ifndef WBC_IMUCHK_H
#define WBC_IMUCHK_H

#include <stdint.h>

#include "wbc_est.h"
#include "wbc_kin.h"

/** The rate check and the snapshots start after this long in double stance with the feet
 *  agreeing (s): the landing at start-up rocks both feet together, and the estimator needs
 *  its first second to converge (wbc_est.h kp = 1/s). Once armed it stays armed. */
#define WBC_IMUCHK_ARM_S 0.5
/** A run of identical IMU samples is a frozen IMU once the kinematic base rate exceeded this
 *  during the run (rad/s; the joint-rate noise of a still robot stays below it). */
#define WBC_IMUCHK_FROZEN_MOTION_RAD_S 0.005
/** The filtered rate residual must stay over its threshold this long (s) to be a fault. */
#define WBC_IMUCHK_PERSIST_S 0.010

typedef enum {
    WBC_IMU_OK = 0,
    WBC_IMU_NAN = 1,    /**< NaN/Inf reading */
    WBC_IMU_FROZEN = 2, /**< identical samples */
    WBC_IMU_RATE = 3,   /**< gyro disagrees with the leg kinematics (bias, stuck) */
} wbc_imu_fault_t;

typedef struct {
    int enable;              /**< 0: no check (the IMU alone, as the paper) */
    int frozen_ticks;        /**< identical samples in a row that make a frozen IMU */
    double rate_thr_rad_s;   /**< residual threshold, per axis */
    double rate_tau_s;       /**< residual low-pass time constant */
    double foot_agree_rad_s; /**< the two feet's w_b must agree within this (both flat) */
    double snap_period_s;    /**< foot-in-world snapshot period */
} wbc_imuchk_config_t;

typedef struct {
    wbc_imu_fault_t fault; /**< latched */
    int have_prev;
    double prev[6]; /**< last gyro, accel sample */
    int frozen_n;
    int frozen_moved; /**< the kinematics showed base motion during the run of equal samples */
    int resid_on;
    double resid_f[3];    /**< filtered residual gyro - bias - w_kin, base frame */
    double dfoot_f[3];    /**< filtered w_R - w_L (the two feet's rates relative to the base) */
    double w_kin[3];      /**< kinematic base angular velocity, base frame (last update) */
    int flat;             /**< double stance and the feet agree (last update) */
    double flat_s;        /**< time flat in a row */
    int armed;            /**< 1 after WBC_IMUCHK_ARM_S flat */
    int n_snap;           /**< 0, 1 or 2 snapshots taken */
    double snap_age_s;    /**< time since the newest snapshot */
    double R_ef[2][2][9]; /**< [newest, older][sole]: foot orientation, estimator frame */
    double q_kin[4];      /**< kinematic attitude of the fallback */
    double over_s;        /**< time the residual has been over its threshold in a row */
    double resid_peak[3]; /**< largest |filtered residual| seen while healthy (diagnostics) */
} wbc_imuchk_t;

void wbc_imuchk_config_default(wbc_imuchk_config_t *cfg);
/** 1 if the config is usable (disabled or every value in range). */
int wbc_imuchk_config_valid(const wbc_imuchk_config_t *cfg);
void wbc_imuchk_reset(wbc_imuchk_t *c);

/**
 * Detection, before the estimator's update. k: forward kinematics of this tick (P1: R_b,
 * a_b); stance: both soles in contact (GCOMP / BALANCE); est: the estimator (its bias).
 * Returns the latched fault (WBC_IMU_OK while the IMU is trusted).
 */
wbc_imu_fault_t wbc_imuchk_check(wbc_imuchk_t *c, const wbc_imuchk_config_t *cfg,
                                 const wbc_kin_t *k, const double dq_rad_s[CB_N_JOINTS],
                                 const double gyro_rad_s[3], const double accel_m_s2[3], int stance,
                                 const wbc_est_t *est, double dt_s);

/** After a trusted estimator update: the foot-in-world snapshots (double stance only). */
void wbc_imuchk_track(wbc_imuchk_t *c, const wbc_imuchk_config_t *cfg, const wbc_kin_t *k,
                      int stance, const wbc_est_t *est, double dt_s);

/**
 * The kinematic attitude (q_wb, estimator frame) and base angular velocity of this tick from
 * the older snapshot. Returns 1, or 0 when there is none (no double stance, no snapshot).
 */
int wbc_imuchk_attitude(wbc_imuchk_t *c, const wbc_kin_t *k, int stance, double q_wb[4],
                        double w_b_rad_s[3]);

/** The fault's name ("ok", "nan", "frozen", "rate"). */
const char *wbc_imuchk_fault_name(wbc_imu_fault_t f);

#endif /* WBC_IMUCHK_H */
