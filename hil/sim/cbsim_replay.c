/* cbsim_replay: the hung robot (no contact, no joint stops) under a given joint-torque
 * sequence, on either engine: the dynamics check against Pinocchio's ABA
 * (tests/sim/test_aba_reference.py, docs/cross_sim.md "Dynamics reference").
 *
 *   cbsim_replay --record TAU.bin [-t S]
 *       records the torque sequence: ODE, hung, the stand-in PD (cbsim_standin.h, gains x 0.1
 *       and x 0.5: smooth torques) tracking 0.5 Hz .. 1.3 Hz sines of +-0.2 rad on every
 *       joint around the default posture;
 *       one row of 34 float64 per 0.2 ms step
 *   cbsim_replay -e ode|mujoco --tau TAU.bin --out Q.bin [--passive]
 *       applies TAU.bin open loop (zero-order hold per step) and writes, per step including
 *       t = 0, the row [t, q[34], dq[34], E_kin + E_pot] (float64). --passive: zero torque
 *       for as many steps as TAU.bin has, from the swinging posture below (energy drift).
 *
 * Exit 0, 2 on bad arguments or files, 4 on an emulator error.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cbsim.h"
#include "cbsim_standin.h"

static void usage(void)
{
    fprintf(stderr, "usage: cbsim_replay --record TAU.bin [-t S]\n"
                    "       cbsim_replay -e ode|mujoco --tau TAU.bin --out Q.bin [--passive]\n");
}

static void hung_cfg(cbsim_config_t *cfg, cbsim_engine_t e)
{
    cbsim_config_default(cfg);
    cfg->mount = CBSIM_MOUNT_HUNG;
    cfg->actuation = CBSIM_ACT_TORQUE;
    cfg->joint_limits = 0; /* pure multibody dynamics: no stops */
    cfg->contact.body_collision = 0;
    cfg->hang_clearance_m = 0.5;
    cfg->engine = e;
    const char *integ = getenv("CBSIM_MJ_INTEGRATOR"); /* experiments: 1 = implicitfast */
    if (integ != NULL) {
        cfg->mujoco.integrator = atoi(integ);
    }
}

/* the swinging posture of --passive: limbs raised, released at rest */
static void swing_posture(double *q)
{
    q[CB_J_R_HIP_FLEX] = -0.9;
    q[CB_J_L_HIP_FLEX] = 0.3;
    q[CB_J_R_KNEE] = 0.2;
    q[CB_J_L_KNEE] = 1.0;
    q[CB_J_R_SHOULDER_FLEX] = -1.0;
    q[CB_J_L_SHOULDER_FLEX] = 0.6;
    q[CB_J_R_ELBOW] = -1.2;
    q[CB_J_L_ELBOW] = -0.4;
    q[CB_J_R_HIP_ABD] = -0.3;
    q[CB_J_L_HIP_ABD] = 0.2;
}

static int record(const char *path, double t_s)
{
    cbsim_config_t cfg;
    hung_cfg(&cfg, CBSIM_ENGINE_ODE);
    cbsim_t sim;
    if (cbsim_init(&sim, &cfg) != CB_OK) {
        return 4;
    }
    FILE *f = fopen(path, "wb");
    if (f == NULL) {
        cbsim_destroy(&sim);
        return 2;
    }
    cbsim_pd_t pd;
    cbsim_pd_init(&pd, cfg.q0_rad);
    for (int j = 0; j < CB_N_JOINTS; ++j) { /* soft: a smooth torque, no stiff-servo ringing */
        pd.kp_Nm_rad[j] *= 0.1;
        pd.kd_Nm_s_rad[j] *= 0.5;
    }
    cbsim_truth_t tr;
    cbsim_observe(&sim, NULL, &tr);
    cbsim_actuation_t act;
    memset(&act, 0, sizeof act);
    long n = lround(t_s / CB_JOINT_DT_S);
    int rc = 0;
    for (long k = 0; k < n && rc == 0; ++k) {
        double t = (double)k * CB_JOINT_DT_S;
        for (int j = 0; j < CB_N_JOINTS; ++j) {
            double fq = 0.5 + 0.8 * (double)j / CB_N_JOINTS;
            pd.q_ref_rad[j] = cfg.q0_rad[j] + 0.2 * sin(2.0 * M_PI * fq * t);
        }
        cbsim_pd_torque(&pd, tr.q_rad, tr.dq_rad_s, act.tau_Nm);
        fwrite(act.tau_Nm, sizeof(double), CB_N_JOINTS, f);
        rc = cbsim_step(&sim, &act, NULL, &tr) == CB_OK ? 0 : 4;
    }
    fclose(f);
    cbsim_destroy(&sim);
    return rc;
}

