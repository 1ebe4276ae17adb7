/* The emulator's sensor and hydraulic faults (hil/sim/sim_faults.h, hil/sim/cbsim.h):
 * sensor faults on a synthetic wiring sample against their definition (held values, binomial
 * spike counts, exact offsets and clips); hydraulic faults in the actuator model against
 * physics: no chamber pressure above the supply, a stuck spool does not move, the steady
 * spool of a null-shifted valve, the leakage time constant scaling with leak_scale. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cb_test.h"
#include "cbsim.h"
#include "cbsim_hyd.h"
#include "sim_faults.h"

static void plan_of(cb_fault_plan_t *p, const char *faults)
{
    char json[2048], err[200] = "";
    snprintf(json, sizeof json, "{\"seed\": 3, \"faults\": %s}", faults);
    assert_int_equal(cb_fault_plan_parse(p, json, err, sizeof err), CB_OK);
}

typedef struct {
    cb_wire_joint_sensor_t j[CB_N_JOINTS];
    double g[3], a[3];
} wire_t;

static void wire_at(wire_t *w, uint64_t k)
{
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        w->j[j].encoder_counts = (int32_t)(1000 + 3 * (int64_t)k + j);
        w->j[j].rod_force_N = 100.0 * j - 2000.0 + 0.5 * (double)k;
        w->j[j].p_a_Pa = w->j[j].p_b_Pa = 1e6;
    }
    for (int i = 0; i < 3; ++i) {
        w->g[i] = 0.01 * (i + 1) + 1e-4 * (double)k;
        w->a[i] = (i == 2 ? 9.81 : 0.0) + 3.0 * sin(1e-3 * (double)k + i);
    }
}

#define T(k) ((int64_t)(k)*CB_JOINT_PERIOD_US)

static void test_sensor_faults(void **st)
{
    (void)st;
    static cb_fault_plan_t plan;
    /* ticks 1000..1999 (0.2 s .. 0.4 s) */
    plan_of(
        &plan,
        "["
        "{\"kind\": \"encoder_stuck\", \"t_s\": 0.2, \"dur_s\": 0.2, \"joint\": \"r_knee\"},"
        "{\"kind\": \"encoder_spike\", \"t_s\": 0.2, \"dur_s\": 0.2, \"joint\": \"l_knee\","
        " \"amp_deg\": 5, \"rate\": 0.1},"
        "{\"kind\": \"loadcell_saturate\", \"t_s\": 0.2, \"dur_s\": 0.2, \"joint\": "
        "\"r_hip_flex\", \"limit_N\": 50},"
        "{\"kind\": \"loadcell_offset\", \"t_s\": 0.2, \"dur_s\": 0.2, \"joint\": "
        "\"l_hip_flex\", \"offset_N\": -250},"
        "{\"kind\": \"loadcell_nan\", \"t_s\": 0.2, \"dur_s\": 0.2, \"joint\": \"r_ankle_flex\"},"
        "{\"kind\": \"gyro_bias\", \"t_s\": 0.2, \"dur_s\": 0.2, \"axis\": \"y\", "
        "\"bias_deg_s\": 2},"
        "{\"kind\": \"accel_saturate\", \"t_s\": 0.2, \"dur_s\": 0.2, \"limit_m_s2\": 1.5}]");
    static sim_faults_t sf;
    sim_faults_init(&sf, &plan);
    assert_true(sf.has_sensor && !sf.has_hyd);
    const int rk = CB_J_R_KNEE, lk = CB_J_L_KNEE, rh = CB_J_R_HIP_FLEX, lh = CB_J_L_HIP_FLEX,
              ra = CB_J_R_ANKLE_FLEX;
    const int32_t spike = (int32_t)lround(5.0 / 360.0 * CB_LS_ENCODER_COUNTS_PER_REV);
    int spikes = 0;
    for (uint64_t k = 0; k < 3000; ++k) {
        wire_t w, ref;
        wire_at(&w, k);
        ref = w;
        sim_faults_sensors(&sf, T(k), k, w.j, w.g, w.a);
        const int in = k >= 1000 && k < 2000;
        for (int j = 0; j < CB_N_JOINTS; ++j) {
            if (!in || (j != rk && j != lk && j != rh && j != lh && j != ra)) {
                assert_int_equal(w.j[j].encoder_counts, ref.j[j].encoder_counts);
                assert_true(w.j[j].rod_force_N == ref.j[j].rod_force_N);
            }
        }
        if (in) {
            assert_int_equal(w.j[rk].encoder_counts, 1000 + 3 * 1000 + rk); /* held at t_s */
            const int32_t d = w.j[lk].encoder_counts - ref.j[lk].encoder_counts;
            assert_true(d == 0 || d == spike || d == -spike);
            spikes += d != 0;
            assert_true(w.j[rh].rod_force_N == fmax(-50.0, fmin(50.0, ref.j[rh].rod_force_N)));
            assert_near(w.j[lh].rod_force_N, ref.j[lh].rod_force_N - 250.0, 1e-9);
            assert_true(isnan(w.j[ra].rod_force_N));
            assert_near(w.g[1], ref.g[1] + 2.0 * M_PI / 180.0, 1e-12);
            assert_true(w.g[0] == ref.g[0] && w.g[2] == ref.g[2]);
            for (int i = 0; i < 3; ++i) {
                assert_true(fabs(w.a[i]) <= 1.5);
                assert_true(w.a[i] == ref.a[i] || fabs(w.a[i]) == 1.5);
            }
        } else {
            assert_true(memcmp(w.g, ref.g, sizeof w.g) == 0 && memcmp(w.a, ref.a, sizeof w.a) == 0);
        }
    }
    /* Binomial(1000, 0.1): 100 +- 9.5 */
    assert_true(fabs(spikes - 100.0) <= 4.5 * sqrt(1000 * 0.1 * 0.9));
    assert_int_equal(sf.injected[CB_FAULT_ENCODER_SPIKE], spikes);
    assert_int_equal(sf.injected[CB_FAULT_ENCODER_STUCK], 1000);
}

