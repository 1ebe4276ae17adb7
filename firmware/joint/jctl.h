/**
 * @file jctl.h
 * @brief Joint image: the 5 kHz local joint controller of one CB joint board (paper §IV-A,
 *        steps L1-L4), single precision, no heap, no I/O, time as an argument.
 *
 * Every feedback computation is done in actuator space (rod length L, rod velocity dL/dt,
 * rod force F) through the polynomial linkage kinematics of jctl_linkage.h:
 *   L1  desired joint torque -> desired actuator force    F_des = tau_des / r(q)
 *   L2  desired reaction on the force sensor               F_s,des = g(q) F_des
 *   L3  sensor reading -> actuator reaction force          F_meas = h(q) F_s, tau_meas = r F_meas
 *   L4  force feedback in actuator space -> valve current  (PI on F_des - F_meas, valve-flow
 *       linearisation with chamber volumes and optional pressures, rod-velocity flow
 *       compensation, saturation with anti-windup)
 * g(q) = F_sensor / F_rod and h(q) ~ 1 / g(q) are the sensor's own kinematics, each a piecewise
 * cubic of its own (generated tables, cb_linkage_poly_t.sens_gain / sens_inv): on the leg
 * pitch joints the sensor is a load pin in the cylinder's base pivot, its sensitive axis
 * fixed in the parent link while the cylinder swings with the joint (g = cos of the angle
 * between the two, 0.42..1 on hip flexion); on the other joints an in-line rod load cell
 * (g = h = 1 exactly). Friction and piston inertia act upstream of either sensor, so the
 * force L3 recovers is the force the linkage turns into joint torque (docs/joint.md).
 * Position and velocity modes wrap an actuator-space PD around the same force loop.
 *
 * Calling rules: jctl_config_default() then jctl_init() once; jctl_step() every
 * CB_JOINT_PERIOD_US (200 us) with the sample time in `in->t_us`. Any number of instances may
 * live in one process (no globals). All units SI; the only non-SI input is the encoder count.
 *
 * Safety (all faults latch in `faults` until a fresh command with clear_faults = 1 arrives
 * while their cause is gone):
 *   - command older than cfg.cmd_timeout_us (default 3 ms) -> JCTL_FAULT_CMD_TIMEOUT and the
 *     board's own fallback, cfg.cmd_loss (issue 21, docs/faults.md "Losing the WBC"):
 *       JCTL_LOSS_DAMP: JCTL_ACTIVE_SAFE_DAMP, actuator-space damping F_des = -c_safe dL/dt
 *         (the limb yields slowly under load, no stored-energy release);
 *       JCTL_LOSS_HOLD: JCTL_ACTIVE_HOLD, the actuator-space position servo of POSITION mode
 *         on the rod length measured when the loss was detected, with the last commanded
 *         joint torque (tau_des, or the feed-forward of POSITION / VELOCITY) as feed-forward;
 *       JCTL_LOSS_LOCK: JCTL_ACTIVE_NULL, valve current 0 (the spool centred locks the
 *         cylinder hydraulically, up to the valve's null leakage);
 *   - NaN / out-of-range encoder, load cell or pressures -> JCTL_FAULT_ENCODER / _FORCE /
 *     _PRESSURE and JCTL_ACTIVE_NULL: valve current 0 (spool centred: the cylinder is
 *     hydraulically locked);
 *   - NaN / out-of-range command -> JCTL_FAULT_CMD_INVALID and safe damping;
 *   - sample time not increasing -> JCTL_FAULT_TIME and valve null;
 *   - soft joint limits: inside cfg.soft_limit_margin_rad of a joint limit an actuator-space
 *     spring-damper pushes back (flag JCTL_FLAG_SOFT_LIMIT, not a fault).
 * Before the first command the board stays in JCTL_ACTIVE_OFF (valve null), no fault.
 */
#ifndef JCTL_H
#define JCTL_H

#include <stdint.h>

#include "cb_config.h"
#include "cb_linkage_poly.h"
#include "cb_status.h"

/** The boards' default fallback on command loss (chosen by measurement, docs/faults.md). */
#ifndef JCTL_LOSS_DEFAULT
#define JCTL_LOSS_DEFAULT JCTL_LOSS_HOLD
#endif

/** Commanded mode (from the WBC). */
typedef enum {
    JCTL_MODE_OFF = 0,      /**< valve null */
    JCTL_MODE_TORQUE = 1,   /**< track tau_des (paper §II-D: the WBC's torque output) */
    JCTL_MODE_POSITION = 2, /**< track q_des, dq_des; tau_des is a feed-forward torque */
    JCTL_MODE_VELOCITY = 3, /**< track dq_des; tau_des is a feed-forward torque */
} jctl_mode_t;

