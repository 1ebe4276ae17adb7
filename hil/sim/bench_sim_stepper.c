/* bench_sim_stepper: the measurements behind the stepper and contact choice in
 * docs/emulator.md. For each ODE stepper setting:
 *  A. hung robot, passive (zero torque, no joint stops) for T s from the default posture:
 *     energy drift |E - E0| relative to the peak kinetic energy, max hinge anchor separation;
 *  B. standing with the stand-in PD (ideal torques) for T s: us/step, max anchor separation,
 *     vertical force error, fall flag.
 * Then, for the two sole geometries: a 1 cm drop onto both feet and a 20 mm step-down onto
 * one foot edge (contact chatter = changes of the contact count in the last 0.5 s, residual
 * pelvis speed, peak penetration).
 * Usage: bench_sim_stepper [T_seconds] */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cbsim.h"
#include "cbsim_standin.h"

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

typedef struct {
    const char *label;
    cbsim_stepper_cfg_t s;
} stepper_row_t;

static void passive_hung(const cbsim_stepper_cfg_t *st, double T, double *dE_rel, double *dE_end,
                         double *drift, double *us)
{
    cbsim_config_t cfg;
    cbsim_config_default(&cfg);
    cfg.mount = CBSIM_MOUNT_HUNG;
    cfg.joint_limits = 0;
    cfg.stepper = *st;
    /* start away from the rest posture so everything swings: arms forward, legs apart */
    cfg.q0_rad[CB_J_R_SHOULDER_FLEX] = -0.8;
    cfg.q0_rad[CB_J_L_SHOULDER_ABD] = 0.6;
    cfg.q0_rad[CB_J_R_HIP_ABD] = -0.3;
    cfg.q0_rad[CB_J_L_HIP_FLEX] = -0.6;
    cfg.q0_rad[CB_J_TORSO_FLEX] = 0.3;
    cbsim_t sim;
    if (cbsim_init(&sim, &cfg) != CB_OK) {
        *dE_rel = *dE_end = *drift = *us = NAN;
        return;
    }
    cbsim_truth_t t;
    cbsim_observe(&sim, NULL, &t);
    double E0 = t.energy_kin_J + t.energy_pot_J, dE = 0.0, kmax = 0.0;
    *drift = 0.0;
    cbsim_actuation_t in;
    memset(&in, 0, sizeof in);
    long n = (long)(T / CB_JOINT_DT_S + 0.5);
    double w0 = now_s();
    for (long i = 0; i < n; ++i) {
        if (cbsim_step(&sim, &in, NULL, &t) != CB_OK) {
            break;
        }
        dE = fmax(dE, fabs(t.energy_kin_J + t.energy_pot_J - E0));
        kmax = fmax(kmax, t.energy_kin_J);
        *drift = fmax(*drift, t.max_joint_error_m);
    }
    *us = 1e6 * (now_s() - w0) / (double)n;
    *dE_rel = dE / kmax;
    *dE_end = (t.energy_kin_J + t.energy_pot_J - E0) / kmax;
    cbsim_destroy(&sim);
}

static void standing(const cbsim_config_t *base, double T, double *drift, double *fz_err,
                     int *fallen, double *us)
{
    cbsim_config_t cfg = *base;
    cbsim_t sim;
    if (cbsim_init(&sim, &cfg) != CB_OK) {
        *drift = *fz_err = *us = NAN;
        return;
    }
    cbsim_pd_t pd;
    cbsim_pd_init(&pd, cfg.q0_rad);
    cbsim_sensors_t s;
    cbsim_truth_t t;
    cbsim_observe(&sim, &s, &t);
    cbsim_actuation_t in;
    memset(&in, 0, sizeof in);
    long n = (long)(T / CB_JOINT_DT_S + 0.5);
    double acc = 0.0, wall = 0.0;
    *drift = 0.0;
    for (long i = 0; i < n; ++i) {
        cbsim_pd_torque(&pd, s.q_rad, t.dq_rad_s, in.tau_Nm);
        double w0 = now_s();
        if (cbsim_step(&sim, &in, &s, &t) != CB_OK) {
            break;
        }
        wall += now_s() - w0;
        *drift = fmax(*drift, t.max_joint_error_m);
        if (i >= n / 2) {
            acc += fabs(t.total_contact_force_w[2] - CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2);
        }
    }
    *fz_err = acc / (double)(n - n / 2);
    *fallen = t.fallen;
    *us = 1e6 * wall / (double)n;
    cbsim_destroy(&sim);
}

