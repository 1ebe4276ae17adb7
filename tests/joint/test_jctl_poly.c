/**
 * @file test_jctl_poly.c
 * @brief The joint image's single-precision linkage polynomials against the exact geometry
 *        (hil/hydraulics hyd_moment_arm_m / hyd_rod_length_m, itself checked against the
 *        analytic crank): moment-arm error <= 0.5 % (issue 5) everywhere in the range of
 *        motion, rod length within 0.2 mm, at most third order per segment.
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
        cmocka_unit_test(test_extrapolates_smoothly_outside_range),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
