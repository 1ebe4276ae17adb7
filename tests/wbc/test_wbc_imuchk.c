/* IMU cross-check against the leg kinematics (firmware/wbc/wbc_imuchk.c, issue 21) on a
 * synthetic stance with a known truth:
 *  - the robot sways in the sagittal plane (hip, knee and ankle flexion, the same on both legs,
 *    two sines) with both feet flat on a sloped, yawed ground (the feet's world orientation
 *    R_wf is fixed and not level), so the true base attitude is R_wb = R_wf R_bf(q)^T;
 *  - the IMU's gyro is the true base rate from a central difference of that R_wb(t) (not the
 *    detector's sum of joint axes), its accelerometer the gravity R_wb^T g, both with white
 *    noise (0.002 rad/s, 0.02 m/s^2); the joint rates get 0.005 rad/s of noise;
 *  - the WBC's own attitude estimator (wbc_est, default gains) runs beside it, as in wbc_step.
 * Checked: 20 s of clean stance give no alarm (and the residual stays below half the
 * threshold); a NaN is caught in its tick, a frozen IMU in frozen_ticks samples, a 5 deg/s
 * gyro bias within 100 ms (measured: printed) while 1 deg/s is below the threshold; one foot
 * rolling suspends the rate check; the fallback attitude (the older foot snapshot composed
 * with the FK) keeps the true gravity direction within 0.3 deg for 3 s after the IMU is lost;
 * wbc_step balances on it (CB_OK, WBC_OUT_IMU_KIN) where with the check off the NaN is the old
 * safe output (CB_ERR_NAN). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cb_test.h"

#include "math/cb_math3.h"
#include "wbc/wbc.h"
#include "wbc/wbc_imuchk.h"

#define DT 0.001
#define DEG (3.14159265358979323846 / 180.0)

static unsigned long long s_rng;

static double gauss(void)
{
    /* xorshift64* + Box-Muller */
    double u[2];
    for (int i = 0; i < 2; ++i) {
        s_rng ^= s_rng >> 12;
        s_rng ^= s_rng << 25;
        s_rng ^= s_rng >> 27;
        u[i] = ((double)((s_rng * 2685821657736338717ull) >> 11) + 0.5) / 9007199254740992.0;
    }
    return sqrt(-2.0 * log(u[0])) * cos(2.0 * 3.14159265358979323846 * u[1]);
}

static const int leg_flex[2][3] = {{CB_J_R_HIP_FLEX, CB_J_R_KNEE, CB_J_R_ANKLE_FLEX},
                                   {CB_J_L_HIP_FLEX, CB_J_L_KNEE, CB_J_L_ANKLE_FLEX}};

/* sagittal sway; roll_foot = 1: the right ankle also rolls (that foot does not stay flat) */
static void posture(double t, int roll_foot, double q[CB_N_JOINTS], double dq[CB_N_JOINTS])
{
    memset(q, 0, sizeof(double) * CB_N_JOINTS);
    memset(dq, 0, sizeof(double) * CB_N_JOINTS);
    const double w1 = 2.0 * 3.14159265358979323846 * 0.8, w2 = 2.0 * 3.14159265358979323846 * 2.3;
    const double a = 0.06 * sin(w1 * t) + 0.02 * sin(w2 * t);
    const double da = 0.06 * w1 * cos(w1 * t) + 0.02 * w2 * cos(w2 * t);
    const double base[3] = {-0.2, 0.4, -0.2}, gain[3] = {1.0, -0.6, 0.4};
    for (int l = 0; l < 2; ++l) {
        for (int i = 0; i < 3; ++i) {
            q[leg_flex[l][i]] = base[i] + gain[i] * a;
            dq[leg_flex[l][i]] = gain[i] * da;
        }
    }
    if (roll_foot) {
        q[CB_J_R_ANKLE_ABD] = 0.1 * sin(w1 * t);
        dq[CB_J_R_ANKLE_ABD] = 0.1 * w1 * cos(w1 * t);
    }
    q[CB_J_R_SHOULDER_FLEX] = 0.5 * sin(w2 * t); /* an arm moving changes nothing */
    dq[CB_J_R_SHOULDER_FLEX] = 0.5 * w2 * cos(w2 * t);
}

