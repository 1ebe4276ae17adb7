/* Scripted operator (operator_script.h). cJSON (Debian libcjson) parses the file once at
 * start; this is the HIL port of the operator console, not control code. */
#include "operator/operator_script.h"

#include "math/cb_math3.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

/* Times (t_s, t_stop_s, ramp_s) and frequencies a timeline may name: beyond these the
 * microsecond arithmetic of the timeline would overflow (found by tests/fuzz). */
#define OP_MAX_TIME_S 1e5
#define OP_MAX_FREQ_HZ 100.0

/* The whole scenario file is read into this static buffer: no heap use in this object. */

static int mode_of(const char *name)
{
    static const char *const names[] = {"KEEP", "IDLE", "GCOMP_HUNG", "GCOMP", "BALANCE"};
    for (int i = 0; i < 5; ++i) {
        if (strcmp(name, names[i]) == 0) {
            return i;
        }
    }
    return -1;
}

static int vec3(const cJSON *o, const char *key, double out[3])
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
    if (v == NULL) {
        return 0;
    }
    if (!cJSON_IsArray(v) || cJSON_GetArraySize(v) != 3) {
        return -1;
    }
    for (int i = 0; i < 3; ++i) {
        const cJSON *e = cJSON_GetArrayItem(v, i);
        if (!cJSON_IsNumber(e) || !isfinite(e->valuedouble)) {
            return -1;
        }
        out[i] = e->valuedouble;
    }
    return 1;
}

/* task slots are the WBC's default task points (wbc_config_default: cb_frames order) */
static int task_slot(const char *frame)
{
    static const char *const names[CB_MAX_TASKS] = {"r_hand_point", "l_hand_point", "r_sole_center",
                                                    "l_sole_center"};
    for (int i = 0; frame != NULL && i < CB_MAX_TASKS; ++i) {
        if (strcmp(frame, names[i]) == 0) {
            return i;
        }
    }
    return -1;
}

static double num(const cJSON *o, const char *key, double def)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
    return cJSON_IsNumber(v) ? v->valuedouble : def;
}

cb_status_t op_script_load(op_script_t *s, const char *path, char *err, int err_len)
{
    memset(s, 0, sizeof *s);
    wbc_config_default(&s->wbc_defaults);
    cb_scenario_t sc;
    cb_status_t st = cb_scenario_open(&sc, path, err, err_len);
    if (st == CB_OK) {
        st = op_script_from_scenario(s, &sc, err, err_len);
    }
    cb_scenario_close(&sc);
    return st;
}

/* "commands": the timeline. @return CB_OK or CB_ERR_RANGE with err set */
static cb_status_t parse_commands(op_script_t *tmp, const cJSON *root, char *err, int err_len)
{
    cb_status_t st = CB_OK;
    const cJSON *it;
    cJSON_ArrayForEach(it, cJSON_GetObjectItemCaseSensitive(root, "commands"))
    {
        if (tmp->n_cmds >= OP_MAX_CMDS) {
            snprintf(err, (size_t)err_len, "more than %d commands", OP_MAX_CMDS);
            st = CB_ERR_RANGE;
            break;
        }
        op_cmd_t *c = &tmp->cmd[tmp->n_cmds];
        double t = num(it, "t_s", NAN);
        if (!isfinite(t) || t < 0 || t > OP_MAX_TIME_S ||
            (tmp->n_cmds && t * 1e6 < (double)tmp->cmd[tmp->n_cmds - 1].t_us)) {
            snprintf(err, (size_t)err_len, "commands[%d].t_s missing, negative or out of order",
                     tmp->n_cmds);
            st = CB_ERR_RANGE;
            break;
        }
        c->t_us = llround(t * 1e6);
        const cJSON *m = cJSON_GetObjectItemCaseSensitive(it, "mode");
        c->mode = CMD_MODE_KEEP;
        if (m != NULL) {
            int mv = cJSON_IsString(m) ? mode_of(m->valuestring) : -1;
            if (mv < 0) {
                snprintf(err, (size_t)err_len, "commands[%d].mode unknown", tmp->n_cmds);
                st = CB_ERR_RANGE;
                break;
            }
            c->mode = (int8_t)mv;
        }
        c->ramp_s = num(it, "ramp_s", 0.0);
        if (!(c->ramp_s >= 0.0 && c->ramp_s <= OP_MAX_TIME_S)) {
            snprintf(err, (size_t)err_len, "commands[%d].ramp_s outside [0, %g] s", tmp->n_cmds,
                     OP_MAX_TIME_S);
            st = CB_ERR_RANGE;
            break;
        }
        c->task = -1;
        const cJSON *task = cJSON_GetObjectItemCaseSensitive(it, "task");
        if (task != NULL) {
            c->task =
                task_slot(cJSON_GetStringValue(cJSON_GetObjectItemCaseSensitive(task, "frame")));
            if (c->task < 0 || vec3(task, "offset_m", c->task_offset_m) < 0) {
                snprintf(err, (size_t)err_len, "commands[%d].task: unknown frame or bad offset_m",
                         tmp->n_cmds);
                st = CB_ERR_RANGE;
                break;
            }
            c->task_kp_N_m = num(task, "kp_N_m", 2000.0);
            c->task_kd_N_s_m = num(task, "kd_N_s_m", 100.0);
            const cJSON *rel = cJSON_GetObjectItemCaseSensitive(task, "relative_to");
            if (rel != NULL && !(cJSON_IsString(rel) && (strcmp(rel->valuestring, "com") == 0 ||
                                                         strcmp(rel->valuestring, "world") == 0))) {
                snprintf(err, (size_t)err_len,
                         "commands[%d].task.relative_to must be \"com\" or \"world\"", tmp->n_cmds);
                st = CB_ERR_RANGE;
                break;
            }
            c->task_com_relative = rel != NULL && strcmp(rel->valuestring, "com") == 0;
        }
        c->has_offset = vec3(it, "com_offset_m", c->offset_m);
        if (c->has_offset < 0) {
            snprintf(err, (size_t)err_len, "commands[%d].com_offset_m must be [x, y, z]",
                     tmp->n_cmds);
            st = CB_ERR_RANGE;
            break;
        }
        tmp->n_cmds++;
    }
    return st;
}

