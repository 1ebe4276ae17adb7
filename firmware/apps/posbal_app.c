/* HIL glue of the position-based baseline (posbal_app.h). cJSON parses the scenario once at
 * start (port layer, like operator_script.c); the control law is firmware/wbc/posbal.c. */
#include "apps/posbal_app.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "wbc/posbal.h"

static char s_text[1 << 16];
static int s_enabled;
static posbal_t s_pb;
static posbal_output_t s_out;
static int s_have_out;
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

cb_status_t posbal_app_load(const char *path, char *err, int err_len)
{
    s_enabled = 0;
    s_have_out = 0;
    posbal_config_t cfg;
    posbal_config_default(&cfg);
    if (path == NULL) {
        return posbal_init(&s_pb, &cfg);
    }
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        snprintf(err, (size_t)err_len, "cannot read %s", path);
        return CB_ERR_IO;
    }
    size_t n = fread(s_text, 1, sizeof s_text - 1, f);
    fclose(f);
    s_text[n] = '\0';
    cJSON *root = cJSON_Parse(s_text);
    if (root == NULL) {
        snprintf(err, (size_t)err_len, "%s: not valid JSON", path);
        return CB_ERR_ARG;
    }
    cb_status_t st = CB_OK;
    const cJSON *ctl = cJSON_GetObjectItemCaseSensitive(root, "controller");
    if (ctl != NULL) {
        const char *name = cJSON_GetStringValue(ctl);
        if (name != NULL && strcmp(name, "position") == 0) {
            s_enabled = 1;
        } else if (name == NULL || strcmp(name, "compliant") != 0) {
            snprintf(err, (size_t)err_len, "controller: expected \"compliant\" or \"position\"");
            st = CB_ERR_ARG;
        }
    }
    const cJSON *pb = cJSON_GetObjectItemCaseSensitive(root, "posbal");
    if (st == CB_OK && pb != NULL) {
        struct {
            const char *key;
            double *v;
            double lo, hi;
        } keys[] = {
            {"omega_n_rad_s", &cfg.omega_n_rad_s, 0.1, 20.0},
            {"zeta", &cfg.zeta, 0.1, 5.0},
            {"k_zmp", &cfg.k_zmp, 0.0, 2.0},
            {"zmp_filter_hz", &cfg.zmp_filter_hz, 0.1, 100.0},
            {"com_rate_max_m_s", &cfg.com_rate_max_m_s, 0.01, 2.0},
            {"clik_1_s", &cfg.clik_1_s, 0.1, 200.0},
            {"null_kp_1_s", &cfg.null_kp_1_s, 0.0, 50.0},
            {"support_margin_m", &cfg.support_margin_m, 0.0, 0.1},
            {"w_expensive", &cfg.w_expensive, 1.0, 1e4},
            {"fz_diff_gain_m_Ns", &cfg.fz_diff_gain_m_Ns, 0.0, 1e-2},
            {"foot_damping_Nms_rad", &cfg.foot_damping_Nms_rad, 1.0, 1e7},
            {"foot_leak_s", &cfg.foot_leak_s, 0.01, 100.0},
        };
        for (size_t i = 0; i < sizeof keys / sizeof keys[0] && st == CB_OK; ++i) {
            if (num(pb, keys[i].key, keys[i].v, keys[i].lo, keys[i].hi, err, err_len) < 0) {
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
    cJSON_Delete(root);
    if (st == CB_OK && posbal_init(&s_pb, &cfg) != CB_OK) {
        snprintf(err, (size_t)err_len, "posbal: inconsistent gains");
        st = CB_ERR_ARG;
    }
    const char *dir = getenv("CB_RUN_DIR");
    if (st == CB_OK && s_enabled && dir != NULL && *dir) {
        char lp[512];
        snprintf(lp, sizeof lp, "%s/posbal.csv", dir);
        s_log = fopen(lp, "w");
        if (s_log != NULL) {
            fprintf(s_log, "t_s,balance,com_ref_x,com_ref_y,com_tgt_x,com_tgt_y,zmp_s_x,zmp_s_y,"
                           "zmp_m_x,zmp_m_y,d_x,d_y,fz_r,fz_l,task_err,rate_limited,foot_dz,"
                           "roll_r,pitch_r,roll_l,pitch_l\n");
        }
    }
    if (st == CB_OK && s_enabled) {
        fprintf(stderr,
                "cb_wbc_fw: controller POSITION-BASED baseline (issue 14): ZMP feedback k_zmp "
                "%.2f, w_n %.2f rad/s, weighting %s; foot F/T sensors from the wiring\n",
                cfg.k_zmp, cfg.omega_n_rad_s,
                cfg.weighting == POSBAL_WEIGHT_WAIST ? "waist" : "trunk");
    }
    return st;
}

int posbal_app_enabled(void)
{
    return s_enabled;
}

void posbal_app_step(int actuating, int balance, int64_t t_us, const double q_rad[CB_N_JOINTS],
                     const double base_rpy_rad[3], const double com_target_xy_m[2],
                     const double ft_force_N[2][3], const double ft_moment_Nm[2][3])
{
    if (!s_enabled) {
        return;
    }
    if (!actuating) {
        posbal_reset(&s_pb); /* the next actuating tick holds the posture it finds */
        s_have_out = 0;
        return;
    }
    static posbal_input_t in;
    in.t_us = t_us;
    memcpy(in.q_rad, q_rad, sizeof in.q_rad);
    memcpy(in.base_rpy_rad, base_rpy_rad, sizeof in.base_rpy_rad);
    memcpy(in.ft_force_N, ft_force_N, sizeof in.ft_force_N);
    memcpy(in.ft_moment_Nm, ft_moment_Nm, sizeof in.ft_moment_Nm);
    in.com_offset_m[0] = com_target_xy_m[0];
    in.com_offset_m[1] = com_target_xy_m[1];
    /* the stabilizer runs whenever the robot is actuated; GCOMP holds the CoM where it was
     * found (as the compliant controller's GCOMP does not move it), BALANCE takes the CoM
     * target of the command layer */
    in.balance = 1;
    in.com_hold = (uint8_t)(balance == 0);
    const cb_status_t st = posbal_step(&s_pb, &in, &s_out);
    s_have_out = s_have_out || st == CB_OK;
    if (s_log != NULL && st == CB_OK && (s_log_div++ % 10) == 0) {
        const posbal_output_t *o = &s_out;
        fprintf(s_log,
                "%.3f,%d,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.1f,%.1f,%.5f,%d,"
                "%.5f,%.5f,%.5f,%.5f,%.5f\n",
                (double)t_us * 1e-6, balance, o->com_ref_m[0], o->com_ref_m[1], o->com_tgt_m[0],
                o->com_tgt_m[1], o->zmp_sensed_m[0], o->zmp_sensed_m[1], o->zmp_model_m[0],
                o->zmp_model_m[1], o->zmp_err_f_m[0], o->zmp_err_f_m[1], o->fz_N[0], o->fz_N[1],
                o->task_err_max, o->rate_limited, o->foot_dz_m, o->foot_rot_rad[0][0],
                o->foot_rot_rad[0][1], o->foot_rot_rad[1][0], o->foot_rot_rad[1][1]);
    }
}

int posbal_app_slot(int joint, cb_can_joint_cmd_t *slot)
{
    if (!s_enabled || joint < 0 || joint >= CB_N_JOINTS) {
        return 0;
    }
    if (!s_have_out) {
        slot->mode = CB_CAN_MODE_OFF; /* no reference yet: do not command a position */
        slot->tau_des_Nm = 0.0f;
        return 1;
    }
    slot->mode = CB_CAN_MODE_POSITION;
    slot->tau_des_Nm = 0.0f; /* pure position servo, as on [12]/[13]'s robots */
    slot->q_des_rad = (float)s_out.q_des_rad[joint];
    slot->dq_des_rad_s = (float)s_out.dq_des_rad_s[joint];
    return 1;
}
