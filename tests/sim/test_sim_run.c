/* Whole-robot runs of cbsim: determinism (bytes), standing with the stand-in PD, Newton's law
 * for the whole body against the reported contact and external forces, hung mount statics,
 * sensor models (encoder quantisation, IMU noise statistics, accelerometer at rest). */
#include <math.h>
#include <string.h>

#include "cb_test.h"

#include "cbsim.h"
#include "cbsim_standin.h"

static uint64_t fnv1a(uint64_t h, const void *data, size_t n)
{
    const unsigned char *b = data;
    for (size_t i = 0; i < n; ++i) {
        h = (h ^ b[i]) * 0x100000001b3ULL;
    }
    return h;
}

static void busy_config(cbsim_config_t *cfg, uint64_t seed)
{
    cbsim_config_default(cfg);
    cfg->seed = seed;
    cfg->sensors.gyro_noise_rad_s = 0.01;
    cfg->sensors.acc_noise_m_s2 = 0.05;
    cfg->sensors.load_cell_noise_N = 1.0;
    cfg->n_pushes = 1;
    cfg->pushes[0] = (cbsim_push_t){.link = CB_L_CHEST,
                                    .point_l = {0, 0, 0.2},
                                    .force_w = {-60, 20, 0},
                                    .t_start_s = 0.05,
                                    .duration_s = 0.1,
                                    .profile = CBSIM_PROFILE_HALF_SINE};
    cfg->n_hands = 1;
    cfg->hands[0] = (cbsim_hand_t){.link = CB_L_R_HAND,
                                   .point_l = {0, 0, -0.08},
                                   .center_is_relative = 1,
                                   .amplitude_w = {0, 0, 0.05},
                                   .freq_hz = 2.0,
                                   .stiffness_N_m = 300,
                                   .damping_N_s_m = 20,
                                   .t_start_s = 0.0,
                                   .t_stop_s = 1.0};
}

typedef struct {
    cbsim_t sim;
    cbsim_pd_t pd;
    cbsim_sensors_t s;
    cbsim_truth_t t;
    uint64_t h_sens, h_truth;
} runner_t;

static void runner_init(runner_t *r, const cbsim_config_t *cfg)
{
    memset(r, 0, sizeof *r);
    assert_int_equal(cbsim_init(&r->sim, cfg), CB_OK);
    cbsim_pd_init(&r->pd, cfg->q0_rad);
    cbsim_observe(&r->sim, &r->s, &r->t);
    r->h_sens = r->h_truth = 0xcbf29ce484222325ULL;
}

static void runner_step(runner_t *r)
{
    cbsim_actuation_t in;
    memset(&in, 0, sizeof in);
    cbsim_pd_torque(&r->pd, r->s.q_rad, r->t.dq_rad_s, in.tau_Nm);
    assert_int_equal(cbsim_step(&r->sim, &in, &r->s, &r->t), CB_OK);
    r->h_sens = fnv1a(r->h_sens, &r->s, sizeof r->s);
    r->h_truth = fnv1a(r->h_truth, &r->t, sizeof r->t);
}

#define DET_STEPS 1500

static void test_determinism_identical_bytes(void **state)
{
    (void)state;
    static runner_t a, b, c, d;
    cbsim_config_t cfg;
    busy_config(&cfg, 7);
    runner_init(&a, &cfg);
    for (int i = 0; i < DET_STEPS; ++i) {
        runner_step(&a);
    }
    cbsim_destroy(&a.sim);
    /* second run, alone */
    runner_init(&b, &cfg);
    for (int i = 0; i < DET_STEPS; ++i) {
        runner_step(&b);
    }
    cbsim_destroy(&b.sim);
    assert_true(a.h_sens == b.h_sens);
    assert_true(a.h_truth == b.h_truth);
    assert_memory_equal(&a.t, &b.t, sizeof a.t);
    /* two instances stepped alternately in one process still reproduce the solo run */
    runner_init(&c, &cfg);
    runner_init(&d, &cfg);
    for (int i = 0; i < DET_STEPS; ++i) {
        runner_step(&c);
        runner_step(&d);
    }
    cbsim_destroy(&c.sim);
    cbsim_destroy(&d.sim);
    assert_true(c.h_truth == a.h_truth && d.h_truth == a.h_truth);
    assert_true(c.h_sens == a.h_sens && d.h_sens == a.h_sens);
    /* and a different seed gives different sensor noise */
    busy_config(&cfg, 8);
    runner_init(&c, &cfg);
    for (int i = 0; i < 10; ++i) {
        runner_step(&c);
    }
    cbsim_destroy(&c.sim);
    assert_true(memcmp(&c.s.gyro_b, &a.s.gyro_b, sizeof a.s.gyro_b) != 0);
}