/* "trajectories" (parsed while st is CB_OK). @return st, or CB_ERR_RANGE with err set */
static cb_status_t parse_trajectories(op_script_t *tmp, const cJSON *root, cb_status_t st,
                                      char *err, int err_len)
{
    const cJSON *it;
    cJSON_ArrayForEach(it, cJSON_GetObjectItemCaseSensitive(root, "trajectories"))
    {
        if (st != CB_OK || tmp->n_traj >= OP_MAX_TRAJ) {
            break;
        }
        op_traj_t *tr = &tmp->traj[tmp->n_traj++];
        const double t0 = num(it, "t_s", 0.0), t1 = num(it, "t_stop_s", 1e3);
        const int times_ok = t0 >= 0.0 && t0 <= OP_MAX_TIME_S && t1 >= 0.0 && t1 <= OP_MAX_TIME_S;
        tr->t0_us = times_ok ? llround(t0 * 1e6) : 0;
        tr->t1_us = times_ok ? llround(t1 * 1e6) : 0;
        tr->freq_hz = num(it, "freq_hz", 0.5);
        tr->task = -1;
        tr->joint = -1;
        const char *kind = cJSON_GetStringValue(cJSON_GetObjectItemCaseSensitive(it, "kind"));
        int bad = kind == NULL;
        if (!bad && strcmp(kind, "joint_sine") == 0) {
            const char *jn = cJSON_GetStringValue(cJSON_GetObjectItemCaseSensitive(it, "joint"));
            for (int j = 0; jn != NULL && j < CB_N_JOINTS; ++j) {
                if (strcmp(jn, cb_joints[j].name) == 0) {
                    tr->joint = j;
                }
            }
            tr->amplitude_rad = num(it, "amplitude_rad", NAN);
            bad = tr->joint < 0 || !isfinite(tr->amplitude_rad) || fabs(tr->amplitude_rad) > 1.0;
        } else if (!bad && strcmp(kind, "task_sine") == 0) {
            tr->task =
                task_slot(cJSON_GetStringValue(cJSON_GetObjectItemCaseSensitive(it, "frame")));
            bad = tr->task < 0 || vec3(it, "amplitude_m", tr->amplitude_m) <= 0;
        } else if (!bad && strcmp(kind, "com_sine") == 0) {
            bad = vec3(it, "com_amplitude_m", tr->amplitude_m) <= 0;
        } else {
            bad = 1;
        }
        if (bad || !times_ok || !(tr->freq_hz >= 0.0 && tr->freq_hz <= OP_MAX_FREQ_HZ)) {
            snprintf(err, (size_t)err_len, "trajectories[%d] malformed", tmp->n_traj - 1);
            st = CB_ERR_RANGE;
        }
    }
    return st;
}

