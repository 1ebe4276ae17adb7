/**
 * @file wbc.h
 * @brief Whole-body compliant balance controller of CB (Hyon, Hale, Cheng, T-RO 2007,
 *        §II-III): passivity-based gravity compensation, CoP-constrained balancing, optimal
 *        contact-force distribution, reaching / force tasks, yaw and orientation moments,
 *        damping injection. Pure C, double precision, no heap, no I/O, no clock reads.
 *
 * Calling rule: wbc_init() once, then wbc_step() every CB_WBC_PERIOD_US (1 kHz) with the
 * latest joint state, IMU sample and command; t_us must increase. All memory is caller owned.
 *
 * Frames. Σ_W (`_w`): z up (against gravity, from the attitude estimate); origin at the
 * centre point between the feet (§IV-B) -- the mean of the sole centres of the feet that have
 * at least one active contact (both feet if none); x axis along the mean heading of those
 * feet (so gyro yaw drift never reaches the control law). `_b`: base (pelvis) frame.
 *
 * Sign conventions (the paper mixes two; these make every printed gain law stabilising):
 *  - f_u (29) is the force commanded on the CoM: M r''_C = f_u (5).
 *  - f̄_P, f̄_S, f̄_F are applied forces (robot -> environment; GAF sense of §II-A), so a
 *    supporting contact pushes with f_z < 0 and f̄_P = M g - f_u, g = (0, 0, -9.81)
 *    (P3 / (10) with this sign of f_u); the ZMP (31) then reads exactly as printed.
 *  - T_z (36)-(41) is reported as the yaw moment applied to the ground about the CoP;
 *    the heading law (40) acts on the robot (T_z,applied = -T̄_z1).
 */
#ifndef WBC_H
#define WBC_H

#include <stdint.h>

#include "cb_config.h"
#include "cb_status.h"
#include "wbc_comest.h"
#include "wbc_est.h"
#include "wbc_imuchk.h"
#include "wbc_kin.h"

/** Controller mode (the LCM / command layer maps onto this). */
typedef enum {
    WBC_MODE_IDLE = 0,       /**< zero torque (estimator keeps running) */
    WBC_MODE_GCOMP_HUNG = 1, /**< base fixed in the world, no ground contact: tau_j =
                                  -(gravity torque of joint j's subtree) - D dq (+ tasks);
                                  supplementary video 1 "hung lower body" */
    WBC_MODE_GCOMP = 2,      /**< standing, f_u = 0, desired CoP under the CoM (clamped) */
    WBC_MODE_BALANCE = 3,    /**< (29) + (31)/(32) + distribution + tasks + moments */
} wbc_mode_t;

/** Command flags (wbc_command_t.flags). */
enum {
    WBC_CMD_INERTIA_CORRECTION = 1u << 0,  /**< use (8)-(9) instead of (11) */
    WBC_CMD_COM_FEEDFORWARD = 1u << 1,     /**< add M r̈̄_C to (29) */
    WBC_CMD_TASK_GAF_COMP = 1u << 2,       /**< (35): subtract task forces (and their moment
                                                about the CoM) from the GAF in advance */
    WBC_CMD_TASK_NO_BALANCE = 1u << 3,     /**< remove the f_u contribution from the limb
                                                joints of active tasks (§III-B) */
    WBC_CMD_YAW_CONTROL = 1u << 4,         /**< (36)-(40): heading control through contacts */
    WBC_CMD_YAW_SWING_COMP = 1u << 5,      /**< (41): compensate the task forces' yaw moment */
    WBC_CMD_ORIENT_CONTROL = 1u << 6,      /**< (42): roll/pitch of base or chest */
    WBC_CMD_HORIZ_WEIGHT_NORMAL = 1u << 7, /**< footnote-2-style weighting of (25)-(26)/(39)
                                               by the normal force (friction follows load) */
    WBC_CMD_POSTURE = 1u << 8,             /**< beyond the paper: weak joint springs
                                                -cfg.posture_kp (q - cmd.q_ref) added to (28) */
    WBC_CMD_NORMAL_WEIGHT = 1u << 9,       /**< footnote 2 on the normal forces (22):
                                                A_z# = W^-1 A_z^T (A_z W^-1 A_z^T)^-1,
                                                W = diag(cfg.normal_weight) per contact */
};

