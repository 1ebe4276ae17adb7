/**
 * @file cmd_sm.h
 * @brief Operator command validation and the mode state machine (pure C: no I/O, no heap,
 *        time as an argument; STYLE.md #1, #2).
 *
 * Every command (an LCM `cblcm.command` converted to cb_command_t by the telemetry layer) is
 * checked whole before anything is applied: a NaN/Inf anywhere, an out-of-range value in a
 * group being set, an unknown mode or set bit, a forbidden transition, a setpoint the target
 * mode does not accept, or a CoM target outside the current support hull rejects the whole
 * message and changes nothing. The caller publishes the cmd_result_t (CB_CMD_ACK).
 *
 * Modes and allowed transitions ('=' stays, setpoint updates only):
 *
 *     from \ to    IDLE  GCOMP_HUNG  GCOMP  BALANCE  FAULT  DESCENT
 *     IDLE          =       arm       arm      -       Y      -
 *     GCOMP_HUNG    Y        =         -       -       Y      Y
 *     GCOMP         Y        -         =       Y       Y      Y
 *     BALANCE       Y        -         Y       =       Y      Y
 *     FAULT         Y        -         -       -       =      -
 *     DESCENT       Y        -         -       -       Y      =
 *
 * "arm": leaving IDLE starts actuation and needs arm_key == CMD_ARM_KEY; GCOMP and BALANCE
 * also need a support hull (>= 3 contact points, non-degenerate). A stray command therefore
 * cannot start actuation: an all-zero message is rejected as empty, a command without the
 * key cannot leave IDLE, BALANCE is only reachable from GCOMP, a replayed old command fails
 * the age check and, while actuating, the sequence check. A plain stop (mode FAULT, nothing
 * else set) is always accepted. FAULT is latched until an explicit IDLE command.
 *
 * DESCENT (issue 11, docs/faults.md): a controlled damped descent. The WBC enters it itself
 * (cmd_sm_descent) when a leg or torso joint board is lost or too many boards are, and an
 * operator may command it from an actuating mode (a plain mode change, nothing set). In
 * DESCENT the WBC's torques are not used: every healthy board gets a joint-space damping
 * command (velocity mode, dq_des = 0), the faulted ones OFF. Latched like FAULT: only an
 * explicit IDLE (or a stop, FAULT) leaves it; no setpoint group is accepted in it.
 */
#ifndef CMD_SM_H
#define CMD_SM_H

#include <stdint.h>

#include "cb_config.h"

/** Modes; the values are the wire values of cblcm.command.MODE_* (tests/command checks). */
typedef enum {
    CMD_MODE_KEEP = 0,       /**< in a command: no mode change */
    CMD_MODE_IDLE = 1,       /**< no actuation (valves at null) */
    CMD_MODE_GCOMP_HUNG = 2, /**< gravity compensation while hanging (paper Fig. 9 setup) */
    CMD_MODE_GCOMP = 3,      /**< gravity compensation on the ground, f_u = 0 (P1-P6) */
    CMD_MODE_BALANCE = 4,    /**< CoP-constrained balancer (29)-(32) */
    CMD_MODE_FAULT = 5,      /**< stop: actuation off, latched until an IDLE command */
    CMD_MODE_DESCENT = 6,    /**< damped descent: joint damping on every healthy board, latched */
    CMD_MODE_COUNT = 7
} cmd_mode_t;

/** The WBC's modes, mirrored here so this library does not depend on firmware/wbc headers.
 *  The integrator maps them 1:1 by name onto wbc_mode_t. */
typedef enum { CMD_WBC_IDLE, CMD_WBC_GCOMP_HUNG, CMD_WBC_GCOMP, CMD_WBC_BALANCE } cmd_wbc_mode_t;