/* "wbc_flags". @return st, or CB_ERR_RANGE with err set */
static cb_status_t parse_flags(op_script_t *tmp, const cJSON *root, cb_status_t st, char *err,
                               int err_len)
{
    const cJSON *it;
    static const struct {
        const char *name;
        uint32_t bit;
    } flag_names[] = {
        {"INERTIA_CORRECTION", WBC_CMD_INERTIA_CORRECTION},
        {"COM_FEEDFORWARD", WBC_CMD_COM_FEEDFORWARD},
        {"TASK_GAF_COMP", WBC_CMD_TASK_GAF_COMP},
        {"TASK_NO_BALANCE", WBC_CMD_TASK_NO_BALANCE},
        {"YAW_CONTROL", WBC_CMD_YAW_CONTROL},
        {"YAW_SWING_COMP", WBC_CMD_YAW_SWING_COMP},
        {"ORIENT_CONTROL", WBC_CMD_ORIENT_CONTROL},
        {"HORIZ_WEIGHT_NORMAL", WBC_CMD_HORIZ_WEIGHT_NORMAL},
        {"NORMAL_WEIGHT", WBC_CMD_NORMAL_WEIGHT},
    };
    cJSON_ArrayForEach(it, cJSON_GetObjectItemCaseSensitive(root, "wbc_flags"))
    {
        size_t k = 0;
        while (k < sizeof flag_names / sizeof flag_names[0] &&
               !(cJSON_IsString(it) && strcmp(it->valuestring, flag_names[k].name) == 0)) {
            ++k;
        }
        if (k == sizeof flag_names / sizeof flag_names[0]) {
            snprintf(err, (size_t)err_len, "wbc_flags: unknown flag");
            st = CB_ERR_RANGE;
            break;
        }
        tmp->wbc_flags |= flag_names[k].bit;
    }
    return st;
}

/* "normal_weights" and "gains" (while st is CB_OK). @return st, or CB_ERR_RANGE */
static cb_status_t parse_weights_gains(op_script_t *tmp, const cJSON *root, cb_status_t st,
                                       char *err, int err_len)
{
    /* footnote 2 weights W_jj of the preset contacts on (22) (used with NORMAL_WEIGHT) */
    const cJSON *nw = cJSON_GetObjectItemCaseSensitive(root, "normal_weights");
    if (nw != NULL && st == CB_OK) {
        if (!cJSON_IsArray(nw) || cJSON_GetArraySize(nw) != tmp->wbc_defaults.n_contacts) {
            snprintf(err, (size_t)err_len, "normal_weights: expected %d numbers (one per contact)",
                     tmp->wbc_defaults.n_contacts);
            st = CB_ERR_RANGE;
        }
        for (int i = 0; st == CB_OK && i < tmp->wbc_defaults.n_contacts; ++i) {
            const cJSON *e = cJSON_GetArrayItem(nw, i);
            if (!cJSON_IsNumber(e) || !isfinite(e->valuedouble) || !(e->valuedouble > 0.0)) {
                snprintf(err, (size_t)err_len, "normal_weights[%d] must be a number > 0", i);
                st = CB_ERR_RANGE;
            } else {
                tmp->wbc_defaults.normal_weight[i] = e->valuedouble;
            }
        }
    }
    /* issue 21: "operator": {"heartbeat_timeout_s": T}: the WBC requires a signed command (a
     * heartbeat) at least every T s while actuating (opt-in; 0 or absent: none) */
    const cJSON *op = cJSON_GetObjectItemCaseSensitive(root, "operator");
    if (op != NULL && st == CB_OK) {
        const cJSON *hb = cJSON_GetObjectItemCaseSensitive(op, "heartbeat_timeout_s");
        if (!cJSON_IsObject(op) ||
            (hb != NULL &&
             (!cJSON_IsNumber(hb) || !isfinite(hb->valuedouble) ||
              !(hb->valuedouble == 0.0 || (hb->valuedouble >= 0.05 && hb->valuedouble <= 10.0))))) {
            snprintf(err, (size_t)err_len,
                     "operator.heartbeat_timeout_s must be 0 (off) or 0.05 .. 10 s");
            st = CB_ERR_RANGE;
        } else if (hb != NULL) {
            tmp->heartbeat_timeout_us = llround(hb->valuedouble * 1e6);
        }
    }
    const cJSON *g = cJSON_GetObjectItemCaseSensitive(root, "gains");
    if (g != NULL && st == CB_OK) {
        const wbc_config_t *d = &tmp->wbc_defaults;
        tmp->have_gains = 1;
        tmp->kp_com_N_m[0] = tmp->kp_com_N_m[1] = num(g, "kp_com_xy_N_m", d->kp_com_xy_N_m);
        tmp->kd_com_N_s_m[0] = tmp->kd_com_N_s_m[1] = num(g, "kd_com_xy_N_s_m", d->kd_com_xy_N_s_m);
        tmp->kp_com_N_m[2] = num(g, "kp_com_z_N_m", d->kp_com_z_N_m);
        tmp->kd_com_N_s_m[2] = num(g, "kd_com_z_N_s_m", d->kd_com_z_N_s_m);
    }
    return st;
}

