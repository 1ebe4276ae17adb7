/**
 * @file wbc_comest.h
 * @brief Online estimator of the robot's CoM offset (x, y) and total mass from the legs'
 *        load-pin joint torques, the IMU and the leg kinematics (issue 26; docs/wbc.md
 *        "CoM and mass estimator"). NOT part of the paper's controller: Hyon et al. (T-RO
 *        2007) use no joint torque sensing in the balancer; this does.
 *
 * Measurement (wbc_comest_measure): each leg has 7 joints (hip flex/abd/rot, knee, ankle
 * rot/flex/abd) and its foot takes one ground wrench w = (F, N) (6 unknowns). Standing still,
 * the statics of the subtree beyond joint j (everything from link j+1 down to the sole) about
 * the joint axis a_j read
 *
 *     tau_j + a_j . ((s_j - m_j o_j) x g) + a_j . ((p - o_j) x F + N) = 0,
 *
 * tau_j the measured torque on the child, m_j / s_j the subtree mass and first moment (model),
 * o_j the joint origin, p the sole point: 7 linear equations A w = b per leg. Their least-
 * squares solution is the foot's ground wrench; the one-dimensional residual is a consistency
 * check of the leg's seven load pins (a single biased or stuck pin shows in it). This is the
 * classical identification from joint torques, An, Atkeson & Hollerbach, "Estimation of
 * inertial parameters of rigid body links of manipulators", CDC 1985 (linear in the
 * parameters, least squares), used here for the contact wrench: the statics of the floating
 * base (Ayusawa, Venture & Nakamura, IJRR 2014: the base-link equations need no joint
 * torques; the leg equations give the contact wrench from them). Both feet's wrenches give the
 * total ground force (vertical: M g, the mass) and its CoP; quasi-statically the CoP is under
 * the true CoM (LIPM: x_C - x_P = z_C x''_C / g = 0), so
 *
 *     d = CoP - r_C,model (x, y, Σ_W),   M = F_z / g.
 *
 * Two ways of turning that into the correction (cfg.method), compared in docs/robustness.md:
 *  - WBC_COMEST_LS: recursive least squares of the constant (d, M) from the quasi-static
 *    samples with exponential forgetting (time constant tau_s): for a constant parameter the
 *    RLS estimate is the forgetting-weighted mean of the samples, i.e. a first-order filter;
 *    it does not involve the controller (open loop). Built on the statics above.
 *  - WBC_COMEST_COP_INTEGRAL: an integrator of the measured CoP's error against the CoM
 *    target into the correction, d' = k_i (CoP - r̄_C) (integral action on the ZMP / CoP, as
 *    the modelling-error offset of Stephens, "State estimation for force-controlled humanoid
 *    balance using simple models in the presence of modeling error", ICRA 2011, and Xinjilefu
 *    et al., "Center of mass estimator for humanoids and its application in modelling error
 *    compensation", Humanoids 2015, estimate it): closed loop through the balancer (29), does
 *    not use the model CoM at all. The mass is filtered as in LS in both.
 * A disturbance observer on (29) (M r''_C = f_u + f_d, a constant offset is f_d = M g d / z_C)
 * needs the CoM acceleration and is not implemented (docs/wbc.md says why).
 *
 * Where it enters (wbc.c, only with cfg.enable): r_C,xy + d replaces the model CoM in (29)-
 * (32), P4 and the moments about the CoM, and M replaces the model mass in M g of (11)/(28)
 * (so G-comp carries the true weight) and in the ZMP (31). Off, wbc_step is bit for bit the
 * paper controller.
 *
 * Safe by construction:
 *  - adapts only while quasi-static, judged from measured signals only (gyro, accelerometer,
 *    joint velocities, the measured foot wrenches and their CoP), continuously for hold_s;
 *    a push, a lift-off (a foot's load below min_foot_load), a foot's CoP at its sole edge, a
 *    change of the contact set or of the controller mode freezes it (and restarts hold_s);
 *  - |d| <= d_max_m and M within [1 - m_max_rel, 1 + m_max_rel] x model, with rate limits;
 *  - load-pin faults: a non-finite, out-of-range or invalid (board lost) leg torque, a
 *    measured torque that does not follow the command (stuck / saturated pin), a leg residual
 *    above resid_max_Nm, or a total wrench that breaks Newton (a horizontal ground force the
 *    CoM's acceleration does not account for, F_h != M x''_C; a weight out of range),
 *    persisting fault_s, latch WBC_COMEST_FAULT: the estimates
 *    return to the model (d = 0, M = model) at the rate limits and stay there.
 * Pure C, no heap, no I/O.
 */
#ifndef WBC_COMEST_H
#define WBC_COMEST_H

#include <stdint.h>

#include "cb_config.h"
#include "wbc_kin.h"

