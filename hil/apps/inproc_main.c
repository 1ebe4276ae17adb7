/* cb_inproc: controller-development loop WITHOUT the firmware transport.
 *
 *   cb_inproc --scenario FILE [--short] [--csv OUT.csv]
 *
 * The emulator (ideal-torque actuation) and wbc_step() run in one process and talk by
 * function call: no CAN, no joint boards, no hydraulics, no LCM. It exists to tune and debug
 * the whole-body controller against the physics quickly. It is NOT the HIL: `make hil run`
 * runs the real firmware images over CAN and the lockstep wiring.
 * The WBC sees exactly what the joint boards would report: encoder angles and their filtered
 * differences, and the IMU. Prints a line per 0.1 s and a final verdict (exit 0 = no fall). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cbsim.h"
#include "scenario_cfg.h"
#include "wbc/wbc.h"

int main(int argc, char **argv)
{
    const char *path = NULL, *csv = NULL;
    int short_run = 0;
    double push_scale = 1.0;
    for (int i = 1; i < argc; ++i) {
        if (!strcmp(argv[i], "--scenario") && i + 1 < argc) {
            path = argv[++i];
        } else if (!strcmp(argv[i], "--short")) {
            short_run = 1;
        } else if (!strcmp(argv[i], "--csv") && i + 1 < argc) {
            csv = argv[++i];
        } else if (!strcmp(argv[i], "--push-scale") && i + 1 < argc) {
            push_scale = atof(argv[++i]);
        } else {
            fprintf(stderr, "usage: cb_inproc --scenario FILE [--short] [--csv OUT]\n");
            return 2;
        }
    }
    if (path == NULL) {
        fprintf(stderr, "usage: cb_inproc --scenario FILE [--short] [--csv OUT]\n");
        return 2;
    }
    static scenario_cfg_t sc;
    char err[256];
    if (scenario_cfg_load(path, short_run, &sc, err, sizeof err) != CB_OK) {
        fprintf(stderr, "cb_inproc: %s\n", err);
        return 2;
    }
    sc.sim.actuation = CBSIM_ACT_TORQUE;
    for (int i = 0; i < sc.sim.n_pushes; ++i) {
        for (int k = 0; k < 3; ++k) {
            sc.sim.pushes[i].force_w[k] *= push_scale;
        }
    }
    static cbsim_t sim;
    if (cbsim_init(&sim, &sc.sim) != CB_OK) {
        fprintf(stderr, "cb_inproc: cbsim_init failed\n");
        return 4;
    }
    static wbc_t wbc;
    static wbc_config_t cfg;
    static wbc_input_t in;
    static wbc_output_t out;
    wbc_config_default(&cfg);
    if (wbc_init(&wbc, &cfg) != CB_OK) {
        fprintf(stderr, "cb_inproc: wbc_init failed\n");
        return 4;
    }
    wbc_input_default(&in, &cfg);
    double *g[4] = {&in.cmd.kp_com_xy_N_m, &in.cmd.kd_com_xy_N_s_m, &in.cmd.kp_com_z_N_m,
                    &in.cmd.kd_com_z_N_s_m};
    for (int i = 0; i < 4; ++i) {
        if (!isnan(sc.com_gains[i])) {
            *g[i] = sc.com_gains[i];
        }
    }
    in.cmd.mode = sc.sim.mount == CBSIM_MOUNT_HUNG ? WBC_MODE_GCOMP_HUNG : WBC_MODE_BALANCE;

    static cbsim_sensors_t sens;
    static cbsim_truth_t truth;
    static cbsim_actuation_t act;
    cbsim_observe(&sim, &sens, &truth);
    double q_prev[CB_N_JOINTS];
    memcpy(q_prev, sens.q_rad, sizeof q_prev);
    double dq_f[CB_N_JOINTS] = {0};
    FILE *f = csv ? fopen(csv, "w") : NULL;
    if (f) {
        fprintf(f, "t,com_x,com_y,com_z,cop_des_x,cop_des_y,com_est_x,com_est_y,com_est_z,"
                   "fz_sum,status\n");
    }
    int com_target_set = 0;
    const long n = lround(sc.duration_s * 1e6 / CB_JOINT_PERIOD_US);
    double max_dev = 0.0;
    for (long k = 0; k < n; ++k) {
        /* joint-board-like velocity: filtered encoder differences at 5 kHz (150 Hz LPF) */
        const double a = 1.0 - exp(-2.0 * M_PI * 150.0 * CB_JOINT_DT_S);
        for (int j = 0; j < CB_N_JOINTS; ++j) {
            double v = (sens.q_rad[j] - q_prev[j]) / CB_JOINT_DT_S;
            dq_f[j] += a * (v - dq_f[j]);
            q_prev[j] = sens.q_rad[j];
        }
        if (k % CB_WBC_DIVISOR == 0) {
            in.t_us = sens.t_us + 1; /* strictly increasing from the first tick */
            memcpy(in.q_rad, sens.q_rad, sizeof in.q_rad);
            memcpy(in.dq_rad_s, dq_f, sizeof in.dq_rad_s);
            memcpy(in.gyro_rad_s, sens.gyro_b, sizeof in.gyro_rad_s);
            memcpy(in.accel_m_s2, sens.acc_b, sizeof in.accel_m_s2);
            wbc_step(&wbc, &in, &out);
            if (!com_target_set && out.status == CB_OK) {
                /* hold the CoM where it starts (x, y over the support centre) */
                in.cmd.com_target_w_m[0] = 0.0;
                in.cmd.com_target_w_m[1] = 0.0;
                in.cmd.com_target_w_m[2] = out.com_w_m[2];
                com_target_set = 1;
            }
            for (int j = 0; j < CB_N_JOINTS; ++j) {
                act.tau_Nm[j] = out.tau_Nm[j];
            }
        }
        if (cbsim_step(&sim, &act, &sens, &truth) != CB_OK) {
            fprintf(stderr, "cb_inproc: physics failure at %.3f s\n", truth.t_s);
            return 4;
        }
        double fz = truth.total_contact_force_w[2];
        if (f && k % CB_WBC_DIVISOR == 0) {
            fprintf(f, "%.4f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.2f,%d\n", truth.t_s,
                    truth.com_w[0], truth.com_w[1], truth.com_w[2], out.cop_w_m[0], out.cop_w_m[1],
                    out.com_w_m[0], out.com_w_m[1], out.com_w_m[2], fz, out.status);
        }
        if (k % 500 == 0) {
            printf("t=%6.3f com=(%+.4f %+.4f %.4f) est=(%+.4f %+.4f %.4f) cop_des=(%+.4f %+.4f) "
                   "fz=%7.1f st=%s fl=0x%x ext=%.0f%s\n",
                   truth.t_s, truth.com_w[0], truth.com_w[1], truth.com_w[2], out.com_w_m[0],
                   out.com_w_m[1], out.com_w_m[2], out.cop_w_m[0], out.cop_w_m[1], fz,
                   cb_status_str(out.status), out.flags, truth.ext_force_w[0],
                   truth.fallen ? " FALLEN" : "");
        }
        if (truth.t_s > 1.0) {
            max_dev = fmax(max_dev, hypot(out.com_w_m[0], out.com_w_m[1]));
        }
        if (truth.fallen) {
            break;
        }
    }
    if (f) {
        fclose(f);
    }
    printf("cb_inproc: %s after %.2f s (max horizontal CoM deviation %.4f m)\n",
           truth.fallen ? "FELL" : "standing", truth.t_s, max_dev);
    cbsim_destroy(&sim);
    return truth.fallen ? 1 : 0;
}
