/**
 * @file posbal.h
 * @brief Position-based balancer: the baseline the paper compares itself with in §V-A
 *        (issue 14). Every joint board runs its actuator-space position servo (jctl
 *        JCTL_MODE_POSITION, stiff gains); this controller only computes the joint angle
 *        references. Pure C, double, static sizes, no heap, no I/O, time as an argument.
 *
 * Balance law (sources cited at each equation in posbal.c):
 *  1. Sensed ZMP from the two foot force/torque sensors ("GRF measurement", §V-A; [13]):
 *     per sole p_s = (-M_y / F_z, M_x / F_z) about the sensor point, the sole's bottom
 *     centre, then the F_z-weighted mean of the soles in contact.
 *  2. ZMP feedback moving the desired CoM ([13]'s scheme as §V-A describes it: "the method
 *     [13] modifies the desired ZMP ... the controller accelerates the waist"): the
 *     disturbance d = LPF(p_sensed - p_model), p_model = r_d - (z_c / g) r''_d the ZMP the
 *     reference motion itself produces (cart-table / linear inverted pendulum of [12], [13]),
 *     shifts the CoM target r_tgt = r_bar - k_zmp d (the CoM leans into a push until the
 *     sensed ZMP is back at r_bar); the reference CoM follows r_tgt through a critically
 *     damped second-order filter (bounded acceleration, hence a bounded model-ZMP shift).
 *  3. The reference CoM velocity becomes joint motion by (43), q' = J_P#(-r'_P), with the
 *     weighted pseudo-inverse J_P# = W^-1 J_P^T (J_P W^-1 J_P^T)^-1 of [33]: r_P are the two
 *     sole centres relative to the CoM (they must move by -r'_d), plus the two foot
 *     orientations and the pelvis orientation, held (feet flat, pelvis upright). The weighting
 *     W chooses the compensating DoF (§V-A): "waist" (legs cheap, torso expensive: [13]'s
 *     waist compensation, default) or "trunk" (torso cheap: [12]'s trunk compensation).
 *     Closed-loop inverse kinematics on the reference model (task errors fed back with
 *     cfg.clik_1_s), a null-space pull to the initial posture, joint limits and a rate limit.
 *  4. Ground reaction force control of [13] (the part of Honda's stabilizer that adapts the
 *     feet to unknown ground, with the foot sensors): foot force difference control (the
 *     sole heights move apart until the sensed normal forces split as the ZMP target asks)
 *     and foot damping control (each sole rotates until its sensed moment about the sole
 *     centre is the one its share of the target ZMP asks), in the discrete form of Kajita et
 *     al., IROS 2010 ("Biped walking stabilization based on linear inverted pendulum
 *     tracking", eqs. for the foot force difference and damping controls).
 *  5. Body inclination control with the IMU ([13] stabilizes the upper body's inclination
 *     measured by its gyro and inclinometers; [K10]'s body posture control): the pelvis
 *     attitude target of (43) turns against the measured roll/pitch error,
 *     phi' = -K_b (rp_measured - rp_reference) - phi / T_b.
 * The arms and the neck are held at their initial angles (position servo, not in (43)).
 *
 * Calling rule: posbal_config_default(), posbal_init(); then posbal_step() every WBC tick
 * with the measured joint angles and the sensed foot wrenches; the first call (or the first
 * after posbal_reset) takes the measured posture as the reference.
 */
#ifndef POSBAL_H
#define POSBAL_H

#include <stdint.h>

#include "cb_config.h"
#include "cb_status.h"
#include "wbc_kin.h"

/** Unknowns of (43): base angular velocity (3) + leg (14) + torso (3) joints. */
#define POSBAL_N_SOLVE 20
/** Task rows: two sole positions relative to the CoM (6), two sole orientations (6), the
 *  pelvis orientation (3). */
#define POSBAL_N_ROWS 15

typedef enum {
    POSBAL_WEIGHT_WAIST = 0, /**< [13]: the legs move the waist, torso stiff */
    POSBAL_WEIGHT_TRUNK = 1, /**< [12]: the torso joints move the trunk, legs stiff */
} posbal_weighting_t;

