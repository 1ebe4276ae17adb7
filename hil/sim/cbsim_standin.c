/* Stand-in per-joint PD (not the paper's controller). */
#include "cbsim_standin.h"

#include "cbsim_hyd.h"

#include <math.h>
#include <string.h>

void cbsim_pd_init(cbsim_pd_t *pd, const double q_ref_rad[CB_N_JOINTS])
{
    memcpy(pd->q_ref_rad, q_ref_rad, sizeof pd->q_ref_rad);
    for (int k = 0; k < CB_N_JOINTS; ++k) {
        double kp, kd;
        switch (cb_joints[k].cls) {
        case CB_JOINT_CLASS_LEG:
        case CB_JOINT_CLASS_TORSO: kp = 3000.0, kd = 30.0; break;
        case CB_JOINT_CLASS_ARM: kp = 300.0, kd = 3.0; break;
        default: kp = 100.0, kd = 1.0; break;
        }
        pd->kp_Nm_rad[k] = kp;
        pd->kd_Nm_s_rad[k] = kd;
        pd->tau_max_Nm[k] = cb_joints[k].effort_Nm;
    }
}

void cbsim_pd_torque(const cbsim_pd_t *pd, const double q_rad[CB_N_JOINTS],
                     const double dq_rad_s[CB_N_JOINTS], double tau_Nm[CB_N_JOINTS])
{
    for (int k = 0; k < CB_N_JOINTS; ++k) {
        double t =
            pd->kp_Nm_rad[k] * (pd->q_ref_rad[k] - q_rad[k]) - pd->kd_Nm_s_rad[k] * dq_rad_s[k];
        tau_Nm[k] = fmax(-pd->tau_max_Nm[k], fmin(pd->tau_max_Nm[k], t));
    }
}

void cbsim_valve_servo_init(cbsim_valve_servo_t *v, const double q_ref_rad[CB_N_JOINTS])
{
    memcpy(v->q_ref_rad, q_ref_rad, sizeof v->q_ref_rad);
    v->gain_A_rad = 0.02;
    v->i_max_A = 0.01;
}

void cbsim_valve_servo_current(const cbsim_valve_servo_t *v, const double q_rad[CB_N_JOINTS],
                               double i_A[CB_N_JOINTS])
{
    for (int k = 0; k < CB_N_JOINTS; ++k) {
        double arm = 1.0;
        cbsim_hyd_moment_arm(k, q_rad[k], &arm);
        double i = v->gain_A_rad * (v->q_ref_rad[k] - q_rad[k]) * (arm >= 0.0 ? 1.0 : -1.0);
        i_A[k] = fmax(-v->i_max_A, fmin(v->i_max_A, i));
    }
}
