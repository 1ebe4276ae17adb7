/* Scenario fault plan (cb_fault_plan.h): kind table, cJSON parser, queries. */
#include "cb_fault_plan.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "can/cb_can_frames.h"
#include "cb_model.h"

#define L_CAN CB_FAULT_LAYER_CAN
#define L_SEN CB_FAULT_LAYER_SENSOR
#define L_HYD CB_FAULT_LAYER_HYDRAULIC
#define L_CPU CB_FAULT_LAYER_COMPUTE
#define L_OPR CB_FAULT_LAYER_OPERATOR
#define T_NO CB_FAULT_TARGET_NONE
#define T_BUS CB_FAULT_TARGET_BUS
#define T_JNT CB_FAULT_TARGET_JOINT
#define T_AX CB_FAULT_TARGET_AXIS

/* name, layer, target, n_params, {param keys}, {defaults}, {lower bounds}, {upper bounds} */
static const cb_fault_kind_info_t s_kinds[CB_FAULT_N_KINDS] = {
    [CB_FAULT_CAN_LOSS] =
        {"can_loss", L_CAN, T_BUS, 2, {"rate", "burst"}, {0.1, 1}, {0, 1}, {1, 1000}},
    [CB_FAULT_CAN_CORRUPT] =
        {"can_corrupt", L_CAN, T_BUS, 2, {"rate", "crc"}, {0.01, 0}, {0, 0}, {1, 1}},
    [CB_FAULT_CAN_DUPLICATE] = {"can_duplicate", L_CAN, T_BUS, 1, {"rate"}, {0.1}, {0}, {1}},
    [CB_FAULT_CAN_REORDER] = {"can_reorder", L_CAN, T_BUS, 1, {"rate"}, {0.1}, {0}, {1}},
    [CB_FAULT_CAN_DELAY] =
        {"can_delay", L_CAN, T_BUS, 2, {"delay_ms", "jitter_ms"}, {1, 0}, {0, 0}, {50, 50}},
    [CB_FAULT_BOARD_SILENT] = {"board_silent", L_CAN, T_JNT, 0, {0}, {0}, {0}, {0}},
    [CB_FAULT_BOARD_BABBLE] = {"board_babble", L_CAN, T_JNT, 1, {"rate_hz"}, {5000}, {1}, {20000}},
    [CB_FAULT_BUS_OFF] = {"bus_off", L_CAN, T_BUS, 1, {"recovery_ms"}, {1.4}, {0}, {1000}},
    [CB_FAULT_ENCODER_STUCK] = {"encoder_stuck", L_SEN, T_JNT, 0, {0}, {0}, {0}, {0}},
    [CB_FAULT_ENCODER_SPIKE] =
        {"encoder_spike", L_SEN, T_JNT, 2, {"amp_deg", "rate"}, {10, 0.01}, {0, 0}, {360, 1}},
    [CB_FAULT_LOADCELL_SATURATE] =
        {"loadcell_saturate", L_SEN, T_JNT, 1, {"limit_N"}, {5000}, {0}, {1e6}},
    [CB_FAULT_LOADCELL_OFFSET] =
        {"loadcell_offset", L_SEN, T_JNT, 1, {"offset_N"}, {200}, {-1e5}, {1e5}},
    [CB_FAULT_LOADCELL_NAN] = {"loadcell_nan", L_SEN, T_JNT, 0, {0}, {0}, {0}, {0}},
    [CB_FAULT_GYRO_BIAS] = {"gyro_bias", L_SEN, T_AX, 1, {"bias_deg_s"}, {5}, {-1000}, {1000}},
    [CB_FAULT_IMU_DROPOUT] = {"imu_dropout", L_SEN, T_NO, 1, {"nan"}, {0}, {0}, {1}},
    [CB_FAULT_ACCEL_SATURATE] =
        {"accel_saturate", L_SEN, T_NO, 1, {"limit_m_s2"}, {19.6}, {0.1}, {1000}},
    [CB_FAULT_SUPPLY_DROP] =
        {"supply_drop", L_HYD, T_NO, 2, {"to_MPa", "ramp_s"}, {10, 0}, {0, 0}, {21, 60}},
    [CB_FAULT_VALVE_NULL_SHIFT] =
        {"valve_null_shift", L_HYD, T_JNT, 1, {"shift_frac"}, {0.05}, {-1}, {1}},
    [CB_FAULT_VALVE_STUCK] = {"valve_stuck", L_HYD, T_JNT, 0, {0}, {0}, {0}, {0}},
    [CB_FAULT_LEAKAGE] = {"leakage", L_HYD, T_JNT, 1, {"leak_scale"}, {10}, {0}, {1e4}},
    [CB_FAULT_WBC_OVERRUN] = {"wbc_overrun", L_CPU, T_NO, 1, {"ticks"}, {1}, {1}, {1000}},
    [CB_FAULT_WBC_DIE] = {"wbc_die", L_CPU, T_NO, 1, {"restart_after_s"}, {0}, {0}, {600}},
    [CB_FAULT_JOINT_FW_DIE] = {"joint_fw_die", L_CPU, T_NO, 0, {0}, {0}, {0}, {0}},
    [CB_FAULT_BOARD_DEAD] = {"board_dead", L_CPU, T_JNT, 0, {0}, {0}, {0}, {0}},
    [CB_FAULT_CMD_FLOOD] = {"cmd_flood", L_OPR, T_NO, 1, {"rate_hz"}, {10000}, {1}, {1e5}},
    [CB_FAULT_CMD_STALE] = {"cmd_stale", L_OPR, T_NO, 1, {"age_ms"}, {500}, {1}, {1e6}},
    [CB_FAULT_CMD_REPLAY] = {"cmd_replay", L_OPR, T_NO, 0, {0}, {0}, {0}, {0}},
    [CB_FAULT_CMD_RANGE_EDGE] = {"cmd_range_edge", L_OPR, T_NO, 0, {0}, {0}, {0}, {0}},
};