static void test_imu_dropout(void **st)
{
    (void)st;
    for (int nan = 0; nan < 2; ++nan) {
        static cb_fault_plan_t plan;
        char buf[256];
        snprintf(buf, sizeof buf,
                 "[{\"kind\": \"imu_dropout\", \"t_s\": 0.1, \"dur_s\": 0.05, \"nan\": %d}]", nan);
        plan_of(&plan, buf);
        static sim_faults_t sf;
        sim_faults_init(&sf, &plan);
        for (uint64_t k = 0; k < 1000; ++k) {
            wire_t w, ref;
            wire_at(&w, k);
            ref = w;
            sim_faults_sensors(&sf, T(k), k, w.j, w.g, w.a);
            if (k >= 500 && k < 750) {
                for (int i = 0; i < 3; ++i) {
                    /* frozen at the last sample before t_s (tick 499), or NaN */
                    wire_t before;
                    wire_at(&before, 499);
                    assert_true(nan ? isnan(w.g[i]) && isnan(w.a[i])
                                    : w.g[i] == before.g[i] && w.a[i] == before.a[i]);
                }
            } else {
                assert_true(memcmp(&w, &ref, sizeof w) == 0);
            }
        }
    }
}

/* ---- hydraulics (the actuator adapter cbsim uses) ---- */

static cbsim_hydbank_t *bank(void)
{
    double q[CB_N_JOINTS] = {0};
    q[CB_J_R_KNEE] = 0.5;
    cbsim_hydbank_t *b = cbsim_hyd_create(q);
    assert_non_null(b);
    return b;
}

