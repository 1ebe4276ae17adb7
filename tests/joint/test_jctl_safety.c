/**
 * @file test_jctl_safety.c
 * @brief Watchdog and fault paths of the joint image (issue 5): command timeout -> safe
 *        damping + latched fault; NaN / out-of-range sensors -> valve null + fault code;
 *        invalid command; time going backwards; soft joint limits; latching and clearing;
 *        configuration validation. Open loop: the sensor values are scripted here.
 */
#include <math.h>
#include <string.h>

#include "cb_test.h"
#include "jctl.h"
#include "jctl_linkage.h"

#define J CB_J_R_KNEE
#define PERIOD CB_JOINT_PERIOD_US

typedef struct {
    jctl_t c;
    jctl_input_t in;
    jctl_output_t out;
} rig_t;

static int32_t counts_of(double q)
{
    return (int32_t)lround(q / (2 * M_PI) * 131072.0);
}

static void rig_init(rig_t *r)
{
    memset(r, 0, sizeof(*r));
    assert_int_equal(jctl_init(&r->c, J, NULL), CB_OK);
    r->in.t_us = 10000;
    r->in.encoder_counts = counts_of(1.0);
    r->in.rod_force_N = 0.0f;
    r->in.has_pressure = 1;
    r->in.p_a_Pa = 8e6f;
    r->in.p_b_Pa = 10.6e6f;
}

static int tick(rig_t *r)
{
    int st = jctl_step(&r->c, &r->in, &r->out);
    r->in.t_us += PERIOD;
    return st;
}

static void fresh_cmd(rig_t *r, jctl_mode_t mode, float tau, uint8_t clear)
{
    r->in.cmd.t_us = r->in.t_us;
    r->in.cmd.mode = (uint8_t)mode;
    r->in.cmd.tau_des_Nm = tau;
    r->in.cmd.q_des_rad = 1.0f;
    r->in.cmd.dq_des_rad_s = 0.0f;
    r->in.cmd.clear_faults = clear;
}

static void test_no_command_is_off_without_fault(void **state)
{
    (void)state;
    rig_t r;
    rig_init(&r);
    for (int k = 0; k < 100; ++k) {
        assert_int_equal(tick(&r), CB_OK);
        assert_int_equal(r.out.active, JCTL_ACTIVE_OFF);
        assert_true(r.out.flags & JCTL_FLAG_NO_COMMAND);
        assert_true(r.out.valve_current_A == 0.0f);
        assert_int_equal(r.out.faults, 0);
    }
}

static void test_torque_command_drives_valve_in_the_right_direction(void **state)
{
    (void)state;
    rig_t r;
    rig_init(&r);
    fresh_cmd(&r, JCTL_MODE_TORQUE, 100.0f, 0);
    assert_int_equal(tick(&r), CB_OK);
    assert_int_equal(r.out.active, JCTL_ACTIVE_TORQUE);
    /* positive torque, zero measured force: open towards extension */
    assert_true(r.out.valve_current_A > 0.0f);
    assert_true(r.out.force_des_N > 0.0f);
    /* measured torque is r(q) h(q) * sensor reading (L3; h = 1 for an in-line rod cell) */
    r.in.rod_force_N = 1000.0f;
    r.in.encoder_counts = counts_of(0.2); /* knee load pin 0.8 rad off its axis: g ~ 0.7 */
    fresh_cmd(&r, JCTL_MODE_TORQUE, 100.0f, 0);
    tick(&r);
    assert_true(jlink_sensor_inv(r.c.lp, r.out.q_rad) > 1.2f);
    const float h = jlink_sensor_inv(r.c.lp, r.out.q_rad),
                g = jlink_sensor_gain(r.c.lp, r.out.q_rad);
    assert_rel_near(r.out.force_meas_N, 1000.0 * h, 1e-6, 0);
    assert_rel_near(r.out.tau_meas_Nm, 1000.0 * h * jlink_moment_arm_m(r.c.lp, r.out.q_rad), 1e-6,
                    0);
    /* L1 and L3 use the same moment arm: tau_meas / F_meas = tau_des / F_des */
    assert_rel_near(r.out.tau_meas_Nm, r.out.force_meas_N * 100.0 / r.out.force_des_N, 1e-5, 0);
    /* L2 is the sensor-space image of the L1 set-point; L2 and L3 are inverse maps within the
     * fit tolerance of the two independent cubics (0.25 % each) */
    assert_rel_near(r.out.sensor_des_N, g * r.out.force_des_N, 1e-6, 0);
    assert_rel_near((double)g * (double)h, 1.0, 5e-3, 0);
}