/* The §III-D CoP box, (33)'s streamed task velocity and §IV-C's known forces (issue 18). */
static cb_status_t parse_paper_keys(op_script_t *tmp, const cJSON *root, cb_status_t st, char *err,
                                    int err_len)
{
    const cJSON *it = NULL;
    /* §III-D: asymmetric desired-CoP travel in x, [min, max] in Σ_W */
    const cJSON *box = cJSON_GetObjectItemCaseSensitive(root, "cop_box_x_m");
    if (box != NULL && st == CB_OK) {
        const cJSON *lo = cJSON_GetArrayItem(box, 0), *hi = cJSON_GetArrayItem(box, 1);
        if (!cJSON_IsArray(box) || cJSON_GetArraySize(box) != 2 || !cJSON_IsNumber(lo) ||
            !cJSON_IsNumber(hi) || !(lo->valuedouble < 0.0 && hi->valuedouble > 0.0) ||
            !(lo->valuedouble > -1.0 && hi->valuedouble < 1.0)) {
            snprintf(err, (size_t)err_len,
                     "cop_box_x_m must be [min, max] with -1 < min < 0 < max < 1 (m)");
            st = CB_ERR_RANGE;
        } else {
            tmp->wbc_defaults.cop_x_min_m = lo->valuedouble;
            tmp->wbc_defaults.cop_x_max_m = hi->valuedouble;
        }
    }
    const cJSON *tv = cJSON_GetObjectItemCaseSensitive(root, "task_velocity");
    tmp->task_vel_on = 1;
    if (tv != NULL && st == CB_OK) {
        if (!cJSON_IsBool(tv)) {
            snprintf(err, (size_t)err_len, "task_velocity must be true or false");
            st = CB_ERR_RANGE;
        }
        tmp->task_vel_on = cJSON_IsTrue(tv);
    }
    /* §IV-C: "known_forces": indices of "pushes" on a hand whose force the operator knows */
    cJSON_ArrayForEach(it, cJSON_GetObjectItemCaseSensitive(root, "known_forces"))
    {
        if (st != CB_OK) {
            break;
        }
        const cJSON *pushes = cJSON_GetObjectItemCaseSensitive(root, "pushes");
        const cJSON *p = cJSON_IsNumber(it) ? cJSON_GetArrayItem(pushes, it->valueint) : NULL;
        const char *ln = cJSON_GetStringValue(cJSON_GetObjectItemCaseSensitive(p, "link"));
        const char *prof = cJSON_GetStringValue(cJSON_GetObjectItemCaseSensitive(p, "profile"));
        int slot = ln == NULL                  ? -1
                   : strcmp(ln, "r_hand") == 0 ? 0
                   : strcmp(ln, "l_hand") == 0 ? 1
                                               : -1;
        double fk[3];
        const double t0 = num(p, "t_s", NAN), d = num(p, "duration_s", NAN);
        if (tmp->n_known >= OP_MAX_TRAJ || slot < 0 || vec3(p, "force_N", fk) <= 0 ||
            !(t0 >= 0.0 && t0 <= OP_MAX_TIME_S) || !(d > 0.0 && d <= OP_MAX_TIME_S)) {
            snprintf(err, (size_t)err_len,
                     "known_forces: each entry is the index of a push on r_hand or l_hand");
            st = CB_ERR_RANGE;
            break;
        }
        tmp->known[tmp->n_known].task = slot;
        tmp->known[tmp->n_known].t0_us = llround(t0 * 1e6);
        tmp->known[tmp->n_known].t1_us = llround((t0 + d) * 1e6);
        tmp->known[tmp->n_known].half_sine = prof != NULL && strcmp(prof, "half_sine") == 0;
        memcpy(tmp->known[tmp->n_known].force_w_N, fk, sizeof fk);
        tmp->n_known++;
    }
    return st;
}

/* §III-C orientation tasks: "orient_tasks": [{"frame", "t_s", "kp_Nm_rad", "kd_Nm_s_rad",
 * "step_rad", "step_t_s", "sine_axis", "sine_amplitude_rad", "sine_freq_hz", "sine_t_s",
 * "sine_t_stop_s"}], every value checked (a NaN or out-of-range one refuses the file). */