const cb_fault_kind_info_t *cb_fault_kind_info(cb_fault_kind_t kind)
{
    if (kind <= CB_FAULT_NONE || kind >= CB_FAULT_N_KINDS) {
        return NULL;
    }
    return &s_kinds[kind];
}

cb_fault_kind_t cb_fault_kind_by_name(const char *name)
{
    for (int k = 1; name != NULL && k < CB_FAULT_N_KINDS; ++k) {
        if (strcmp(s_kinds[k].name, name) == 0) {
            return (cb_fault_kind_t)k;
        }
    }
    return CB_FAULT_NONE;
}

const char *cb_fault_layer_name(cb_fault_layer_t layer)
{
    static const char *const names[] = {"can", "sensor", "hydraulic", "compute", "operator"};
    return (unsigned)layer < sizeof names / sizeof names[0] ? names[layer] : "?";
}

static void say(char *err, int err_len, const char *fmt, ...)
{
    if (err == NULL || err_len <= 0) {
        return;
    }
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, (size_t)err_len, fmt, ap);
    va_end(ap);
}

static int target_index(cb_fault_target_t t, const char *name)
{
    if (name == NULL) {
        return -1;
    }
    switch (t) {
    case CB_FAULT_TARGET_BUS:
        for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
            if (strcmp(cb_can_bus_name(b), name) == 0) {
                return b;
            }
        }
        return -1;
    case CB_FAULT_TARGET_JOINT:
        for (int j = 0; j < CB_N_JOINTS; ++j) {
            if (strcmp(cb_joints[j].name, name) == 0) {
                return j;
            }
        }
        return -1;
    case CB_FAULT_TARGET_AXIS:
        return (name[0] >= 'x' && name[0] <= 'z' && name[1] == '\0') ? name[0] - 'x' : -1;
    default: return -1;
    }
}

static const char *target_key(cb_fault_target_t t)
{
    return t == CB_FAULT_TARGET_BUS     ? "bus"
           : t == CB_FAULT_TARGET_JOINT ? "joint"
           : t == CB_FAULT_TARGET_AXIS  ? "axis"
                                        : NULL;
}