static double norm_v(const double v[3])
{
    return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

/* Contact robustness with the stand-in PD: case 0, a 1 cm drop onto both flat feet; case 1,
 * both soles start on a 20 mm block whose edge runs across the feet at x = -0.05 m, so the
 * rear 8.5 cm of each sole overhang the edge (sole-on-edge contact: box-box for box soles;
 * for sphere soles the rear corner spheres have nothing under them). */
static void contact_case(cbsim_sole_geom_t sole, int edge, double T, int *chatter, double *vres,
                         double *pen, int *fallen)
{
    cbsim_config_t cfg;
    cbsim_config_default(&cfg);
    cfg.contact.sole_geom = sole;
    if (edge) {
        cfg.ground.block_enabled = 1;
        cfg.ground.block_center_w[0] = 0.2;
        cfg.ground.block_center_w[2] = 0.01;
        cfg.ground.block_size_m[0] = 0.5;
        cfg.ground.block_size_m[1] = 0.6;
        cfg.ground.block_size_m[2] = 0.02;
    } else {
        cfg.drop_height_m = 0.01;
    }
    cbsim_t sim;
    if (cbsim_init(&sim, &cfg) != CB_OK) {
        *chatter = -1;
        return;
    }
    cbsim_pd_t pd;
    cbsim_pd_init(&pd, cfg.q0_rad);
    cbsim_sensors_t s;
    cbsim_truth_t t;
    cbsim_observe(&sim, &s, &t);
    cbsim_actuation_t in;
    memset(&in, 0, sizeof in);
    long n = (long)(T / CB_JOINT_DT_S + 0.5), tail = (long)(0.5 / CB_JOINT_DT_S);
    int prev = -1;
    *chatter = 0;
    *vres = 0.0;
    *pen = 0.0;
    for (long i = 0; i < n; ++i) {
        cbsim_pd_torque(&pd, s.q_rad, t.dq_rad_s, in.tau_Nm);
        if (cbsim_step(&sim, &in, &s, &t) != CB_OK) {
            break;
        }
        for (int c = 0; c < t.n_contact_rec; ++c) {
            *pen = fmax(*pen, t.contacts[c].depth_m);
        }
        if (i >= n - tail) {
            *chatter += prev >= 0 && t.n_contacts != prev;
            *vres = fmax(*vres, norm_v(t.base_vel_w));
        }
        prev = t.n_contacts;
    }
    *fallen = t.fallen;
    cbsim_destroy(&sim);
}

int main(int argc, char **argv)
{
    double T = argc > 1 ? atof(argv[1]) : 2.0;
    static const stepper_row_t rows[] = {
        {"QuickStep  10 it, w 1.3, CFM 1e-7", {CBSIM_STEPPER_QUICK, 10, 1.3, 1e-7, 0.2}},
        {"QuickStep  20 it, w 1.3, CFM 1e-7", {CBSIM_STEPPER_QUICK, 20, 1.3, 1e-7, 0.2}},
        {"QuickStep  40 it, w 1.3, CFM 1e-7", {CBSIM_STEPPER_QUICK, 40, 1.3, 1e-7, 0.2}},
        {"QuickStep  80 it, w 1.3, CFM 1e-7", {CBSIM_STEPPER_QUICK, 80, 1.3, 1e-7, 0.2}},
        {"QuickStep  20 it, w 1.0, CFM 1e-7", {CBSIM_STEPPER_QUICK, 20, 1.0, 1e-7, 0.2}},
        {"QuickStep  20 it, w 1.3, CFM 1e-9", {CBSIM_STEPPER_QUICK, 20, 1.3, 1e-9, 0.2}},
        {"QuickStep  20 it, w 1.3, CFM 1e-10 (default)",
         {CBSIM_STEPPER_QUICK, 20, 1.3, 1e-10, 0.2}},
        {"QuickStep  40 it, w 1.3, CFM 1e-10", {CBSIM_STEPPER_QUICK, 40, 1.3, 1e-10, 0.2}},
        {"QuickStep  20 it, w 1.3, CFM 1e-5", {CBSIM_STEPPER_QUICK, 20, 1.3, 1e-5, 0.2}},
        {"QuickStep  20 it, w 1.3, CFM 1e-7, ERP 0.05", {CBSIM_STEPPER_QUICK, 20, 1.3, 1e-7, 0.05}},
        {"dWorldStep (reference), CFM 1e-7", {CBSIM_STEPPER_DIRECT, 20, 1.3, 1e-7, 0.2}},
    };
    printf("bench_sim_stepper: T = %.1f s per case, dt = %d us\n", T, CB_JOINT_PERIOD_US);
    printf("%-46s | A hung passive: max|dE|/Kmax  dE_end/Kmax  drift(m)  us/step | B standing PD: "
           "drift(m)  "
           "|Fz-Mg|(N)  fallen  us/step\n",
           "stepper");
    for (size_t i = 0; i < sizeof rows / sizeof rows[0]; ++i) {
        double TA = rows[i].s.kind == CBSIM_STEPPER_DIRECT ? fmin(T, 0.5) : T;
        double dE, dEe, dA, usA, dB, fz, usB;
        int fallen = 0;
        passive_hung(&rows[i].s, TA, &dE, &dEe, &dA, &usA);
        cbsim_config_t cfg;
        cbsim_config_default(&cfg);
        cfg.stepper = rows[i].s;
        standing(&cfg, TA, &dB, &fz, &fallen, &usB);
        printf("%-46s |   %9.2e  %+9.2e  %8.1e  %7.1f |   %8.1e  %9.3f  %6d  %7.1f\n",
               rows[i].label, dE, dEe, dA, usA, dB, fz, fallen, usB);
    }
    printf("\ncontact robustness (QuickStep 20, stand-in PD, %.1f s): chatter = contact-count "
           "changes in the last 0.5 s\n",
           T);
    for (int sole = 0; sole < 2; ++sole) {
        for (int edge = 0; edge < 2; ++edge) {
            int ch = -1, fl = 0;
            double v = NAN, pen = NAN;
            contact_case(sole ? CBSIM_SOLE_SPHERES : CBSIM_SOLE_BOX, edge, T, &ch, &v, &pen, &fl);
            printf("%-8s soles, %-28s chatter %4d  residual |v_pelvis| %.2e m/s  peak depth "
                   "%.2f mm  fallen %d\n",
                   sole ? "sphere" : "box", edge ? "soles over a block edge:" : "1 cm drop:", ch, v,
                   pen * 1e3, fl);
        }
    }
    return 0;
}