/* the feet's world orientation: ground sloped 3 deg about x, 2 deg about y, yawed 0.4 rad */
static void R_wf(double R[9])
{
    double Rx[9], Ry[9], Rz[9], T[9];
    const double ex[3] = {1, 0, 0}, ey[3] = {0, 1, 0}, ez[3] = {0, 0, 1};
    cb_rot_axis_angle(ex, 3.0 * DEG, Rx);
    cb_rot_axis_angle(ey, 2.0 * DEG, Ry);
    cb_rot_axis_angle(ez, 0.4, Rz);
    cb_m3_mul(Rz, Ry, T);
    cb_m3_mul(T, Rx, R);
}

/* the true base attitude for posture q (the right foot defines it: the left is the same) */
static void true_R_wb(double t, int roll, double R[9])
{
    static wbc_kin_t k;
    double q[CB_N_JOINTS], dq[CB_N_JOINTS], Rf[9], Rt[9];
    posture(t, roll, q, dq);
    wbc_kin_fk(&k, q);
    R_wf(Rf);
    const double *Rbf = k.R_b[CB_L_R_FOOT];
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            Rt[3 * r + c] = Rbf[3 * c + r];
        }
    }
    cb_m3_mul(Rf, Rt, R);
}

/* true base rate (base frame) = vee(R^T dR/dt), central difference */
static void true_w_b(double t, int roll, double w[3])
{
    const double h = 1e-6;
    double Rp[9], Rm[9], R[9], dR[9], W[9], Rt[9];
    true_R_wb(t + h, roll, Rp);
    true_R_wb(t - h, roll, Rm);
    true_R_wb(t, roll, R);
    for (int i = 0; i < 9; ++i) {
        dR[i] = (Rp[i] - Rm[i]) / (2.0 * h);
    }
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            Rt[3 * r + c] = R[3 * c + r];
        }
    }
    cb_m3_mul(Rt, dR, W);
    w[0] = 0.5 * (W[7] - W[5]);
    w[1] = 0.5 * (W[2] - W[6]);
    w[2] = 0.5 * (W[3] - W[1]);
}

typedef enum { F_NONE, F_NAN, F_FROZEN, F_BIAS } inj_t;

typedef struct {
    inj_t inj;
    double t_fault, bias_rad_s, dur_s;
    int roll;
    /* results */
    int det_tick; /* ticks after the onset, -1 none */
    wbc_imu_fault_t fault;
    double resid_max; /* |filtered residual| before the onset */
    double att_err_max_deg;
    int fallback_ticks;
} run_t;