/** Delay line of the estimator's samples (10 ms each): what enters the estimate is
 *  (N - 1) x 10 ms old, so the samples just before a gate trips never count. */
#define WBC_COMEST_DELAY_N 21

/** Joints per leg (hip flex, abd, rot, knee, ankle rot, flex, abd). */
#define WBC_COMEST_LEG_JOINTS 7

typedef enum {
    WBC_COMEST_LS = 0,           /**< least squares of the leg statics, forgetting filter */
    WBC_COMEST_COP_INTEGRAL = 1, /**< integrator of measured CoP - CoM target */
} wbc_comest_method_t;

typedef enum {
    WBC_COMEST_MASS_PINS = 0, /**< M = F_z / g of the load-pin ground wrench */
    WBC_COMEST_MASS_DOB = 1,  /**< disturbance observer on the vertical of (29) */
} wbc_comest_mass_source_t;

typedef struct {
    int enable;          /**< 0: the paper controller, untouched (default) */
    int method;          /**< wbc_comest_method_t */
    int adapt_mass;      /**< 1: estimate the mass too */
    int mass_source;     /**< wbc_comest_mass_source_t (default DOB) */
    double tau_s;        /**< LS forgetting time constant (the filter H of CoP and CoM) */
    double tau_mass_s;   /**< mass filter time constant */
    double ki_1_s;       /**< COP_INTEGRAL gain */
    double d_max_m;      /**< bound on |d_x|, |d_y| */
    double d_rate_m_s;   /**< rate limit of d */
    double m_max_rel;    /**< bound on |M / M_model - 1| */
    double m_rate_rel_s; /**< rate limit of M / M_model */
    double hold_s;       /**< quasi-static this long before adapting */
    double push_hold_s;  /**< the same after a disturbance, once established */
    /* quasi-static gates (measured signals) */
    double gyro_max_rad_s; /**< |gyro| per axis */
    double acc_max_m_s2;   /**< |low-passed specific force - g| (world) */
    double dq_max_rad_s;   /**< |dq| of leg and torso joints */
    double cop_jump_m;     /**< |CoP - its low-pass| (a push moves the CoP first) */
    double vcom_max_m_s;   /**< |low-passed CoM velocity| (kinematics), horizontal */
    double min_foot_load;  /**< each foot >= this fraction of the total load */
    double sole_margin_m;  /**< each foot's CoP this far inside its sole */
    /* load-pin fault detection */
    double track_max_Nm; /**< |tau_meas - tau_cmd| (low-passed) of a leg joint */
    double resid_max_Nm; /**< leg least-squares residual (norm of its 7 rows) */
    double fh_max_rel;   /**< |H^2(F_h) - M H^2(x''_C)| / (M g): Newton on the horizontal */
    double fz_max_rel;   /**< |F_z / (M_model g) - 1| */
    double fault_s;      /**< a fault condition this long latches the fallback */
} wbc_comest_config_t;

/** One measurement of the ground wrench from the leg torques (Σ_W). */
typedef struct {
    int ok;                           /**< 1: both legs solved, all torques finite */
    double F_w[CB_N_SOLES][3];        /**< ground force on each foot (world) */
    double N_w[CB_N_SOLES][3];        /**< ground moment on each foot about its sole point */
    double p_w[CB_N_SOLES][3];        /**< sole point (Σ_W) */
    double cop_foot_w[CB_N_SOLES][2]; /**< each foot's CoP (Σ_W, on the sole plane) */
    double resid_Nm[CB_N_SOLES];      /**< least-squares residual norm per leg */
    double F_tot_w[3];                /**< total ground force on the robot */
    double Mz_Nm;                     /**< total yaw moment about the CoP */
    double cop_w[2];                  /**< total CoP on the ground plane z = 0 */
} wbc_comest_meas_t;

typedef enum {
    WBC_COMEST_OFF = 0,    /**< disabled, or not in a standing mode */
    WBC_COMEST_FROZEN = 1, /**< not quasi-static: estimates held */
    WBC_COMEST_ADAPT = 2,  /**< adapting */
    WBC_COMEST_FAULT = 3,  /**< load-pin fault latched: back to the model */
} wbc_comest_state_t;

/** Fault reasons (bits of wbc_comest_t.fault_bits). */
enum {
    WBC_COMEST_F_INVALID = 1u << 0, /**< a leg torque non-finite, invalid or out of range */
    WBC_COMEST_F_TRACK = 1u << 1,   /**< a leg torque does not follow its command */
    WBC_COMEST_F_RESID = 1u << 2,   /**< a leg's statics inconsistent (residual) */
    WBC_COMEST_F_STATIC = 1u << 3,  /**< the total wrench cannot be static */
};