/** Flag set recommended for standing in simulation / on the robot (docs/wbc.md): (35),
 *  heading (40), base roll/pitch (42), load-weighted friction distribution. */
#define WBC_CMD_RECOMMENDED                                                                        \
    (WBC_CMD_TASK_GAF_COMP | WBC_CMD_YAW_CONTROL | WBC_CMD_ORIENT_CONTROL |                        \
     WBC_CMD_HORIZ_WEIGHT_NORMAL)

/** Output flags (wbc_output_t.flags), informational: status stays CB_OK. */
enum {
    WBC_OUT_COP_CLAMPED = 1u << 0,       /**< desired ZMP left the hull / CoP box: (32) */
    WBC_OUT_REDISTRIBUTED = 1u << 1,     /**< (22) had pulling contacts; unilateral solution */
    WBC_OUT_FUZ_LIMITED = 1u << 2,       /**< f_uz hit its bounds */
    WBC_OUT_TAU_SATURATED = 1u << 3,     /**< at least one joint torque was clamped */
    WBC_OUT_FRICTION_VIOLATED = 1u << 4, /**< at least one contact outside its cone */
    WBC_OUT_INERTIA_FALLBACK = 1u << 5,  /**< (8)-(9) singular: (11) used */
    WBC_OUT_EST_NO_ACCEL = 1u << 6,      /**< accelerometer rejected this tick */
    WBC_OUT_TIME_RESET = 1u << 7,        /**< dt invalid or too large: filters restarted */
    WBC_OUT_ATT_OVERRIDE = 1u << 8,      /**< attitude came from the input override */
    WBC_OUT_IMU_KIN = 1u << 9,           /**< IMU distrusted (wbc_imuchk.h): the attitude and
                                              base rate came from the leg kinematics */
};

/** One reaching / force task point (§III-B). */
typedef struct {
    int link;            /**< link index (CB_L_*) */
    double p_local_m[3]; /**< point in the link frame */
} wbc_task_point_t;