/* One entry -> *f. Returns CB_OK or an error with the message in err. */
static cb_status_t parse_one(const cJSON *e, int idx, uint32_t seed, cb_fault_t *f, char *err,
                             int err_len)
{
    if (!cJSON_IsObject(e)) {
        say(err, err_len, "faults[%d]: not an object", idx);
        return CB_ERR_ARG;
    }
    const cJSON *jk = cJSON_GetObjectItemCaseSensitive(e, "kind");
    if (!cJSON_IsString(jk)) {
        say(err, err_len, "faults[%d]: 'kind' missing or not a string", idx);
        return CB_ERR_ARG;
    }
    cb_fault_kind_t kind = cb_fault_kind_by_name(jk->valuestring);
    if (kind == CB_FAULT_NONE) {
        say(err, err_len, "faults[%d]: unknown kind '%.40s'", idx, jk->valuestring);
        return CB_ERR_ARG;
    }
    const cb_fault_kind_info_t *ki = &s_kinds[kind];
    memset(f, 0, sizeof *f);
    f->kind = kind;
    f->target = -1;
    f->seed = seed * 2654435761u + (uint32_t)idx * 40503u + 1u;
    double t_s = NAN, dur_s = 0.0;
    const char *tkey = target_key(ki->target);
    int have_target = 0, have_param[CB_FAULT_MAX_PARAMS] = {0};
    for (int p = 0; p < ki->n_params; ++p) {
        f->p[p] = ki->def[p];
    }
    const cJSON *it;
    cJSON_ArrayForEach(it, e)
    {
        const char *key = it->string;
        if (strcmp(key, "kind") == 0 || strcmp(key, "note") == 0) {
            continue;
        }
        if (tkey != NULL && strcmp(key, tkey) == 0) {
            f->target = cJSON_IsString(it) ? target_index(ki->target, it->valuestring) : -1;
            if (f->target < 0) {
                say(err, err_len, "faults[%d] (%s): unknown %s '%.40s'", idx, ki->name, tkey,
                    cJSON_IsString(it) ? it->valuestring : "(not a string)");
                return CB_ERR_ARG;
            }
            have_target = 1;
            continue;
        }
        double *dst = NULL, lo = 0, hi = 0;
        if (strcmp(key, "t_s") == 0) {
            dst = &t_s, lo = 0, hi = 3600;
        } else if (strcmp(key, "dur_s") == 0) {
            dst = &dur_s, lo = 0, hi = 3600;
        } else {
            for (int p = 0; p < ki->n_params; ++p) {
                if (strcmp(key, ki->param[p]) == 0) {
                    dst = &f->p[p], lo = ki->lo[p], hi = ki->hi[p];
                    have_param[p] = 1;
                }
            }
        }
        if (dst == NULL) {
            say(err, err_len, "faults[%d] (%s): unknown key '%.40s'", idx, ki->name, key);
            return CB_ERR_ARG;
        }
        if (!cJSON_IsNumber(it) || !isfinite(it->valuedouble)) {
            say(err, err_len, "faults[%d] (%s): '%s' must be a number", idx, ki->name, key);
            return CB_ERR_ARG;
        }
        if (it->valuedouble < lo || it->valuedouble > hi) {
            say(err, err_len, "faults[%d] (%s): '%s' = %g outside [%g, %g]", idx, ki->name, key,
                it->valuedouble, lo, hi);
            return CB_ERR_RANGE;
        }
        *dst = it->valuedouble;
    }
    (void)have_param;
    if (!isfinite(t_s)) {
        say(err, err_len, "faults[%d] (%s): 't_s' missing", idx, ki->name);
        return CB_ERR_ARG;
    }
    if (tkey != NULL && !have_target) {
        say(err, err_len, "faults[%d] (%s): '%s' missing", idx, ki->name, tkey);
        return CB_ERR_ARG;
    }
    f->t0_us = (int64_t)llround(t_s * 1e6);
    /* a positive duration lasts at least 1 us (shorter ones rounded to an empty window) */
    const int64_t dur_us = (int64_t)llround(dur_s * 1e6);
    f->t1_us = dur_s > 0 ? f->t0_us + (dur_us > 0 ? dur_us : 1) : INT64_MAX;
    return CB_OK;
}

/* A restarted WBC (wbc_die with restart_after_s > 0, issue 21) takes the robot back once: such
 * an entry must be the plan's only wbc_die (a second death would need a second restart). */
