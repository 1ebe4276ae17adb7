/* HIL glue of the CoM / mass estimator (comest_app.h): its section of the scenario parsed once
 * (cb_scenario.h, like posbal_app.c); the estimator itself is firmware/wbc/wbc_comest.c. */
#include "operator/comest_app.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static FILE *s_log;
static int s_log_div;
static uint32_t s_gates_or; /* gate bits ORed over the 10 ms of a row */

cb_status_t comest_app_from_scenario(const cb_scenario_t *sc, wbc_comest_config_t *cfg_out,
                                     char *err, int err_len)
{
    const cJSON *root = sc->root;
    if (root == NULL) {
        return CB_OK;
    }
    const cJSON *ce = cJSON_GetObjectItemCaseSensitive(root, "com_estimator");
    if (ce == NULL) {
        return CB_OK;
    }
    wbc_comest_config_t cfg = *cfg_out; /* filled completely, copied out only when valid */
    struct {
        const char *key;
        double *v;
    } nums[] = {
    /* every row of firmware/wbc/wbc_comest_params.def is a scenario key */
#define COMEST_PARAM(field, def, lo, hi, lo_open, hi_open, unit, note) {#field, &cfg.field},
#include "wbc/wbc_comest_params.def"
#undef COMEST_PARAM
    };
    cb_status_t st = CB_OK;
    if (!cJSON_IsObject(ce)) {
        snprintf(err, (size_t)err_len, "com_estimator: expected an object");
        st = CB_ERR_ARG;
    }
    const cJSON *it;
    const cJSON *items = st == CB_OK ? ce : NULL;
    cJSON_ArrayForEach(it, items)
    {
        const char *k = it->string;
        if (strcmp(k, "enable") == 0 || strcmp(k, "adapt_mass") == 0) {
            if (!cJSON_IsBool(it)) {
                snprintf(err, (size_t)err_len, "com_estimator.%s: expected true or false", k);
                st = CB_ERR_ARG;
                break;
            }
            *(k[0] == 'e' ? &cfg.enable : &cfg.adapt_mass) = cJSON_IsTrue(it) ? 1 : 0;
            continue;
        }
        if (strcmp(k, "mass_source") == 0) {
            const char *m = cJSON_GetStringValue(it);
            if (m != NULL && strcmp(m, "pins") == 0) {
                cfg.mass_source = WBC_COMEST_MASS_PINS;
            } else if (m != NULL && strcmp(m, "dob") == 0) {
                cfg.mass_source = WBC_COMEST_MASS_DOB;
            } else {
                snprintf(err, (size_t)err_len,
                         "com_estimator.mass_source: expected \"pins\" or \"dob\"");
                st = CB_ERR_ARG;
                break;
            }
            continue;
        }
        if (strcmp(k, "method") == 0) {
            const char *m = cJSON_GetStringValue(it);
            if (m != NULL && strcmp(m, "ls") == 0) {
                cfg.method = WBC_COMEST_LS;
            } else if (m != NULL && strcmp(m, "cop_integral") == 0) {
                cfg.method = WBC_COMEST_COP_INTEGRAL;
            } else {
                snprintf(err, (size_t)err_len,
                         "com_estimator.method: expected \"ls\" or \"cop_integral\"");
                st = CB_ERR_ARG;
                break;
            }
            continue;
        }
        unsigned i = 0;
        while (i < sizeof nums / sizeof nums[0] && strcmp(nums[i].key, k) != 0) {
            ++i;
        }
        if (i == sizeof nums / sizeof nums[0]) {
            snprintf(err, (size_t)err_len, "com_estimator.%s: unknown key", k);
            st = CB_ERR_ARG;
            break;
        }
        if (!cJSON_IsNumber(it) || !isfinite(it->valuedouble)) {
            snprintf(err, (size_t)err_len, "com_estimator.%s: expected a finite number", k);
            st = CB_ERR_ARG;
            break;
        }
        *nums[i].v = it->valuedouble;
    }
    if (st == CB_OK && !wbc_comest_config_valid(&cfg)) {
        snprintf(err, (size_t)err_len, "com_estimator: a value out of range (docs/scenarios.md)");
        st = CB_ERR_ARG;
    }
    if (st != CB_OK) {
        return st;
    }
    *cfg_out = cfg;
    const char *dir = getenv("CB_RUN_DIR");
    if (cfg.enable && dir != NULL && *dir) {
        char lp[512];
        snprintf(lp, sizeof lp, "%s/comest.csv", dir);
        s_log = fopen(lp, "w");
        if (s_log != NULL) {
            fprintf(s_log, "t_s,state,d_x,d_y,mass_kg,com_x,com_y,cop_x,cop_y,fz,fx,fy,mz,"
                           "resid_r,resid_l,qs_s,fault_now,fault_bits,track_max,gates,g_gyro,g_f,g_"
                           "ah,g_dq,g_cop\n");
        }
    }
    if (cfg.enable) {
        fprintf(stderr,
                "cb_wbc_fw: CoM/mass estimator ON (issue 26, joint torque sensing): method %s, "
                "tau %.3g s, |d| <= %.3g m, mass +-%.0f %%\n",
                cfg.method == WBC_COMEST_LS ? "ls" : "cop_integral", cfg.tau_s, cfg.d_max_m,
                100.0 * cfg.m_max_rel);
    }
    return CB_OK;
}

void comest_app_log(int64_t t_us, const wbc_t *w, const wbc_output_t *out)
{
    if (s_log == NULL) {
        return;
    }
    const wbc_comest_t *e = &w->comest;
    /* the gate bits of every tick since the last row (a 1 ms flicker shows) */
    s_gates_or |= e->gate_bits;
    if ((s_log_div++ % 10) != 0) {
        return;
    }
    const unsigned gates = (unsigned)s_gates_or;
    s_gates_or = 0;
    const wbc_comest_meas_t *m = &e->meas;
    double tmax = 0.0;
    for (int i = 0; i < 2 * WBC_COMEST_LEG_JOINTS; ++i) {
        tmax = e->track_lp_Nm[i] > tmax ? e->track_lp_Nm[i] : tmax;
    }
    fprintf(s_log,
            "%.4f,%d,%.6f,%.6f,%.4f,%.6f,%.6f,%.6f,%.6f,%.2f,%.2f,%.2f,%.2f,%.3f,%.3f,%.3f,%u,%u,"
            "%.2f,%u,%.4f,%.4f,%.4f,%.4f,%.4f\n",
            (double)t_us * 1e-6, (int)e->state, e->d_w_m[0], e->d_w_m[1], e->mass_kg,
            out->com_w_m[0], out->com_w_m[1], m->cop_w[0], m->cop_w[1], m->F_tot_w[2],
            m->F_tot_w[0], m->F_tot_w[1], m->Mz_Nm, m->resid_Nm[0], m->resid_Nm[1], e->qs_time_s,
            (unsigned)e->fault_now, (unsigned)e->fault_bits, tmax, gates, e->gate_val[0],
            e->gate_val[1], e->gate_val[2], e->gate_val[3], e->gate_val[4]);
}

void comest_app_close(void)
{
    if (s_log != NULL) {
        fclose(s_log);
        s_log = NULL;
    }
}