static void run(run_t *r)
{
    wbc_config_t cfg;
    wbc_config_default(&cfg);
    static wbc_kin_t k;
    wbc_est_t est;
    wbc_imuchk_t c;
    wbc_est_reset(&est);
    wbc_imuchk_reset(&c);
    s_rng = 0x9E3779B97F4A7C15ull;
    r->det_tick = -1;
    r->fault = WBC_IMU_OK;
    r->resid_max = 0.0;
    r->att_err_max_deg = 0.0;
    r->fallback_ticks = 0;
    double gyro_frozen[3] = {0}, acc_frozen[3] = {0};
    const int n = (int)lround(r->dur_s / DT), n_fault = (int)lround(r->t_fault / DT);
    for (int i = 0; i < n; ++i) {
        const double t = i * DT;
        double q[CB_N_JOINTS], dq[CB_N_JOINTS], dqm[CB_N_JOINTS], R[9], w[3];
        posture(t, r->roll, q, dq);
        for (int j = 0; j < CB_N_JOINTS; ++j) {
            dqm[j] = dq[j] + 0.005 * gauss();
        }
        true_R_wb(t, r->roll, R);
        true_w_b(t, r->roll, w);
        const double g_w[3] = {0.0, 0.0, CB_GRAVITY_M_S2};
        double up_b[3], gyro[3], acc[3];
        cb_m3t_mul_v(R, g_w, up_b);
        for (int a = 0; a < 3; ++a) {
            gyro[a] = w[a] + 0.002 * gauss();
            acc[a] = up_b[a] + 0.02 * gauss();
        }
        const int faulty = r->inj != F_NONE && i >= n_fault;
        if (faulty && r->inj == F_NAN) {
            gyro[0] = gyro[1] = gyro[2] = NAN;
            acc[0] = acc[1] = acc[2] = NAN;
        } else if (faulty && r->inj == F_FROZEN) {
            memcpy(gyro, gyro_frozen, sizeof gyro);
            memcpy(acc, acc_frozen, sizeof acc);
        } else if (faulty && r->inj == F_BIAS) {
            gyro[1] += r->bias_rad_s;
        }
        if (!faulty) {
            memcpy(gyro_frozen, gyro, sizeof gyro);
            memcpy(acc_frozen, acc, sizeof acc);
        }
        wbc_kin_fk(&k, q);
        const wbc_imu_fault_t f =
            wbc_imuchk_check(&c, &cfg.imuchk, &k, dqm, gyro, acc, 1, &est, DT);
        if (f == WBC_IMU_OK) {
            assert_int_equal(wbc_est_update(&est, &cfg.est, gyro, acc, DT), CB_OK);
            wbc_imuchk_track(&c, &cfg.imuchk, &k, 1, &est, DT);
            if (i < n_fault) {
                for (int a = 0; a < 3; ++a) {
                    r->resid_max = fmax(r->resid_max, fabs(c.resid_f[a]));
                }
            }
            continue;
        }
        if (r->det_tick < 0) {
            r->det_tick = i - n_fault;
            r->fault = f;
        }
        double qk[4], wk[3], Rk[9], up_k[3];
        assert_int_equal(wbc_imuchk_attitude(&c, &k, 1, qk, wk), 1);
        ++r->fallback_ticks;
        cb_quat_to_R(qk, Rk);
        cb_m3t_mul_v(Rk, g_w, up_k); /* gravity in the base frame, as the fallback sees it */
        const double cosang = cb_v3_dot(up_k, up_b) / (cb_v3_norm(up_k) * cb_v3_norm(up_b));
        r->att_err_max_deg = fmax(r->att_err_max_deg, acos(fmin(1.0, fmax(-1.0, cosang))) / DEG);
        for (int a = 0; a < 3; ++a) { /* the kinematic rate is the true one, up to the noise of
                                         the joint rates (6 sigma of 3 joints, 2 legs averaged) */
            assert_near(wk[a], w[a], 0.04);
        }
    }
}

static void test_synthetic_feet_agree(void **state)
{
    (void)state;
    static wbc_kin_t k;
    double q[CB_N_JOINTS], dq[CB_N_JOINTS];
    posture(0.37, 0, q, dq);
    wbc_kin_fk(&k, q);
    for (int i = 0; i < 9; ++i) { /* both feet flat: the same orientation in the base frame */
        assert_near(k.R_b[CB_L_R_FOOT][i], k.R_b[CB_L_L_FOOT][i], 1e-12);
    }
}

static void test_clean_stance_no_false_alarm(void **state)
{
    (void)state;
    run_t r = {.inj = F_NONE, .t_fault = 20.0, .dur_s = 20.0};
    run(&r);
    wbc_config_t cfg;
    wbc_config_default(&cfg);
    printf("clean stance 20 s: peak |filtered residual| %.4f rad/s (threshold %.4f)\n", r.resid_max,
           cfg.imuchk.rate_thr_rad_s);
    assert_int_equal(r.det_tick, -1);
    assert_true(r.resid_max < 0.5 * cfg.imuchk.rate_thr_rad_s);
    assert_true(r.resid_max > 0.0); /* the residual was evaluated */
}

static void test_nan_detected_in_its_tick_and_fallback_holds_attitude(void **state)
{
    (void)state;
    run_t r = {.inj = F_NAN, .t_fault = 2.0, .dur_s = 5.0};
    run(&r);
    printf("NaN: detected after %d ms, fallback attitude error <= %.3f deg over %d ticks\n",
           r.det_tick, r.att_err_max_deg, r.fallback_ticks);
    assert_int_equal(r.fault, WBC_IMU_NAN);
    assert_int_equal(r.det_tick, 0);
    assert_int_equal(r.fallback_ticks, 3000);
    assert_true(r.att_err_max_deg < 0.3);
}

static void test_frozen_detected_in_frozen_ticks(void **state)
{
    (void)state;
    run_t r = {.inj = F_FROZEN, .t_fault = 2.0, .dur_s = 3.0};
    run(&r);
    wbc_config_t cfg;
    wbc_config_default(&cfg);
    printf("frozen: detected after %d ms\n", r.det_tick);
    assert_int_equal(r.fault, WBC_IMU_FROZEN);
    /* the last live sample plus frozen_ticks - 1 repeats: frozen_ticks equal samples */
    assert_int_equal(r.det_tick, cfg.imuchk.frozen_ticks - 2);
    assert_true(r.att_err_max_deg < 0.3);
}