/** set_mask bits (= cblcm.command.SET_*). */
#define CMD_SET_COM 1
#define CMD_SET_GAINS 2
#define CMD_SET_DAMPING 4
#define CMD_SET_TASKS 8
#define CMD_SET_ALL (CMD_SET_COM | CMD_SET_GAINS | CMD_SET_DAMPING | CMD_SET_TASKS)
/** arm_key that a command leaving IDLE must carry ("CBGO" = cblcm.command.ARM_KEY). */
#define CMD_ARM_KEY 0x4342474F
/** Length of cmd_result_t.text including the terminating NUL (= command_ack.text[96]). */
#define CMD_TEXT_LEN 96

/** A command, pure-C mirror of cblcm.command (same fields, same units). */
typedef struct {
    int64_t t_us;                         /**< sender's estimate of simulated time, us */
    int32_t seq;                          /**< sender sequence number */
    int32_t arm_key;                      /**< CMD_ARM_KEY to leave IDLE */
    int8_t mode;                          /**< cmd_mode_t, CMD_MODE_KEEP = no change */
    int32_t set_mask;                     /**< CMD_SET_* groups present */
    double com_target_w[3];               /**< desired CoM bar r_C (29), world frame, m */
    double kp_com_N_m[3];                 /**< K_PC diagonal (29), N/m */
    double kd_com_N_s_m[3];               /**< K_DC diagonal (29), N s/m */
    double kp_rot_Nm_rad[3];              /**< base orientation stiffness (III-C), N m/rad */
    double kd_rot_Nm_s_rad[3];            /**< base orientation damping, N m s/rad */
    double damping_Nm_s_rad[CB_N_JOINTS]; /**< joint damping D (15), N m s/rad */
    int16_t task_link[CB_MAX_TASKS];      /**< task link index, -1 = slot unused */
    double task_pos_w[CB_MAX_TASKS][3];   /**< task target bar r_Fj (33), world, m */
    double task_kp_N_m[CB_MAX_TASKS];     /**< K_PF (33), N/m */
    double task_kd_N_s_m[CB_MAX_TASKS];   /**< K_DF (33), N s/m */
    double task_force_N[CB_MAX_TASKS][3]; /**< feed-forward task force, world, N */
    /* issue 11, authentication (cmd_auth.h checks these, cmd_sm ignores them) */
    int64_t nonce;   /**< the WBC's boot nonce the command was signed for */
    uint8_t sig[32]; /**< HMAC-SHA256 tag (cmd_auth.h), all zero = unsigned */
} cb_command_t;

/** Current support: ground contact points (world x, y) the WBC is using in (22)/(27). */
typedef struct {
    double xy_m[CB_MAX_CONTACTS][2];
    int n;
} cmd_support_t;

/** Validation limits (inclusive). cmd_limits_default() gives the documented defaults. */
typedef struct {
    double com_xy_max_m;             /**< |x|, |y| of the CoM target (also bounded by the hull) */
    double com_z_min_m, com_z_max_m; /**< CoM target height above ground */
    double hull_margin_m;            /**< CoM target must be this far inside the hull edges */
    double hull_min_area_m2;         /**< smaller hull = no support */
    double kp_com_max_N_m, kd_com_max_N_s_m;
    double kp_rot_max_Nm_rad, kd_rot_max_Nm_s_rad;
    double damping_max_Nm_s_rad;
    double task_pos_max_m; /**< per component, world */
    double task_kp_max_N_m, task_kd_max_N_s_m;
    double task_force_max_N; /**< per component */
    int64_t max_cmd_age_us;  /**< |now - cmd.t_us| above this = stale; 0 disables */
} cmd_limits_t;

/** Latest accepted setpoints; valid_mask says which groups have been commanded. */
typedef struct {
    int32_t valid_mask;
    double com_target_w[3];
    double kp_com_N_m[3], kd_com_N_s_m[3];
    double kp_rot_Nm_rad[3], kd_rot_Nm_s_rad[3];
    double damping_Nm_s_rad[CB_N_JOINTS];
    int16_t task_link[CB_MAX_TASKS];
    double task_pos_w[CB_MAX_TASKS][3];
    double task_kp_N_m[CB_MAX_TASKS], task_kd_N_s_m[CB_MAX_TASKS];
    double task_force_N[CB_MAX_TASKS][3];
} cmd_setpoints_t;

