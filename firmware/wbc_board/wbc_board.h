/**
 * @file wbc_board.h
 * @brief The WBC computer's firmware above the hardware (the twin of joint/jboard.h): the
 *        supervisor around wbc_step. Pure C, double, no heap, no OS, no clock: the port hands
 *        in the time, the sensor sample and the commands; CAN frames and fault reports go out
 *        through firmware/port/cb_board_wbc.h.
 *
 * The same code runs in every WBC image: the HIL process cb_wbc_fw (firmware/apps) and the
 * bare-metal Cortex-M7 image (firmware/apps/wbc_board_main.c, docs/mcu.md).
 *
 * What it holds (issue 11, docs/faults.md "Detection and responses"):
 *  - CAN drain: every limb bus validated (cb_can_rx), joint states -> wbc_input_t;
 *  - board health: a board silent for WBC_BOARD_STATE_TIMEOUT_TICKS ms (3 consecutive state
 *    frames missing) or reporting a latched fault is "lost": an arm or neck joint becomes
 *    inactive at once (P4, paper §II-D: joint_active = 0, a damping command to its board) and
 *    the robot keeps balancing on the others, however many (a whole arm bus); a lost leg or
 *    torso board leaves its cylinder locked (valve null), so its joint stays in the WBC as a
 *    rigid one (q held, dq = 0) and the others balance (issue 21: the loss rule by role);
 *    more than WBC_BOARD_MAX_LOCKED leg/torso boards lost for WBC_BOARD_LEG_CONFIRM_TICKS ms
 *    starts a controlled damped descent (mode DESCENT: joint-space damping on every healthy
 *    board, latched until IDLE). A board whose
 *    only latched fault is a command timeout gets CLEAR_FAULTS and comes back; a board back
 *    from silence is active again;
 *  - supply monitor: the manifold pressure is low-pass filtered (WBC_BOARD_SUPPLY_TAU_S); below
 *    WBC_BOARD_SUPPLY_LOW_PA the torque limits are scaled by the available pressure, back above
 *    WBC_BOARD_SUPPLY_OK_PA they are restored;
 *  - a failed CB_ASSERT, or wbc_step failing WBC_BOARD_STEP_FAIL_TICKS ticks in a row while
 *    actuating: DESCENT;
 *  - commands: authentication (cmd_auth) then the mode machine (cmd_sm); accepted setpoints
 *    -> wbc_command_t (CoM target with the streamed velocity feed-forward of (29), gains,
 *    tasks, swing feet);
 *  - the stop policy (issue 21, docs/faults.md "Stop policy"): a plain stop that is not
 *    authenticated (CMD_AUTH_ESTOP: from anyone) is a PROTECTIVE STOP, not FAULT: the mode
 *    stays, the robot keeps balancing on the setpoints it had (a streamed CoM target stops
 *    where it is), and every command is refused (CMD_REJ_PSTOP) except a step down (IDLE,
 *    FAULT, DESCENT, nothing set) and a signed one carrying arm_key = CMD_ARM_KEY, which
 *    re-arms (and is then handled as usual). An authenticated plain stop is the operator's
 *    own stop: FAULT as before. A signed command with mode KEEP and nothing set is the
 *    operator HEARTBEAT (accepted, changes nothing); with heartbeat_timeout_us > 0 (the
 *    scenario's operator.heartbeat_timeout_s, opt-in) an actuating WBC that has had no
 *    authenticated command for that long goes into a protective stop;
 *  - the CAN schedule: one command frame per bus per tick (torque mode while actuating,
 *    position mode for trajectory joints and for the position-based baseline, velocity-mode
 *    damping for inactive joints and in DESCENT, CLEAR_FAULTS, OFF otherwise); no NaN
 *    reaches a frame (cb_can_guard_cmd, counted and reported).
 *
 * Calling rules per 1 kHz tick (the order of cb_wbc_fw's loop):
 *   wbc_board_sense(); wbc_board_command() for each operator command; wbc_board_prepare();
 *   (the port may set traj_* for trajectory joints); wbc_board_control(); wbc_board_actuate().
 */
#ifndef WBC_BOARD_H
#define WBC_BOARD_H

#include <stdint.h>

#include "can/cb_can_frames.h"
#include "can/cb_can_rx.h"
#include "command/cmd_auth.h"
#include "command/cmd_sm.h"
#include "port/cb_board_wbc.h"
#include "wbc/posbal.h"
#include "wbc/wbc.h"

/** A board whose last state frame is this many WBC ticks old (3 consecutive frames missing:
 *  3 ms, the boards' own command timeout) is lost. Detection latency <= 3 ms from the first
 *  missing frame. */
#define WBC_BOARD_STATE_TIMEOUT_TICKS 3
/** A leg or torso board counts as lost (locked) after this long (ms; a short gap, e.g. a
 *  burst of lost frames, only holds its last state meanwhile). */