static void test_supply_drop_bounds_pressure(void **st)
{
    (void)st;
    cbsim_hydbank_t *b = bank();
    const int j = CB_J_R_KNEE;
    cbsim_hyd_out_t o;
    /* blocked rod, valve open towards A: p_a rises to the supply, never above */
    for (int k = 0; k < 5000; ++k) {
        cbsim_hyd_step(b, j, CB_JOINT_DT_S, 0.5 * 0.01, 0.5, 0.0, &o);
    }
    const double p21 = o.p_a_Pa;
    assert_true(p21 > 0.9 * 21e6 && p21 <= 21e6 + 1.0);
    assert_int_equal(cbsim_hyd_set_fault(b, j, 10e6, 0.0, 0, 1.0), 0);
    double pmax = 0.0;
    for (int k = 0; k < 5000; ++k) {
        cbsim_hyd_step(b, j, CB_JOINT_DT_S, 0.5 * 0.01, 0.5, 0.0, &o);
        pmax = k > 2500 ? fmax(pmax, o.p_a_Pa) : pmax;
    }
    /* the chamber bleeds through the valve to the lowered supply: at most 10 MPa */
    assert_true(pmax <= 10e6 + 1.0 && pmax > 0.9 * 10e6);
    cbsim_hyd_free(b);
}

static void test_valve_stuck_and_null_shift(void **st)
{
    (void)st;
    cbsim_hydbank_t *b = bank();
    const int j = CB_J_R_HIP_FLEX;
    cbsim_hyd_out_t o;
    /* null shift 0.1: zero command, the spool settles where a command of 0.1 of the rated
     * current puts it (the spool's steady state is the normalised current) */
    assert_int_equal(cbsim_hyd_set_fault(b, j, 21e6, 0.1, 0, 1.0), 0);
    for (int k = 0; k < 5000; ++k) {
        cbsim_hyd_step(b, j, CB_JOINT_DT_S, 0.0, 0.0, 0.0, &o);
    }
    assert_near(o.spool, 0.1, 1e-6);
    /* stuck: the spool does not move, whatever the command */
    assert_int_equal(cbsim_hyd_set_fault(b, j, 21e6, 0.0, 1, 1.0), 0);
    const double x = o.spool;
    for (int k = 0; k < 500; ++k) {
        cbsim_hyd_step(b, j, CB_JOINT_DT_S, k % 2 ? 0.05 : -0.05, 0.0, 0.0, &o);
        assert_true(o.spool == x);
    }
    /* free again: it follows the command */
    assert_int_equal(cbsim_hyd_set_fault(b, j, 21e6, 0.0, 0, 1.0), 0);
    for (int k = 0; k < 5000; ++k) {
        cbsim_hyd_step(b, j, CB_JOINT_DT_S, 0.0, 0.0, 0.0, &o);
    }
    assert_near(o.spool, 0.0, 1e-6);
    cbsim_hyd_free(b);
}

/* log of (p_a - mid) decay over n steps of a blocked actuator with the spool stuck at null:
 * only the valve's internal leakage moves oil, dp_a/dt = -(beta / V_a) 2 c_l (p_a - mid) */
static double leak_decay(double scale, int n)
{
    cbsim_hydbank_t *b = bank();
    const int j = CB_J_R_KNEE;
    cbsim_hyd_out_t o;
    assert_int_equal(cbsim_hyd_set_fault(b, j, 21e6, 0.0, 1, scale), 0);
    cbsim_hyd_step(b, j, CB_JOINT_DT_S, 0.0, 0.5, 0.0, &o);
    const double mid = 0.5 * (21e6 + CB_TANK_PA), e0 = o.p_a_Pa - mid;
    for (int k = 0; k < n; ++k) {
        cbsim_hyd_step(b, j, CB_JOINT_DT_S, 0.0, 0.5, 0.0, &o);
    }
    assert_true(o.spool == 0.0);
    cbsim_hyd_free(b);
    return log((o.p_a_Pa - mid) / e0);
}

static void test_leakage_scales_time_constant(void **st)
{
    (void)st;
    const double d1 = leak_decay(1.0, 2000), d10 = leak_decay(10.0, 2000);
    assert_true(d1 < 0.0 && d10 < d1);
    /* the rate is linear in the leakage conductance (backward Euler: to within h k c_l) */
    assert_rel_near(d10 / d1, 10.0, 0.02, 0.0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sensor_faults),
        cmocka_unit_test(test_imu_dropout),
        cmocka_unit_test(test_supply_drop_bounds_pressure),
        cmocka_unit_test(test_valve_stuck_and_null_shift),
        cmocka_unit_test(test_leakage_scales_time_constant),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
