/* HIL glue of the position-based baseline (posbal_app.h). cJSON parses the scenario once at
 * start (port layer, like operator_script.c); the control law is firmware/wbc/posbal.c, run
 * by the WBC board (firmware/wbc_board). */
#include "operator/posbal_app.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "wbc/posbal.h"
#include "wbc_board/wbc_board.h"

static FILE *s_log; /* DIR/posbal.csv at 100 Hz (diagnostics; stdio-buffered, HIL port) */
static int s_log_div;

static int num(const cJSON *o, const char *key, double *v, double lo, double hi, char *err,
               int err_len)
{
    const cJSON *x = cJSON_GetObjectItemCaseSensitive(o, key);
    if (x == NULL) {
        return 0;
    }
    if (!cJSON_IsNumber(x) || !(x->valuedouble >= lo && x->valuedouble <= hi)) {
        snprintf(err, (size_t)err_len, "posbal.%s: expected a number in [%g, %g]", key, lo, hi);
        return -1;
    }
    *v = x->valuedouble;
    return 1;
}

cb_status_t posbal_app_from_scenario(const cb_scenario_t *sc, int *enabled,
                                     posbal_config_t *cfg_out, char *err, int err_len)
{
    int on = 0;
    posbal_config_t cfg;
    posbal_config_default(&cfg);
    *enabled = 0;
    *cfg_out = cfg;
    if (sc->root == NULL) {
        return CB_OK;
    }
    cb_status_t st = CB_OK;
    const cJSON *ctl = cb_scenario_get(sc, "controller");
    if (ctl != NULL) {
        const char *name = cJSON_GetStringValue(ctl);
        if (name != NULL && strcmp(name, "position") == 0) {
            on = 1;
        } else if (name == NULL || strcmp(name, "compliant") != 0) {
            snprintf(err, (size_t)err_len, "controller: expected \"compliant\" or \"position\"");
            st = CB_ERR_ARG;
        }
    }
    const cJSON *pb = cb_scenario_get(sc, "posbal");
    if (st == CB_OK && pb != NULL) {
        /* the keys a scenario may set and their ranges: firmware/wbc/posbal_params.def */
        struct {
            const char *key;
            double *v;
            double lo, hi;
            int scenario;
        } keys[] = {
#define POSBAL_PARAM(field, def, lo, hi, unit, scen, note) {#field, &cfg.field, lo, hi, scen},
#include "wbc/posbal_params.def"
#undef POSBAL_PARAM
        };
        const cJSON *it;
        cJSON_ArrayForEach(it, pb)
        {
            size_t i = 0;
            while (i < sizeof keys / sizeof keys[0] &&
                   !(keys[i].scenario && strcmp(keys[i].key, it->string) == 0)) {
                ++i;
            }
            if (i == sizeof keys / sizeof keys[0] && strcmp(it->string, "weighting") != 0) {
                snprintf(err, (size_t)err_len, "posbal.%s: unknown key (docs/parameters.md)",
                         it->string);
                st = CB_ERR_ARG;
                break;
            }
        }
        for (size_t i = 0; i < sizeof keys / sizeof keys[0] && st == CB_OK; ++i) {
            if (keys[i].scenario &&
                num(pb, keys[i].key, keys[i].v, keys[i].lo, keys[i].hi, err, err_len) < 0) {
                st = CB_ERR_ARG;
            }
        }
        const cJSON *w = cJSON_GetObjectItemCaseSensitive(pb, "weighting");
        if (st == CB_OK && w != NULL) {
            const char *wn = cJSON_GetStringValue(w);
            if (wn != NULL && strcmp(wn, "waist") == 0) {
                cfg.weighting = POSBAL_WEIGHT_WAIST;
            } else if (wn != NULL && strcmp(wn, "trunk") == 0) {
                cfg.weighting = POSBAL_WEIGHT_TRUNK;
            } else {
                snprintf(err, (size_t)err_len, "posbal.weighting: expected \"waist\" or \"trunk\"");
                st = CB_ERR_ARG;
            }
        }
    }
    const char *dir = getenv("CB_RUN_DIR");
    if (st == CB_OK && on && dir != NULL && *dir) {
        char lp[512];
        snprintf(lp, sizeof lp, "%s/posbal.csv", dir);
        s_log = fopen(lp, "w");
        if (s_log != NULL) {
            fprintf(s_log, "t_s,balance,com_ref_x,com_ref_y,com_tgt_x,com_tgt_y,zmp_s_x,zmp_s_y,"
                           "zmp_m_x,zmp_m_y,d_x,d_y,fz_r,fz_l,task_err,rate_limited,foot_dz,"
                           "roll_r,pitch_r,roll_l,pitch_l\n");
        }
    }
    if (st == CB_OK && on) {
        fprintf(stderr,
                "cb_wbc_fw: controller POSITION-BASED baseline (issue 14): ZMP feedback k_zmp "
                "%.2f, w_n %.2f rad/s, weighting %s; foot F/T sensors from the wiring\n",
                cfg.k_zmp, cfg.omega_n_rad_s,
                cfg.weighting == POSBAL_WEIGHT_WAIST ? "waist" : "trunk");
    }
    *enabled = on;
    *cfg_out = cfg;
    return st;
}

void posbal_app_log(const wbc_board_t *b, int64_t t_us)
{
    if (s_log == NULL || !b->pb_stepped || b->pb_status != CB_OK || (s_log_div++ % 10) != 0) {
        return;
    }
    const posbal_output_t *o = &b->pb_out;
    const int balance = cmd_sm_mode(&b->sm) == CMD_MODE_BALANCE;
    fprintf(s_log,
            "%.3f,%d,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.1f,%.1f,%.5f,%d,"
            "%.5f,%.5f,%.5f,%.5f,%.5f\n",
            (double)t_us * 1e-6, balance, o->com_ref_m[0], o->com_ref_m[1], o->com_tgt_m[0],
            o->com_tgt_m[1], o->zmp_sensed_m[0], o->zmp_sensed_m[1], o->zmp_model_m[0],
            o->zmp_model_m[1], o->zmp_err_f_m[0], o->zmp_err_f_m[1], o->fz_N[0], o->fz_N[1],
            o->task_err_max, o->rate_limited, o->foot_dz_m, o->foot_rot_rad[0][0],
            o->foot_rot_rad[0][1], o->foot_rot_rad[1][0], o->foot_rot_rad[1][1]);
}
