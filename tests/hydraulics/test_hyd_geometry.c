/**
 * @file test_hyd_geometry.c
 * @brief Linkage geometry of the actuator model against the analytic planar crank:
 *        L = sqrt(a^2 + b^2 + h^2 - 2 a b cos(q + psi0)), dL/dq = a b sin(q + psi0) / L,
 *        with a, b the pin radii about the axis, h the axial offset, psi0 the pin angle in the
 *        zero posture (all computed here from the pins). Tolerance 1e-9 relative.
 */
#include "cb_test.h"
#include "cb_config.h"
#include "hyd.h"

typedef struct {
    double a, b, h, psi0;
} crank_t;

static crank_t crank_of(int j)
{
    const double *k = cb_joints[j].axis;
    const double *p = cb_actuators[j].parent_pin_m, *c = cb_actuators[j].child_pin_m;
    double pk = p[0] * k[0] + p[1] * k[1] + p[2] * k[2];
    double ck = c[0] * k[0] + c[1] * k[1] + c[2] * k[2];
    double pp[3], cp[3];
    for (int i = 0; i < 3; ++i) {
        pp[i] = p[i] - pk * k[i];
        cp[i] = c[i] - ck * k[i];
    }
    double x[3] = {pp[1] * cp[2] - pp[2] * cp[1], pp[2] * cp[0] - pp[0] * cp[2],
                   pp[0] * cp[1] - pp[1] * cp[0]};
    crank_t r;
    r.a = sqrt(pp[0] * pp[0] + pp[1] * pp[1] + pp[2] * pp[2]);
    r.b = sqrt(cp[0] * cp[0] + cp[1] * cp[1] + cp[2] * cp[2]);
    r.h = ck - pk;
    r.psi0 = atan2(x[0] * k[0] + x[1] * k[1] + x[2] * k[2],
                   pp[0] * cp[0] + pp[1] * cp[1] + pp[2] * cp[2]);
    return r;
}

static void test_moment_arm_matches_analytic_crank(void **state)
{
    (void)state;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        crank_t c = crank_of(j);
        double lo = cb_joints[j].lower_rad, hi = cb_joints[j].upper_rad;
        for (int k = 0; k <= 100; ++k) {
            double q = lo + (hi - lo) * k / 100.0;
            double psi = q + c.psi0;
            double L = sqrt(c.a * c.a + c.b * c.b + c.h * c.h - 2.0 * c.a * c.b * cos(psi));
            double r = c.a * c.b * sin(psi) / L;
            assert_rel_near(hyd_rod_length_m(j, q), L, 1e-9, 1e-12);
            assert_rel_near(hyd_moment_arm_m(j, q), r, 1e-9, 1e-12);
        }
    }
}

static void test_moment_arm_is_derivative_of_rod_length(void **state)
{
    (void)state;
    const double h = 1e-5;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        double lo = cb_joints[j].lower_rad, hi = cb_joints[j].upper_rad;
        for (int k = 0; k <= 20; ++k) {
            double q = lo + (hi - lo) * k / 20.0;
            double fd = (hyd_rod_length_m(j, q + h) - hyd_rod_length_m(j, q - h)) / (2.0 * h);
            assert_rel_near(hyd_moment_arm_m(j, q), fd, 1e-8, 1e-9);
        }
    }
}

static void test_instance_geometry_and_torque_mapping(void **state)
{
    (void)state;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        hyd_params_t p;
        assert_int_equal(hyd_params_default(j, &p), CB_OK);
        double lo = cb_joints[j].lower_rad, hi = cb_joints[j].upper_rad;
        /* piston stays inside the stroke over the range of motion, with margin at both ends */
        double x_lo = hyd_params_rod_length_m(&p, lo) - p.len_retracted_m;
        double x_hi = hyd_params_rod_length_m(&p, hi) - p.len_retracted_m;
        assert_true(fmin(x_lo, x_hi) > 0.004 && fmax(x_lo, x_hi) < p.stroke_m - 0.004);
        /* torque = moment arm * rod force in the step output */
        hyd_actuator_t a;
        hyd_output_t o;
        assert_int_equal(hyd_init(&a, j, &p), CB_OK);
        double q = lo + 0.3 * (hi - lo);
        assert_int_equal(hyd_set_pressures(&a, 12e6, 6e6), CB_OK);
        assert_int_equal(hyd_step(&a, CB_JOINT_DT_S, 0.0, q, 0.0, &o), CB_OK);
        assert_rel_near(o.moment_arm_m, hyd_moment_arm_m(j, q), 1e-12, 1e-12);
        assert_rel_near(o.tau_Nm, o.moment_arm_m * o.rod_force_N, 1e-12, 1e-9);
        assert_rel_near(o.hyd_force_N, o.p_a_Pa * p.area_a_m2 - o.p_b_Pa * p.area_b_m2, 1e-12,
                        1e-9);
        /* one-to-one: the moment arm keeps its sign over the range */
        for (int k = 0; k <= 50; ++k) {
            assert_true(hyd_moment_arm_m(j, lo + (hi - lo) * k / 50.0) > 1e-3);
        }
    }
}