/** What the board is actually doing. */
typedef enum {
    JCTL_ACTIVE_OFF = 0,
    JCTL_ACTIVE_TORQUE = 1,
    JCTL_ACTIVE_POSITION = 2,
    JCTL_ACTIVE_VELOCITY = 3,
    JCTL_ACTIVE_SAFE_DAMP = 4, /**< command timeout / invalid command */
    JCTL_ACTIVE_NULL = 5,      /**< sensor or time fault (or JCTL_LOSS_LOCK): valve current 0 */
    JCTL_ACTIVE_HOLD = 6,      /**< command timeout with JCTL_LOSS_HOLD: hold position */
} jctl_active_t;

/** What a board does on its own when the WBC's commands stop (cfg.cmd_loss). */
typedef enum {
    JCTL_LOSS_DAMP = 0, /**< safe damping (the behaviour before issue 21) */
    JCTL_LOSS_HOLD = 1, /**< hold the last measured position, last torque as feed-forward */
    JCTL_LOSS_LOCK = 2, /**< valve null: hydraulic lock */
} jctl_loss_t;

/* Latched fault bits (jctl_output_t.faults). */
#define JCTL_FAULT_CMD_TIMEOUT 0x01u
#define JCTL_FAULT_ENCODER 0x02u
#define JCTL_FAULT_FORCE 0x04u
#define JCTL_FAULT_PRESSURE 0x08u
#define JCTL_FAULT_CMD_INVALID 0x10u
#define JCTL_FAULT_TIME 0x20u
/** Faults that put the valve to null (the others select safe damping). */
#define JCTL_FAULTS_NULL                                                                           \
    (JCTL_FAULT_ENCODER | JCTL_FAULT_FORCE | JCTL_FAULT_PRESSURE | JCTL_FAULT_TIME)

/* Non-latched status flags (jctl_output_t.flags), valid for this tick only. */
#define JCTL_FLAG_SOFT_LIMIT 0x01u /**< soft joint-limit spring active */
#define JCTL_FLAG_I_SAT 0x02u      /**< valve current saturated */
#define JCTL_FLAG_TAU_LIMIT 0x04u  /**< tau_des clipped to the joint's effort limit */
#define JCTL_FLAG_NO_COMMAND 0x08u /**< no command received yet */
#define JCTL_FLAG_CMD_STALE 0x10u  /**< command timed out (fault latched as well) */

/** Command from the WBC (1 kHz over CAN); the latest one is passed to every jctl_step. */
typedef struct {
    int64_t t_us;         /**< command time in the board clock (the port layer stamps it on
                               reception unless the clocks are synchronised); a changed t_us
                               marks a new command */
    uint8_t mode;         /**< jctl_mode_t */
    uint8_t clear_faults; /**< 1: clear latched faults whose cause is gone (act on new cmd) */
    float tau_des_Nm;     /**< desired joint torque (TORQUE) or feed-forward (POSITION/VELOCITY) */
    float q_des_rad;      /**< POSITION */
    float dq_des_rad_s;   /**< POSITION, VELOCITY */
} jctl_command_t;

/** Sensor sample of one 5 kHz tick plus the latest command. */
typedef struct {
    int64_t t_us;           /**< sample time, board clock (strictly increasing) */
    int32_t encoder_counts; /**< joint encoder, cfg.encoder_counts_per_rev per revolution */
    float rod_force_N;      /**< force-sensor reading (N): the rod load cell, or the joint's
                                 load pin (cb_joint_hw_t.sensor); > 0 with the rod pushing
                                 out (extending) */
    float p_a_Pa, p_b_Pa;   /**< cap-side / rod-side chamber pressures (absolute) */
    uint8_t has_pressure;   /**< 1 if p_a_Pa, p_b_Pa are measured */
    jctl_command_t cmd;
} jctl_input_t;

typedef struct {
    float valve_current_A; /**< servo-valve current, |i| <= cfg.i_max_frac * rated */
    float q_rad;           /**< joint angle (encoder) */
    float dq_rad_s;        /**< filtered differentiation of q */
    float tau_meas_Nm;     /**< measured joint torque r(q) * F_meas (L3) */
    float force_des_N;     /**< actuator-space force setpoint after limits (L1) */
    float sensor_des_N;    /**< desired reaction on the force sensor, g(q) force_des_N (L2) */
    float force_meas_N;    /**< actuator reaction force from the force sensor (L3) */
    uint32_t faults;       /**< latched JCTL_FAULT_* bits */
    uint32_t flags;        /**< JCTL_FLAG_* bits of this tick */
    uint8_t active;        /**< jctl_active_t */
} jctl_output_t;

