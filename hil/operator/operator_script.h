/**
 * @file operator_script.h
 * @brief Scripted operator for scenario runs: the scenario's command timeline
 *        (hil/scenarios/NAME.json, "commands" and "trajectories", docs/scenarios.md) turned
 *        into cb_command_t messages at exact simulated times. They go through the same
 *        validator and mode machine as live LCM commands; only their source differs, so
 *        scenario runs are deterministic. Host port code (parses JSON once at start, with
 *        cJSON); nothing is parsed or allocated while running.
 */
#ifndef OPERATOR_SCRIPT_H
#define OPERATOR_SCRIPT_H

#include <stdint.h>

#include "command/cmd_sm.h"
#include "port/hil/cb_scenario.h"
#include "wbc/wbc.h"

#define OP_MAX_CMDS 64
#define OP_MAX_TRAJ 8

typedef struct {
    int64_t t_us;
    int8_t mode;    /**< cmd_mode_t, CMD_MODE_KEEP = none */
    int has_offset; /**< CoM target = reference + offset */
    double offset_m[3];
    double ramp_s;           /**< move to the new offset linearly over this time (0 = step) */
    int task;                /**< task slot (wbc_config_t.task) to start, -1 = none */
    double task_offset_m[3]; /**< task target = task point at activation + offset (ramped) */
    double task_kp_N_m, task_kd_N_s_m;
    uint8_t task_com_relative; /**< "relative_to": "com": target relative to r_C, (33) */
} op_cmd_t;

typedef struct {
    int64_t t0_us, t1_us;
    int joint; /**< >= 0: "joint_sine", joint under trajectory (position) control */
    double amplitude_rad;
    int task;              /**< -1: CoM offset sine; else task slot whose target oscillates */
    double amplitude_m[3]; /**< offset amplitude per axis */
    double freq_hz;
} op_traj_t;

typedef struct {
    int n_cmds, next;
    op_cmd_t cmd[OP_MAX_CMDS];
    int n_traj;
    op_traj_t traj[OP_MAX_TRAJ];
    int have_gains;
    double kp_com_N_m[3], kd_com_N_s_m[3];
    int have_ref;
    double ref_w_m[3];  /**< CoM reference captured at the first actuating command */
    double offset_m[3]; /**< current CoM offset (end of the ramp) */
    double offset_from_m[3];
    int64_t ramp_t0_us, ramp_t1_us;
    int task_on[CB_MAX_TASKS];
    double task_ref_w_m[CB_MAX_TASKS][3]; /**< task point when the task started */
    double task_off_m[CB_MAX_TASKS][3];   /**< task target offset (end of the ramp) */
    int64_t task_t0_us[CB_MAX_TASKS], task_t1_us[CB_MAX_TASKS];
    double task_kp[CB_MAX_TASKS], task_kd[CB_MAX_TASKS];
    int32_t seq;
    int64_t last_traj_us;
    uint32_t wbc_flags;           /**< "wbc_flags": WBC_CMD_* options of the run (wbc.h) */
    int64_t heartbeat_timeout_us; /**< "operator.heartbeat_timeout_s" (0: no heartbeat) */
    wbc_config_t
        wbc_defaults; /**< controller defaults (task/contact points, gains), read at load */
    double joint_ref_rad[CB_N_JOINTS]; /**< angle of a trajectory joint when it started */
    uint8_t joint_started[CB_N_JOINTS];
    /* (33) as written: the target velocity travels with the streamed target */
    int task_vel_on; /**< "task_velocity" (default true): stream ṙ̄_F (analytic) */
    uint8_t task_com_relative[CB_MAX_TASKS];
    double task_sent_w_m[CB_MAX_TASKS][3];       /**< task target of the last streamed command */
    double task_sent_vel_w_m_s[CB_MAX_TASKS][3]; /**< its analytic time derivative */
    int64_t task_sent_us;                        /**< when it was streamed */
    /* §IV-C anticipation: pushes whose force the operator knows a priori ("known_forces") */
    int n_known;
    struct {
        int task;             /**< hand task slot the force acts at */
        int64_t t0_us, t1_us; /**< the push's time span */
        int half_sine;        /**< profile */
        double force_w_N[3];  /**< peak force on the robot, world */
    } known[OP_MAX_TRAJ];
    /* §III-C orientation tasks ("orient_tasks"), one per task slot at most */
    int n_orient;
    struct {
        int task;           /**< task slot whose link is oriented */
        int64_t t0_us;      /**< start: the target is the link's orientation then ... */
        double kp, kd;      /**< K_PO, K_DO (all three world axes) */
        double step_rad[3]; /**< ... rotated by this rotation vector (world) from step_us */
        int64_t step_us;
        double axis[3]; /**< then by A sin(2 pi f (t - t_sine)) about this unit axis */
        double amp_rad, freq_hz;
        int64_t sine_t0_us, sine_t1_us;
    } orient[CB_MAX_TASKS];
} op_script_t;

