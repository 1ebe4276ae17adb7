/* The emulator's sensor and hydraulic fault injection (sim_faults.h). */
#include "sim_faults.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define DEG (M_PI / 180.0)

void sim_faults_init(sim_faults_t *sf, const cb_fault_plan_t *plan)
{
    memset(sf, 0, sizeof *sf);
    if (plan != NULL) {
        sf->plan = *plan;
    }
    sf->has_sensor = cb_fault_plan_has_layer(&sf->plan, CB_FAULT_LAYER_SENSOR);
    sf->has_hyd = cb_fault_plan_has_layer(&sf->plan, CB_FAULT_LAYER_HYDRAULIC);
    sf->supply_Pa = NAN; /* nothing applied yet */
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        sf->valve[j].leak_scale = 1.0;
    }
}

static int in_window(const cb_fault_t *f, int64_t t_us)
{
    return t_us >= f->t0_us && t_us < f->t1_us;
}

static double clip(double v, double lim)
{
    return v > lim ? lim : v < -lim ? -lim : v;
}

void sim_faults_sensors(sim_faults_t *sf, int64_t t_us, uint64_t tick,
                        cb_wire_joint_sensor_t joint[CB_N_JOINTS], double gyro_rad_s[3],
                        double accel_m_s2[3])
{
    if (!sf->has_sensor) {
        return;
    }
    /* the IMU sample before any IMU fault of this tick (what a dropout freezes) */
    double prev_g[3], prev_a[3];
    memcpy(prev_g, sf->have_last ? sf->last_gyro : gyro_rad_s, sizeof prev_g);
    memcpy(prev_a, sf->have_last ? sf->last_acc : accel_m_s2, sizeof prev_a);
    for (int i = 0; i < sf->plan.n; ++i) {
        const cb_fault_t *f = &sf->plan.f[i];
        if (!in_window(f, t_us)) {
            sf->held[i] = 0;
            continue;
        }
        const int j = f->target;
        int hit = 1;
        switch (f->kind) {
        case CB_FAULT_ENCODER_STUCK:
            if (!sf->held[i]) {
                sf->held[i] = 1;
                sf->held_counts[i] = joint[j].encoder_counts;
            }
            joint[j].encoder_counts = sf->held_counts[i];
            break;
        case CB_FAULT_ENCODER_SPIKE:
            hit = cb_fault_rand(f, 2u * tick) < f->p[1];
            if (hit) {
                const double sign = cb_fault_rand(f, 2u * tick + 1u) < 0.5 ? -1.0 : 1.0;
                joint[j].encoder_counts +=
                    (int32_t)lround(sign * f->p[0] / 360.0 * CB_LS_ENCODER_COUNTS_PER_REV);
            }
            break;
        case CB_FAULT_LOADCELL_SATURATE:
            joint[j].rod_force_N = clip(joint[j].rod_force_N, f->p[0]);
            break;
        case CB_FAULT_LOADCELL_OFFSET: joint[j].rod_force_N += f->p[0]; break;
        case CB_FAULT_LOADCELL_NAN: joint[j].rod_force_N = NAN; break;
        case CB_FAULT_GYRO_BIAS: gyro_rad_s[j] += f->p[0] * DEG; break;
        case CB_FAULT_IMU_DROPOUT:
            if (f->p[0] >= 0.5) {
                for (int k = 0; k < 3; ++k) {
                    gyro_rad_s[k] = accel_m_s2[k] = NAN;
                }
                break;
            }
            if (!sf->held[i]) {
                sf->held[i] = 1;
                memcpy(sf->held_gyro[i], prev_g, sizeof prev_g);
                memcpy(sf->held_acc[i], prev_a, sizeof prev_a);
            }
            memcpy(gyro_rad_s, sf->held_gyro[i], 3 * sizeof(double));
            memcpy(accel_m_s2, sf->held_acc[i], 3 * sizeof(double));
            break;
        case CB_FAULT_ACCEL_SATURATE:
            for (int k = 0; k < 3; ++k) {
                accel_m_s2[k] = clip(accel_m_s2[k], f->p[0]);
            }
            break;
        default: hit = 0; break;
        }
        sf->injected[f->kind] += (uint64_t)hit;
    }
    memcpy(sf->last_gyro, gyro_rad_s, sizeof sf->last_gyro);
    memcpy(sf->last_acc, accel_m_s2, sizeof sf->last_acc);
    sf->have_last = 1;
}

double sim_faults_supply_Pa(const sim_faults_t *sf, int64_t t_us, double nominal_Pa)
{
    double p = nominal_Pa;
    for (int i = 0; i < sf->plan.n; ++i) {
        const cb_fault_t *f = &sf->plan.f[i];
        if (f->kind != CB_FAULT_SUPPLY_DROP || !in_window(f, t_us)) {
            continue;
        }
        const double to = f->p[0] * 1e6, ramp_s = f->p[1];
        const double s = (double)(t_us - f->t0_us) * 1e-6;
        const double v =
            ramp_s > 0.0 && s < ramp_s ? nominal_Pa + (to - nominal_Pa) * s / ramp_s : to;
        p = v < p ? v : p; /* two drops at once: the lower one */
    }
    return p;
}

cb_status_t sim_faults_hydraulics(sim_faults_t *sf, int64_t t_us, cbsim_t *sim)
{
    if (!sf->has_hyd) {
        return CB_OK;
    }
    cbsim_valve_fault_t want[CB_N_JOINTS];
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        want[j] = (cbsim_valve_fault_t){0.0, 0, 1.0};
    }
    for (int i = 0; i < sf->plan.n; ++i) {
        const cb_fault_t *f = &sf->plan.f[i];
        if (!in_window(f, t_us)) {
            continue;
        }
        switch (f->kind) {
        case CB_FAULT_VALVE_NULL_SHIFT: want[f->target].null_shift_frac += f->p[0]; break;
        case CB_FAULT_VALVE_STUCK: want[f->target].spool_stuck = 1; break;
        case CB_FAULT_LEAKAGE: want[f->target].leak_scale *= f->p[0]; break;
        default: continue;
        }
        sf->injected[f->kind]++;
    }
    if (isnan(sf->supply_Pa)) { /* first call: the model's nominal supply */
        sf->nominal_supply_Pa = sf->supply_Pa = cbsim_supply_Pa(sim);
    }
    const double ps = sim_faults_supply_Pa(sf, t_us, sf->nominal_supply_Pa);
    sf->injected[CB_FAULT_SUPPLY_DROP] += ps != sf->nominal_supply_Pa;
    cb_status_t st = ps != sf->supply_Pa ? cbsim_set_supply_Pa(sim, ps) : CB_OK;
    if (st == CB_OK) {
        sf->supply_Pa = ps;
    }
    for (int j = 0; j < CB_N_JOINTS && st == CB_OK; ++j) {
        if (memcmp(&want[j], &sf->valve[j], sizeof want[j]) != 0) {
            st = cbsim_set_valve_fault(sim, j, &want[j]);
            sf->valve[j] = want[j];
        }
    }
    return st;
}

void sim_faults_print(const sim_faults_t *sf, void *file)
{
    FILE *f = file;
    fprintf(f, "cbsim: sim_faults {");
    const char *sep = "";
    for (int k = 1; k < CB_FAULT_N_KINDS; ++k) {
        if (sf->injected[k] > 0) {
            fprintf(f, "%s\"%s\": %llu", sep, cb_fault_kind_info((cb_fault_kind_t)k)->name,
                    (unsigned long long)sf->injected[k]);
            sep = ", ";
        }
    }
    fprintf(f, "}\n");
}
