/* bench_sim: real-time factor of the emulator alone for the full CB robot (35 bodies, 34
 * hinges, standing on both soles), one core, with the cost split per phase. The actuation is
 * held by a trivial in-process stand-in: a per-joint PD on ideal torques (row label "torque"),
 * and, when this build links cbhyd, valve currents from a proportional position servo (row
 * label "valve"). The MuJoCo rows run the same robot on the second engine (docs/cross_sim.md).
 * Results: docs/performance/emulator.md. Usage: bench_sim [sim_seconds]. */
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
    cbsim_act_mode_t act;
    cbsim_sole_geom_t sole;
    int iterations;
    cbsim_engine_t engine;
    int mj_elliptic;
} row_t;

static int run(const row_t *r, double T)
{
    cbsim_config_t cfg;
    cbsim_config_default(&cfg);
    cfg.actuation = r->act;
    cfg.contact.sole_geom = r->sole;
    cfg.stepper.iterations = r->iterations;
    cfg.engine = r->engine;
    if (r->engine == CBSIM_ENGINE_MUJOCO) {
        cfg.mujoco.elliptic = r->mj_elliptic;
    }
    cfg.profile = 1;
    cbsim_t sim;
    cb_status_t st = cbsim_init(&sim, &cfg);
    if (st != CB_OK) {
        printf("%-34s  skipped (%s)\n", r->label, cb_status_str(st));
        return 0;
    }
    cbsim_pd_t pd;
    cbsim_pd_init(&pd, cfg.q0_rad);
    cbsim_valve_servo_t vs;
    cbsim_valve_servo_init(&vs, cfg.q0_rad);
    cbsim_sensors_t s;
    cbsim_truth_t t;
    cbsim_observe(&sim, &s, &t);
    cbsim_actuation_t in;
    memset(&in, 0, sizeof in);
    long n = (long)(T / CB_JOINT_DT_S + 0.5);
    double wall = 0.0;
    for (long i = 0; i < n; ++i) {
        if (r->act == CBSIM_ACT_VALVE) {
            cbsim_valve_servo_current(&vs, s.q_rad, in.valve_current_A);
        } else {
            cbsim_pd_torque(&pd, s.q_rad, t.dq_rad_s, in.tau_Nm);
        }
        double t0 = now_s();
        st = cbsim_step(&sim, &in, &s, &t);
        wall += now_s() - t0;
        if (st != CB_OK) {
            printf("%-34s  step failed: %s\n", r->label, cb_status_str(st));
            cbsim_destroy(&sim);
            return 1;
        }
    }
    cbsim_profile_t p;
    cbsim_get_profile(&sim, &p);
    double us = 1e6 / (double)p.steps;
    printf("%-34s %6.1f us/step  RTF %5.2f  | collision %5.1f  ODE step %5.1f  hydraulics %5.1f  "
           "other %4.1f us | contacts %2d  fallen %d\n",
           r->label, 1e6 * wall / (double)n, T / wall, p.collision_s * us, p.ode_step_s * us,
           p.hydraulics_s * us, p.other_s * us, t.n_contacts, t.fallen);
    cbsim_destroy(&sim);
    return 0;
}

int main(int argc, char **argv)
{
    double T = argc > 1 ? atof(argv[1]) : 3.0;
    static const row_t rows[] = {
        {"torque, box soles, QS 20 (default)", CBSIM_ACT_TORQUE, CBSIM_SOLE_BOX, 20, 0, 0},
        {"torque, sphere soles, QS 20", CBSIM_ACT_TORQUE, CBSIM_SOLE_SPHERES, 20, 0, 0},
        {"torque, box soles, QS 10", CBSIM_ACT_TORQUE, CBSIM_SOLE_BOX, 10, 0, 0},
        {"torque, box soles, QS 40", CBSIM_ACT_TORQUE, CBSIM_SOLE_BOX, 40, 0, 0},
        {"valve (cbhyd), box soles, QS 20", CBSIM_ACT_VALVE, CBSIM_SOLE_BOX, 20, 0, 0},
        /* MuJoCo (docs/cross_sim.md): "collision" = mj_step1 (kinematics, collision, constraint
         * set-up), "ODE step" = mj_step2 (Newton solve, integration) */
        {"MuJoCo torque, box soles, elliptic", CBSIM_ACT_TORQUE, CBSIM_SOLE_BOX, 20,
         CBSIM_ENGINE_MUJOCO, 1},
        {"MuJoCo torque, box soles, pyramidal", CBSIM_ACT_TORQUE, CBSIM_SOLE_BOX, 20,
         CBSIM_ENGINE_MUJOCO, 0},
        {"MuJoCo valve (cbhyd), elliptic", CBSIM_ACT_VALVE, CBSIM_SOLE_BOX, 20, CBSIM_ENGINE_MUJOCO,
         1},
    };
    printf("bench_sim: CB emulator alone, %d joints, standing, %.1f s simulated per row, "
           "dt = %d us, one core; stand-in actuation (not the paper's controller)\n",
           CB_N_JOINTS, T, CB_JOINT_PERIOD_US);
    int rc = 0;
    for (size_t i = 0; i < sizeof rows / sizeof rows[0]; ++i) {
        rc |= run(&rows[i], T);
    }
    return rc;
}