/* The stand-in PD (ideal torques) keeps the robot standing for 2 s on flat ground. */
static void test_stands_two_seconds(void **state)
{
    (void)state;
    static runner_t r;
    cbsim_config_t cfg;
    cbsim_config_default(&cfg);
    runner_init(&r, &cfg);
    double z0 = r.t.base_pos_w[2], fz_mean = 0.0, drift = 0.0;
    const int n = (int)(2.0 / CB_JOINT_DT_S), tail = (int)(0.5 / CB_JOINT_DT_S);
    for (int i = 0; i < n; ++i) {
        runner_step(&r);
        assert_false(r.t.fallen);
        assert_near(r.t.base_pos_w[2], z0, 0.01);
        drift = fmax(drift, r.t.max_joint_error_m);
        if (i >= n - tail) {
            fz_mean += r.t.total_contact_force_w[2] / tail;
        }
        /* CoP inside the union of the two soles (feet at x ~ 0, y = +-0.09) */
        assert_true(fabs(r.t.cop_w[0]) < 0.135 && fabs(r.t.cop_w[1]) < 0.15);
        assert_true(r.t.sole_in_contact[0] && r.t.sole_in_contact[1]);
    }
    assert_rel_near(fz_mean, CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2, 0.01, 0.0);
    assert_true(drift < 1e-4);
    for (int k = 0; k < CB_N_CONTACTS; ++k) {
        assert_true(r.t.corner_normal_force_N[k] > 0.0); /* flat feet: all 8 corners loaded */
    }
    /* accelerometer at (near) rest reads about +g */
    assert_near(r.s.acc_b[2], CB_GRAVITY_M_S2, 0.5);
    cbsim_destroy(&r.sim);
}

/* Newton for the whole body, every step: M dv_com = h (F_contact + F_ext) + M g h. Joint
 * forces are internal, so this checks the reported contact and push/hand forces against the
 * motion ODE produced. */
static void test_momentum_balance_with_reported_forces(void **state)
{
    (void)state;
    static runner_t r;
    cbsim_config_t cfg;
    busy_config(&cfg, 3);
    cfg.pushes[0].force_w[0] = -150.0;
    runner_init(&r, &cfg);
    const double M = CB_TOTAL_MASS_KG, h = CB_JOINT_DT_S;
    double worst = 0.0, max_ext = 0.0;
    for (int i = 0; i < 1500; ++i) {
        double v0[3];
        memcpy(v0, r.t.com_vel_w, sizeof v0);
        runner_step(&r);
        for (int k = 0; k < 3; ++k) {
            double lhs = M * (r.t.com_vel_w[k] - v0[k]);
            double rhs = h * (r.t.total_contact_force_w[k] + r.t.ext_force_w[k] -
                              (k == 2 ? M * CB_GRAVITY_M_S2 : 0.0));
            worst = fmax(worst, fabs(lhs - rhs));
        }
        max_ext = fmax(max_ext, fabs(r.t.ext_force_w[0]));
    }
    /* 1e-6 N s per step against impulses of ~0.18 N s (weight) */
    print_message("momentum balance: worst residual %.3g N s/step\n", worst);
    assert_true(worst < 1e-6);
    assert_true(max_ext > 100.0); /* the push did act */
    cbsim_destroy(&r.sim);
}

/* Hung: the fixture carries the weight at rest; gyro noise has the configured statistics. */
static void test_hung_statics_and_imu_noise(void **state)
{
    (void)state;
    static runner_t r;
    cbsim_config_t cfg;
    cbsim_config_default(&cfg);
    cfg.mount = CBSIM_MOUNT_HUNG;
    cfg.sensors.gyro_noise_rad_s = 0.02;
    cfg.sensors.gyro_bias_rad_s[1] = 0.005;
    cfg.sensors.acc_noise_m_s2 = 0.1;
    cfg.sensors.encoder_bits = 12;
    runner_init(&r, &cfg);
    const int n = 5000;
    double s1 = 0.0, s2 = 0.0, a1 = 0.0, fh = 0.0;
    const double res = 2.0 * M_PI / 4096.0;
    for (int i = 0; i < n; ++i) {
        runner_step(&r);
        s1 += r.s.gyro_b[1];
        s2 += r.s.gyro_b[1] * r.s.gyro_b[1];
        a1 += r.s.acc_b[2];
        fh += r.t.hanger_force_w[2] / n;
        for (int k = 0; k < CB_N_JOINTS; ++k) {
            assert_true(fabs(r.s.q_rad[k] - r.t.q_rad[k]) <= 0.5 * res + 1e-12);
            double cnt = r.s.q_rad[k] / res;
            assert_near(cnt, round(cnt), 1e-6);
        }
        assert_false(r.t.fallen);
    }
    double mean = s1 / n, sd = sqrt(s2 / n - mean * mean);
    /* mean of n draws: std 0.02 / sqrt(5000) = 2.8e-4; std estimate within ~2 % (1 sigma) */
    assert_near(mean, 0.005, 1.2e-3);
    assert_rel_near(sd, 0.02, 0.06, 0.0);
    assert_near(a1 / n, CB_GRAVITY_M_S2, 0.01);
    /* the fixture holds the weight: mean F = M g + M dv_com / T, with dv_com ~ 0 (the limbs
     * only jitter from the coarse 12-bit encoders in the PD) */
    assert_rel_near(fh, CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2, 1e-3, 0.0);
    assert_int_equal(r.t.n_contacts, 0);
    cbsim_destroy(&r.sim);
}

