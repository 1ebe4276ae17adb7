/**
 * @file test_jctl_poly.c
 * @brief The joint image's single-precision linkage polynomials against the exact geometry
 *        (hil/hydraulics hyd_moment_arm_m / hyd_rod_length_m, itself checked against the
 *        analytic crank): moment-arm error <= 0.5 % (issue 5) everywhere in the range of
 *        motion, rod length within 0.2 mm, at most third order per segment; the L2 / L3
 *        force-sensor maps g(q), h(q) within 0.5 % of the exact sensor gain.
 */
#include "cb_test.h"
#include "hyd.h"
#include "jctl_linkage.h"

static void test_moment_arm_within_half_percent(void **state)
{
    (void)state;
    double worst = 0;
    int worst_j = -1;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        const cb_linkage_poly_t *lp = &cb_linkage_poly[j];
        assert_true(lp->n_seg >= 1 && lp->n_seg <= CB_LINKAGE_MAX_SEG);
        double lo = cb_joints[j].lower_rad, hi = cb_joints[j].upper_rad;
        for (int k = 0; k <= 3000; ++k) {
            double q = lo + (hi - lo) * k / 3000.0;
            float len, arm;
            jlink_eval(lp, (float)q, &len, &arm);
            double r = hyd_moment_arm_m(j, q);
            double e = fabs((double)arm - r) / fabs(r);
            if (e > worst) {
                worst = e;
                worst_j = j;
            }
            assert_near(len, hyd_rod_length_m(j, q), 2e-4);
            assert_near(jlink_moment_arm_m(lp, (float)q), arm, 0.0);
            assert_near(jlink_rod_length_m(lp, (float)q), len, 0.0);
        }
    }
    print_message("worst moment-arm error %.4f %% (%s)\n", 100 * worst, cb_joints[worst_j].name);
    assert_true(worst <= 0.005);
}

/* L2 g(q) and L3 h(q) tables (float) against the exact sensor gain of the model (cbhyd,
 * double, itself checked against a pin-displacement finite difference in test_hyd_geometry):
 * relative error <= 0.5 % over the range, g h = 1 to the same tolerance, identity exactly for
 * the in-line rod load cells; worst errors printed (the fit report lists them per joint). */
static void test_sensor_maps_within_half_percent(void **state)
{
    (void)state;
    double worst_g = 0, worst_h = 0;
    int wj_g = 0, wj_h = 0;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        const cb_linkage_poly_t *lp = &cb_linkage_poly[j];
        assert_int_equal(cb_joint_hw[j].sensor, cb_actuators[j].sensor);
        double lo = cb_joints[j].lower_rad, hi = cb_joints[j].upper_rad;
        for (int k = 0; k <= 3000; ++k) {
            double q = lo + (hi - lo) * k / 3000.0;
            float len, arm, g, h;
            jlink_eval_all(lp, (float)q, &len, &arm, &g, &h);
            assert_true(g == jlink_sensor_gain(lp, (float)q) &&
                        h == jlink_sensor_inv(lp, (float)q));
            double ge = hyd_sensor_gain(j, q);
            if (cb_actuators[j].sensor == CB_SENSOR_ROD_LOAD_CELL) {
                assert_true(g == 1.0f && h == 1.0f);
                continue;
            }
            double eg = fabs(g / ge - 1.0), eh = fabs(h * ge - 1.0);
            if (eg > worst_g) {
                worst_g = eg;
                wj_g = j;
            }
            if (eh > worst_h) {
                worst_h = eh;
                wj_h = j;
            }
        }
    }
    print_message("worst L2 gain error %.4f %% (%s), L3 inverse error %.4f %% (%s)\n",
                  100 * worst_g, cb_joints[wj_g].name, 100 * worst_h, cb_joints[wj_h].name);
    assert_true(worst_g <= 0.005 && worst_h <= 0.005);
}

static void test_extrapolates_smoothly_outside_range(void **state)
{
    (void)state;
    /* slightly outside the limits the end segments extrapolate (no jump, no garbage) */
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        const cb_linkage_poly_t *lp = &cb_linkage_poly[j];
        double lo = cb_joints[j].lower_rad, hi = cb_joints[j].upper_rad;
        for (int s = -1; s <= 1; s += 2) {
            double q = s < 0 ? lo - 0.02 : hi + 0.02;
            double r = hyd_moment_arm_m(j, q);
            assert_rel_near(jlink_moment_arm_m(lp, (float)q), r, 0.02, 0);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_moment_arm_within_half_percent),
        cmocka_unit_test(test_sensor_maps_within_half_percent),
        cmocka_unit_test(test_extrapolates_smoothly_outside_range),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