/* Force-sensor gain g(q) = F_sensor / F_rod (paper §IV-A L2/L3) by an independent route: a
 * load pin reads the cylinder force along its axis n, and the cylinder force is along the rod,
 * so g = u . n is the rate of change of the rod length when the pivot it sits in moves along n:
 * a central difference of hyd_params_rod_length_m with a displaced pin (base pin moved by -n,
 * or rod-end pin moved by +n in the child frame). */
static void test_sensor_gain_is_rod_length_sensitivity_to_the_pin(void **state)
{
    (void)state;
    int n_pins = 0;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        hyd_params_t p;
        assert_int_equal(hyd_params_default(j, &p), CB_OK);
        double lo = cb_joints[j].lower_rad, hi = cb_joints[j].upper_rad, gmax = 0.0;
        for (int k = 0; k <= 40; ++k) {
            double q = lo + (hi - lo) * k / 40.0;
            double g = hyd_sensor_gain(j, q);
            assert_rel_near(hyd_params_sensor_gain(&p, q), g, 1e-15, 0.0);
            if (p.sensor == CB_SENSOR_ROD_LOAD_CELL) {
                assert_true(g == 1.0);
                continue;
            }
            const double h = 1e-6;
            hyd_params_t pp = p, pm = p;
            double *xp = p.sensor == CB_SENSOR_BASE_LOAD_PIN ? pp.parent_pin_m : pp.child_pin_m;
            double *xm = p.sensor == CB_SENSOR_BASE_LOAD_PIN ? pm.parent_pin_m : pm.child_pin_m;
            double sgn = p.sensor == CB_SENSOR_BASE_LOAD_PIN ? -1.0 : 1.0;
            for (int i = 0; i < 3; ++i) {
                xp[i] += sgn * h * p.sensor_axis[i];
                xm[i] -= sgn * h * p.sensor_axis[i];
            }
            double fd =
                (hyd_params_rod_length_m(&pp, q) - hyd_params_rod_length_m(&pm, q)) / (2.0 * h);
            assert_rel_near(g, fd, 1e-8, 1e-10);
            assert_true(g >= 0.1 && g <= 1.0 + 1e-12);
            gmax = fmax(gmax, g);
        }
        if (p.sensor != CB_SENSOR_ROD_LOAD_CELL) {
            ++n_pins;
            assert_true(gmax > 0.999); /* axis inside the rod's swing */
            /* the step output reads the rod force through g at the step's angle */
            hyd_actuator_t a;
            hyd_output_t o;
            double q = lo + 0.8 * (hi - lo);
            assert_int_equal(hyd_init(&a, j, &p), CB_OK);
            assert_int_equal(hyd_set_pressures(&a, 12e6, 6e6), CB_OK);
            assert_int_equal(hyd_step(&a, CB_JOINT_DT_S, 0.0, q, 0.0, &o), CB_OK);
            assert_rel_near(o.sensor_force_N, hyd_sensor_gain(j, q) * o.rod_force_N, 1e-12, 1e-9);
            assert_true(fabs(o.sensor_force_N) < 0.99 * fabs(o.rod_force_N));
            /* a pin whose axis is across the rod cannot be inverted (L3): refused */
            hyd_params_t bad = p;
            bad.sensor_axis[0] = p.sensor_axis[2];
            bad.sensor_axis[2] = -p.sensor_axis[0];
            assert_int_equal(hyd_init(&a, j, &bad), CB_ERR_RANGE);
            bad = p;
            bad.sensor_axis[0] *= 2.0; /* not a unit vector */
            assert_int_equal(hyd_init(&a, j, &bad), CB_ERR_RANGE);
        }
    }
    print_message("%d joints with a non-collocated load pin\n", n_pins);
    assert_true(n_pins >= 6);
}

static void test_bad_arguments(void **state)
{
    (void)state;
    hyd_actuator_t a;
    hyd_output_t o;
    hyd_params_t p;
    assert_int_equal(hyd_init(&a, -1, NULL), CB_ERR_ARG);
    assert_int_equal(hyd_init(&a, CB_N_JOINTS, NULL), CB_ERR_ARG);
    assert_int_equal(hyd_params_default(0, &p), CB_OK);
    p.area_b_m2 = 2.0 * p.area_a_m2;
    assert_int_equal(hyd_init(&a, 0, &p), CB_ERR_RANGE);
    assert_int_equal(hyd_init(&a, 0, NULL), CB_OK);
    assert_int_equal(hyd_step(&a, CB_JOINT_DT_S, NAN, 0.0, 0.0, &o), CB_ERR_NAN);
    assert_int_equal(hyd_step(&a, 0.0, 0.0, 0.0, 0.0, &o), CB_ERR_RANGE);
    assert_int_equal(hyd_step(NULL, CB_JOINT_DT_S, 0.0, 0.0, 0.0, &o), CB_ERR_ARG);
    assert_true(isnan(hyd_moment_arm_m(99, 0.0)));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_moment_arm_matches_analytic_crank),
        cmocka_unit_test(test_moment_arm_is_derivative_of_rod_length),
        cmocka_unit_test(test_instance_geometry_and_torque_mapping),
        cmocka_unit_test(test_sensor_gain_is_rod_length_sensitivity_to_the_pin),
        cmocka_unit_test(test_bad_arguments),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