/** Why a command was rejected (= command_ack.reason). */
typedef enum {
    CMD_OK = 0,
    CMD_REJ_EMPTY,        /**< mode KEEP and nothing set */
    CMD_REJ_NAN,          /**< NaN or Inf in any floating-point field */
    CMD_REJ_RANGE,        /**< value outside cmd_limits_t */
    CMD_REJ_MODE_UNKNOWN, /**< mode not a cmd_mode_t */
    CMD_REJ_MASK_UNKNOWN, /**< set_mask has bits outside CMD_SET_ALL */
    CMD_REJ_TRANSITION,   /**< transition not in the table above */
    CMD_REJ_NOT_ARMED,    /**< leaving IDLE without CMD_ARM_KEY */
    CMD_REJ_NO_SUPPORT,   /**< GCOMP/BALANCE/CoM target need >= 3 support points */
    CMD_REJ_HULL,         /**< CoM target outside the support hull */
    CMD_REJ_NOT_IN_MODE,  /**< this setpoint group is not accepted in the target mode */
    CMD_REJ_STALE_SEQ,    /**< seq not newer than the last accepted one while actuating */
    CMD_REJ_STALE_TIME,   /**< t_us too far from now */
    CMD_REJ_AUTH,         /**< not authenticated (cmd_auth.h: index = cmd_auth_verdict_t) */
    CMD_REJ_PSTOP,        /**< protective stop: re-arm first (wbc_board.h, arm_key) */
    CMD_REJ_SHED,         /**< authenticated, but over CMD_AUTH_MAX_PER_TICK this tick */
    CMD_REASON_COUNT
} cmd_reason_t;

/** Which field a rejection points at (= command_ack.field). */
typedef enum {
    CMD_F_NONE = -1,
    CMD_F_T_US = 0,
    CMD_F_SEQ,
    CMD_F_ARM_KEY,
    CMD_F_MODE,
    CMD_F_SET_MASK,
    CMD_F_COM_TARGET,
    CMD_F_KP_COM,
    CMD_F_KD_COM,
    CMD_F_KP_ROT,
    CMD_F_KD_ROT,
    CMD_F_DAMPING,
    CMD_F_TASK_LINK,
    CMD_F_TASK_POS,
    CMD_F_TASK_KP,
    CMD_F_TASK_KD,
    CMD_F_TASK_FORCE,
    CMD_F_SUPPORT,
    CMD_F_NONCE, /**< cmd_auth.h */
    CMD_F_SIG,   /**< cmd_auth.h */
    CMD_FIELD_COUNT
} cmd_field_t;

/** Outcome of one cmd_sm_handle call (the CB_CMD_ACK content). */
typedef struct {
    int accepted; /**< 1 applied whole, 0 rejected whole */
    int status;   /**< cb_status_t */
    cmd_reason_t reason;
    cmd_field_t field;
    int index;   /**< element index in the field (flattened), -1 if none */
    int32_t seq; /**< echo of the command's seq */
    cmd_mode_t mode_before, mode_after;
    int32_t applied_mask; /**< CMD_SET_* groups this command changed (0 if rejected) */
    int32_t n_accepted, n_rejected;
    char text[CMD_TEXT_LEN]; /**< "accepted ..." / "rejected: <why>: <field>[i]" */
} cmd_result_t;

/** State machine object (caller-owned). */
typedef struct {
    cmd_limits_t lim;
    cmd_mode_t mode;
    int64_t mode_since_us;
    int have_seq;
    int32_t last_seq;
    cmd_setpoints_t sp;
    int32_t n_accepted, n_rejected;
} cmd_sm_t;

/** Documented default limits (docs/lcm.md). */
void cmd_limits_default(cmd_limits_t *lim);

/** Zero the machine, mode IDLE at t_us, setpoints = paper defaults ((29) gains, (15)
 *  damping), valid_mask 0. lim NULL = cmd_limits_default(). CB_ERR_ARG on NULL self or
 *  bad limits. */
int cmd_sm_init(cmd_sm_t *self, const cmd_limits_t *lim, int64_t t_us);