/** The timeline of a parsed scenario (cb_scenario.h; no scenario: the empty script). Same
 *  checks and errors as op_script_load; *s is the empty script on failure. */
cb_status_t op_script_from_scenario(op_script_t *s, const cb_scenario_t *sc, char *err,
                                    int err_len);

/** Load the timeline of `path` (NULL: empty script). CB_ERR_ARG / CB_ERR_RANGE / CB_ERR_IO
 *  with a message in err. */
cb_status_t op_script_load(op_script_t *s, const char *path, char *err, int err_len);

/** 1 and *c filled while a command is due at now_us (call repeatedly until 0). `out` is
 *  the controller's last output (CoM estimate for the reference). */
int op_script_due(op_script_t *s, int64_t now_us, const wbc_output_t *out, cb_command_t *c);

/** Joints under trajectory control (§II-D note 7) at now_us: from its start time on, a
 *  "joint_sine" joint follows q_ref + A sin(2 pi f t) (holding q_ref after t_stop); its
 *  board runs in position mode with the WBC's torque as feed-forward. q_now: current angles.
 *  Returns the number of such joints; fills active[], q_des[], dq_des[] (limits enforced). */
int op_script_joint_targets(op_script_t *s, int64_t now_us, const double q_now[CB_N_JOINTS],
                            uint8_t active[CB_N_JOINTS], double q_des[CB_N_JOINTS],
                            double dq_des[CB_N_JOINTS]);

/** (33) as written (docs/scenarios.md "task_velocity"): if task slot t's setpoint pos_w is the
 *  target the script streamed last, writes its analytic velocity ṙ̄_F into vel and the age
 *  of that command (s) into *age_s, and returns 1; 0 otherwise (a live command, or
 *  "task_velocity": false: the target velocity is then 0, as a held setpoint). */
int op_script_task_velocity(const op_script_t *s, int t, const double pos_w[3], int64_t now_us,
                            double vel[3], double *age_s);

/** §IV-C: the known external force on task slot t at now_us ("known_forces", world, on the
 *  robot); 0 when none is known. */
void op_script_known_force(const op_script_t *s, int t, int64_t now_us, double f_w[3]);

/** §III-C orientation task of slot t at now_us ("orient_tasks", docs/scenarios.md): 0 if none is
 *  on; else 1 with E = exp(sine) exp(step) (world rotation, row-major) that the caller applies
 *  to the link orientation R_0 captured at the task's start (target R̄_F = E R_0), w_w the
 *  target angular velocity ω̄_F (world, analytic), kp / kd the gains, *t0_us the start. */
int op_script_orient_target(const op_script_t *s, int t, int64_t now_us, double E[9], double w_w[3],
                            double *kp, double *kd, int64_t *t0_us);

#endif /* OPERATOR_SCRIPT_H */
