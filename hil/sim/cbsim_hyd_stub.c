/* cbsim <-> cbhyd adapter, stub for builds without hil/hydraulics (valve mode unavailable,
 * no rod force in torque mode). */
#include "cbsim_hyd.h"

#include <stddef.h>

int cbsim_hyd_available(void)
{
    return 0;
}
cbsim_hydbank_t *cbsim_hyd_create(const double *q_rad)
{
    (void)q_rad;
    return NULL;
}
void cbsim_hyd_free(cbsim_hydbank_t *bank)
{
    (void)bank;
}
int cbsim_hyd_set_model(cbsim_hydbank_t *bank, double supply_Pa, double bandwidth_scale)
{
    (void)bank, (void)supply_Pa, (void)bandwidth_scale;
    return -1;
}
int cbsim_hyd_step(cbsim_hydbank_t *bank, int j, double dt_s, double i_A, double q_rad,
                   double dq_rad_s, cbsim_hyd_out_t *out)
{
    (void)bank, (void)j, (void)dt_s, (void)i_A, (void)q_rad, (void)dq_rad_s;
    *out = (cbsim_hyd_out_t){0};
    return -1;
}
int cbsim_hyd_set_fault(cbsim_hydbank_t *bank, int j, double supply_Pa, double null_shift_frac,
                        int spool_frozen, double leak_scale)
{
    (void)bank, (void)j, (void)supply_Pa, (void)null_shift_frac, (void)spool_frozen,
        (void)leak_scale;
    return -1;
}
double cbsim_hyd_nominal_supply_Pa(void)
{
    return 0.0;
}
int cbsim_hyd_rod_force(int j, double q_rad, double tau_Nm, double *rod_force_N)
{
    (void)j, (void)q_rad, (void)tau_Nm;
    *rod_force_N = 0.0;
    return -1;
}
int cbsim_hyd_sensor_force(int j, double q_rad, double tau_Nm, double *sensor_N)
{
    (void)j, (void)q_rad, (void)tau_Nm;
    *sensor_N = 0.0;
    return -1;
}
int cbsim_hyd_moment_arm(int j, double q_rad, double *dL_dq_m)
{
    (void)j, (void)q_rad;
    *dL_dq_m = 0.0;
    return -1;
}
