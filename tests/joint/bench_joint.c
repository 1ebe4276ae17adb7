/**
 * @file bench_joint.c
 * @brief Cost of the joint image's 5 kHz tick: one joint, and all 34 boards of the robot per
 *        tick (torque mode, pressures measured, command refreshed at 1 kHz); and, for the
 *        emulator's budget, hyd_step of the 34 actuators per 0.2 ms step. Host timing only.
 */
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "hyd.h"
#include "jctl.h"

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(void)
{
    static jctl_t ctl[CB_N_JOINTS];
    static jctl_input_t in[CB_N_JOINTS];
    jctl_output_t out;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        if (jctl_init(&ctl[j], j, NULL) != CB_OK) {
            return 1;
        }
        memset(&in[j], 0, sizeof(in[j]));
        in[j].has_pressure = 1;
        in[j].p_a_Pa = 9e6f;
        in[j].p_b_Pa = 11e6f;
        in[j].cmd.mode = JCTL_MODE_TORQUE;
        in[j].cmd.tau_des_Nm = 10.0f;
        double mid = 0.5 * (cb_joints[j].lower_rad + cb_joints[j].upper_rad);
        in[j].encoder_counts = (int32_t)(mid / 6.283185307 * 131072.0);
    }
    const int ticks = 200000;
    volatile float sink = 0.0f;
    int64_t t = 1000;
    double best_all = 1e9, best_one = 1e9;
    for (int rep = 0; rep < 3; ++rep) {
        double t0 = now_s();
        for (int k = 0; k < ticks; ++k, t += CB_JOINT_PERIOD_US) {
            for (int j = 0; j < CB_N_JOINTS; ++j) {
                in[j].t_us = t;
                if (k % CB_WBC_DIVISOR == 0) {
                    in[j].cmd.t_us = t;
                }
                in[j].encoder_counts += (k & 8) ? 1 : -1;
                in[j].rod_force_N = (float)(k % 100);
                jctl_step(&ctl[j], &in[j], &out);
                sink += out.valve_current_A;
            }
        }
        double all = (now_s() - t0) / ticks;
        best_all = all < best_all ? all : best_all;
        /* one board alone (hot cache) */
        t0 = now_s();
        for (int k = 0; k < ticks; ++k, t += CB_JOINT_PERIOD_US) {
            in[3].t_us = t;
            if (k % CB_WBC_DIVISOR == 0) {
                in[3].cmd.t_us = t;
            }
            in[3].encoder_counts += (k & 8) ? 1 : -1;
            jctl_step(&ctl[3], &in[3], &out);
            sink += out.valve_current_A;
        }
        double one = (now_s() - t0) / ticks;
        best_one = one < best_one ? one : best_one;
    }
    printf("bench_joint: jctl_step (float, torque mode, pressures on), best of 3 x %d ticks\n",
           ticks);
    printf("  one joint, one tick          : %.1f ns   (target <= 500 ns)\n", 1e9 * best_one);
    printf("  all %d joints, one tick      : %.2f us  (%.1f ns per joint; budget 200 us)\n",
           CB_N_JOINTS, 1e6 * best_all, 1e9 * best_all / CB_N_JOINTS);
    /* actuator model (emulator side) */
    static hyd_actuator_t act[CB_N_JOINTS];
    hyd_output_t ho;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        hyd_init(&act[j], j, NULL);
    }
    double best_hyd = 1e9;
    const int hticks = 20000;
    for (int rep = 0; rep < 3; ++rep) {
        double t0 = now_s();
        for (int k = 0; k < hticks; ++k) {
            for (int j = 0; j < CB_N_JOINTS; ++j) {
                double q = 0.5 * (cb_joints[j].lower_rad + cb_joints[j].upper_rad);
                hyd_step(&act[j], CB_JOINT_DT_S, ((k & 64) ? 1e-3 : -1e-3), q, 0.1, &ho);
                sink += (float)ho.tau_Nm;
            }
        }
        double all = (now_s() - t0) / hticks;
        best_hyd = all < best_hyd ? all : best_hyd;
    }
    printf("  hyd_step, all %d actuators   : %.2f us  (%.2f us per actuator, 0.2 ms step in 2 "
           "sub-steps)\n",
           CB_N_JOINTS, 1e6 * best_hyd, 1e6 * best_hyd / CB_N_JOINTS);
    (void)sink;
    return 0;
}
