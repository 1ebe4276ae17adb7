/* Scenario JSON -> cbsim_config_t. cJSON (Debian libcjson) is used rather than a hand-written
 * parser: this is host code, not firmware. */
#include "scenario_cfg.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int scenario_link_index(const char *name)
{
    for (int i = 0; i < CB_N_LINKS; ++i) {
        if (strcmp(cb_links[i].name, name) == 0) {
            return i;
        }
    }
    return -1;
}

int scenario_joint_index(const char *name)
{
    for (int i = 0; i < CB_N_JOINTS; ++i) {
        if (strcmp(cb_joints[i].name, name) == 0) {
            return i;
        }
    }
    return -1;
}

typedef struct {
    char *err;
    int len;
    int failed;
} ctx_t;

static void fail(ctx_t *c, const char *fmt, const char *a, const char *b)
{
    if (!c->failed) {
        snprintf(c->err, (size_t)c->len, fmt, a, b);
        c->failed = 1;
    }
}

static double num(ctx_t *c, const cJSON *o, const char *key, double def, double lo, double hi)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
    if (v == NULL) {
        return def;
    }
    if (!cJSON_IsNumber(v) || !isfinite(v->valuedouble)) {
        fail(c, "'%s': expected a finite number%s", key, "");
        return def;
    }
    if (v->valuedouble < lo || v->valuedouble > hi) {
        char range[64];
        snprintf(range, sizeof range, " in [%g, %g]", lo, hi);
        fail(c, "'%s': value out of range%s", key, range);
        return def;
    }
    return v->valuedouble;
}

static void vec3(ctx_t *c, const cJSON *o, const char *key, double out[3], double lim)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
    if (v == NULL) {
        return;
    }
    if (!cJSON_IsArray(v) || cJSON_GetArraySize(v) != 3) {
        fail(c, "'%s': expected [x, y, z]%s", key, "");
        return;
    }
    for (int i = 0; i < 3; ++i) {
        const cJSON *e = cJSON_GetArrayItem(v, i);
        if (!cJSON_IsNumber(e) || !isfinite(e->valuedouble) || fabs(e->valuedouble) > lim) {
            fail(c, "'%s': elements must be finite numbers with |x| <= limit%s", key, "");
            return;
        }
        out[i] = e->valuedouble;
    }
}

static const char *str(const cJSON *o, const char *key, const char *def)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
    return cJSON_IsString(v) ? v->valuestring : def;
}

static int link_of(ctx_t *c, const cJSON *o)
{
    const char *n = str(o, "link", NULL);
    int i = n ? scenario_link_index(n) : -1;
    if (i < 0) {
        fail(c, "unknown or missing link '%s'%s", n ? n : "(none)", "");
    }
    return i;
}

cb_status_t scenario_cfg_load(const char *path, int short_run, scenario_cfg_t *out, char *err,
                              int err_len)
{
    cb_scenario_t sc;
    cb_status_t st = path != NULL ? cb_scenario_open(&sc, path, err, err_len) : CB_ERR_IO;
    if (path == NULL) {
        snprintf(err, (size_t)err_len, "cannot read scenario file (none given)");
    }
    if (st == CB_OK) {
        st = scenario_cfg_from_scenario(&sc, short_run, out, err, err_len);
        cb_scenario_close(&sc);
    }
    return st;
}