static void rig_init_loss(rig_t *r, int loss)
{
    rig_init(r);
    jctl_config_t cfg;
    assert_int_equal(jctl_config_default(&cfg, J), CB_OK);
    cfg.cmd_loss = loss;
    assert_int_equal(jctl_init(&r->c, J, &cfg), CB_OK);
}

/* issue 21: the boards' own fallback on a command timeout, JCTL_LOSS_HOLD: the rod length
 * measured at the detection is held by POSITION's actuator-space servo, with the last
 * commanded torque as feed-forward; JCTL_LOSS_LOCK: valve null (hydraulic lock). */
static void test_command_timeout_hold_and_lock(void **state)
{
    (void)state;
    rig_t r;
    rig_init_loss(&r, JCTL_LOSS_HOLD);
    fresh_cmd(&r, JCTL_MODE_TORQUE, 50.0f, 0);
    const int64_t t_cmd = r.in.cmd.t_us;
    while (r.in.t_us - t_cmd <= 3000) { /* the same 3 ms detection as safe damping */
        assert_int_equal(tick(&r), CB_OK);
        assert_int_equal(r.out.active, JCTL_ACTIVE_TORQUE);
    }
    assert_int_equal(tick(&r), CB_ERR_FAULT);
    assert_int_equal(r.out.active, JCTL_ACTIVE_HOLD);
    assert_true(r.out.faults & JCTL_FAULT_CMD_TIMEOUT);
    /* at rest where it was lost: the held force is the last torque's, tau / r(q) (L1) */
    const float r_arm = jlink_moment_arm_m(r.c.lp, r.out.q_rad);
    tick(&r);
    assert_rel_near(r.out.force_des_N, 50.0 / r_arm, 1e-3, 0);
    /* pushed away from the held angle, it pushes back (a servo, not a damper): after the
     * joint moved +0.05 rad and stopped, the force is below the feed-forward, and above it
     * after moving -0.05 rad from the held angle */
    const int32_t c0 = r.in.encoder_counts, dc = counts_of(0.05);
    r.in.encoder_counts = c0 + dc;
    for (int k = 0; k < 400; ++k) { /* 80 ms at rest there: no velocity left */
        tick(&r);
    }
    assert_true(fabsf(r.out.dq_rad_s) < 1e-3f);
    const float sgn = r_arm > 0.0f ? 1.0f : -1.0f; /* rod length grows with q if r > 0 */
    assert_true(sgn * (r.out.force_des_N - 50.0f / r_arm) < -100.0f);
    r.in.encoder_counts = c0 - dc;
    for (int k = 0; k < 400; ++k) {
        tick(&r);
    }
    assert_true(sgn * (r.out.force_des_N - 50.0f / r_arm) > 100.0f);
    /* the last torque was that of the last valid command, in every mode: a position command's
     * feed-forward is held too, and an OFF command holds no torque */
    fresh_cmd(&r, JCTL_MODE_TORQUE, -30.0f, 1); /* back to normal: clear_faults */
    assert_int_equal(tick(&r), CB_OK);
    assert_int_equal(r.out.active, JCTL_ACTIVE_TORQUE);
    assert_rel_near(r.c.tau_last_Nm, -30.0, 1e-6, 0);

    rig_t k;
    rig_init_loss(&k, JCTL_LOSS_LOCK);
    fresh_cmd(&k, JCTL_MODE_TORQUE, 50.0f, 0);
    while (k.in.t_us - k.in.cmd.t_us <= 3000) {
        assert_int_equal(tick(&k), CB_OK);
        assert_true(k.out.valve_current_A != 0.0f);
    }
    assert_int_equal(tick(&k), CB_ERR_FAULT);
    assert_int_equal(k.out.active, JCTL_ACTIVE_NULL);
    for (int i = 0; i < 50; ++i) {
        k.in.encoder_counts += 20;
        tick(&k);
        assert_true(k.out.valve_current_A == 0.0f); /* spool centred: the cylinder locks */
    }
    /* an unknown policy is refused */
    jctl_config_t bad;
    jctl_config_default(&bad, J);
    bad.cmd_loss = 3;
    assert_int_equal(jctl_init(&k.c, J, &bad), CB_ERR_RANGE);
}

