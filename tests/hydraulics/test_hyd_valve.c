/**
 * @file test_hyd_valve.c
 * @brief Servo-valve model: measured spool bandwidth (phase -90 deg and -3 dB frequencies from
 *        simulated sine responses through hyd_step at 5 kHz) against the 2nd-order parameters
 *        (within 10 %), step response against the analytic 2nd-order step, saturation, the
 *        orifice law at rated conditions and the null leakage.
 */
#include "cb_test.h"
#include "cb_config.h"
#include "hyd.h"

#define DT CB_JOINT_DT_S

/* gain and phase (rad) of spool / (i / i_rated) at f_hz, by correlation over whole periods */
static void spool_response(int joint, double f_hz, double *gain, double *phase)
{
    hyd_actuator_t a;
    hyd_output_t o;
    assert_int_equal(hyd_init(&a, joint, NULL), CB_OK);
    const double amp = 0.05, w = 2.0 * M_PI * f_hz;
    const double i_r = a.p.rated_current_A;
    int settle = (int)ceil(0.05 / DT), n = (int)lround(ceil(8.0 / f_hz / DT));
    double sc = 0, ss = 0, t = 0;
    for (int k = 0; k < settle + n; ++k) {
        /* the current is held over [t, t + DT]: evaluate the sine at mid-step (ZOH centring) */
        double u = amp * sin(w * (t + 0.5 * DT));
        assert_int_equal(hyd_step(&a, DT, u * i_r, 0.0, 0.0, &o), CB_OK);
        t += DT;
        if (k >= settle) {
            sc += o.spool * cos(w * t);
            ss += o.spool * sin(w * t);
        }
        hyd_set_pressures(&a, 10e6, 10e6); /* keep the chambers away from the rails */
    }
    /* spool = G sin(wt + phi): ss ~ n G cos(phi) / 2, sc ~ n G sin(phi) / 2 */
    *gain = 2.0 * sqrt(sc * sc + ss * ss) / n / amp;
    *phase = atan2(sc, ss);
}

static double find_freq(int joint, int use_phase)
{
    double lo = 10.0, hi = 600.0;
    for (int it = 0; it < 30; ++it) {
        double mid = sqrt(lo * hi), g, ph;
        spool_response(joint, mid, &g, &ph);
        int below = use_phase ? (ph > -M_PI / 2) : (g > 1.0 / sqrt(2.0));
        if (below) {
            lo = mid;
        } else {
            hi = mid;
        }
        if (hi / lo < 1.002) {
            break;
        }
    }
    return sqrt(lo * hi);
}

static void test_spool_bandwidth_matches_parameters(void **state)
{
    (void)state;
    const int joints[] = {CB_J_R_KNEE, CB_J_R_WRIST_FLEX}; /* one per valve type */
    for (size_t k = 0; k < sizeof joints / sizeof joints[0]; ++k) {
        int j = joints[k];
        const cb_valve_desc_t *v = &cb_valves[cb_actuators[j].valve];
        double z = v->damping;
        double f90 = find_freq(j, 1), f3 = find_freq(j, 0);
        /* 2nd order: phase -90 deg at fn; |H| = 1/sqrt 2 at fn sqrt(1 - 2z^2 + sqrt(4z^4 - 4z^2 +
         * 2)) */
        double f3_ref =
            v->bandwidth_hz * sqrt(1.0 - 2 * z * z + sqrt(4 * z * z * z * z - 4 * z * z + 2));
        print_message(
            "valve %s: -90 deg at %.1f Hz (param %.1f), -3 dB at %.1f Hz (2nd order %.1f)\n",
            v->name, f90, v->bandwidth_hz, f3, f3_ref);
        assert_rel_near(f90, v->bandwidth_hz, 0.10, 0.0);
        assert_rel_near(f3, f3_ref, 0.10, 0.0);
    }
}

static void test_spool_step_is_second_order(void **state)
{
    (void)state;
    hyd_actuator_t a;
    hyd_output_t o;
    int j = CB_J_R_KNEE;
    assert_int_equal(hyd_init(&a, j, NULL), CB_OK);
    double wn = 2 * M_PI * a.p.spool_bandwidth_hz, z = a.p.spool_damping;
    double wd = wn * sqrt(1 - z * z), u = 0.2;
    for (int k = 1; k <= 100; ++k) {
        assert_int_equal(hyd_step(&a, DT, u * a.p.rated_current_A, 0.3, 0.0, &o), CB_OK);
        double t = k * DT;
        double ref = u * (1 - exp(-z * wn * t) * (cos(wd * t) + z / sqrt(1 - z * z) * sin(wd * t)));
        assert_near(o.spool, ref, 0.01 * u);
    }
}

static void test_spool_saturates(void **state)
{
    (void)state;
    hyd_actuator_t a;
    hyd_output_t o;
    assert_int_equal(hyd_init(&a, 0, NULL), CB_OK);
    for (int k = 0; k < 200; ++k) {
        hyd_step(&a, DT, -3.0 * a.p.rated_current_A, 0.0, 0.0, &o);
        assert_true(o.spool >= -a.p.spool_max);
    }
    assert_near(o.spool, -a.p.spool_max, 1e-12);
}

static void test_orifice_law_and_leakage(void **state)
{
    (void)state;
    hyd_actuator_t a;
    hyd_output_t o;
    int j = CB_J_R_ANKLE_FLEX;
    assert_int_equal(hyd_init(&a, j, NULL), CB_OK);
    const hyd_params_t *p = &a.p;
    /* null: spool centred, flows are the land leakage c_l (ps - p) - c_l (p - pt) */
    double pa = 15e6, pb = 4e6;
    hyd_set_pressures(&a, pa, pb);
    hyd_step(&a, 1e-9, 0.0, 0.0, 0.0, &o);
    double cl = p->leakage_m3_s_Pa;
    assert_rel_near(o.flow_a_m3_s, cl * (p->supply_Pa - o.p_a_Pa) - cl * (o.p_a_Pa - p->tank_Pa),
                    1e-6, 0);
    assert_rel_near(o.flow_b_m3_s, cl * (p->supply_Pa - o.p_b_Pa) - cl * (o.p_b_Pa - p->tank_Pa),
                    1e-6, 0);
    /* fully open at rated conditions: rated_dp split over two lands gives rated flow */
    for (int k = 0; k < 100; ++k) {
        hyd_step(&a, DT, p->rated_current_A, 0.0, 0.0, &o); /* open the spool */
    }
    assert_near(o.spool, 1.0, 1e-6);
    double half = 0.5 * p->rated_dp_Pa;
    hyd_set_pressures(&a, p->supply_Pa - half, p->tank_Pa + half);
    hyd_step(&a, 1e-9, p->rated_current_A, 0.0, 0.0, &o);
    double leak_a = cl * (p->supply_Pa - o.p_a_Pa) - cl * (o.p_a_Pa - p->tank_Pa);
    assert_rel_near(o.flow_a_m3_s - leak_a, p->rated_flow_m3_s, 1e-3, 0);
    assert_rel_near(
        -(o.flow_b_m3_s - (cl * (p->supply_Pa - o.p_b_Pa) - cl * (o.p_b_Pa - p->tank_Pa))),
        p->rated_flow_m3_s, 1e-3, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_spool_bandwidth_matches_parameters),
        cmocka_unit_test(test_spool_step_is_second_order),
        cmocka_unit_test(test_spool_saturates),
        cmocka_unit_test(test_orifice_law_and_leakage),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
