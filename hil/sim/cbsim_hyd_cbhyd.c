/* cbsim <-> cbhyd adapter: every call into hil/hydraulics/hyd.h is here. */
#include "cbsim_hyd.h"

#include <math.h>
#include <stdlib.h>

#include "cb_config.h"
#include "hyd.h"

struct cbsim_hydbank {
    hyd_actuator_t act[CB_N_JOINTS];
    double leak0[CB_N_JOINTS];        /* nominal valve leakage (fault injection scales it) */
    double null_shift_A[CB_N_JOINTS]; /* valve null shift (fault injection), A */
};

int cbsim_hyd_available(void)
{
    return 1;
}

cbsim_hydbank_t *cbsim_hyd_create(const double *q_rad)
{
    (void)q_rad; /* hyd_init starts at rest (zero rod force) whatever the angle */
    cbsim_hydbank_t *b = calloc(1, sizeof *b);
    if (b == NULL) {
        return NULL;
    }
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        if (hyd_init(&b->act[j], j, NULL) != CB_OK) {
            free(b);
            return NULL;
        }
        b->leak0[j] = b->act[j].p.leakage_m3_s_Pa;
    }
    return b;
}

void cbsim_hyd_free(cbsim_hydbank_t *bank)
{
    free(bank);
}

int cbsim_hyd_set_model(cbsim_hydbank_t *bank, double supply_Pa, double bandwidth_scale)
{
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        hyd_params_t p = bank->act[j].p;
        if (supply_Pa > 0.0) {
            p.supply_Pa = supply_Pa;
        }
        p.spool_bandwidth_hz *= bandwidth_scale;
        if (hyd_init(&bank->act[j], j, &p) != CB_OK) { /* validates, restarts at rest */
            return -1;
        }
    }
    return 0;
}

int cbsim_hyd_step(cbsim_hydbank_t *bank, int j, double dt_s, double i_A, double q_rad,
                   double dq_rad_s, cbsim_hyd_out_t *out)
{
    hyd_output_t o;
    const double i = bank->null_shift_A[j] != 0.0 ? i_A + bank->null_shift_A[j] : i_A;
    cb_status_t st = hyd_step(&bank->act[j], dt_s, i, q_rad, dq_rad_s, &o);
    if (st != CB_OK) {
        *out = (cbsim_hyd_out_t){0};
        return -1;
    }
    out->tau_Nm = o.tau_Nm;
    out->rod_force_N = o.rod_force_N;
    out->sensor_force_N = o.sensor_force_N;
    out->p_a_Pa = o.p_a_Pa;
    out->p_b_Pa = o.p_b_Pa;
    out->spool = o.spool;
    return 0;
}

int cbsim_hyd_set_fault(cbsim_hydbank_t *bank, int j, double supply_Pa, double null_shift_frac,
                        int spool_frozen, double leak_scale)
{
    if (bank == NULL || j < 0 || j >= CB_N_JOINTS || !isfinite(supply_Pa) ||
        !isfinite(null_shift_frac) || !(leak_scale >= 0.0) || !isfinite(leak_scale)) {
        return -1;
    }
    hyd_actuator_t *a = &bank->act[j];
    /* the supply cannot fall below tank: the valve's P port then just sees tank pressure */
    a->p.supply_Pa = supply_Pa > a->p.tank_Pa + 1.0 ? supply_Pa : a->p.tank_Pa + 1.0;
    a->p.leakage_m3_s_Pa = bank->leak0[j] * leak_scale;
    a->spool_frozen = spool_frozen != 0;
    bank->null_shift_A[j] = null_shift_frac * a->p.rated_current_A;
    return 0;
}

double cbsim_hyd_nominal_supply_Pa(void)
{
    return CB_SUPPLY_PA;
}

int cbsim_hyd_rod_force(int j, double q_rad, double tau_Nm, double *rod_force_N)
{
    /* ideal-torque mode: the rod force that would produce tau through the linkage */
    double arm = hyd_moment_arm_m(j, q_rad);
    if (!(fabs(arm) > 1e-9)) {
        *rod_force_N = 0.0;
        return -1;
    }
    *rod_force_N = tau_Nm / arm;
    return 0;
}

int cbsim_hyd_sensor_force(int j, double q_rad, double tau_Nm, double *sensor_N)
{
    double f;
    int rc = cbsim_hyd_rod_force(j, q_rad, tau_Nm, &f);
    *sensor_N = rc == 0 ? f * hyd_sensor_gain(j, q_rad) : 0.0;
    return rc;
}

int cbsim_hyd_moment_arm(int j, double q_rad, double *dL_dq_m)
{
    *dL_dq_m = hyd_moment_arm_m(j, q_rad);
    return 0;
}