static void test_command_timeout_enters_safe_damping_and_latches(void **state)
{
    (void)state;
    rig_t r;
    rig_init_loss(&r, JCTL_LOSS_DAMP);
    fresh_cmd(&r, JCTL_MODE_TORQUE, 50.0f, 0);
    int64_t t_cmd = r.in.cmd.t_us;
    /* the same command keeps being passed in: fine until it is older than 3 ms */
    while (r.in.t_us - t_cmd <= 3000) {
        assert_int_equal(tick(&r), CB_OK);
        assert_int_equal(r.out.active, JCTL_ACTIVE_TORQUE);
    }
    assert_int_equal(tick(&r), CB_ERR_FAULT);
    assert_int_equal(r.out.active, JCTL_ACTIVE_SAFE_DAMP);
    assert_true(r.out.faults & JCTL_FAULT_CMD_TIMEOUT);
    assert_true(r.out.flags & JCTL_FLAG_CMD_STALE);
    /* safe damping resists motion: joint moving positively -> force (current) negative */
    for (int k = 0; k < 50; ++k) {
        r.in.encoder_counts += 20; /* ~0.5 rad/s */
        tick(&r);
    }
    assert_true(r.out.dq_rad_s > 0.3f);
    assert_true(r.out.force_des_N < 0.0f);
    /* same motion under a live zero-torque command: the damping lowers the valve current */
    {
        rig_t z;
        rig_init(&z);
        for (int k = 0; k < 50; ++k) {
            fresh_cmd(&z, JCTL_MODE_TORQUE, 0.0f, 0);
            z.in.encoder_counts += 20;
            tick(&z);
        }
        assert_int_equal(z.out.active, JCTL_ACTIVE_TORQUE);
        assert_true(r.out.valve_current_A < z.out.valve_current_A - 1e-5f);
    }
    /* a fresh command alone does not clear the latched fault ... */
    fresh_cmd(&r, JCTL_MODE_TORQUE, 50.0f, 0);
    assert_int_equal(tick(&r), CB_ERR_FAULT);
    assert_int_equal(r.out.active, JCTL_ACTIVE_SAFE_DAMP);
    /* ... a fresh command with clear_faults does */
    fresh_cmd(&r, JCTL_MODE_TORQUE, 50.0f, 1);
    assert_int_equal(tick(&r), CB_OK);
    assert_int_equal(r.out.faults, 0);
    assert_int_equal(r.out.active, JCTL_ACTIVE_TORQUE);
}