typedef struct {
    wbc_comest_state_t state;
    double d_w_m[2]; /**< CoM offset estimate (Σ_W) */
    double mass_kg;  /**< mass estimate */
    double mass_model_kg;
    double qs_time_s;    /**< how long the quasi-static gates have held */
    double adapt_time_s; /**< total time adapted */
    int long_hold;       /**< 1: a disturbance after establishment, push_hold_s applies */
    double fault_time_s;
    uint32_t fault_bits;  /**< latched reasons */
    uint32_t fault_now;   /**< this tick's conditions */
    double gate_val[5];   /**< the gated values: |gyro|max, ||f|-g|, |a_h|, |dq|max, CoP jump */
    uint32_t gate_bits;   /**< quasi-static gates failing this tick (1 not standing, 2 mode or
                               contacts changed, 4 gyro, 8 |f|, 16 horizontal accel, 32 dq,
                               64 CoP jump, 128 foot load, 256 foot CoP at the edge, 512 CoM
                               velocity) */
    uint32_t contact_key; /**< contacts of the last tick */
    int mode_prev;
    int started;
    double cop_lp_w[2];             /**< low-passed CoP (jump gate) */
    double acc_lp_w[3];             /**< low-passed specific force (world), 0.05 s */
    double acc_slow_w[3];           /**< the same, 1 s */
    double gyro_lp[3];              /**< gyro, 0.05 s */
    double vcom_lp_w[3];            /**< model CoM velocity, tau_s */
    double lipm_w[2];               /**< z_C / g H^2(x''_C) (LIPM correction of the CoP) */
    double r_lp1_w[2], r_lp_w[2];   /**< H(x_P - x_C,model), H^2(...) */
    double p_lp1_w[2], p_lp_w[2];   /**< H(x_P), H^2(x_P) */
    double fh_lp1_w[2], fh_lp_w[2]; /**< H(F_h), H^2(F_h): the ground's horizontal force */
    double track_lp_Nm[2 * WBC_COMEST_LEG_JOINTS];
    double resid_lp_Nm[CB_N_SOLES];
    double tau_cmd_prev_Nm[CB_N_JOINTS]; /**< the controller's last command (wbc.c sets it) */
    int tau_cmd_prev_valid;
    double fuz_prev_N;                /**< the controller's last f_uz (29) (wbc.c sets it) */
    wbc_comest_meas_t meas;           /**< last measurement */
    double dl[WBC_COMEST_DELAY_N][3]; /**< delay line (d_x, d_y, mass) samples */
    int dl_head;
    double dl_acc_t;
} wbc_comest_t;

/** Defaults (docs/wbc.md): enable = 0, LS, adapt_mass = 1, gates and limits. */
void wbc_comest_config_default(wbc_comest_config_t *c);

/** 1 if every field is finite and in range (enable 0/1, method known, bounds > 0). */
int wbc_comest_config_valid(const wbc_comest_config_t *c);

/** Resets to the model: d = 0, M = mass_model_kg. */
void wbc_comest_reset(wbc_comest_t *e, double mass_model_kg);

/**
 * The ground wrench of both feet from the leg torques (the statics above, least squares per
 * leg), given the forward kinematics k (wbc_kin_fk), the Σ_W attitude R_wb and origin org_w
 * (base-frame vectors rotated; point_w = R_wb p_b - org_w) and gravity. tau: measured joint
 * torques, firmware order. Returns m->ok.
 */
int wbc_comest_measure(const wbc_kin_t *k, const double R_wb[9], const double org_w[3],
                       const double tau_Nm[CB_N_JOINTS], wbc_comest_meas_t *m);

/** Inputs of one update (all measured, except com_model / com_target / mode). */
typedef struct {
    double dt_s;
    int standing;                      /**< GCOMP / BALANCE with all sole contacts active */
    int mode;                          /**< controller mode (a change freezes) */
    uint32_t contact_key;              /**< active contacts bitmask (a change freezes) */
    const double *gyro_rad_s;          /**< [3] base frame */
    const double *accel_m_s2;          /**< [3] base frame, specific force */
    const double *dq_rad_s;            /**< [CB_N_JOINTS] */
    const double *tau_meas_Nm;         /**< [CB_N_JOINTS] */
    const uint8_t *tau_meas_valid;     /**< [CB_N_JOINTS] */
    const double *com_model_w_m;       /**< [3] model CoM, Σ_W */
    const double *com_vel_model_w_m_s; /**< [3] its velocity (kinematics of measured q, dq) */
    const double *com_target_w_m;      /**< [3] r̄_C (COP_INTEGRAL) */
} wbc_comest_in_t;

/** One tick: measure, judge, adapt or freeze, detect faults. */
void wbc_comest_update(wbc_comest_t *e, const wbc_comest_config_t *cfg, const wbc_kin_t *k,
                       const double R_wb[9], const double org_w[3], const wbc_comest_in_t *in);

#endif /* WBC_COMEST_H */
