/* Shared set-up of the WBC benchmarks: full CB (34 joints), 8 sole contacts, 2 hand tasks,
 * BALANCE with (35); inputs vary every tick (a slow sway + noise) so nothing is cached. */
#ifndef BENCH_WBC_COMMON_H
#define BENCH_WBC_COMMON_H

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "wbc/wbc.h"

static inline double bench_now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static inline void bench_posture(double q[CB_N_JOINTS], int i)
{
    memset(q, 0, sizeof(double) * CB_N_JOINTS);
    double s = 0.05 * sin(2e-3 * i);
    for (int b = 0; b <= 7; b += 7) {
        q[b + 0] = -0.3 + s;
        q[b + 3] = 0.6;
        q[b + 5] = -0.3 - s;
    }
    q[CB_J_R_ELBOW] = q[CB_J_L_ELBOW] = -0.5;
    q[CB_J_R_SHOULDER_FLEX] = -0.3 + s;
    q[CB_J_TORSO_FLEX] = 0.1 * s;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        q[j] += 1e-4 * ((double)((i * 7919 + j * 104729) % 1000) / 1000.0 - 0.5);
    }
}

/* flags: extra WBC_CMD_* on top of WBC_CMD_TASK_GAF_COMP */
static inline void bench_setup(wbc_t *w, wbc_config_t *cfg, wbc_input_t *in, uint32_t flags)
{
    wbc_config_default(cfg);
    wbc_init(w, cfg);
    wbc_input_default(in, cfg);
    in->cmd.mode = WBC_MODE_BALANCE;
    in->cmd.flags = WBC_CMD_TASK_GAF_COMP | flags;
    in->cmd.com_target_w_m[0] = 0.01;
    in->cmd.com_target_w_m[2] = 0.84;
    for (int t = 0; t < 2; ++t) { /* two hand tasks */
        in->cmd.task[t].active = 1;
        in->cmd.task[t].target_w_m[0] = 0.3;
        in->cmd.task[t].target_w_m[1] = t ? 0.25 : -0.25;
        in->cmd.task[t].target_w_m[2] = 1.0;
    }
    in->att_override = 0; /* exercise the estimator too */
    in->accel_m_s2[2] = CB_GRAVITY_M_S2;
    in->t_us = 0;
}

static inline void bench_tick(wbc_input_t *in, int i)
{
    in->t_us += CB_WBC_PERIOD_US;
    bench_posture(in->q_rad, i);
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        in->dq_rad_s[j] = 0.01 * cos(1e-3 * i + j);
    }
    in->gyro_rad_s[0] = 1e-3 * sin(1e-3 * i);
}

static int bench_cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* sorts v in place; returns the p-quantile */
static inline double bench_quantile(double *v, int n, double p)
{
    qsort(v, (size_t)n, sizeof *v, bench_cmp);
    int k = (int)(p * (n - 1) + 0.5);
    return v[k];
}

#endif