#define WBC_BOARD_LEG_CONFIRM_TICKS 10
/** More leg/torso boards lost (locked joints) than this at once -> DESCENT. */
#define WBC_BOARD_MAX_LOCKED 1
/** wbc_step failing this many ticks in a row while actuating -> DESCENT. */
#define WBC_BOARD_STEP_FAIL_TICKS 3
/** CLEAR_FAULTS attempts per board for a latched command timeout. */
#define WBC_BOARD_CLEAR_TRIES 5
/** Supply pressure: filter time constant, low threshold, recovery threshold. */
#define WBC_BOARD_SUPPLY_TAU_S 0.005
#define WBC_BOARD_SUPPLY_LOW_PA 18.0e6
#define WBC_BOARD_SUPPLY_OK_PA 19.0e6
/** Lowest torque-limit scale with a low supply (the valves still give some force). */
#define WBC_BOARD_SUPPLY_SCALE_MIN 0.2
/** DESCENT: feed-forward fraction of the WBC's gravity torques on the boards' damping, from
 *  WBC_BOARD_DESCENT_FF0 at the start down to WBC_BOARD_DESCENT_FF1 over WBC_BOARD_DESCENT_S:
 *  the robot sinks at the speed the damping allows for the missing fraction. */
#ifndef WBC_BOARD_DESCENT_FF0
#define WBC_BOARD_DESCENT_FF0 1.0
#endif
#ifndef WBC_BOARD_DESCENT_FF1
#define WBC_BOARD_DESCENT_FF1 1.0
#endif
#ifndef WBC_BOARD_DESCENT_S
#define WBC_BOARD_DESCENT_S 3.0
#endif

/** Balance-aware DESCENT (issue 21): when more leg/torso boards are lost than
 *  WBC_BOARD_MAX_LOCKED while the WBC was balancing with a working step, DESCENT keeps the
 *  controller balancing (BALANCE, the lost joints locked and rigid, P4) and lowers the CoM
 *  target by WBC_BOARD_LOWER_DROP_M at WBC_BOARD_LOWER_V_M_S to a crouch, where it holds,
 *  with the paper's vertical CoM gains (§III-D, 5000 / 500) for the lowering. A failed step
 *  (or an assertion) falls back to the damped hold below. */
#ifndef WBC_BOARD_LOWER_DROP_M
#define WBC_BOARD_LOWER_DROP_M 0.12
#endif
#ifndef WBC_BOARD_LOWER_V_M_S
#define WBC_BOARD_LOWER_V_M_S 0.1
#endif
#define WBC_BOARD_LOWER_KP_Z_N_M 5000.0
#define WBC_BOARD_LOWER_KD_Z_N_S_M 500.0

/** What the WBC knows of one joint board. */
typedef struct {
    int64_t t_us; /**< when the last valid state arrived (-1: never) */
    cb_can_state_t st;
    int32_t rx_frames; /**< accepted state frames (CB_JOINTS counter) */
    float tau_sent_Nm; /**< torque last commanded (CB_JOINTS) */
} wbc_board_joint_t;

/** Health of one joint board. */
typedef struct {
    uint8_t lost;        /**< 1 while silent or latched-faulted */
    uint8_t inactive;    /**< 1: joint_active = 0 in the WBC (P4) */
    uint8_t clear_tries; /**< CLEAR_FAULTS attempts for a latched command timeout */
    uint8_t clear_now;   /**< send CLEAR_FAULTS in this tick's command */
    uint8_t locked;      /**< leg/torso lost >= WBC_BOARD_LEG_CONFIRM_TICKS: rigid, valve null */
    int64_t since_us;    /**< when it was lost */
    uint16_t faults;     /**< CAN fault bits at the detection */
} wbc_board_health_t;

/** Start-up configuration. */
typedef struct {
    wbc_config_t wbc;
    uint32_t cmd_flags; /**< WBC_CMD_* options of the run (in.cmd.flags) */
    const uint8_t *key; /**< robot key (CMD_AUTH_KEY_LEN bytes), NULL: none */
    int64_t nonce;      /**< this boot's nonce */
    int posbal;         /**< 1: the position-based baseline drives the boards */
    posbal_config_t posbal_cfg;
    /** operator heartbeat: no authenticated command for this long while actuating ->
     *  protective stop. 0: no heartbeat required (scripted scenarios have no source). */
    int64_t heartbeat_timeout_us;
} wbc_board_config_t;

/** Causes of a protective stop (cblcm.fault detail of KIND_PROTECTIVE_STOP). */
enum { WBC_PSTOP_KEYLESS = 1, WBC_PSTOP_HEARTBEAT = 2 };

