/* cbsim with the hydraulic actuators (cbhyd): the load-cell path in torque mode against an
 * independent linkage geometry (rod length from the actuator pins of cb_model.h, derivative by
 * central differences), and the valve path end to end (hung robot held by the valve-current
 * stand-in, pressures physical, identical bytes on a rerun). The force sensor is the rod load
 * cell or, on the leg pitch joints, a base load pin (gain g(q) recomputed here). Skipped in
 * builds without cbhyd. */
#include <math.h>
#include <string.h>

#include "cb_test.h"

#include "cbsim.h"
#include "cbsim_standin.h"

/* L(q) = |R(axis, q) child_pin - parent_pin| (docs/model.md), Rodrigues written out here. */
static double rod_length(int j, double q)
{
    const cb_actuator_desc_t *a = &cb_actuators[j];
    const double *u = cb_joints[a->joint].axis, *c = a->child_pin_m, *p = a->parent_pin_m;
    double cs = cos(q), sn = sin(q), ud = u[0] * c[0] + u[1] * c[1] + u[2] * c[2];
    double x[3] = {u[1] * c[2] - u[2] * c[1], u[2] * c[0] - u[0] * c[2], u[0] * c[1] - u[1] * c[0]};
    double d2 = 0.0;
    for (int i = 0; i < 3; ++i) {
        double r = c[i] * cs + x[i] * sn + u[i] * ud * (1.0 - cs) - p[i];
        d2 += r * r;
    }
    return sqrt(d2);
}

static double arm_fd(int j, double q)
{
    const double e = 1e-6;
    return (rod_length(j, q + e) - rod_length(j, q - e)) / (2.0 * e);
}

/* Force-sensor gain (docs/joint.md, L2/L3): 1 for the in-line rod load cell; for a load pin
 * the cosine between the rod and the pin's sensitive axis, recomputed here from the pins. */
static double sensor_gain(int j, double q)
{
    const cb_actuator_desc_t *a = &cb_actuators[j];
    if (a->sensor == CB_SENSOR_ROD_LOAD_CELL) {
        return 1.0;
    }
    const double *u = cb_joints[a->joint].axis, *c = a->child_pin_m, *p = a->parent_pin_m;
    double cs = cos(q), sn = sin(q);
    double rc[3], n[3], d[3], dd = 0.0, dn = 0.0;
    for (int pass = 0; pass < 2; ++pass) { /* rotate the child pin, then (child-fixed) n */
        const double *v = pass == 0 ? c : a->sensor_axis;
        double *o = pass == 0 ? rc : n;
        double ud = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
        double x[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
                       u[0] * v[1] - u[1] * v[0]};
        for (int i = 0; i < 3; ++i) {
            o[i] = v[i] * cs + x[i] * sn + u[i] * ud * (1.0 - cs);
        }
    }
    const double *ax = a->sensor == CB_SENSOR_BASE_LOAD_PIN ? a->sensor_axis : n;
    for (int i = 0; i < 3; ++i) {
        d[i] = rc[i] - p[i];
        dd += d[i] * d[i];
        dn += d[i] * ax[i];
    }
    return dn / sqrt(dd);
}

static void test_torque_mode_load_cell_is_tau_over_arm(void **state)
{
    (void)state;
    if (!cbsim_has_hydraulics()) { /* a missing model is a failure, not a skip */
        fail_msg("hydraulics model not linked (cbsim_hyd_stub.c): link hil/hydraulics");
    }
    cbsim_config_t cfg;
    cbsim_config_default(&cfg);
    cfg.mount = CBSIM_MOUNT_HUNG;
    cbsim_t sim;
    assert_int_equal(cbsim_init(&sim, &cfg), CB_OK);
    cbsim_actuation_t in;
    memset(&in, 0, sizeof in);
    for (int k = 0; k < CB_N_JOINTS; ++k) {
        in.tau_Nm[k] = 5.0 + k; /* the load cell reads the force that makes this torque */
    }
    cbsim_sensors_t s;
    cbsim_truth_t t;
    assert_int_equal(cbsim_step(&sim, &in, &s, &t), CB_OK);
    assert_int_equal(s.rod_force_valid, 1);
    for (int k = 0; k < CB_N_JOINTS; ++k) {
        /* the sensor uses the angle at the end of the step, like the encoder */
        double f_ref = in.tau_Nm[k] / arm_fd(k, t.q_rad[k]) * sensor_gain(k, t.q_rad[k]);
        assert_rel_near(s.rod_force_N[k], f_ref, 1e-6, 1e-9);
    }
    cbsim_destroy(&sim);
}