typedef struct {
    double omega_n_rad_s;    /**< reference CoM filter natural frequency */
    double zeta;             /**< and damping ratio */
    double k_zmp;            /**< ZMP feedback gain (1 = lean until the sensed ZMP is at r_bar) */
    double zmp_filter_hz;    /**< low-pass on the ZMP error */
    double com_rate_max_m_s; /**< |r'_d| limit */
    double clik_1_s;         /**< inverse-kinematics task-error gain */
    double null_kp_1_s;      /**< null-space pull to the initial posture */
    double support_margin_m; /**< r_tgt kept this far inside the soles' bounding box */
    double fz_min_N;         /**< a sole with less normal force is not in the sensed ZMP */
    posbal_weighting_t weighting;
    double w_cheap, w_expensive, w_base; /**< W diagonal entries (43) */
    double lambda;                       /**< damping of J W^-1 J^T (singular postures) */
    double dq_max_rad_s;                 /**< joint reference rate limit */
    /* 4. ground reaction force control ([13]; Kajita et al. 2010 form) */
    double fz_diff_gain_m_Ns;    /**< foot height difference rate per N of force-split error */
    double fz_diff_max_m;        /**< |height difference| limit */
    double foot_damping_Nms_rad; /**< foot rotation rate = moment error / this */
    double foot_leak_s;          /**< foot rotation returns to flat with this time constant */
    double foot_rot_max_rad;     /**< |foot rotation| limit (roll, pitch) */
    /* 5. body inclination control */
    double body_kp_1_s;      /**< K_b */
    double body_leak_s;      /**< T_b */
    double body_rot_max_rad; /**< |phi| limit */
} posbal_config_t;

typedef struct {
    int64_t t_us;              /**< strictly increasing */
    double q_rad[CB_N_JOINTS]; /**< measured joint angles (boards); read at the start */
    double base_rpy_rad[3];    /**< measured base roll, pitch, yaw (IMU estimator, §IV-B
                                    frame): the start, and 5. (roll, pitch) */
    double ft_force_N[2][3];   /**< SENSED: foot F/T sensor force (0 right, 1 left), foot
                                    frame, force of the ground on the foot */
    double ft_moment_Nm[2][3]; /**< SENSED: moment about the sole's bottom centre */
    double com_offset_m[2];    /**< r_bar: CoM target relative to the support centre */
    uint8_t balance;           /**< 0: hold the posture, 1: stabilizer on (2.-4.) */
    uint8_t com_hold;          /**< 1: r_bar = the CoM where the start found it (the
                                    GCOMP mode of the command layer), 0: com_offset_m */
} posbal_input_t;

typedef struct {
    cb_status_t status;
    double q_des_rad[CB_N_JOINTS];    /**< position servo references */
    double dq_des_rad_s[CB_N_JOINTS]; /**< their rates (velocity feed-forward) */
    double zmp_sensed_m[2];           /**< sensed ZMP (support frame: origin between the
                                           soles, world-oriented) */
    double zmp_model_m[2];            /**< p_model of the reference motion */
    double zmp_err_f_m[2];            /**< filtered d */
    double com_ref_m[3];              /**< r_d */
    double com_tgt_m[2];              /**< r_tgt after the support clamp */
    double fz_N[2];                   /**< sensed normal force per sole */
    double task_err_max;              /**< largest |task error| of the IK (m or rad) */
    double foot_dz_m;                 /**< left minus right sole height offset (force
                                           difference control) */
    double foot_rot_rad[2][2];        /**< roll, pitch offset per sole (damping control) */
    double body_rot_rad[2];           /**< pelvis attitude offset (inclination control) */
    uint8_t zmp_valid;
    uint8_t rate_limited;
} posbal_output_t;

typedef struct {
    posbal_config_t cfg;
    wbc_kin_t kin;
    int started;
    int64_t t_prev_us;
    double q_ref[CB_N_JOINTS], q0[CB_N_JOINTS];
    double R[9], R0[9];            /**< reference pelvis attitude, initial */
    double foot0_m[2][3];          /**< sole centres, support frame (fixed) */
    double footR0[2][9];           /**< sole orientations (fixed) */
    double box_lo[2], box_hi[2];   /**< soles' bounding box minus margin */
    double r_d[3], v_d[3], a_d[3]; /**< reference CoM and its rates */
    double d_f[2];                 /**< filtered ZMP error */
    double z_c;                    /**< CoM height above the soles at the start */
    double r_start[2];             /**< reference CoM at the start */
    double dz;                     /**< foot force difference control state */
    double th[2][2];               /**< foot damping control state (roll, pitch) */
    double phi[2];                 /**< body inclination control state (roll, pitch) */
    /* scratch of (43) */
    double J[POSBAL_N_ROWS * POSBAL_N_SOLVE];
    double A[POSBAL_N_ROWS * POSBAL_N_ROWS];
    double Jfull[3 * WBC_NDOF];
} posbal_t;

void posbal_config_default(posbal_config_t *cfg);
/** CB_ERR_ARG on NULL / out-of-range gains. */
cb_status_t posbal_init(posbal_t *self, const posbal_config_t *cfg);
/** The next step takes the measured posture as the reference again. */
void posbal_reset(posbal_t *self);
/** One tick. On CB_ERR_NAN (non-finite input) or CB_ERR_ARG the references are held. */
cb_status_t posbal_step(posbal_t *self, const posbal_input_t *in, posbal_output_t *out);

/** Index of joint j among the unknowns of (43) (3 + position), or -1 (held joint). */
int posbal_solve_index(int joint);

#endif /* POSBAL_H */