/** Static configuration (gains defaults, limits, filters). wbc_config_default() fills it. */
typedef struct {
    /* contacts: preset ground contact points (P4), defaults = cb_contacts (Fig. 4(a)) */
    int n_contacts; /**< <= CB_MAX_CONTACTS */
    wbc_task_point_t contact[CB_MAX_CONTACTS];
    int contact_sole[CB_MAX_CONTACTS]; /**< sole index (0 right, 1 left) or -1 */
    /* task points, defaults: r_hand_point, l_hand_point, r_sole_center, l_sole_center */
    wbc_task_point_t task[CB_MAX_TASKS];
    /* (29) default CoM gains (§III-D): vertical 5000/500, horizontal 100/50 */
    double kp_com_xy_N_m, kd_com_xy_N_s_m, kp_com_z_N_m, kd_com_z_N_s_m;
    double fuz_min_N, fuz_max_N;         /**< bounds on f_uz (lower bound of §III-A) */
    double cop_limit_x_m, cop_limit_y_m; /**< |desired CoP| box in Σ_W (Fig. 10: 0.135) */
    double hull_margin_m;                /**< CoP kept this far inside the support hull */
    double min_com_height_m;             /**< below this CoM height (Σ_W) (31) is refused */
    /* (40) heading, (42) orientation default gains (moments, N m/rad, N m s/rad) */
    double kp_yaw_Nm_rad, kd_yaw_Nm_s_rad;
    double kp_orient_Nm_rad, kd_orient_Nm_s_rad;
    int orient_link; /**< link whose roll/pitch (42) controls (CB_L_PELVIS) */
    /* (33) default task gains (N/m, N s/m) */
    double kp_task_N_m, kd_task_N_s_m;
    /* (15) damping per joint, N m s/rad */
    double damping_Nm_s_rad[CB_N_JOINTS];
    /* WBC_CMD_POSTURE joint springs, N m/rad (default 0 everywhere = the paper) */
    double posture_kp_Nm_rad[CB_N_JOINTS];
    /* limits */
    double tau_limit_Nm[CB_N_JOINTS]; /**< symmetric saturation, default URDF effort */
    double friction_mu;               /**< friction cone check */
    /** footnote 2 weight W_jj of preset contact j on the normal forces (22), used with
     *  WBC_CMD_NORMAL_WEIGHT; > 0, default 1 (= plain (22)). A larger weight takes load off
     *  that contact ("reduce the load to some limbs"). */
    double normal_weight[CB_MAX_CONTACTS];
    /* estimator and filters */
    wbc_est_config_t est;
    double com_vel_cutoff_hz;  /**< first-order filter on the differentiated CoM */
    int com_vel_from_jacobian; /**< 1: CoM velocity = J q̇ (filtered) instead of differences */
    double dt_max_s;           /**< a step longer than this restarts the filters */
    /** desired-CoP travel in x, Σ_W, as an asymmetric box (§III-D: "from -0.05 m to +0.1 m
     *  in the X-direction"); the box used by (32) is [cop_x_min_m, cop_x_max_m] intersected
     *  with ±cop_limit_x_m. Default ∓0.135 (= the symmetric Fig. 10 box). */
    double cop_x_min_m, cop_x_max_m;
    /** issue 26, beyond the paper: online CoM offset / mass estimator from the legs' joint
     *  torques (wbc_comest.h); comest.enable = 0 (default) is the paper controller */
    wbc_comest_config_t comest;
    /** issue 21, beyond the paper: IMU cross-check against the leg kinematics and the
     *  kinematic attitude as its fallback (wbc_imuchk.h); imuchk.enable = 1 by default (it
     *  only observes while the IMU agrees) */
    wbc_imuchk_config_t imuchk;
} wbc_config_t;

/** Per-task command. */
typedef struct {
    uint8_t active;                /**< 0: no task force */
    double target_w_m[3];          /**< r̄_F^W (world) */
    double target_vel_w_m_s[3];    /**< ṙ̄_F^W */
    double kp_N_m[3], kd_N_s_m[3]; /**< K_PF, K_DF per world axis (33) */
    double ff_force_w_N[3];        /**< feed-forward applied force added to (33) */
    /** known external force on the robot at this task point, world (§IV-C: "if the
     *  controller knew the external forces a priori, it would be able to compensate them in
     *  an anticipatory manner by simply subtracting [them] from the desired GAF in the same
     *  way as (35)"): enters (35) as the applied force -ext_force (and its moment about the
     *  CoM) with WBC_CMD_TASK_GAF_COMP; not a torque of (34). Needs the task active. */
    double ext_force_w_N[3];
    /** 1: target_w_m / target_vel_w_m_s are relative to the CoM, as (33) is printed:
     *  r̄_F^W = r_C + r̄_F, ṙ̄_F^W = ṙ_C + ṙ̄_F (r_C, ṙ_C: this tick's CoM estimate) */
    uint8_t com_relative;
} wbc_task_cmd_t;

