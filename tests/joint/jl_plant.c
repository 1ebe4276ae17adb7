#include "jl_plant.h"

#include <math.h>
#include <string.h>

#include "cb_config.h"

double jl_subtree_inertia(int joint)
{
    /* link origins in the base frame, zero posture (all frames parallel to the base) */
    double org[CB_N_LINKS][3] = {{0}};
    for (int k = 0; k < CB_N_JOINTS; ++k) {
        const cb_joint_desc_t *j = &cb_joints[k];
        for (int i = 0; i < 3; ++i) {
            org[j->child_link][i] = org[j->parent_link][i] + j->origin_m[i];
        }
    }
    const double *ax = cb_joints[joint].axis;
    const double *o = org[cb_joints[joint].child_link];
    double I = 0.0;
    for (int l = 1; l < CB_N_LINKS; ++l) {
        /* is l in the subtree of joint's child? walk up */
        int m = l, in = 0;
        while (m > 0) {
            if (m == cb_joints[joint].child_link) {
                in = 1;
                break;
            }
            m = cb_joints[cb_links[m].parent_joint].parent_link;
        }
        if (!in) {
            continue;
        }
        const cb_link_desc_t *L = &cb_links[l];
        double c[3], cc = 0.0, ca = 0.0;
        for (int i = 0; i < 3; ++i) {
            c[i] = org[l][i] + L->com_m[i] - o[i];
            cc += c[i] * c[i];
            ca += c[i] * ax[i];
        }
        const double *t = L->inertia_kgm2; /* ixx iyy izz ixy ixz iyz */
        double Im[3][3] = {{t[0], t[3], t[4]}, {t[3], t[1], t[5]}, {t[4], t[5], t[2]}};
        double Ia = 0.0;
        for (int i = 0; i < 3; ++i) {
            for (int k = 0; k < 3; ++k) {
                Ia += ax[i] * Im[i][k] * ax[k];
            }
        }
        I += Ia + L->mass_kg * (cc - ca * ca);
    }
    return I;
}

int jl_init(jl_plant_t *pl, int joint, double q0, double inertia_kgm2, const jctl_config_t *cfg)
{
    memset(pl, 0, sizeof(*pl));
    pl->joint = joint;
    pl->q = q0;
    pl->q_anchor = q0;
    pl->inertia_kgm2 = inertia_kgm2;
    pl->use_pressure_sensors = 1;
    pl->t_us = 1000;
    if (jctl_init(&pl->ctl, joint, cfg) != CB_OK || hyd_init(&pl->hyd, joint, NULL) != CB_OK) {
        return -1;
    }
    /* settle the actuator state at q0 with the valve centred (one short step) */
    return hyd_step(&pl->hyd, 1e-6, 0.0, pl->q, 0.0, &pl->ho) == CB_OK ? 0 : -1;
}

void jl_command(jl_plant_t *pl, jctl_mode_t mode, double tau, double q_des, double dq_des)
{
    pl->cmd.t_us = pl->t_us;
    pl->cmd.mode = (uint8_t)mode;
    pl->cmd.tau_des_Nm = (float)tau;
    pl->cmd.q_des_rad = (float)q_des;
    pl->cmd.dq_des_rad_s = (float)dq_des;
}

int jl_tick(jl_plant_t *pl)
{
    const double dt = CB_JOINT_DT_S;
    jctl_input_t in;
    memset(&in, 0, sizeof(in));
    in.t_us = pl->t_us;
    in.encoder_counts = (int32_t)lround(pl->q / (2.0 * M_PI) * pl->ctl.cfg.encoder_counts_per_rev);
    in.rod_force_N = (float)pl->ho.sensor_force_N; /* rod cell or load pin, as the emulator */
    in.p_a_Pa = (float)pl->ho.p_a_Pa;
    in.p_b_Pa = (float)pl->ho.p_b_Pa;
    in.has_pressure = (uint8_t)pl->use_pressure_sensors;
    in.cmd = pl->cmd;
    int st = jctl_step(&pl->ctl, &in, &pl->jo);
    hyd_step(&pl->hyd, dt, pl->jo.valve_current_A, pl->q, pl->blocked ? 0.0 : pl->dq, &pl->ho);
    if (!pl->blocked) {
        double tau = pl->ho.tau_Nm + pl->k_env * (pl->q_anchor - pl->q) - pl->c_env * pl->dq;
        pl->dq += dt * tau / pl->inertia_kgm2; /* semi-implicit Euler, as ODE */
        pl->q += dt * pl->dq;
    }
    pl->t_us += CB_JOINT_PERIOD_US;
    return st;
}
