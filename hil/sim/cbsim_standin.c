/* Stand-in per-joint PD (not the paper's controller). */
#include "cbsim_standin.h"

#include <math.h>
#include <string.h>

void cbsim_pd_init(cbsim_pd_t *pd, const double q_ref_rad[CB_N_JOINTS])
{
    memcpy(pd->q_ref_rad, q_ref_rad, sizeof pd->q_ref_rad);
    for (int k = 0; k < CB_N_JOINTS; ++k) {
        double kp, kd;
        switch (cb_joints[k].cls) {
        case CB_JOINT_CLASS_LEG:
        case CB_JOINT_CLASS_TORSO:
            kp = 3000.0, kd = 30.0;
            break;
        case CB_JOINT_CLASS_ARM:
            kp = 300.0, kd = 3.0;
            break;
        default:
            kp = 100.0, kd = 1.0;
            break;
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
        double t = pd->kp_Nm_rad[k] * (pd->q_ref_rad[k] - q_rad[k]) - pd->kd_Nm_s_rad[k] * dq_rad_s[k];
        tau_Nm[k] = fmax(-pd->tau_max_Nm[k], fmin(pd->tau_max_Nm[k], t));
    }
}