/**
 * Orientation task of a task slot's link (§III-C: "orientation control for swinging legs or
 * hands can be implemented similarly to (33)"): the PD law of (33) on the rotation vector of
 * the orientation error gives a task moment, mapped to the joints as (34) by the angular
 * Jacobian of the link:
 *   e_F = log(R_F R̄_F^T)   (R_F = exp([e_F]x) R̄_F; world vector, Σ_W)
 *   m̄_F = -K_PO e_F - K_DO (ω_F - ω̄_F) + m_ff,   τ_o = J_ωF^T m̄_F
 * m̄_F is an applied moment in the sense of f̄_F (robot -> environment). It is compensated
 * like (35) (WBC_CMD_TASK_GAF_COMP: its moment about the CoM is balanced by the ZMP, as the
 * paper's "subtract the contact forces caused by the orientation control ... as in (35)"),
 * enters (41) with WBC_CMD_YAW_SWING_COMP, and WBC_CMD_TASK_NO_BALANCE treats its limb as a
 * task limb. It acts on cfg.task[t].link and is independent of the slot's position task.
 *
 * Set with wbc_set_orient_task(), beside the input rather than in it: wbc_input_t keeps its
 * layout (golden vectors, the MCU replay transfer cm_wbc_replay.h), so a replayed input does
 * not carry the orientation tasks.
 */
typedef struct {
    uint8_t active;
    double target_quat_w[4]; /**< R̄_F, link -> Σ_W, (w, x, y, z); |q| in [0.9, 1.1], normalised */
    double target_w_rad_s[3]; /**< ω̄_F, Σ_W */
    double kp_Nm_rad[3],
        kd_Nm_s_rad[3];       /**< K_PO, K_DO per Σ_W axis, in [0, WBC_ORIENT_GAIN_MAX] */
    double ff_moment_w_Nm[3]; /**< feed-forward applied moment added to m̄_F */
} wbc_orient_task_cmd_t;

/** Upper bound on an orientation-task gain (N m/rad and N m s/rad). */
#define WBC_ORIENT_GAIN_MAX 1000.0
/** Upper bound on |ω̄_F| (rad/s) and |m_ff| (N m) of an orientation task. */
#define WBC_ORIENT_RATE_MAX 20.0
#define WBC_ORIENT_FF_MAX 200.0

/** Command part of the input. wbc_input_default() fills it from the config. */
typedef struct {
    wbc_mode_t mode;
    uint32_t flags;                  /**< WBC_CMD_* */
    double com_target_w_m[3];        /**< r̄_C in Σ_W */
    double com_vel_target_w_m_s[3];  /**< ṙ̄_C */
    double com_acc_target_w_m_s2[3]; /**< r̈̄_C (feed-forward, WBC_CMD_COM_FEEDFORWARD) */
    double kp_com_xy_N_m, kd_com_xy_N_s_m, kp_com_z_N_m, kd_com_z_N_s_m; /**< (29) */
    double heading_target_rad; /**< ē_3 of (40), base yaw relative to Σ_W */
    double kp_yaw_Nm_rad, kd_yaw_Nm_s_rad;
    double orient_target_rp_rad[2]; /**< roll, pitch target of cfg.orient_link (42) */
    double kp_orient_Nm_rad, kd_orient_Nm_s_rad;
    wbc_task_cmd_t task[CB_MAX_TASKS];
    double q_ref_rad[CB_N_JOINTS]; /**< posture reference for WBC_CMD_POSTURE */
} wbc_command_t;

/** Everything one step needs. */
typedef struct {
    int64_t t_us;                 /**< time of the sample, strictly increasing */
    double q_rad[CB_N_JOINTS];    /**< joint angles (joint boards), firmware order */
    double dq_rad_s[CB_N_JOINTS]; /**< joint velocities */
    double gyro_rad_s[3];         /**< pelvis gyro, base frame */
    double accel_m_s2[3];         /**< pelvis accelerometer (specific force), base frame */
    uint8_t att_override;         /**< 1: use quat_wb / w_b below instead of the IMU */
    double att_quat_wb[4];        /**< (w, x, y, z) base -> world (any yaw) */
    double att_w_b_rad_s[3];      /**< base angular velocity, base frame */
    uint8_t contact_active[CB_MAX_CONTACTS]; /**< P4: ground contact points in use */
    uint8_t joint_active[CB_N_JOINTS];       /**< P4: 0 = joint not torque-controlled by the WBC
                                                  (its tau is 0, it still counts in kinematics) */
    uint8_t joint_traj[CB_N_JOINTS]; /**< 1 = joint under trajectory (position) control on its
                                          board (§II-D note 7): it keeps its J_S column and its
                                          tau is the (28)+(34) feed-forward without the (15)
                                          damping and posture spring, which would fight the
                                          commanded motion (the board's loop damps it) */
    wbc_command_t cmd;
    /* issue 26: measured joint torques (load pins, the boards' state frames), read only by
     * the CoM / mass estimator (cfg.comest.enable); never part of the NaN check above */
    double tau_meas_Nm[CB_N_JOINTS];
    uint8_t tau_meas_valid[CB_N_JOINTS]; /**< 0: board lost / no state: not used */
} wbc_input_t;

