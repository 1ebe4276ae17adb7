/**
 * @file cbsim_standin.h
 * @brief In-process stand-in controllers for trying the emulator alone (demo, tests,
 *        benchmark). A per-joint PD that holds a reference posture. This is NOT the paper's
 *        controller (that is firmware/wbc/): it has no balance or force control at all.
 */
#ifndef CBSIM_STANDIN_H
#define CBSIM_STANDIN_H

#include "cbsim.h"

typedef struct {
    double q_ref_rad[CB_N_JOINTS];
    double kp_Nm_rad[CB_N_JOINTS];
    double kd_Nm_s_rad[CB_N_JOINTS];
    double tau_max_Nm[CB_N_JOINTS]; /**< clip (cb_joints[].effort_Nm) */
} cbsim_pd_t;

/** Gains by joint class (legs/torso stiff, arms and neck softer), effort limits from the model. */
void cbsim_pd_init(cbsim_pd_t *pd, const double q_ref_rad[CB_N_JOINTS]);

/** tau = kp (q_ref - q) - kd dq, clipped; q and dq from the caller (e.g. encoder angle and the
 *  true velocity: the stand-in is allowed to cheat). */
void cbsim_pd_torque(const cbsim_pd_t *pd, const double q_rad[CB_N_JOINTS],
                     const double dq_rad_s[CB_N_JOINTS], double tau_Nm[CB_N_JOINTS]);

/** Trivial valve-current stand-in (valve mode): a proportional position servo,
 *  i = clip(gain (q_ref - q) sign(dL/dq), +-i_max), so a flow-control valve moves each joint
 *  toward q_ref (positive current extends the rod; dL/dq > 0 means extension raises q). */
typedef struct {
    double q_ref_rad[CB_N_JOINTS];
    double gain_A_rad;
    double i_max_A;
} cbsim_valve_servo_t;

/** gain 0.02 A/rad (rated 10 mA at 0.5 rad error; 0.2 A/rad chatters and the feet creep),
 *  i_max 10 mA (rated). */
void cbsim_valve_servo_init(cbsim_valve_servo_t *v, const double q_ref_rad[CB_N_JOINTS]);
void cbsim_valve_servo_current(const cbsim_valve_servo_t *v, const double q_rad[CB_N_JOINTS],
                               double i_A[CB_N_JOINTS]);

#endif /* CBSIM_STANDIN_H */