/** Tuning (one table of parameters; units in the names). Defaults: jctl_config_default(). */
typedef struct {
    /* L4 force loop, actuator space */
    float force_bw_hz;  /**< force-loop crossover (Hz), default 40; range 5..80 */
    float force_ki_hz;  /**< PI integral corner (Hz), default 5; 0 disables */
    float ref_bw_hz;    /**< setpoint reference filter (Hz), default 150 */
    float ref_ff;       /**< reference-derivative feed-forward fraction, default 1 */
    float vel_comp;     /**< rod-velocity flow compensation fraction, default 1; 0..1.5 */
    float vel_lead_s;   /**< velocity prediction horizon for it (s); default: filter lag +
                             spool lag + 1 tick (~2.4 ms) */
    float i_max_frac;   /**< current limit as a fraction of rated current, default 1 */
    float leak_comp;    /**< valve null-leakage feed-forward fraction (catalogue value), 1 */
    float use_pressure; /**< 1: use measured pressures in the valve-flow linearisation */
    float sensor_comp;  /**< 1 (default): L2/L3 through the sensor kinematics g(q), h(q);
                             0: ignore them, take the reading as the rod force (for the
                             comparison in tests/joint and docs/joint.md only) */
    /* outer loops, actuator space (joint-space values at mid range are converted at init) */
    float pos_kp_Nm_rad;   /**< position stiffness at mid range (N m/rad) */
    float pos_kd_Nms_rad;  /**< position / velocity damping at mid range (N m s/rad) */
    float safe_kd_Nms_rad; /**< safe-mode damping at mid range (N m s/rad) */
    float pos_vmax_frac;   /**< position/velocity modes: rod-speed reference limit as a
                                fraction of the valve's speed at full opening, default 0.3 */
    /* soft limits */
    float soft_limit_margin_rad; /**< default 0.05 */
    float soft_limit_kp_Nm_rad;  /**< spring at mid range (N m/rad) */
    /* sensors */
    int32_t encoder_counts_per_rev; /**< default 131072 (17 bit, the HIL wiring) */
    int32_t encoder_zero_counts;    /**< count at q = 0 */
    float dq_filter_hz;             /**< velocity low-pass cut-off (Hz), default 300 */
    float q_range_margin_rad;       /**< q outside limits +- this is a sensor fault, 0.3 */
    float force_max_N;              /**< |rod force| above this is a sensor fault; 0: 1.5 ps A */
    /* watchdog */
    int32_t cmd_timeout_us; /**< default 3000 */
    int32_t cmd_loss;       /**< jctl_loss_t on a command timeout (default JCTL_LOSS_DEFAULT) */
} jctl_config_t;

/** Controller state: caller-owned, no pointers except into const tables. */
typedef struct {
    int joint;
    jctl_config_t cfg;
    const cb_linkage_poly_t *lp;
    const cb_joint_hw_t *hw;
    /* derived (init) */
    float omega_c; /**< 2 pi force_bw_hz */
    float omega_i; /**< 2 pi force_ki_hz */
    float omega_r; /**< 2 pi ref_bw_hz */
    float kp_L_N_m, kd_L_N_s_m, safe_kd_N_s_m, lim_kp_N_m;
    float q_soft_lo, q_soft_hi, L_soft_lo, L_soft_hi;
    float v_lim_m_s; /**< rod-speed reference limit (position / velocity modes) */
    float q_fault_lo, q_fault_hi;
    float dq_alpha; /**< velocity filter coefficient per nominal tick */
    float rad_per_count;
    float i_rated;
    /* run state */
    int64_t t_prev_us;
    int64_t cmd_t_us; /**< t_us of the last command seen */
    float q_prev;
    float dq_f;
    float ddq_f; /**< filtered joint acceleration (rad/s^2) */
    float integ; /**< PI integral state (N) */
    float f_ref; /**< filtered force setpoint (N) */
    uint32_t faults;
    uint8_t have_sample, have_cmd;
    uint8_t prev_active; /**< jctl_active_t of the last tick (integrator reset on change) */
    float tau_last_Nm;   /**< torque (or feed-forward) of the last valid command */
    float L_hold_m;      /**< JCTL_ACTIVE_HOLD: rod length held */
    float tau_hold_Nm;   /**< JCTL_ACTIVE_HOLD: feed-forward held */
} jctl_t;

/** Defaults for `joint` (gains per joint class, see docs/joint.md). */
cb_status_t jctl_config_default(jctl_config_t *cfg, int joint);

/** Validate cfg (NULL = defaults), bind the joint's tables, zero the state. */
cb_status_t jctl_init(jctl_t *self, int joint, const jctl_config_t *cfg);

/** One 5 kHz tick. Always writes *out (valve null on any failure). Returns CB_OK, or
 *  CB_ERR_FAULT while a fault is latched, CB_ERR_ARG for NULL pointers. */
cb_status_t jctl_step(jctl_t *self, const jctl_input_t *in, jctl_output_t *out);

/** Encoder counts -> rad with this board's calibration. */
float jctl_counts_to_rad(const jctl_t *self, int32_t counts);

#endif /* JCTL_H */