static cb_status_t parse_orient_tasks(op_script_t *tmp, const cJSON *root, cb_status_t st,
                                      char *err, int err_len)
{
    const cJSON *it = NULL;
    const cJSON *arr = cJSON_GetObjectItemCaseSensitive(root, "orient_tasks");
    if (arr != NULL && st == CB_OK && !cJSON_IsArray(arr)) {
        snprintf(err, (size_t)err_len, "orient_tasks must be an array");
        return CB_ERR_RANGE;
    }
    cJSON_ArrayForEach(it, arr)
    {
        if (st != CB_OK) {
            break;
        }
        const int n = tmp->n_orient;
        const int slot =
            task_slot(cJSON_GetStringValue(cJSON_GetObjectItemCaseSensitive(it, "frame")));
        int dup = 0;
        for (int i = 0; i < n; ++i) {
            dup |= tmp->orient[i].task == slot;
        }
        double step[3] = {0.0, 0.0, 0.0}, axis[3] = {0.0, 0.0, 1.0};
        int typed = 1; /* every key present is a number (a string is not a default) */
        static const char *const keys[] = {"t_s",      "kp_Nm_rad",          "kd_Nm_s_rad",
                                           "step_t_s", "sine_amplitude_rad", "sine_freq_hz",
                                           "sine_t_s", "sine_t_stop_s"};
        for (int k = 0; k < 8; ++k) {
            const cJSON *v = cJSON_GetObjectItemCaseSensitive(it, keys[k]);
            typed &= v == NULL || (cJSON_IsNumber(v) && isfinite(v->valuedouble));
        }
        const cJSON *kv = NULL;
        cJSON_ArrayForEach(kv, it) /* no unknown key (a misspelt one would be ignored) */
        {
            int known = kv->string != NULL &&
                        (strcmp(kv->string, "frame") == 0 || strcmp(kv->string, "step_rad") == 0 ||
                         strcmp(kv->string, "sine_axis") == 0);
            for (int k = 0; k < 8 && !known && kv->string != NULL; ++k) {
                known = strcmp(kv->string, keys[k]) == 0;
            }
            typed &= known;
        }
        const double t0 = num(it, "t_s", NAN), kp = num(it, "kp_Nm_rad", NAN);
        const double kd = num(it, "kd_Nm_s_rad", NAN), t_step = num(it, "step_t_s", t0);
        const double amp = num(it, "sine_amplitude_rad", 0.0), f = num(it, "sine_freq_hz", 0.0);
        const double ts0 = num(it, "sine_t_s", t0), ts1 = num(it, "sine_t_stop_s", OP_MAX_TIME_S);
        const int vs = vec3(it, "step_rad", step), va = vec3(it, "sine_axis", axis);
        const double an = sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]);
        const double sn = sqrt(step[0] * step[0] + step[1] * step[1] + step[2] * step[2]);
        const int ok = typed && n < CB_MAX_TASKS && slot >= 0 && !dup && vs >= 0 && va >= 0 &&
                       t0 >= 0.0 && t0 <= OP_MAX_TIME_S && kp >= 0.0 && kp <= WBC_ORIENT_GAIN_MAX &&
                       kd >= 0.0 && kd <= WBC_ORIENT_GAIN_MAX && t_step >= t0 &&
                       t_step <= OP_MAX_TIME_S && sn <= 1.5 && an > 0.1 && an < 10.0 &&
                       amp >= 0.0 && amp <= 1.0 && f >= 0.0 && f <= OP_MAX_FREQ_HZ &&
                       amp * 2.0 * M_PI * f <= WBC_ORIENT_RATE_MAX && ts0 >= t0 && ts1 > ts0 &&
                       ts1 <= OP_MAX_TIME_S;
        if (!ok) {
            snprintf(err, (size_t)err_len,
                     "orient_tasks[%d]: known keys only, a task frame (once), t_s in [0, %g], "
                     "kp_Nm_rad and "
                     "kd_Nm_s_rad in [0, %g]; optional step_rad (|.| <= 1.5 rad) from step_t_s "
                     ">= t_s, sine_axis (nonzero), sine_amplitude_rad in [0, 1], sine_freq_hz "
                     ">= 0 with amplitude * 2 pi f <= %g rad/s, t_s <= sine_t_s < sine_t_stop_s",
                     n, OP_MAX_TIME_S, WBC_ORIENT_GAIN_MAX, WBC_ORIENT_RATE_MAX);
            st = CB_ERR_RANGE;
            break;
        }
        tmp->orient[n].task = slot;
        tmp->orient[n].t0_us = llround(t0 * 1e6);
        tmp->orient[n].kp = kp;
        tmp->orient[n].kd = kd;
        memcpy(tmp->orient[n].step_rad, step, sizeof step);
        tmp->orient[n].step_us = llround(t_step * 1e6);
        for (int k = 0; k < 3; ++k) {
            tmp->orient[n].axis[k] = axis[k] / an;
        }
        tmp->orient[n].amp_rad = amp;
        tmp->orient[n].freq_hz = f;
        tmp->orient[n].sine_t0_us = llround(ts0 * 1e6);
        tmp->orient[n].sine_t1_us = llround(ts1 * 1e6);
        tmp->n_orient++;
    }
    return st;
}