static void test_nan_force_nulls_valve_and_latches(void **state)
{
    (void)state;
    rig_t r;
    rig_init(&r);
    fresh_cmd(&r, JCTL_MODE_TORQUE, 200.0f, 0);
    tick(&r);
    assert_true(r.out.valve_current_A != 0.0f);
    r.in.rod_force_N = NAN;
    fresh_cmd(&r, JCTL_MODE_TORQUE, 200.0f, 0);
    assert_int_equal(tick(&r), CB_ERR_FAULT);
    assert_int_equal(r.out.active, JCTL_ACTIVE_NULL);
    assert_true(r.out.valve_current_A == 0.0f);
    assert_true(r.out.faults & JCTL_FAULT_FORCE);
    /* sensor back to normal: still latched */
    r.in.rod_force_N = 0.0f;
    fresh_cmd(&r, JCTL_MODE_TORQUE, 200.0f, 0);
    tick(&r);
    assert_true(r.out.faults & JCTL_FAULT_FORCE);
    assert_true(r.out.valve_current_A == 0.0f);
    /* clear while the cause is still present: stays latched */
    r.in.rod_force_N = 1e9f;
    fresh_cmd(&r, JCTL_MODE_TORQUE, 200.0f, 1);
    tick(&r);
    assert_true(r.out.faults & JCTL_FAULT_FORCE);
    assert_true(r.out.valve_current_A == 0.0f);
    /* cause gone + clear: back to torque control */
    r.in.rod_force_N = 0.0f;
    fresh_cmd(&r, JCTL_MODE_TORQUE, 200.0f, 1);
    assert_int_equal(tick(&r), CB_OK);
    assert_int_equal(r.out.active, JCTL_ACTIVE_TORQUE);
    assert_true(r.out.valve_current_A > 0.0f);
}

static void test_encoder_and_pressure_faults(void **state)
{
    (void)state;
    rig_t r;
    rig_init(&r);
    fresh_cmd(&r, JCTL_MODE_TORQUE, 100.0f, 0);
    tick(&r);
    r.in.encoder_counts = counts_of(cb_joints[J].upper_rad + 0.5); /* impossible reading */
    fresh_cmd(&r, JCTL_MODE_TORQUE, 100.0f, 0);
    assert_int_equal(tick(&r), CB_ERR_FAULT);
    assert_true(r.out.faults & JCTL_FAULT_ENCODER);
    assert_true(r.out.valve_current_A == 0.0f);

    rig_init(&r);
    fresh_cmd(&r, JCTL_MODE_TORQUE, 100.0f, 0);
    r.in.p_b_Pa = NAN;
    assert_int_equal(tick(&r), CB_ERR_FAULT);
    assert_true(r.out.faults & JCTL_FAULT_PRESSURE);
    assert_int_equal(r.out.active, JCTL_ACTIVE_NULL);
    /* pressures not claimed as measured: not checked */
    rig_init(&r);
    r.in.has_pressure = 0;
    r.in.p_b_Pa = NAN;
    fresh_cmd(&r, JCTL_MODE_TORQUE, 100.0f, 0);
    assert_int_equal(tick(&r), CB_OK);
    assert_true(isfinite(r.out.valve_current_A) && r.out.valve_current_A > 0.0f);
}

static void test_invalid_command_and_time_fault(void **state)
{
    (void)state;
    rig_t r;
    rig_init(&r);
    fresh_cmd(&r, JCTL_MODE_TORQUE, NAN, 0);
    assert_int_equal(tick(&r), CB_ERR_FAULT);
    assert_true(r.out.faults & JCTL_FAULT_CMD_INVALID);
    assert_int_equal(r.out.active, JCTL_ACTIVE_SAFE_DAMP);
    assert_true(isfinite(r.out.valve_current_A));
    rig_init(&r);
    fresh_cmd(&r, (jctl_mode_t)9, 0.0f, 0);
    tick(&r);
    assert_true(r.out.faults & JCTL_FAULT_CMD_INVALID);

    rig_init(&r);
    fresh_cmd(&r, JCTL_MODE_TORQUE, 100.0f, 0);
    tick(&r);
    r.in.t_us -= 2 * PERIOD; /* same sample time again */
    assert_int_equal(tick(&r), CB_ERR_FAULT);
    assert_true(r.out.faults & JCTL_FAULT_TIME);
    assert_true(r.out.valve_current_A == 0.0f);
}