/** Output: torques and every intermediate a user debugs with. */
typedef struct {
    cb_status_t status;         /**< CB_OK or the reason for the safe output */
    uint32_t flags;             /**< WBC_OUT_* */
    wbc_mode_t mode;            /**< mode actually executed (IDLE on a failed step) */
    double tau_Nm[CB_N_JOINTS]; /**< (28) + (34) + (15), saturated */
    uint8_t tau_saturated[CB_N_JOINTS];
    double f_u_N[3];         /**< CoM force after bounds and (32) */
    double f_P_N[3];         /**< desired GAF f̄_P (applied, world), as distributed */
    double zmp_w_m[3];       /**< unclamped desired ZMP (31), Σ_W */
    double cop_w_m[3];       /**< desired CoP (32) in Σ_W (z: ground height used) */
    double T_z_Nm;           /**< yaw moment applied to the ground about the CoP */
    double com_w_m[3];       /**< CoM estimate, Σ_W */
    double com_vel_w_m_s[3]; /**< CoM velocity estimate (filtered), Σ_W */
    int n_contacts_active;
    double f_S_N[CB_MAX_CONTACTS][3]; /**< f̄_S per preset contact (0 when inactive), world */
    double contact_w_m[CB_MAX_CONTACTS][3]; /**< contact point positions, Σ_W */
    uint8_t contact_pushing[CB_MAX_CONTACTS];
    uint8_t contact_friction_ok[CB_MAX_CONTACTS];
    double f_F_N[CB_MAX_TASKS][3];    /**< (33) task forces (applied, world) */
    double task_w_m[CB_MAX_TASKS][3]; /**< task point positions, Σ_W */
    double base_moment_Nm[3]; /**< unactuated base-attitude rows of J_S^T f̄_S (+J_F^T f̄_F):
                                   the moment about the CoM, world (0 in statics) */
    /* estimator state */
    double quat_wb[4]; /**< estimator attitude (w, x, y, z), estimator frame */
    double gyro_bias_rad_s[3];
    double base_rpy_w_rad[3];  /**< base roll, pitch, yaw in Σ_W */
    double world_yaw_rad;      /**< yaw of Σ_W in the estimator frame (feet heading) */
    double origin_est_m[3];    /**< origin of Σ_W from the base origin, estimator frame */
    uint8_t imu_fault;         /**< wbc_imu_fault_t latched by the IMU cross-check (0: trusted) */
    double imu_resid_rad_s[3]; /**< its filtered residual gyro - bias - kinematic rate */
} wbc_output_t;