int op_script_orient_target(const op_script_t *s, int t, int64_t now_us, double E[9], double w_w[3],
                            double *kp, double *kd, int64_t *t0_us)
{
    for (int i = 0; i < s->n_orient; ++i) {
        if (s->orient[i].task != t || now_us < s->orient[i].t0_us) {
            continue;
        }
        const double *st = s->orient[i].step_rad, *u = s->orient[i].axis;
        double Es[9], Ew[9];
        const double sn = now_us >= s->orient[i].step_us ? cb_v3_norm(st) : 0.0;
        if (sn > 0.0) {
            const double us[3] = {st[0] / sn, st[1] / sn, st[2] / sn};
            cb_rot_axis_angle(us, sn, Es);
        } else {
            cb_rot_axis_angle(u, 0.0, Es);
        }
        double th = 0.0, dth = 0.0;
        if (now_us >= s->orient[i].sine_t0_us && now_us < s->orient[i].sine_t1_us) {
            const double w = 2.0 * M_PI * s->orient[i].freq_hz;
            const double tt = (double)(now_us - s->orient[i].sine_t0_us) * 1e-6;
            th = s->orient[i].amp_rad * sin(w * tt);
            dth = s->orient[i].amp_rad * w * cos(w * tt);
        }
        cb_rot_axis_angle(u, th, Ew);
        cb_m3_mul(Ew, Es, E); /* exp(sine) exp(step): ω̄ = axis dθ/dt exactly */
        for (int k = 0; k < 3; ++k) {
            w_w[k] = u[k] * dth;
        }
        *kp = s->orient[i].kp;
        *kd = s->orient[i].kd;
        *t0_us = s->orient[i].t0_us;
        return 1;
    }
    return 0;
}

cb_status_t op_script_from_scenario(op_script_t *s, const cb_scenario_t *sc, char *err, int err_len)
{
    memset(s, 0, sizeof *s);
    wbc_config_default(&s->wbc_defaults);
    if (sc->root == NULL) {
        return CB_OK;
    }
    const cJSON *root = sc->root;
    op_script_t tmp; /* filled completely, copied out only when valid */
    memset(&tmp, 0, sizeof tmp);
    wbc_config_default(&tmp.wbc_defaults);
    cb_status_t st = parse_commands(&tmp, root, err, err_len);
    st = parse_trajectories(&tmp, root, st, err, err_len);
    st = parse_flags(&tmp, root, st, err, err_len);
    st = parse_weights_gains(&tmp, root, st, err, err_len);
    st = parse_paper_keys(&tmp, root, st, err, err_len);
    st = parse_orient_tasks(&tmp, root, st, err, err_len);
    if (st == CB_OK) {
        *s = tmp;
    }
    return st;
}

static double ramp(int64_t now, int64_t t0, int64_t t1)
{
    if (now >= t1 || t1 <= t0) {
        return 1.0;
    }
    return now <= t0 ? 0.0 : (double)(now - t0) / (double)(t1 - t0);
}

static double sine_of(const op_traj_t *tr, int64_t now_us)
{
    if (now_us < tr->t0_us || now_us >= tr->t1_us) {
        return 0.0;
    }
    return sin(2.0 * M_PI * tr->freq_hz * (double)(now_us - tr->t0_us) * 1e-6);
}

static double dsine_of(const op_traj_t *tr, int64_t now_us)
{
    if (now_us < tr->t0_us || now_us >= tr->t1_us) {
        return 0.0;
    }
    const double w = 2.0 * M_PI * tr->freq_hz;
    return w * cos(w * (double)(now_us - tr->t0_us) * 1e-6);
}