static uint64_t fnv1a(uint64_t h, const void *data, size_t n)
{
    const unsigned char *b = data;
    for (size_t i = 0; i < n; ++i) {
        h = (h ^ b[i]) * 0x100000001b3ULL;
    }
    return h;
}

static uint64_t run_hung_valve(int steps, cbsim_truth_t *last, cbsim_sensors_t *last_s)
{
    cbsim_config_t cfg;
    cbsim_config_default(&cfg);
    cfg.mount = CBSIM_MOUNT_HUNG;
    cfg.actuation = CBSIM_ACT_VALVE;
    cbsim_t sim;
    assert_int_equal(cbsim_init(&sim, &cfg), CB_OK);
    cbsim_valve_servo_t vs;
    cbsim_valve_servo_init(&vs, cfg.q0_rad);
    cbsim_sensors_t s;
    cbsim_truth_t t;
    cbsim_observe(&sim, &s, &t);
    cbsim_actuation_t in;
    memset(&in, 0, sizeof in);
    uint64_t h = 0xcbf29ce484222325ULL;
    for (int i = 0; i < steps; ++i) {
        cbsim_valve_servo_current(&vs, s.q_rad, in.valve_current_A);
        assert_int_equal(cbsim_step(&sim, &in, &s, &t), CB_OK);
        h = fnv1a(h, &s, sizeof s);
        h = fnv1a(h, &t, sizeof t);
        for (int k = 0; k < CB_N_JOINTS; ++k) {
            /* absolute pressures between the cavitation floor and a little over supply */
            assert_true(s.p_a_Pa[k] >= 0.0 && s.p_a_Pa[k] < 1.2 * CB_SUPPLY_PA);
            assert_true(s.p_b_Pa[k] >= 0.0 && s.p_b_Pa[k] < 1.2 * CB_SUPPLY_PA);
        }
    }
    *last = t;
    *last_s = s;
    cbsim_destroy(&sim);
    return h;
}

static void test_valve_mode_holds_hung_posture_deterministically(void **state)
{
    (void)state;
    if (!cbsim_has_hydraulics()) { /* a missing model is a failure, not a skip */
        fail_msg("hydraulics model not linked (cbsim_hyd_stub.c): link hil/hydraulics");
    }
    cbsim_config_t cfg;
    cbsim_config_default(&cfg);
    static cbsim_truth_t t1, t2;
    static cbsim_sensors_t s1, s2;
    uint64_t h1 = run_hung_valve(2500, &t1, &s1);
    uint64_t h2 = run_hung_valve(2500, &t2, &s2);
    assert_true(h1 == h2);
    assert_int_equal(s1.pressures_valid, 1);
    for (int k = 0; k < CB_N_JOINTS; ++k) {
        assert_near(t1.q_rad[k], cfg.q0_rad[k], 0.05); /* the servo holds the posture */
        assert_true(fabs(t1.dq_rad_s[k]) < 0.5);
    }
    /* the applied joint torque is the sensor's force through the linkage (tau = F_s / g dL/dq);
     * the arm is taken at the end-of-step angle, |dq| h < 1e-4 rad away from hyd's */
    for (int k = 0; k < CB_N_JOINTS; ++k) {
        double g = sensor_gain(k, t1.q_rad[k]);
        assert_rel_near(t1.tau_Nm[k], s1.rod_force_N[k] / g * arm_fd(k, t1.q_rad[k]), 2e-3, 1e-3);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_torque_mode_load_cell_is_tau_over_arm),
        cmocka_unit_test(test_valve_mode_holds_hung_posture_deterministically),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