typedef struct {
    wbc_t wbc;
    wbc_config_t cfg;
    wbc_input_t in;
    wbc_output_t out;
    cmd_sm_t sm;
    cmd_auth_t auth;
    cb_can_rx_t rx[CB_CAN_N_BUSES];
    uint8_t cmd_seq[CB_CAN_N_BUSES];
    wbc_board_joint_t joint[CB_N_JOINTS];
    wbc_board_health_t health[CB_N_JOINTS];
    uint32_t nan_can; /**< non-finite command fields blocked */
    uint8_t nan_reported[CB_N_JOINTS];
    int32_t fault_seq;
    double supply_f; /**< filtered supply pressure (Pa), -1 before the first sample */
    int supply_low;
    double tau_scale;     /**< torque-limit scale from the supply pressure */
    unsigned assert_base; /**< cb_assert_count() at init */
    int assert_seen;
    int step_fail;              /**< consecutive failed wbc_step ticks while actuating */
    uint8_t imu_fault_reported; /**< last out.imu_fault reported (issue 21, wbc_imuchk.h) */
    uint8_t lower;              /**< balance-aware DESCENT in progress (WBC_BOARD_LOWER_*) */
    double lower_z0_m;          /**< CoM target height when it started (Σ_W) */
    double lower_xy_m[2];       /**< CoM target x, y kept while lowering */
    /* joints under trajectory control (§II-D note 7), position mode on their boards; set by
     * the port between wbc_board_prepare and wbc_board_control */
    uint8_t traj_active[CB_N_JOINTS];
    double traj_q[CB_N_JOINTS], traj_dq[CB_N_JOINTS];
    /* streamed CoM target: last target, its slope and times (apply_setpoints) */
    double sp_last[3], sp_slope[3];
    int64_t sp_last_t_us, sp_prev_t_us;
    /* the position-based baseline (issue 14), when configured */
    int pb_enabled;
    posbal_t pb;
    posbal_input_t pb_in;
    posbal_output_t pb_out;
    int pb_have_out;
    int pb_stepped;              /**< posbal_step ran this tick */
    cb_status_t pb_status;       /**< its status */
    cb_board_wbc_sensors_t sens; /**< this tick's sample */
    /* stop policy (issue 21): protective stop, operator heartbeat */
    uint8_t pstop;          /**< 1: protective stop (held up, re-arm needed) */
    int pstop_why;          /**< WBC_PSTOP_* */
    int64_t pstop_since_us; /**< when it began */
    uint32_t n_pstop;       /**< protective stops entered */
    int64_t hb_timeout_us;  /**< 0: no heartbeat required */
    int64_t hb_last_us;     /**< last authenticated command (-1: none yet) */
} wbc_board_t;

/** wbc_init, cmd_sm_init, cmd_auth_init, posbal_init, the CAN validators.
 *  CB_OK, CB_ERR_ARG (wbc config), CB_ERR_RANGE (posbal gains). */
cb_status_t wbc_board_init(wbc_board_t *b, const wbc_board_config_t *cfg);

/** Start of a tick: drains every limb bus (cb_board_wbc_can_recv), joint states into the
 *  controller input, board health (only once startup_done: the boards have had time to
 *  report), supply monitor, a failed assertion, the IMU sample. */
void wbc_board_sense(wbc_board_t *b, int64_t now_us, int startup_done,
                     const cb_board_wbc_sensors_t *s);

/** One operator command: authentication, then the stop policy (protective stop, heartbeat,
 *  re-arm: above), then the mode machine. *r gets the outcome (the ack).
 *  @return the cmd_auth verdict (cmd_auth_passes(): it was authenticated or a plain stop). */
int wbc_board_command(wbc_board_t *b, const cb_command_t *c, int64_t t_us, cmd_result_t *r);

/** Accepted setpoints -> the controller's command (mode, CoM target, gains, tasks, swing). */
void wbc_board_prepare(wbc_board_t *b, int64_t now_us);

/** wbc_step on this tick's input (trajectory joints from traj_active); DESCENT after
 *  WBC_BOARD_STEP_FAIL_TICKS failed steps while actuating. */
void wbc_board_control(wbc_board_t *b, int64_t now_us);

/** 1 while the mode machine actuates (GCOMP / BALANCE). */
int wbc_board_actuating(const wbc_board_t *b);

/** The baseline (when enabled) and one command frame per bus (cb_board_wbc_can_send). */
void wbc_board_actuate(wbc_board_t *b, int64_t now_us);

/** One detection (seq, mode filled in) to cb_board_wbc_fault; for the port's own detections
 *  too (e.g. a WBC overrun), so they share the sequence. */
void wbc_board_fault(wbc_board_t *b, int64_t t_us, int kind, int target, const char *target_name,
                     int reaction, int32_t latency_us, int32_t detail, const char *text);

/** A report's explanation as text (at most len-1 characters), for hosted ports
 *  (wbc_board_text.c: snprintf; the bare-metal image does not link it). */
void wbc_board_fault_text(const cb_board_wbc_fault_t *f, char *buf, int len);

#endif /* WBC_BOARD_H */
