/* Model tables: the numbers DESIGN.md §4 and the paper give for CB, checked on the
 * generated firmware tables. Tolerances: exact sums to 1e-9, dimensions to 1e-12. */
#include <string.h>

#include "cb_test.h"

#include "cb_model.h"

static void test_total_mass_is_cb(void **state)
{
    (void)state;
    double m = 0.0;
    for (int i = 0; i < CB_N_LINKS; ++i) {
        assert_true(cb_links[i].mass_kg > 0.0);
        m += cb_links[i].mass_kg;
    }
    assert_near(m, CB_TOTAL_MASS_KG, 1e-9);
    assert_near(m, 93.7, 0.1);
}

static int count_prefix(const char *prefix)
{
    int n = 0;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        n += strncmp(cb_joints[j].name, prefix, strlen(prefix)) == 0;
    }
    return n;
}

static void test_joint_groups(void **state)
{
    (void)state;
    assert_int_equal(CB_N_JOINTS, 34);
    /* each leg 7, each arm 7, torso 3, neck 3 */
    assert_int_equal(count_prefix("r_hip") + count_prefix("r_knee") + count_prefix("r_ankle"), 7);
    assert_int_equal(count_prefix("l_hip") + count_prefix("l_knee") + count_prefix("l_ankle"), 7);
    assert_int_equal(count_prefix("r_shoulder") + count_prefix("r_elbow") + count_prefix("r_wrist"),
                     7);
    assert_int_equal(count_prefix("l_shoulder") + count_prefix("l_elbow") + count_prefix("l_wrist"),
                     7);
    assert_int_equal(count_prefix("torso"), 3);
    assert_int_equal(count_prefix("neck"), 3);
}

static void test_tree_is_topological(void **state)
{
    (void)state;
    assert_int_equal(cb_links[0].parent_joint, -1);
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        assert_int_equal(cb_joints[j].child_link, j + 1);
        assert_true(cb_joints[j].parent_link < cb_joints[j].child_link);
        assert_int_equal(cb_links[j + 1].parent_joint, j);
        const double *a = cb_joints[j].axis;
        assert_near(a[0] * a[0] + a[1] * a[1] + a[2] * a[2], 1.0, 1e-12);
        assert_true(cb_joints[j].lower_rad < cb_joints[j].upper_rad);
    }
}

static void base_heights(double *hip_z, double *sole_z)
{
    /* zero posture: link frames parallel to the base, positions add up */
    double z[CB_N_LINKS] = {0.0};
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        z[cb_joints[j].child_link] = z[cb_joints[j].parent_link] + cb_joints[j].origin_m[2];
    }
    *hip_z = z[cb_joints[CB_J_R_HIP_FLEX].child_link];
    *sole_z = z[CB_L_R_FOOT] + cb_contacts[0].pos_m[2];
}

static void test_hip_height(void **state)
{
    (void)state;
    double hip_z, sole_z;
    base_heights(&hip_z, &sole_z);
    assert_near(hip_z - sole_z, 0.82, 0.01);
    assert_near(CB_ZERO_BASE_HEIGHT_M, -sole_z, 1e-12);
}

static void test_soles_and_contacts(void **state)
{
    (void)state;
    assert_int_equal(CB_N_SOLES, 2);
    assert_int_equal(CB_N_CONTACTS, 8);
    for (int s = 0; s < CB_N_SOLES; ++s) {
        assert_near(cb_soles[s].size_m[0], 0.27, 1e-12);
        assert_near(cb_soles[s].size_m[1], 0.12, 1e-12);
        assert_near(cb_soles[s].size_m[2], 0.02, 1e-12);
    }
    /* each contact is a bottom corner of its foot's sole box */
    for (int c = 0; c < CB_N_CONTACTS; ++c) {
        const cb_sole_desc_t *sole = NULL;
        for (int s = 0; s < CB_N_SOLES; ++s) {
            if (cb_soles[s].link == cb_contacts[c].link) {
                sole = &cb_soles[s];
            }
        }
        assert_non_null(sole);
        for (int k = 0; k < 2; ++k) {
            assert_near(fabs(cb_contacts[c].pos_m[k] - sole->center_m[k]), 0.5 * sole->size_m[k],
                        1e-12);
        }
        assert_near(cb_contacts[c].pos_m[2], sole->center_m[2] - 0.5 * sole->size_m[2], 1e-12);
    }
    /* paper Fig. 4(a): S1..S4 right sole (S1,S2 fore), S5..S8 left sole (S5,S6 fore) */
    for (int c = 0; c < 8; ++c) {
        assert_int_equal(cb_contacts[c].link, c < 4 ? CB_L_R_FOOT : CB_L_L_FOOT);
        assert_true((cb_contacts[c].pos_m[0] > 0.0) == ((c % 4) < 2));
    }
}

static void test_linkages_one_to_one(void **state)
{
    (void)state;
    /* rod length must be strictly monotonic over the range of motion */
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        const cb_actuator_desc_t *a = &cb_actuators[j];
        assert_int_equal(a->joint, j);
        const double *ax = cb_joints[j].axis;
        double prev = 0.0, sign = 0.0;
        for (int k = 0; k <= 100; ++k) {
            double q = cb_joints[j].lower_rad +
                       (cb_joints[j].upper_rad - cb_joints[j].lower_rad) * k / 100.0;
            const double *b = a->child_pin_m;
            /* Rodrigues rotation of the child pin about the axis */
            double cq = cos(q), sq = sin(q);
            double d = ax[0] * b[0] + ax[1] * b[1] + ax[2] * b[2];
            double cr[3] = {ax[1] * b[2] - ax[2] * b[1], ax[2] * b[0] - ax[0] * b[2],
                            ax[0] * b[1] - ax[1] * b[0]};
            double l2 = 0.0;
            for (int i = 0; i < 3; ++i) {
                double r = b[i] * cq + cr[i] * sq + ax[i] * d * (1 - cq) - a->parent_pin_m[i];
                l2 += r * r;
            }
            double len = sqrt(l2);
            if (k > 0) {
                double s = len > prev ? 1.0 : -1.0;
                if (k > 1) {
                    assert_true(s == sign);
                }
                sign = s;
            }
            prev = len;
        }
        assert_true(a->stroke_m > 0.0 && a->bore_m > a->rod_m);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_total_mass_is_cb),    cmocka_unit_test(test_joint_groups),
        cmocka_unit_test(test_tree_is_topological), cmocka_unit_test(test_hip_height),
        cmocka_unit_test(test_soles_and_contacts),  cmocka_unit_test(test_linkages_one_to_one),
    };
    return cmocka_run_group_tests_name("model_tables", tests, NULL, NULL);
}