/* Current setpoints of the streamed quantities into *c: CoM (ramp + sines), tasks. */
static void stream(op_script_t *s, int64_t now_us, cb_command_t *c)
{
    const double a = ramp(now_us, s->ramp_t0_us, s->ramp_t1_us);
    c->set_mask |= CMD_SET_COM;
    for (int k = 0; k < 3; ++k) {
        double off = s->offset_from_m[k] + a * (s->offset_m[k] - s->offset_from_m[k]);
        for (int i = 0; i < s->n_traj; ++i) {
            if (s->traj[i].task < 0 && s->traj[i].joint < 0) {
                off += s->traj[i].amplitude_m[k] * sine_of(&s->traj[i], now_us);
            }
        }
        c->com_target_w[k] = s->ref_w_m[k] + off;
    }
    int any_task = 0;
    for (int t = 0; t < CB_MAX_TASKS; ++t) {
        c->task_link[t] = -1;
        if (!s->task_on[t]) {
            continue;
        }
        any_task = 1;
        c->task_link[t] = (int16_t)s->wbc_defaults.task[t].link;
        const double b = ramp(now_us, s->task_t0_us[t], s->task_t1_us[t]);
        /* d/dt of the ramp: 1 / (t1 - t0) while it runs */
        const double db = (now_us > s->task_t0_us[t] && now_us < s->task_t1_us[t])
                              ? 1e6 / (double)(s->task_t1_us[t] - s->task_t0_us[t])
                              : 0.0;
        for (int k = 0; k < 3; ++k) {
            double p = s->task_ref_w_m[t][k] + b * s->task_off_m[t][k];
            double v = db * s->task_off_m[t][k];
            for (int i = 0; i < s->n_traj; ++i) {
                if (s->traj[i].task == t) {
                    p += s->traj[i].amplitude_m[k] * sine_of(&s->traj[i], now_us);
                    v += s->traj[i].amplitude_m[k] * dsine_of(&s->traj[i], now_us);
                }
            }
            c->task_pos_w[t][k] = p;
            s->task_sent_w_m[t][k] = p;
            s->task_sent_vel_w_m_s[t][k] = v;
        }
        c->task_kp_N_m[t] = s->task_kp[t];
        c->task_kd_N_s_m[t] = s->task_kd[t];
    }
    if (any_task) {
        c->set_mask |= CMD_SET_TASKS;
        s->task_sent_us = now_us;
    }
}

int op_script_task_velocity(const op_script_t *s, int t, const double pos_w[3], int64_t now_us,
                            double vel[3], double *age_s)
{
    if (!s->task_vel_on || t < 0 || t >= CB_MAX_TASKS || !s->task_on[t] ||
        memcmp(pos_w, s->task_sent_w_m[t], sizeof s->task_sent_w_m[t]) != 0) {
        return 0;
    }
    memcpy(vel, s->task_sent_vel_w_m_s[t], sizeof s->task_sent_vel_w_m_s[t]);
    *age_s = (double)(now_us - s->task_sent_us) * 1e-6;
    return 1;
}

void op_script_known_force(const op_script_t *s, int t, int64_t now_us, double f_w[3])
{
    f_w[0] = f_w[1] = f_w[2] = 0.0;
    for (int i = 0; i < s->n_known; ++i) {
        if (s->known[i].task != t || now_us < s->known[i].t0_us || now_us >= s->known[i].t1_us) {
            continue;
        }
        double a = 1.0;
        if (s->known[i].half_sine) {
            a = sin(M_PI * (double)(now_us - s->known[i].t0_us) /
                    (double)(s->known[i].t1_us - s->known[i].t0_us));
        }
        for (int k = 0; k < 3; ++k) {
            f_w[k] += a * s->known[i].force_w_N[k];
        }
    }
}

static int streaming(const op_script_t *s, int64_t now_us)
{
    if (s->ramp_t1_us > 0 && now_us < s->ramp_t1_us + 20000) {
        return 1;
    }
    for (int t = 0; t < CB_MAX_TASKS; ++t) {
        if (s->task_on[t]) {
            return 1;
        }
    }
    for (int i = 0; i < s->n_traj; ++i) {
        if (s->traj[i].joint < 0 && now_us >= s->traj[i].t0_us &&
            now_us <= s->traj[i].t1_us + 20000) {
            return 1;
        }
    }
    return 0;
}

int op_script_joint_targets(op_script_t *s, int64_t now_us, const double q_now[CB_N_JOINTS],
                            uint8_t active[CB_N_JOINTS], double q_des[CB_N_JOINTS],
                            double dq_des[CB_N_JOINTS])
{
    int n = 0;
    memset(active, 0, CB_N_JOINTS);
    for (int i = 0; i < s->n_traj; ++i) {
        const op_traj_t *tr = &s->traj[i];
        const int j = tr->joint;
        if (j < 0 || now_us < tr->t0_us) {
            continue;
        }
        if (!s->joint_started[j]) {
            s->joint_started[j] = 1;
            s->joint_ref_rad[j] = q_now[j];
        }
        const double w = 2.0 * M_PI * tr->freq_hz;
        const double t = (double)(now_us - tr->t0_us) * 1e-6;
        const int moving = now_us < tr->t1_us;
        double q = s->joint_ref_rad[j] + (moving ? tr->amplitude_rad * sin(w * t) : 0.0);
        const double lo = cb_joints[j].lower_rad + 0.05, hi = cb_joints[j].upper_rad - 0.05;
        q_des[j] = q < lo ? lo : (q > hi ? hi : q);
        dq_des[j] = moving ? tr->amplitude_rad * w * cos(w * t) : 0.0;
        active[j] = 1;
        n++;
    }
    return n;
}