static void test_soft_limit_pushes_back(void **state)
{
    (void)state;
    rig_t r;
    rig_init(&r);
    const double hi = cb_joints[J].upper_rad, lo = cb_joints[J].lower_rad;
    /* inside the upper soft zone with zero torque command: force pushes towards lower q */
    r.in.encoder_counts = counts_of(hi - 0.01);
    fresh_cmd(&r, JCTL_MODE_TORQUE, 0.0f, 0);
    tick(&r);
    assert_true(r.out.flags & JCTL_FLAG_SOFT_LIMIT);
    assert_true(r.out.force_des_N < 0.0f); /* dL/dq > 0: negative force lowers q */
    r.in.encoder_counts = counts_of(lo + 0.01);
    fresh_cmd(&r, JCTL_MODE_TORQUE, 0.0f, 0);
    tick(&r);
    assert_true(r.out.flags & JCTL_FLAG_SOFT_LIMIT);
    assert_true(r.out.force_des_N > 0.0f);
    r.in.encoder_counts = counts_of(0.5 * (lo + hi));
    fresh_cmd(&r, JCTL_MODE_TORQUE, 0.0f, 0);
    tick(&r);
    assert_false(r.out.flags & JCTL_FLAG_SOFT_LIMIT);
}

static void test_limits_and_saturation(void **state)
{
    (void)state;
    rig_t r;
    rig_init(&r);
    fresh_cmd(&r, JCTL_MODE_TORQUE, 1e6f, 0);
    r.in.rod_force_N = -10000.0f;
    tick(&r);
    assert_true(r.out.flags & JCTL_FLAG_TAU_LIMIT);
    assert_true(r.out.flags & JCTL_FLAG_I_SAT);
    assert_true(fabsf(r.out.valve_current_A) <= r.c.hw->valve_rated_current_A * 1.0001f);
}

static void test_config_validation_and_instances(void **state)
{
    (void)state;
    jctl_t c;
    jctl_config_t cfg;
    assert_int_equal(jctl_config_default(&cfg, -1), CB_ERR_ARG);
    assert_int_equal(jctl_init(&c, CB_N_JOINTS, NULL), CB_ERR_ARG);
    assert_int_equal(jctl_step(NULL, NULL, NULL), CB_ERR_ARG);
    assert_int_equal(jctl_config_default(&cfg, 0), CB_OK);
    cfg.force_bw_hz = NAN;
    assert_int_equal(jctl_init(&c, 0, &cfg), CB_ERR_RANGE);
    assert_int_equal(jctl_config_default(&cfg, 0), CB_OK);
    cfg.sensor_comp = 2.0f; /* L2/L3 on (1) or off (0) only */
    assert_int_equal(jctl_init(&c, 0, &cfg), CB_ERR_RANGE);
    assert_int_equal(jctl_config_default(&cfg, 0), CB_OK);
    cfg.cmd_timeout_us = 0;
    assert_int_equal(jctl_init(&c, 0, &cfg), CB_ERR_RANGE);
    /* two instances do not share state */
    rig_t a, b;
    rig_init(&a);
    rig_init(&b);
    a.in.rod_force_N = NAN;
    fresh_cmd(&a, JCTL_MODE_TORQUE, 10.0f, 0);
    fresh_cmd(&b, JCTL_MODE_TORQUE, 10.0f, 0);
    tick(&a);
    assert_int_equal(tick(&b), CB_OK);
    assert_true(a.out.faults != 0 && b.out.faults == 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_no_command_is_off_without_fault),
        cmocka_unit_test(test_torque_command_drives_valve_in_the_right_direction),
        cmocka_unit_test(test_command_timeout_enters_safe_damping_and_latches),
        cmocka_unit_test(test_command_timeout_hold_and_lock),
        cmocka_unit_test(test_nan_force_nulls_valve_and_latches),
        cmocka_unit_test(test_encoder_and_pressure_faults),
        cmocka_unit_test(test_invalid_command_and_time_fault),
        cmocka_unit_test(test_soft_limit_pushes_back),
        cmocka_unit_test(test_limits_and_saturation),
        cmocka_unit_test(test_config_validation_and_instances),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
