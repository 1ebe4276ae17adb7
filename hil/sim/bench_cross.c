/* bench_cross: the step cost of the two engines (ODE, MuJoCo) measured side by side on a
 * loaded machine (docs/cross_sim.md "Speed"). All cases live in one process and run in
 * interleaved chunks of 0.1 s simulated, so every case sees the same load; per case the
 * thread CPU time per step (min and median over the chunks) and the wall time per step
 * (min over the chunks) are reported, with the cost split of cbsim_get_profile.
 * The robot stands on both soles under the stand-in PD (torque) or valve servo (valve).
 * Usage: bench_cross [rounds] (default 20, i.e. 2 s simulated per case). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cbsim.h"
#include "cbsim_standin.h"

#define N_CASES 4
#define MAX_ROUNDS 200
#define CHUNK 500 /* steps = 0.1 s */

static double clk(clockid_t id)
{
    struct timespec ts;
    clock_gettime(id, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

typedef struct {
    const char *label;
    cbsim_engine_t engine;
    cbsim_act_mode_t act;
    cbsim_t sim;
    cbsim_pd_t pd;
    cbsim_valve_servo_t vs;
    cbsim_sensors_t s;
    cbsim_truth_t t;
    double cpu[MAX_ROUNDS], wall[MAX_ROUNDS];
} case_t;

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    int rounds = argc > 1 ? atoi(argv[1]) : 20;
    if (rounds < 1 || rounds > MAX_ROUNDS) {
        fprintf(stderr, "usage: bench_cross [rounds 1..%d]\n", MAX_ROUNDS);
        return 2;
    }
    static case_t cs[N_CASES] = {
        {.label = "ODE QuickStep 20, torque", .engine = CBSIM_ENGINE_ODE, .act = CBSIM_ACT_TORQUE},
        {.label = "MuJoCo Newton, torque", .engine = CBSIM_ENGINE_MUJOCO, .act = CBSIM_ACT_TORQUE},
        {.label = "ODE QuickStep 20, valve", .engine = CBSIM_ENGINE_ODE, .act = CBSIM_ACT_VALVE},
        {.label = "MuJoCo Newton, valve", .engine = CBSIM_ENGINE_MUJOCO, .act = CBSIM_ACT_VALVE},
    };
    for (int c = 0; c < N_CASES; ++c) {
        cbsim_config_t cfg;
        cbsim_config_default(&cfg);
        cfg.engine = cs[c].engine;
        cfg.actuation = cs[c].act;
        cfg.profile = 1;
        /* tuning experiments (docs/cross_sim.md "Speed"): CBSIM_MJ_TOL, CBSIM_MJ_ITER,
         * CBSIM_MJ_PYRAMIDAL=1 */
        if (getenv("CBSIM_MJ_TOL") != NULL) {
            cfg.mujoco.tolerance = atof(getenv("CBSIM_MJ_TOL"));
        }
        if (getenv("CBSIM_MJ_ITER") != NULL) {
            cfg.mujoco.iterations = atoi(getenv("CBSIM_MJ_ITER"));
        }
        if (getenv("CBSIM_MJ_PYRAMIDAL") != NULL) {
            cfg.mujoco.elliptic = 0;
        }
        cb_status_t st = cbsim_init(&cs[c].sim, &cfg);
        if (st != CB_OK) {
            fprintf(stderr, "bench_cross: %s: %s\n", cs[c].label, cb_status_str(st));
            return 1;
        }
        cbsim_pd_init(&cs[c].pd, cfg.q0_rad);
        cbsim_valve_servo_init(&cs[c].vs, cfg.q0_rad);
        cbsim_observe(&cs[c].sim, &cs[c].s, &cs[c].t);
    }
    cbsim_actuation_t in;
    memset(&in, 0, sizeof in);
    for (int r = 0; r < rounds; ++r) {
        for (int c = 0; c < N_CASES; ++c) {
            case_t *k = &cs[c];
            double c0 = clk(CLOCK_THREAD_CPUTIME_ID), w0 = clk(CLOCK_MONOTONIC);
            for (int i = 0; i < CHUNK; ++i) {
                if (k->act == CBSIM_ACT_VALVE) {
                    cbsim_valve_servo_current(&k->vs, k->s.q_rad, in.valve_current_A);
                } else {
                    cbsim_pd_torque(&k->pd, k->s.q_rad, k->t.dq_rad_s, in.tau_Nm);
                }
                if (cbsim_step(&k->sim, &in, &k->s, &k->t) != CB_OK) {
                    fprintf(stderr, "bench_cross: %s: step failed\n", k->label);
                    return 1;
                }
            }
            k->cpu[r] = (clk(CLOCK_THREAD_CPUTIME_ID) - c0) / CHUNK;
            k->wall[r] = (clk(CLOCK_MONOTONIC) - w0) / CHUNK;
        }
    }
    printf("bench_cross: %d x 0.1 s interleaved per case, standing, dt = %d us; us per step\n",
           rounds, CB_JOINT_PERIOD_US);
    printf("%-26s %8s %8s %8s %6s | profile split (mean, us): collision/step1  "
           "solve/step2  hydraulics  other | contacts fallen\n",
           "case", "cpu min", "cpu med", "wall min", "RTF*");
    for (int c = 0; c < N_CASES; ++c) {
        case_t *k = &cs[c];
        qsort(k->cpu, (size_t)rounds, sizeof(double), cmp);
        qsort(k->wall, (size_t)rounds, sizeof(double), cmp);
        cbsim_profile_t p;
        cbsim_get_profile(&k->sim, &p);
        double us = 1e6 / (double)p.steps;
        printf("%-26s %8.1f %8.1f %8.1f %6.2f | %6.1f %6.1f %6.1f %6.1f | %d %d\n", k->label,
               1e6 * k->cpu[0], 1e6 * k->cpu[rounds / 2], 1e6 * k->wall[0],
               CB_JOINT_DT_S / k->cpu[rounds / 2], p.collision_s * us, p.ode_step_s * us,
               p.hydraulics_s * us, p.other_s * us, k->t.n_contacts, k->t.fallen);
        cbsim_destroy(&k->sim);
    }
    printf("RTF* = emulator alone on one core from the median CPU time per step\n");
    return 0;
}