/** Validate and (only if everything is valid) apply one command at simulated time t_us.
 *  support: the WBC's current contact points (may be NULL = no support). out is always
 *  filled. Returns out->status (CB_OK if accepted). Never blocks, O(CB_N_JOINTS). */
int cmd_sm_handle(cmd_sm_t *self, const cb_command_t *in, const cmd_support_t *support,
                  int64_t t_us, cmd_result_t *out);

/** Firmware-side stop (WBC failure, joint-board fault, lockstep timeout): any mode -> FAULT. */
int cmd_sm_fault(cmd_sm_t *self, int64_t t_us);
/** Firmware-side controlled descent (a leg board lost, too many boards lost, a failed
 *  assertion): an actuating mode -> DESCENT. IDLE, FAULT and DESCENT stay as they are (there
 *  is nothing to descend from, or a stop already holds). @return 1 if the mode changed to
 *  DESCENT, 0 if not, CB_ERR_ARG for NULL. */
int cmd_sm_descent(cmd_sm_t *self, int64_t t_us);

/** 1 if (from -> to) is in the transition table (from == to counts as allowed). */
int cmd_transition_allowed(cmd_mode_t from, cmd_mode_t to);
/** 1 for modes in which the WBC's torques drive the valves (GCOMP_HUNG, GCOMP, BALANCE);
 *  DESCENT drives them with board-side damping only (0 here, see cmd_mode_damps). */
int cmd_mode_actuates(cmd_mode_t m);
/** 1 for DESCENT: every healthy board in joint-space damping. */
int cmd_mode_damps(cmd_mode_t m);
/** Mode the WBC should run; FAULT, DESCENT, KEEP and unknown values map to CMD_WBC_IDLE. */
cmd_wbc_mode_t cmd_mode_to_wbc(cmd_mode_t m);

static inline cmd_mode_t cmd_sm_mode(const cmd_sm_t *self)
{
    return self->mode;
}
static inline const cmd_setpoints_t *cmd_sm_setpoints(const cmd_sm_t *self)
{
    return &self->sp;
}

/** Stable names for logs ("BALANCE", "CMD_REJ_HULL", "kp_com_N_m"); never NULL. */
const char *cmd_mode_name(int m);
const char *cmd_reason_name(int r);
const char *cmd_field_name(int f);

/** Convex hull test used for CoM targets: 1 if (x, y) is at least margin_m inside the
 *  convex hull of the support points, 0 if outside, -1 if the hull is degenerate
 *  (fewer than 3 points, NaN, or area below min_area_m2). */
int cmd_point_in_support(const cmd_support_t *support, double x, double y, double margin_m,
                         double min_area_m2);

/* ---- command sequence numbers: RFC 1982 serial-number arithmetic (SERIAL_BITS = 32) ----
 * seq is an int32 on the wire, read as a 32-bit serial number that wraps: INT32_MAX is
 * followed by INT32_MIN, -1 by 0. a is newer than b iff (uint32)(a - b) is in 1 .. 2^31 - 1;
 * equal is a replay, a distance of exactly 2^31 is undefined in RFC 1982 and refused here.
 * Before this, seq compared as a signed int: after INT32_MAX every signed command was refused
 * until reboot and last_seq + 1 overflowed (undefined behaviour). A replay from 2^31 commands
 * back would look newer again, which needs 2^31 commands in one boot (the nonce binds a
 * signature to one boot; at the 4-per-tick budget, 6 days) and is also older than the
 * 500 ms freshness window (cmd_auth.h). */
static inline int cmd_seq_newer(int32_t a, int32_t b)
{
    const uint32_t d = (uint32_t)a - (uint32_t)b;
    return d != 0u && d < 0x80000000u;
}
/** The serial number after s (INT32_MAX -> INT32_MIN), without signed overflow. */
static inline int32_t cmd_seq_next(int32_t s)
{
    const uint32_t n = (uint32_t)s + 1u;
    return n <= (uint32_t)INT32_MAX ? (int32_t)n : (int32_t)(n - 0x80000000u) + INT32_MIN;
}

#endif /* CMD_SM_H */