static void test_gyro_bias_5dps_detected_within_100ms(void **state)
{
    (void)state;
    run_t r = {.inj = F_BIAS, .t_fault = 2.0, .dur_s = 3.0, .bias_rad_s = 5.0 * DEG};
    run(&r);
    printf("gyro bias 5 deg/s: detected after %d ms (target 100 ms)\n", r.det_tick);
    assert_int_equal(r.fault, WBC_IMU_RATE);
    assert_true(r.det_tick >= 0 && r.det_tick <= 100);
    assert_true(r.att_err_max_deg < 0.3);
    /* the opposite sign alike */
    run_t m = {.inj = F_BIAS, .t_fault = 2.0, .dur_s = 3.0, .bias_rad_s = -5.0 * DEG};
    run(&m);
    assert_true(m.fault == WBC_IMU_RATE && m.det_tick >= 0 && m.det_tick <= 100);
}

static void test_gyro_bias_below_threshold_not_flagged(void **state)
{
    (void)state;
    run_t r = {.inj = F_BIAS, .t_fault = 2.0, .dur_s = 4.0, .bias_rad_s = 1.0 * DEG};
    run(&r);
    assert_int_equal(r.det_tick, -1); /* 1 deg/s < 2.86 deg/s: left to the estimator's bias */
}

static void test_rolling_foot_suspends_the_rate_check(void **state)
{
    (void)state;
    run_t r = {.inj = F_BIAS, .t_fault = 2.0, .dur_s = 3.0, .bias_rad_s = 5.0 * DEG, .roll = 1};
    /* with one ankle rolling the feet disagree: no second sensor, no verdict on the rate */
    wbc_config_t cfg;
    wbc_config_default(&cfg);
    static wbc_kin_t k;
    wbc_est_t est;
    wbc_imuchk_t c;
    wbc_est_reset(&est);
    wbc_imuchk_reset(&c);
    int flat = 0;
    for (int i = 0; i < 3000; ++i) {
        double q[CB_N_JOINTS], dq[CB_N_JOINTS];
        posture(i * DT, 1, q, dq);
        wbc_kin_fk(&k, q);
        const double gyro[3] = {0.01 * sin(i * 0.1), r.bias_rad_s, 0.0}; /* noisy: not frozen */
        const double acc[3] = {0.0, 0.0, CB_GRAVITY_M_S2 + 0.01 * cos(i * 0.1)};
        assert_int_equal(wbc_imuchk_check(&c, &cfg.imuchk, &k, dq, gyro, acc, 1, &est, DT),
                         WBC_IMU_OK);
        flat += c.flat;
    }
    assert_true(flat < 300); /* the ankle roll is seen nearly all the time */
    /* no double stance: no kinematic attitude */
    double qk[4], wk[3];
    assert_int_equal(wbc_imuchk_attitude(&c, &k, 0, qk, wk), 0);
}

/* a noiseless IMU on a still robot repeats itself: not a frozen IMU (no base motion in the
 * kinematics); a NaN before the check is armed costs its tick and does not latch */
static void test_still_noiseless_imu_and_early_nan_not_latched(void **state)
{
    (void)state;
    wbc_config_t cfg;
    wbc_config_default(&cfg);
    static wbc_kin_t k;
    wbc_est_t est;
    wbc_imuchk_t c;
    wbc_est_reset(&est);
    wbc_imuchk_reset(&c);
    double q[CB_N_JOINTS], dq[CB_N_JOINTS];
    posture(0.0, 0, q, dq);
    memset(dq, 0, sizeof dq);
    wbc_kin_fk(&k, q);
    const double gyro[3] = {0.0, 0.0, 0.0}, acc[3] = {0.0, 0.0, CB_GRAVITY_M_S2};
    const double nan3[3] = {NAN, NAN, NAN};
    assert_int_equal(wbc_imuchk_check(&c, &cfg.imuchk, &k, dq, nan3, acc, 1, &est, DT),
                     WBC_IMU_NAN);
    assert_int_equal(c.fault, WBC_IMU_OK); /* not armed yet: not latched */
    for (int i = 0; i < 2000; ++i) {
        assert_int_equal(wbc_imuchk_check(&c, &cfg.imuchk, &k, dq, gyro, acc, 1, &est, DT),
                         WBC_IMU_OK);
    }
    assert_true(c.armed && c.frozen_n > 1000);
    assert_int_equal(wbc_imuchk_check(&c, &cfg.imuchk, &k, dq, nan3, acc, 1, &est, DT),
                     WBC_IMU_NAN);
    assert_int_equal(c.fault, WBC_IMU_NAN); /* armed: latched */
}