/* Push profile as reported: a half-sine of peak F over T delivers the impulse 2 F T / pi, and
 * is zero outside [t0, t0 + T); the hand force never exceeds its clip. */
static void test_push_profile_and_hand_clip(void **state)
{
    (void)state;
    static runner_t r;
    cbsim_config_t cfg;
    cbsim_config_default(&cfg);
    cfg.mount = CBSIM_MOUNT_HUNG;
    cfg.n_pushes = 2;
    cfg.pushes[0] = (cbsim_push_t){.link = CB_L_CHEST,
                                   .force_w = {-100, 0, 0},
                                   .t_start_s = 0.02,
                                   .duration_s = 0.1,
                                   .profile = CBSIM_PROFILE_HALF_SINE};
    cfg.pushes[1] = (cbsim_push_t){.link = CB_L_R_THIGH,
                                   .point_l = {0.05, 0, -0.2},
                                   .force_w = {0, 30, 0},
                                   .t_start_s = 0.05,
                                   .duration_s = 0.05,
                                   .profile = CBSIM_PROFILE_STEP};
    cfg.n_hands = 1;
    cfg.hands[0] = (cbsim_hand_t){.link = CB_L_L_HAND,
                                  .center_is_relative = 1,
                                  .amplitude_w = {0.3, 0, 0},
                                  .freq_hz = 3.0,
                                  .stiffness_N_m = 2000,
                                  .max_force_N = 25.0,
                                  .t_start_s = 0.0,
                                  .t_stop_s = 0.1};
    runner_init(&r, &cfg);
    double J0 = 0.0, J1 = 0.0, hmax = 0.0;
    const double h = CB_JOINT_DT_S;
    for (int i = 0; i < 1000; ++i) {
        double t_apply = i * h; /* forces act over the step that starts here */
        runner_step(&r);
        J0 += r.t.push_force_w[0][0] * h;
        J1 += r.t.push_force_w[1][1] * h;
        if (t_apply < 0.02 || t_apply >= 0.12 + 1e-12) {
            assert_near(r.t.push_force_w[0][0], 0.0, 0.0);
        }
        double *f = r.t.hand_force_w[0];
        hmax = fmax(hmax, sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]));
        if (t_apply >= 0.1) {
            assert_near(f[0], 0.0, 0.0); /* hand released */
        }
    }
    /* midpoint sampling of sin over 500 steps: relative error ~ (pi/500)^2 / 24 */
    assert_rel_near(J0, -2.0 * 100.0 * 0.1 / M_PI, 1e-4, 0.0);
    assert_rel_near(J1, 30.0 * 0.05, 1e-9, 0.0);
    assert_near(hmax, 25.0, 1e-9); /* clipped at 25 N (0.3 m x 2000 N/m would be 600 N) */
    cbsim_destroy(&r.sim);
}

/* With no actuation the robot collapses: the detector latches once, with a time and reason. */
static void test_fall_detector_latches(void **state)
{
    (void)state;
    static runner_t r;
    cbsim_config_t cfg;
    cbsim_config_default(&cfg);
    runner_init(&r, &cfg);
    cbsim_actuation_t in;
    memset(&in, 0, sizeof in);
    double t_fall = -1.0;
    for (int i = 0; i < 10000 && t_fall < 0.0; ++i) {
        assert_int_equal(cbsim_step(&r.sim, &in, &r.s, &r.t), CB_OK);
        if (r.t.fallen) {
            t_fall = r.t.fall_t_s;
            assert_near(t_fall, r.t.t_s, 1e-12);
            assert_true(r.t.fall_reason == 1 || r.t.fall_reason == 2);
        }
    }
    assert_true(t_fall > 0.05 && t_fall < 2.0);
    for (int i = 0; i < 500; ++i) {
        assert_int_equal(cbsim_step(&r.sim, &in, &r.s, &r.t), CB_OK);
        assert_int_equal(r.t.fallen, 1);
        assert_near(r.t.fall_t_s, t_fall, 0.0);
    }
    cbsim_destroy(&r.sim);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_determinism_identical_bytes),
        cmocka_unit_test(test_stands_two_seconds),
        cmocka_unit_test(test_momentum_balance_with_reported_forces),
        cmocka_unit_test(test_hung_statics_and_imu_noise),
        cmocka_unit_test(test_push_profile_and_hand_clip),
        cmocka_unit_test(test_fall_detector_latches),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