int op_script_due(op_script_t *s, int64_t now_us, const wbc_output_t *out, cb_command_t *c)
{
    memset(c, 0, sizeof *c);
    c->t_us = now_us;
    c->arm_key = CMD_ARM_KEY;
    for (int t = 0; t < CB_MAX_TASKS; ++t) {
        c->task_link[t] = -1;
    }
    if (s->next < s->n_cmds && s->cmd[s->next].t_us <= now_us) {
        const op_cmd_t *e = &s->cmd[s->next++];
        c->seq = ++s->seq;
        c->mode = e->mode;
        int actuating = e->mode == CMD_MODE_GCOMP || e->mode == CMD_MODE_BALANCE;
        if (actuating && !s->have_ref) {
            s->ref_w_m[0] = 0.0; /* over the centre point between the feet (§IV-B) */
            s->ref_w_m[1] = 0.0;
            s->ref_w_m[2] = out->com_w_m[2];
            s->have_ref = 1;
        }
        if (e->has_offset) {
            const double a = ramp(now_us, s->ramp_t0_us, s->ramp_t1_us);
            for (int k = 0; k < 3; ++k) {
                s->offset_from_m[k] += a * (s->offset_m[k] - s->offset_from_m[k]);
            }
            memcpy(s->offset_m, e->offset_m, sizeof s->offset_m);
            s->ramp_t0_us = now_us;
            s->ramp_t1_us = now_us + llround(e->ramp_s * 1e6);
        }
        if (e->task >= 0) {
            s->task_on[e->task] = 1;
            memcpy(s->task_ref_w_m[e->task], out->task_w_m[e->task], sizeof s->task_ref_w_m[0]);
            s->task_com_relative[e->task] = e->task_com_relative;
            for (int k = 0; k < 3 && e->task_com_relative; ++k) { /* (33): r̄_F = r̄_F^W - r_C */
                s->task_ref_w_m[e->task][k] -= out->com_w_m[k];
            }
            /* A reaching task on a sole lifts that foot (its contacts go inactive), and the
             * origin of Σ_W moves to the centre of the remaining support (wbc.h): re-express
             * the CoM reference and the task references in that frame. */
            const wbc_config_t *d = &s->wbc_defaults;
            double ctr[2] = {0.0, 0.0};
            int n = 0;
            for (int i = 0; i < d->n_contacts; ++i) {
                int swing = 0;
                for (int t = 0; t < CB_MAX_TASKS; ++t) {
                    swing |= s->task_on[t] && d->task[t].link == d->contact[i].link;
                }
                if (!swing) {
                    ctr[0] += out->contact_w_m[i][0];
                    ctr[1] += out->contact_w_m[i][1];
                    n++;
                }
            }
            int lifts = 0;
            for (int i = 0; i < d->n_contacts; ++i) {
                lifts |= d->contact[i].link == d->task[e->task].link;
            }
            if (lifts && n > 0) {
                for (int k = 0; k < 2; ++k) {
                    s->ref_w_m[k] -= ctr[k] / n;
                    for (int t = 0; t < CB_MAX_TASKS; ++t) { /* CoM-relative: unchanged */
                        s->task_ref_w_m[t][k] -= s->task_com_relative[t] ? 0.0 : ctr[k] / n;
                    }
                }
            }
            memcpy(s->task_off_m[e->task], e->task_offset_m, sizeof s->task_off_m[0]);
            s->task_t0_us[e->task] = now_us;
            s->task_t1_us[e->task] = now_us + llround(e->ramp_s * 1e6);
            s->task_kp[e->task] = e->task_kp_N_m;
            s->task_kd[e->task] = e->task_kd_N_s_m;
        }
        if (s->have_ref && e->mode != CMD_MODE_GCOMP && e->mode != CMD_MODE_GCOMP_HUNG) {
            stream(s, now_us, c);
        }
        if (s->have_gains && actuating) {
            c->set_mask |= CMD_SET_GAINS;
            memcpy(c->kp_com_N_m, s->kp_com_N_m, sizeof c->kp_com_N_m);
            memcpy(c->kd_com_N_s_m, s->kd_com_N_s_m, sizeof c->kd_com_N_s_m);
            const wbc_config_t *d = &s->wbc_defaults;
            for (int k = 0; k < 3; ++k) {
                c->kp_rot_Nm_rad[k] = d->kp_orient_Nm_rad;
                c->kd_rot_Nm_s_rad[k] = d->kd_orient_Nm_s_rad;
            }
        }
        return 1;
    }
    /* streaming setpoints (ramps, sines, tasks), every 10 ms */
    if (s->have_ref && streaming(s, now_us) && now_us - s->last_traj_us >= 10000) {
        s->last_traj_us = now_us;
        c->seq = ++s->seq;
        c->mode = CMD_MODE_KEEP;
        stream(s, now_us, c);
        return 1;
    }
    return 0;
}