static void test_config_validation(void **state)
{
    (void)state;
    wbc_imuchk_config_t c;
    wbc_imuchk_config_default(&c);
    assert_true(wbc_imuchk_config_valid(&c));
    c.rate_thr_rad_s = NAN;
    assert_false(wbc_imuchk_config_valid(&c));
    wbc_imuchk_config_default(&c);
    c.frozen_ticks = 1;
    assert_false(wbc_imuchk_config_valid(&c));
    c.enable = 0; /* off: nothing else is read */
    assert_true(wbc_imuchk_config_valid(&c));
    wbc_config_t cfg;
    wbc_config_default(&cfg);
    cfg.imuchk.rate_tau_s = -1.0;
    static wbc_t w;
    assert_int_equal(wbc_init(&w, &cfg), CB_ERR_ARG);
    assert_string_equal(wbc_imuchk_fault_name(WBC_IMU_RATE), "rate");
}

/* wbc_step standing on the zero posture, both feet flat: the IMU goes NaN at 1 s */
static cb_status_t step_nan_imu(int enable, int *kin_ticks)
{
    static wbc_t w;
    static wbc_input_t in;
    static wbc_output_t out;
    wbc_config_t cfg;
    wbc_config_default(&cfg);
    cfg.imuchk.enable = enable;
    assert_int_equal(wbc_init(&w, &cfg), CB_OK);
    wbc_input_default(&in, &cfg);
    in.cmd.mode = WBC_MODE_BALANCE;
    s_rng = 12345;
    cb_status_t last = CB_OK;
    *kin_ticks = 0;
    for (int i = 0; i < 1500; ++i) {
        in.t_us = (int64_t)i * 1000;
        for (int a = 0; a < 3; ++a) {
            in.gyro_rad_s[a] = i >= 1000 ? NAN : 0.002 * gauss();
            in.accel_m_s2[a] = i >= 1000 ? NAN : (a == 2 ? CB_GRAVITY_M_S2 : 0.0) + 0.02 * gauss();
        }
        last = wbc_step(&w, &in, &out);
        if (i < 1000) {
            assert_int_equal(last, CB_OK);
            assert_false(out.flags & WBC_OUT_IMU_KIN);
        }
        if (out.flags & WBC_OUT_IMU_KIN) {
            ++*kin_ticks;
            assert_int_equal(out.imu_fault, WBC_IMU_NAN);
            for (int j = 0; j < CB_N_JOINTS; ++j) {
                assert_true(isfinite(out.tau_Nm[j]));
            }
            /* the zero posture on flat feet: the base is level */
            assert_near(out.base_rpy_w_rad[0], 0.0, 0.005);
            assert_near(out.base_rpy_w_rad[1], 0.0, 0.005);
        }
    }
    return last;
}

static void test_wbc_step_balances_on_the_kinematic_attitude(void **state)
{
    (void)state;
    int kin = 0;
    assert_int_equal(step_nan_imu(1, &kin), CB_OK);
    assert_int_equal(kin, 500);
    assert_int_equal(step_nan_imu(0, &kin), CB_ERR_NAN); /* the paper's estimator alone */
    assert_int_equal(kin, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_synthetic_feet_agree),
        cmocka_unit_test(test_clean_stance_no_false_alarm),
        cmocka_unit_test(test_nan_detected_in_its_tick_and_fallback_holds_attitude),
        cmocka_unit_test(test_frozen_detected_in_frozen_ticks),
        cmocka_unit_test(test_gyro_bias_5dps_detected_within_100ms),
        cmocka_unit_test(test_gyro_bias_below_threshold_not_flagged),
        cmocka_unit_test(test_rolling_foot_suspends_the_rate_check),
        cmocka_unit_test(test_still_noiseless_imu_and_early_nan_not_latched),
        cmocka_unit_test(test_config_validation),
        cmocka_unit_test(test_wbc_step_balances_on_the_kinematic_attitude),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