static void put_row(FILE *f, const cbsim_truth_t *t)
{
    double row[2 + 2 * CB_N_JOINTS];
    row[0] = t->t_s;
    memcpy(row + 1, t->q_rad, sizeof t->q_rad);
    memcpy(row + 1 + CB_N_JOINTS, t->dq_rad_s, sizeof t->dq_rad_s);
    row[1 + 2 * CB_N_JOINTS] = t->energy_kin_J + t->energy_pot_J;
    fwrite(row, sizeof row, 1, f);
}

static int replay(cbsim_engine_t e, const char *tau_path, const char *out_path, int passive)
{
    FILE *fi = fopen(tau_path, "rb");
    if (fi == NULL) {
        fprintf(stderr, "cbsim_replay: cannot read %s\n", tau_path);
        return 2;
    }
    FILE *fo = fopen(out_path, "wb");
    if (fo == NULL) {
        fclose(fi);
        fprintf(stderr, "cbsim_replay: cannot write %s\n", out_path);
        return 2;
    }
    cbsim_config_t cfg;
    hung_cfg(&cfg, e);
    if (passive) {
        swing_posture(cfg.q0_rad);
    }
    cbsim_t sim;
    if (cbsim_init(&sim, &cfg) != CB_OK) {
        fclose(fi);
        fclose(fo);
        return 4;
    }
    cbsim_truth_t tr;
    cbsim_observe(&sim, NULL, &tr);
    put_row(fo, &tr);
    cbsim_actuation_t act;
    memset(&act, 0, sizeof act);
    int rc = 0;
    while (rc == 0 && fread(act.tau_Nm, sizeof(double), CB_N_JOINTS, fi) == CB_N_JOINTS) {
        if (passive) {
            memset(act.tau_Nm, 0, sizeof act.tau_Nm);
        }
        if (cbsim_step(&sim, &act, NULL, &tr) != CB_OK) {
            rc = 4;
            break;
        }
        put_row(fo, &tr);
    }
    fclose(fi);
    fclose(fo);
    cbsim_destroy(&sim);
    return rc;
}

int main(int argc, char **argv)
{
    const char *rec = NULL, *tau = NULL, *out = NULL, *eng = NULL;
    double t_s = 1.0;
    int passive = 0;
    for (int i = 1; i < argc; ++i) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--record") && v) {
            rec = v;
            ++i;
        } else if (!strcmp(a, "-t") && v) {
            t_s = atof(v);
            ++i;
        } else if (!strcmp(a, "-e") && v) {
            eng = v;
            ++i;
        } else if (!strcmp(a, "--tau") && v) {
            tau = v;
            ++i;
        } else if (!strcmp(a, "--out") && v) {
            out = v;
            ++i;
        } else if (!strcmp(a, "--passive")) {
            passive = 1;
        } else {
            usage();
            return 2;
        }
    }
    if (rec != NULL) {
        if (!(t_s > 0.0 && t_s <= 60.0)) {
            usage();
            return 2;
        }
        return record(rec, t_s);
    }
    if (tau == NULL || out == NULL || eng == NULL ||
        (strcmp(eng, "ode") != 0 && strcmp(eng, "mujoco") != 0)) {
        usage();
        return 2;
    }
    return replay(strcmp(eng, "mujoco") == 0 ? CBSIM_ENGINE_MUJOCO : CBSIM_ENGINE_ODE, tau, out,
                  passive);
}