/** Controller object (caller owned; treat as opaque). */
typedef struct {
    wbc_config_t cfg;
    wbc_est_t est;
    wbc_kin_t kin;
    int64_t last_t_us;
    int started;
    double com_prev_w_m[3];
    double com_vel_w_m_s[3];
    uint32_t origin_key_prev;
    uint32_t est_key_prev; /* stance feet of the estimator's last kinematic aid */
    int com_prev_valid;
    uint8_t task_limb[CB_MAX_TASKS][CB_N_JOINTS];
    double work_inertia[WBC_KIN_INV_INERTIA_WORK]; /* scratch of (8)-(9) */
    wbc_comest_t comest; /* issue 26: CoM offset / mass estimate (cfg.comest) */
    /* §III-C orientation tasks (wbc_set_orient_task) and what the last step made of them */
    wbc_orient_task_cmd_t orient_task[CB_MAX_TASKS];
    double orient_err_rad[CB_MAX_TASKS][3]; /* e_F of the last step (0 when inactive) */
    double orient_m_Nm[CB_MAX_TASKS][3];    /* m̄_F of the last step */
    double R_wb_last[9];                    /* Σ_W attitude of the base at the last step */
    int R_wb_valid;
    int orient_dirty;    /* orient_err_rad / orient_m_Nm hold a step's values */
    wbc_imuchk_t imuchk; /* issue 21: IMU cross-check (cfg.imuchk) */
} wbc_t;

/** Fills cfg with the defaults (CB model, §III-D gains; see docs/wbc.md). */
void wbc_config_default(wbc_config_t *cfg);

/** Validates cfg and resets the controller. CB_ERR_ARG on NULL / inconsistent config. */
cb_status_t wbc_init(wbc_t *self, const wbc_config_t *cfg);

/** Fills an input with a safe default command: IDLE, all contacts and joints active, CoM
 *  target (0, 0, 0.8) m, gains from cfg, tasks inactive, no flags, identity override. */
void wbc_input_default(wbc_input_t *in, const wbc_config_t *cfg);

/**
 * One control tick (P1-P6 of §II-D). Never writes NaN torques.
 * Returns (= out->status):
 *  - CB_OK.
 *  - CB_ERR_ARG: NULL pointer, unknown mode, non-increasing t_us -> zero torques.
 *  - CB_ERR_NAN: NaN/Inf in the input -> pure damping tau = -D dq on joints whose dq is
 *    finite (0 otherwise); the estimator is not updated.
 *  - CB_ERR_STATE: no attitude yet (estimator waiting for a valid accelerometer sample)
 *    -> pure damping.
 *  - CB_ERR_SINGULAR: fewer than 3 non-collinear active contacts in GCOMP/BALANCE
 *    (A_z A_z^T singular) or a failed distribution -> pure damping.
 *  - CB_ERR_RANGE: CoM height in Σ_W below cfg.min_com_height_m (31 undefined) -> damping.
 */
cb_status_t wbc_step(wbc_t *self, const wbc_input_t *in, wbc_output_t *out);

/**
 * Sets (or, active = 0, clears) the orientation task of task slot t (wbc_orient_task_cmd_t).
 * CB_ERR_ARG: NULL, t out of range; CB_ERR_NAN: a NaN/Inf; CB_ERR_RANGE: a gain outside
 * [0, WBC_ORIENT_GAIN_MAX], |q| outside [0.9, 1.1], |ω̄_F| > WBC_ORIENT_RATE_MAX or
 * |m_ff| > WBC_ORIENT_FF_MAX. On an error nothing changes (the previous task stays).
 */
cb_status_t wbc_set_orient_task(wbc_t *self, int t, const wbc_orient_task_cmd_t *cmd);

/**
 * Orientation of `link` in Σ_W at the last successful step (R, link -> Σ_W, row-major): the
 * reference an orientation target is usually made from. 0 before any step, else 1.
 */
int wbc_link_orientation_w(const wbc_t *self, int link, double R[9]);

/** Issue 21, a restarted WBC taking the robot back: the base attitude (§II-D note 1) set in the
 *  estimator (wbc_est_set, bias kept) and the CoM-velocity filter restarted from J ν at the
 *  next step, so the attitude's jump is not taken for a CoM motion (its (29) D term would
 *  push). q_wb is normalised. */
void wbc_set_attitude(wbc_t *self, const double q_wb[4]);

#endif /* WBC_H */
