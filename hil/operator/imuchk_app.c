/* HIL glue of the IMU cross-check (imuchk_app.h); the check itself is firmware/wbc/wbc_imuchk.c. */
#include "operator/imuchk_app.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static FILE *s_log;

cb_status_t imuchk_app_from_scenario(const cb_scenario_t *sc, wbc_imuchk_config_t *cfg_out,
                                     char *err, int err_len)
{
    const cJSON *ic =
        sc->root != NULL ? cJSON_GetObjectItemCaseSensitive(sc->root, "imu_check") : NULL;
    if (ic == NULL) {
        return CB_OK;
    }
    if (!cJSON_IsObject(ic)) {
        snprintf(err, (size_t)err_len, "imu_check: expected an object");
        return CB_ERR_ARG;
    }
    wbc_imuchk_config_t cfg = *cfg_out;
    int log = 0;
    const cJSON *it;
    cJSON_ArrayForEach(it, ic)
    {
        const char *k = it->string;
        if (strcmp(k, "enable") == 0 || strcmp(k, "log") == 0) {
            if (!cJSON_IsBool(it)) {
                snprintf(err, (size_t)err_len, "imu_check.%s: expected true or false", k);
                return CB_ERR_ARG;
            }
            *(k[0] == 'e' ? &cfg.enable : &log) = cJSON_IsTrue(it) ? 1 : 0;
        } else if (strcmp(k, "rate_thr_deg_s") == 0) {
            if (!cJSON_IsNumber(it) || !(it->valuedouble > 0.0) || !(it->valuedouble <= 90.0)) {
                snprintf(err, (size_t)err_len, "imu_check.rate_thr_deg_s: expected (0, 90]");
                return CB_ERR_ARG;
            }
            cfg.rate_thr_rad_s = it->valuedouble * 3.14159265358979323846 / 180.0;
        } else {
            snprintf(err, (size_t)err_len,
                     "imu_check.%s: unknown key (known: enable, rate_thr_deg_s, log)", k);
            return CB_ERR_ARG;
        }
    }
    if (!wbc_imuchk_config_valid(&cfg)) {
        snprintf(err, (size_t)err_len, "imu_check: a value out of range");
        return CB_ERR_ARG;
    }
    *cfg_out = cfg;
    const char *dir = getenv("CB_RUN_DIR");
    if (log && dir != NULL && *dir) {
        char lp[512];
        snprintf(lp, sizeof lp, "%s/imuchk.csv", dir);
        s_log = fopen(lp, "w");
        if (s_log != NULL) {
            fprintf(s_log, "t_s,fault,flat,resid_x,resid_y,resid_z,kin\n");
        }
    }
    fprintf(stderr, "cb_wbc_fw: IMU cross-check %s (issue 21), threshold %.2f deg/s\n",
            cfg.enable ? "ON" : "OFF", cfg.rate_thr_rad_s * 180.0 / 3.14159265358979323846);
    return CB_OK;
}

void imuchk_app_log(int64_t t_us, const wbc_t *w, const wbc_output_t *out)
{
    if (s_log == NULL) {
        return;
    }
    const wbc_imuchk_t *c = &w->imuchk;
    fprintf(s_log, "%.4f,%d,%d,%.6f,%.6f,%.6f,%d\n", (double)t_us * 1e-6, (int)c->fault, c->flat,
            c->resid_f[0], c->resid_f[1], c->resid_f[2], (out->flags & WBC_OUT_IMU_KIN) != 0);
}

void imuchk_app_close(void)
{
    if (s_log != NULL) {
        fclose(s_log);
        s_log = NULL;
    }
}