cb_status_t scenario_cfg_from_scenario(const cb_scenario_t *sc, int short_run, scenario_cfg_t *out,
                                       char *err, int err_len)
{
    ctx_t c = {err, err_len, 0};
    if (sc->root == NULL) {
        snprintf(err, (size_t)err_len, "no scenario");
        return CB_ERR_ARG;
    }
    const cJSON *root = sc->root;
    scenario_cfg_t s; /* filled completely, copied out only when valid */
    memset(&s, 0, sizeof s);
    cbsim_config_default(&s.sim);
    snprintf(s.name, sizeof s.name, "%s", str(root, "name", "unnamed"));
    double full = num(&c, root, "duration_s", 10.0, 0.01, 600.0);
    double shrt = num(&c, root, "short_duration_s", full, 0.01, 600.0);
    s.duration_s = short_run ? shrt : full;
    s.record_divisor = (int)num(&c, root, "record_divisor", CB_WBC_DIVISOR, 1, 5000);
    const cJSON *gains = cJSON_GetObjectItemCaseSensitive(root, "gains");
    static const char *const gain_keys[4] = {"kp_com_xy_N_m", "kd_com_xy_N_s_m", "kp_com_z_N_m",
                                             "kd_com_z_N_s_m"};
    for (int i = 0; i < 4; ++i) {
        s.com_gains[i] = num(&c, gains, gain_keys[i], NAN, 0.0, 1e5);
    }
    const char *mount = str(root, "mount", "ground");
    if (strcmp(mount, "ground") == 0) {
        s.sim.mount = CBSIM_MOUNT_STANDING;
    } else if (strcmp(mount, "hung") == 0) {
        s.sim.mount = CBSIM_MOUNT_HUNG;
    } else {
        fail(&c, "'mount': '%s' is not 'ground' or 'hung'%s", mount, "");
    }
    const char *act = str(root, "actuation", "valve");
    if (strcmp(act, "valve") == 0) {
        s.sim.actuation = CBSIM_ACT_VALVE;
    } else if (strcmp(act, "torque") == 0) {
        s.sim.actuation = CBSIM_ACT_TORQUE;
    } else {
        fail(&c, "'actuation': '%s' is not 'valve' or 'torque'%s", act, "");
    }
    /* physics engine (docs/cross_sim.md): the firmware cannot tell which one runs */
    const char *eng = str(root, "sim", "ode");
    if (strcmp(eng, "ode") == 0) {
        s.sim.engine = CBSIM_ENGINE_ODE;
    } else if (strcmp(eng, "mujoco") == 0) {
        s.sim.engine = CBSIM_ENGINE_MUJOCO;
    } else {
        fail(&c, "'sim': '%s' is not 'ode' or 'mujoco'%s", eng, "");
    }
    /* MuJoCo's own settings (docs/cross_sim.md); read only when "sim" is "mujoco" */
    const cJSON *mj = cJSON_GetObjectItemCaseSensitive(root, "mujoco");
    if (mj != NULL) {
        const char *cone = str(mj, "cone", "elliptic");
        if (strcmp(cone, "elliptic") != 0 && strcmp(cone, "pyramidal") != 0) {
            fail(&c, "'mujoco.cone': '%s' is not 'elliptic' or 'pyramidal'%s", cone, "");
        }
        s.sim.mujoco.elliptic = strcmp(cone, "elliptic") == 0;
        s.sim.mujoco.impedance = num(&c, mj, "impedance", s.sim.mujoco.impedance, 0.1, 0.9999);
        s.sim.mujoco.iterations = (int)num(&c, mj, "iterations", s.sim.mujoco.iterations, 1, 1000);
        s.sim.mujoco.tolerance = num(&c, mj, "tolerance", s.sim.mujoco.tolerance, 0.0, 0.1);
        s.sim.mujoco.impratio = num(&c, mj, "impratio", s.sim.mujoco.impratio, 0.01, 1000.0);
        s.sim.mujoco.noslip_iterations =
            (int)num(&c, mj, "noslip_iterations", s.sim.mujoco.noslip_iterations, 0, 1000);
        const char *cm = str(mj, "contact", "spring");
        if (strcmp(cm, "spring") == 0) {
            s.sim.mujoco.contact_model = CBSIM_MJ_CONTACT_SPRING;
        } else if (strcmp(cm, "timeconst") == 0) {
            s.sim.mujoco.contact_model = CBSIM_MJ_CONTACT_TIMECONST;
        } else {
            fail(&c, "'mujoco.contact': '%s' is not 'spring' or 'timeconst'%s", cm, "");
        }
        const cJSON *gm = cJSON_GetObjectItemCaseSensitive(mj, "ground_mix");
        if (gm != NULL && !cJSON_IsBool(gm)) {
            fail(&c, "'mujoco.ground_mix' must be true or false%s%s", "", "");
        }
        s.sim.mujoco.ground_mix = cJSON_IsTrue(gm) ? 1 : 0;
        if (s.sim.mujoco.ground_mix && s.sim.mujoco.contact_model != CBSIM_MJ_CONTACT_TIMECONST) {
            fail(&c, "'mujoco.ground_mix' needs 'mujoco.contact': 'timeconst'%s%s", "", "");
        }
        const char *integ = str(mj, "integrator", "euler");
        if (strcmp(integ, "euler") == 0) {
            s.sim.mujoco.integrator = 0;
        } else if (strcmp(integ, "implicit") == 0) {
            s.sim.mujoco.integrator = 2;
        } else {
            fail(&c, "'mujoco.integrator': '%s' is not 'euler' or 'implicit'%s", integ, "");
        }
    }
    /* ODE's stepper (docs/emulator.md "Stepper"), for cross-engine experiments */
    const cJSON *od = cJSON_GetObjectItemCaseSensitive(root, "ode");
    if (od != NULL) {
        const char *kind = str(od, "stepper", "quick");
        if (strcmp(kind, "quick") != 0 && strcmp(kind, "direct") != 0) {
            fail(&c, "'ode.stepper': '%s' is not 'quick' or 'direct'%s", kind, "");
        }
        s.sim.stepper.kind =
            strcmp(kind, "direct") == 0 ? CBSIM_STEPPER_DIRECT : CBSIM_STEPPER_QUICK;
        s.sim.stepper.iterations =
            (int)num(&c, od, "iterations", s.sim.stepper.iterations, 1, 1000);
    }
    const cJSON *ct = cJSON_GetObjectItemCaseSensitive(root, "contact");
    if (ct != NULL) { /* both engines: the sole-corner spring (docs/emulator.md "Contacts") */
        s.sim.contact.stiffness_N_m =
            num(&c, ct, "stiffness_N_m", s.sim.contact.stiffness_N_m, 1e3, 1e8);
        s.sim.contact.damping_N_s_m =
            num(&c, ct, "damping_N_s_m", s.sim.contact.damping_N_s_m, 0.0, 1e6);
    }
    s.sim.seed = (uint64_t)num(&c, root, "seed", (double)s.sim.seed, 0, 4294967295.0);

    const cJSON *posture = cJSON_GetObjectItemCaseSensitive(root, "posture");
    const cJSON *it;
    if (posture != NULL && !cJSON_IsObject(posture)) { /* a list has no joint names */
        fail(&c, "'posture': expected an object {joint: angle}%s%s", "", "");
        posture = NULL;
    }
    cJSON_ArrayForEach(it, posture)
    {
        int j = scenario_joint_index(it->string);
        if (j < 0) {
            fail(&c, "'posture': unknown joint '%s'%s", it->string, "");
            continue;
        }
        s.sim.q0_rad[j] =
            num(&c, posture, it->string, 0.0, cb_joints[j].lower_rad, cb_joints[j].upper_rad);
    }

    const cJSON *g = cJSON_GetObjectItemCaseSensitive(root, "ground");
    if (g != NULL) {
        s.sim.ground.slope_rad = num(&c, g, "slope_deg", 0.0, -15.0, 15.0) * M_PI / 180.0;
        s.sim.contact.mu = num(&c, g, "mu", s.sim.contact.mu, 0.05, 3.0);
        const cJSON *b = cJSON_GetObjectItemCaseSensitive(g, "block");
        if (b != NULL) {
            s.sim.ground.block_enabled = 1;
            vec3(&c, b, "center_m", s.sim.ground.block_center_w, 10.0);
            vec3(&c, b, "size_m", s.sim.ground.block_size_m, 10.0);
        }
        if (s.sim.ground.slope_rad != 0.0) {
            s.sim.adapt_ankles_to_slope = 1;
        }
    }

    const cJSON *sens = cJSON_GetObjectItemCaseSensitive(root, "sensors");
    if (sens != NULL) {
        s.sim.sensors.gyro_noise_rad_s = num(&c, sens, "gyro_noise_rad_s", 0.0, 0.0, 1.0);
        s.sim.sensors.acc_noise_m_s2 = num(&c, sens, "acc_noise_m_s2", 0.0, 0.0, 10.0);
        s.sim.sensors.load_cell_noise_N = num(&c, sens, "load_cell_noise_N", 0.0, 0.0, 1000.0);
        vec3(&c, sens, "gyro_bias_rad_s", s.sim.sensors.gyro_bias_rad_s, 1.0);
        vec3(&c, sens, "acc_bias_m_s2", s.sim.sensors.acc_bias_m_s2, 5.0);
    }

    /* the emulated robot differs from the firmware's model (issue 12 Monte Carlo) */
    const cJSON *me = cJSON_GetObjectItemCaseSensitive(root, "model_error");
    if (me != NULL) {
        cbsim_model_error_t *e = &s.sim.model_error;
        e->mass_scale = num(&c, me, "mass_scale", 1.0, 0.5, 2.0);
        e->inertia_scale = num(&c, me, "inertia_scale", 1.0, 0.2, 5.0);
        vec3(&c, me, "com_offset_m", e->com_offset_m, 0.2);
        e->valve_bandwidth_scale = num(&c, me, "valve_bandwidth_scale", 1.0, 0.1, 10.0);
        e->supply_Pa = num(&c, me, "supply_MPa", CB_SUPPLY_PA * 1e-6, 1.0, 40.0) * 1e6;
    }

    const cJSON *pushes = cJSON_GetObjectItemCaseSensitive(root, "pushes");
    cJSON_ArrayForEach(it, pushes)
    {
        if (s.sim.n_pushes >= CBSIM_MAX_PUSHES) {
            fail(&c, "'pushes': more than the emulator's maximum%s%s", "", "");
            break;
        }
        cbsim_push_t *p = &s.sim.pushes[s.sim.n_pushes++];
        p->link = link_of(&c, it);
        vec3(&c, it, "point_m", p->point_l, 2.0);
        vec3(&c, it, "force_N", p->force_w, 5000.0);
        p->t_start_s = num(&c, it, "t_s", 0.0, 0.0, 600.0);
        p->duration_s = num(&c, it, "duration_s", 0.1, 1e-4, 60.0);
        const char *prof = str(it, "profile", "half_sine");
        p->profile = strcmp(prof, "step") == 0 ? CBSIM_PROFILE_STEP : CBSIM_PROFILE_HALF_SINE;
    }

    const cJSON *hands = cJSON_GetObjectItemCaseSensitive(root, "hands");
    cJSON_ArrayForEach(it, hands)
    {
        if (s.sim.n_hands >= CBSIM_MAX_HANDS) {
            fail(&c, "'hands': more than the emulator's maximum%s%s", "", "");
            break;
        }
        cbsim_hand_t *h = &s.sim.hands[s.sim.n_hands++];
        h->link = link_of(&c, it);
        vec3(&c, it, "point_m", h->point_l, 2.0);
        h->center_is_relative = 1;
        vec3(&c, it, "amplitude_m", h->amplitude_w, 1.0);
        vec3(&c, it, "velocity_m_s", h->velocity_w, 1.0);
        h->freq_hz = num(&c, it, "freq_hz", 1.0, 0.0, 20.0);
        h->stiffness_N_m = num(&c, it, "stiffness_N_m", 500.0, 0.0, 1e5);
        h->damping_N_s_m = num(&c, it, "damping_N_s_m", 20.0, 0.0, 1e4);
        h->max_force_N = num(&c, it, "max_force_N", 200.0, 0.0, 5000.0);
        h->t_start_s = num(&c, it, "t_s", 0.0, 0.0, 600.0);
        h->t_stop_s = num(&c, it, "t_stop_s", 600.0, 0.0, 600.0);
        h->push_only = cJSON_IsTrue(cJSON_GetObjectItemCaseSensitive(it, "push_only"));
    }
    if (c.failed) {
        return CB_ERR_RANGE;
    }
    *out = s;
    return CB_OK;
}
