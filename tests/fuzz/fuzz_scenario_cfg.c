/**
 * @file fuzz_scenario_cfg.c
 * @brief libFuzzer: the emulator's scenario loader (hil/apps/scenario_cfg.c) over any file
 *        content. Properties: a load either fails with a terminated message and leaves *out
 *        untouched, or gives a configuration with every value inside the documented ranges
 *        (docs/scenarios.md) and every index valid.
 */
#include "fuzz_common.h"
#include "scenario_cfg.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void finite3(const double v[3], double lim, const char *what)
{
    for (int i = 0; i < 3; ++i) {
        FUZZ_CHECK(isfinite(v[i]) && fabs(v[i]) <= lim, "%s[%d] = %g", what, i, v[i]);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static scenario_cfg_t out, ref;
    char err[256];
    memset(&out, 0x6B, sizeof out);
    memcpy(&ref, &out, sizeof ref);
    memset(err, 'x', sizeof err);
    const int short_run = size > 0 && (data[size - 1] & 1u);
    const cb_status_t st =
        scenario_cfg_load(fz_as_file(data, size), short_run, &out, err, (int)sizeof err);
    if (st != CB_OK) {
        FUZZ_CHECK(st == CB_ERR_ARG || st == CB_ERR_RANGE || st == CB_ERR_IO, "status %d", st);
        FUZZ_CHECK(memchr(err, '\0', sizeof err) != NULL && err[0] != '\0', "error message");
        FUZZ_CHECK(memcmp(&out, &ref, sizeof out) == 0, "failed load wrote the config");
        return 0;
    }
    FUZZ_CHECK(memchr(out.name, '\0', sizeof out.name) != NULL, "name not terminated");
    FUZZ_CHECK(out.duration_s >= 0.01 && out.duration_s <= 600.0, "duration %g", out.duration_s);
    FUZZ_CHECK(out.record_divisor >= 1 && out.record_divisor <= 5000, "record_divisor");
    for (int i = 0; i < 4; ++i) {
        FUZZ_CHECK(isnan(out.com_gains[i]) || (out.com_gains[i] >= 0 && out.com_gains[i] <= 1e5),
                   "gain %d", i);
    }
    const cbsim_config_t *s = &out.sim;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        FUZZ_CHECK(isfinite(s->q0_rad[j]) && s->q0_rad[j] >= cb_joints[j].lower_rad &&
                       s->q0_rad[j] <= cb_joints[j].upper_rad,
                   "posture of %s", cb_joints[j].name);
    }
    FUZZ_CHECK(isfinite(s->ground.slope_rad) &&
                   fabs(s->ground.slope_rad) <= 15.0 * M_PI / 180.0 + 1e-12,
               "slope");
    FUZZ_CHECK(s->contact.mu >= 0.05 && s->contact.mu <= 3.0, "mu");
    FUZZ_CHECK(s->n_pushes >= 0 && s->n_pushes <= CBSIM_MAX_PUSHES, "n_pushes");
    for (int i = 0; i < s->n_pushes; ++i) {
        const cbsim_push_t *p = &s->pushes[i];
        FUZZ_CHECK(p->link >= 0 && p->link < CB_N_LINKS, "push %d link %d", i, p->link);
        finite3(p->point_l, 2.0, "push point");
        finite3(p->force_w, 5000.0, "push force");
        FUZZ_CHECK(p->t_start_s >= 0 && p->t_start_s <= 600 && p->duration_s >= 1e-4 &&
                       p->duration_s <= 60,
                   "push %d timing", i);
    }
    FUZZ_CHECK(s->n_hands >= 0 && s->n_hands <= CBSIM_MAX_HANDS, "n_hands");
    for (int i = 0; i < s->n_hands; ++i) {
        const cbsim_hand_t *h = &s->hands[i];
        FUZZ_CHECK(h->link >= 0 && h->link < CB_N_LINKS, "hand %d link %d", i, h->link);
        finite3(h->point_l, 2.0, "hand point");
        finite3(h->amplitude_w, 1.0, "hand amplitude");
        finite3(h->velocity_w, 1.0, "hand velocity");
        FUZZ_CHECK(h->freq_hz >= 0 && h->freq_hz <= 20 && h->max_force_N >= 0 &&
                       h->max_force_N <= 5000 && h->stiffness_N_m >= 0 && h->damping_N_s_m >= 0,
                   "hand %d", i);
    }
    finite3(s->sensors.gyro_bias_rad_s, 1.0, "gyro bias");
    finite3(s->sensors.acc_bias_m_s2, 5.0, "accelerometer bias");
    /* model error: the emulator's default, or every value inside its range */
    static cbsim_config_t def;
    cbsim_config_default(&def);
    const cbsim_model_error_t *e = &s->model_error;
    if (memcmp(e, &def.model_error, sizeof *e) != 0) {
        finite3(e->com_offset_m, 0.2, "model error CoM offset");
        FUZZ_CHECK(e->mass_scale >= 0.5 && e->mass_scale <= 2.0 && e->inertia_scale >= 0.2 &&
                       e->inertia_scale <= 5.0 && e->valve_bandwidth_scale >= 0.1 &&
                       e->valve_bandwidth_scale <= 10.0 && e->supply_Pa >= 1e6 &&
                       e->supply_Pa <= 40e6,
                   "model error");
    }
    return 0;
}