static cb_status_t check_restarts(const cb_fault_plan_t *p, char *err, int err_len)
{
    int n_die = 0, restart = -1;
    for (int i = 0; i < p->n; ++i) {
        if (p->f[i].kind == CB_FAULT_WBC_DIE) {
            n_die++;
            restart = (restart < 0 && p->f[i].p[0] > 0.0) ? i : restart;
        }
    }
    if (restart >= 0 && n_die > 1) {
        say(err, err_len,
            "faults[%d] (wbc_die): 'restart_after_s' needs it to be the only wbc_die (%d found)",
            restart, n_die);
        return CB_ERR_ARG;
    }
    return CB_OK;
}

cb_status_t cb_fault_plan_from_scenario(cb_fault_plan_t *plan, const cb_scenario_t *sc, char *err,
                                        int err_len)
{
    static cb_fault_plan_t tmp; /* filled completely, copied out only when valid */
    memset(&tmp, 0, sizeof tmp);
    cb_status_t st = CB_OK;
    const cJSON *js = cb_scenario_get(sc, "seed");
    uint32_t seed = cJSON_IsNumber(js) && js->valuedouble >= 0 && js->valuedouble < 4294967296.0
                        ? (uint32_t)js->valuedouble
                        : 1u;
    const cJSON *faults = cb_scenario_get(sc, "faults");
    if (faults != NULL && !cJSON_IsArray(faults)) {
        say(err, err_len, "'faults' must be a list");
        st = CB_ERR_ARG;
    }
    const cJSON *e;
    int idx = 0;
    cJSON_ArrayForEach(e, faults)
    {
        if (st != CB_OK) {
            break;
        }
        if (tmp.n >= CB_FAULT_MAX) {
            say(err, err_len, "more than %d faults", CB_FAULT_MAX);
            st = CB_ERR_RANGE;
            break;
        }
        st = parse_one(e, idx++, seed, &tmp.f[tmp.n], err, err_len);
        tmp.n += st == CB_OK;
    }
    if (st == CB_OK) {
        st = check_restarts(&tmp, err, err_len);
    }
    if (st == CB_OK) {
        *plan = tmp;
    }
    return st;
}

cb_status_t cb_fault_plan_parse(cb_fault_plan_t *plan, const char *json_text, char *err,
                                int err_len)
{
    cb_scenario_t sc;
    if (json_text == NULL || cb_scenario_from_text(&sc, json_text, NULL, err, err_len) != CB_OK) {
        say(err, err_len, "scenario: not a JSON object");
        return CB_ERR_ARG;
    }
    const cb_status_t st = cb_fault_plan_from_scenario(plan, &sc, err, err_len);
    cb_scenario_close(&sc);
    return st;
}

cb_status_t cb_fault_plan_load(cb_fault_plan_t *plan, const char *scenario_path, char *err,
                               int err_len)
{
    cb_scenario_t sc;
    cb_status_t st = cb_scenario_open(&sc, scenario_path, err, err_len);
    if (st == CB_OK) {
        st = cb_fault_plan_from_scenario(plan, &sc, err, err_len);
    }
    cb_scenario_close(&sc);
    return st;
}

const cb_fault_t *cb_fault_active(const cb_fault_plan_t *plan, cb_fault_kind_t kind, int target,
                                  int64_t t_us)
{
    for (int i = 0; plan != NULL && i < plan->n; ++i) {
        const cb_fault_t *f = &plan->f[i];
        if (f->kind == kind && (target < 0 || f->target == target) && t_us >= f->t0_us &&
            t_us < f->t1_us) {
            return f;
        }
    }
    return NULL;
}

int cb_fault_plan_has_layer(const cb_fault_plan_t *plan, cb_fault_layer_t layer)
{
    for (int i = 0; plan != NULL && i < plan->n; ++i) {
        if (s_kinds[plan->f[i].kind].layer == layer) {
            return 1;
        }
    }
    return 0;
}

double cb_fault_rand(const cb_fault_t *f, uint64_t counter)
{
    /* splitmix64 of (seed, counter): stateless, so any process draws the same sequence */
    uint64_t z = ((uint64_t)f->seed << 32) ^ (counter + 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    z ^= z >> 31;
    return (double)(z >> 11) * (1.0 / 9007199254740992.0);
}
