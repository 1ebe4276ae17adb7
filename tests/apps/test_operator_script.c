/* Scripted operator (firmware/apps/operator_script.c), issue 22's keys: the analytic task
 * target velocity of (33) against a central difference of the streamed targets, the known
 * force profile of §IV-C, the asymmetric CoP box of §III-D, CoM-relative task targets, and a
 * clear refusal of every malformed value (nothing loaded half-way). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cb_test.h"

#include "math/cb_math3.h"
#include "operator/operator_script.h"

static op_script_t g_s;
static char g_err[200];
static const char *const PATH = "build/test-operator-script.json";

static cb_status_t load(const char *text)
{
    FILE *f = fopen(PATH, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
    cb_status_t st = op_script_load(&g_s, PATH, g_err, (int)sizeof g_err);
    remove(PATH);
    return st;
}

static const char *const SCRIPT =
    "{\"commands\": [{\"t_s\": 0.0, \"mode\": \"GCOMP\"}, {\"t_s\": 0.5, \"mode\": \"BALANCE\"},"
    " {\"t_s\": 1.0, \"task\": {\"frame\": \"r_hand_point\", \"offset_m\": [0.1, 0, 0],"
    " \"kp_N_m\": 300, \"kd_N_s_m\": 30, \"relative_to\": \"com\"}, \"ramp_s\": 1.0}],"
    " \"trajectories\": [{\"kind\": \"task_sine\", \"frame\": \"r_hand_point\", \"t_s\": 2.5,"
    " \"t_stop_s\": 9, \"amplitude_m\": [0.02, 0.03, 0.04], \"freq_hz\": 0.5}],"
    " \"pushes\": [{\"link\": \"pelvis\", \"force_N\": [1, 0, 0], \"t_s\": 1, \"duration_s\": 1},"
    " {\"link\": \"r_hand\", \"force_N\": [60, 0, -10], \"t_s\": 3.0, \"duration_s\": 1.0,"
    " \"profile\": \"half_sine\"}],"
    " \"known_forces\": [1], \"cop_box_x_m\": [-0.05, 0.10]}";

/* runs the script to now_us (1 ms ticks), returns the last streamed task 0 target */
static void run_to(int64_t *t_us, int64_t until_us, wbc_output_t *out, double pos[3])
{
    cb_command_t c;
    for (; *t_us <= until_us; *t_us += 1000) {
        if (op_script_due(&g_s, *t_us, out, &c) && (c.set_mask & CMD_SET_TASKS)) {
            memcpy(pos, c.task_pos_w[0], sizeof c.task_pos_w[0]);
        }
    }
}

static void test_task_velocity_is_the_derivative_of_the_target(void **state)
{
    (void)state;
    assert_int_equal(load(SCRIPT), CB_OK);
    wbc_output_t out;
    memset(&out, 0, sizeof out);
    out.com_w_m[2] = 0.85;
    out.task_w_m[0][0] = 0.3; /* hand point at task start */
    out.task_w_m[0][2] = 0.9;
    int64_t t = 0;
    double p0[3], p1[3], v[3], age;
    /* CoM-relative: the reference is the hand point minus the CoM */
    run_to(&t, 1500000, &out, p0);
    assert_true(g_s.task_com_relative[0]);
    assert_near(p0[2], 0.9 - 0.85, 1e-12);
    /* during the ramp (1.0-2.0 s): velocity = offset / ramp */
    assert_int_equal(op_script_task_velocity(&g_s, 0, p0, t, v, &age), 1);
    assert_near(v[0], 0.1, 1e-9);
    assert_near(v[1], 0.0, 1e-12);
    assert_true(age >= 0.0 && age < 0.0105);
    /* during the sine: analytic derivative vs the central difference of two commands 10 ms
     * apart (error O(w^3 A dt^2) < 1e-5 m/s) */
    run_to(&t, 3300000, &out, p0);
    double vs[3];
    assert_int_equal(op_script_task_velocity(&g_s, 0, p0, t, vs, &age), 1);
    int64_t t0 = g_s.task_sent_us;
    run_to(&t, t0 + 20000, &out, p1);
    assert_int_equal(op_script_task_velocity(&g_s, 0, p1, t, v, &age), 1);
    for (int k = 0; k < 3; ++k) {
        double fd = (p1[k] - p0[k]) / 0.02;
        assert_near(0.5 * (vs[k] + v[k]), fd, 2e-4);
    }
    assert_true(fabs(v[2]) > 0.01);
    /* a setpoint that is not the script's last one (a live command) has no velocity */
    p1[0] += 1e-3;
    assert_int_equal(op_script_task_velocity(&g_s, 0, p1, t, v, &age), 0);
    g_s.task_vel_on = 0;
    p1[0] -= 1e-3;
    assert_int_equal(op_script_task_velocity(&g_s, 0, p1, t, v, &age), 0);
}

static void test_known_force_profile_and_cop_box(void **state)
{
    (void)state;
    assert_int_equal(load(SCRIPT), CB_OK);
    assert_near(g_s.wbc_defaults.cop_x_min_m, -0.05, 0.0);
    assert_near(g_s.wbc_defaults.cop_x_max_m, 0.10, 0.0);
    assert_int_equal(g_s.n_known, 1);
    double f[3];
    op_script_known_force(&g_s, 0, 3500000, f); /* the half-sine's peak */
    assert_near(f[0], 60.0, 1e-9);
    assert_near(f[2], -10.0, 1e-9);
    op_script_known_force(&g_s, 0, 3250000, f);
    assert_near(f[0], 60.0 * sin(M_PI * 0.25), 1e-9);
    op_script_known_force(&g_s, 0, 4000000, f); /* ended */
    assert_near(f[0], 0.0, 0.0);
    op_script_known_force(&g_s, 1, 3500000, f); /* another hand */
    assert_near(f[0], 0.0, 0.0);
    /* without the keys: the symmetric box, no known force, velocity on */
    assert_int_equal(load("{\"commands\": []}"), CB_OK);
    assert_near(g_s.wbc_defaults.cop_x_min_m, -g_s.wbc_defaults.cop_limit_x_m, 0.0);
    assert_int_equal(g_s.n_known, 0);
    assert_int_equal(g_s.task_vel_on, 1);
}

static void test_malformed_keys_are_refused(void **state)
{
    (void)state;
    static const char *const bad[] = {
        "{\"cop_box_x_m\": [0.05, 0.10]}",
        "{\"cop_box_x_m\": [-0.05]}",
        "{\"cop_box_x_m\": [-2, 0.1]}",
        "{\"cop_box_x_m\": \"wide\"}",
        "{\"task_velocity\": 1}",
        "{\"pushes\": [{\"link\": \"pelvis\", \"force_N\": [1, 0, 0], \"t_s\": 1, "
        "\"duration_s\": 1}], \"known_forces\": [0]}",
        "{\"pushes\": [], \"known_forces\": [3]}",
        "{\"pushes\": [{\"link\": \"r_hand\", \"force_N\": [1, 0, 0], \"t_s\": 1, "
        "\"duration_s\": 0}], \"known_forces\": [0]}",
        "{\"commands\": [{\"t_s\": 1, \"task\": {\"frame\": \"r_hand_point\", "
        "\"relative_to\": \"moon\"}}]}",
        /* §III-C orientation tasks: frame, gains, step, sine, times, types, duplicates */
        "{\"orient_tasks\": {\"frame\": \"r_hand_point\"}}",
        "{\"orient_tasks\": [{\"frame\": \"r_hand_point\", \"t_s\": 1, \"kp_Nm_rad\": 1, "
        "\"kd_Nm_s_rad\": 0, \"kp\": 5}]}",
        "{\"orient_tasks\": [{\"frame\": \"head\", \"t_s\": 1, \"kp_Nm_rad\": 1, "
        "\"kd_Nm_s_rad\": 0}]}",
        "{\"orient_tasks\": [{\"frame\": \"r_hand_point\", \"kp_Nm_rad\": 1, "
        "\"kd_Nm_s_rad\": 0}]}",
        "{\"orient_tasks\": [{\"frame\": \"r_hand_point\", \"t_s\": 1, \"kp_Nm_rad\": -1, "
        "\"kd_Nm_s_rad\": 0}]}",
        "{\"orient_tasks\": [{\"frame\": \"r_hand_point\", \"t_s\": 1, \"kp_Nm_rad\": 1e4, "
        "\"kd_Nm_s_rad\": 0}]}",
        "{\"orient_tasks\": [{\"frame\": \"r_hand_point\", \"t_s\": 1, \"kp_Nm_rad\": 1, "
        "\"kd_Nm_s_rad\": 0, \"step_rad\": [0, 0, 2]}]}",
        "{\"orient_tasks\": [{\"frame\": \"r_hand_point\", \"t_s\": 1, \"kp_Nm_rad\": 1, "
        "\"kd_Nm_s_rad\": 0, \"step_rad\": [0, 0]}]}",
        "{\"orient_tasks\": [{\"frame\": \"r_hand_point\", \"t_s\": 1, \"kp_Nm_rad\": 1, "
        "\"kd_Nm_s_rad\": 0, \"step_t_s\": 0.5}]}",
        "{\"orient_tasks\": [{\"frame\": \"r_hand_point\", \"t_s\": 1, \"kp_Nm_rad\": 1, "
        "\"kd_Nm_s_rad\": 0, \"sine_axis\": [0, 0, 0], \"sine_amplitude_rad\": 0.1}]}",
        "{\"orient_tasks\": [{\"frame\": \"r_hand_point\", \"t_s\": 1, \"kp_Nm_rad\": 1, "
        "\"kd_Nm_s_rad\": 0, \"sine_amplitude_rad\": 0.9, \"sine_freq_hz\": 10}]}",
        "{\"orient_tasks\": [{\"frame\": \"r_hand_point\", \"t_s\": 1, \"kp_Nm_rad\": 1, "
        "\"kd_Nm_s_rad\": 0, \"sine_t_s\": 3, \"sine_t_stop_s\": 2}]}",
        "{\"orient_tasks\": [{\"frame\": \"r_hand_point\", \"t_s\": 1, \"kp_Nm_rad\": 1, "
        "\"kd_Nm_s_rad\": 0, \"sine_freq_hz\": \"fast\"}]}",
        "{\"orient_tasks\": [{\"frame\": \"r_hand_point\", \"t_s\": 1, \"kp_Nm_rad\": 1, "
        "\"kd_Nm_s_rad\": 0}, {\"frame\": \"r_hand_point\", \"t_s\": 2, \"kp_Nm_rad\": 1, "
        "\"kd_Nm_s_rad\": 0}]}",
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        assert_int_equal(load(SCRIPT), CB_OK);
        assert_int_equal(load(bad[i]), CB_ERR_RANGE);
        assert_true(strlen(g_err) > 10);
        /* nothing applied half-way: a refused file leaves the empty default script */
        assert_int_equal(g_s.n_cmds, 0);
        assert_int_equal(g_s.n_traj, 0);
        assert_int_equal(g_s.n_known, 0);
        assert_int_equal(g_s.n_orient, 0);
        assert_near(g_s.wbc_defaults.cop_x_min_m, -g_s.wbc_defaults.cop_limit_x_m, 0.0);
        assert_near(g_s.wbc_defaults.cop_x_max_m, g_s.wbc_defaults.cop_limit_x_m, 0.0);
    }
}

/* §III-C: the orientation target E(t) = exp(sine) exp(step) and its analytic angular velocity
 * against a central difference of E: (E(t+h) - E(t-h)) / 2h E(t)^T = [w]x. */
static void test_orient_target_and_its_rate(void **state)
{
    (void)state;
    assert_int_equal(
        load("{\"orient_tasks\": [{\"frame\": \"l_hand_point\", \"t_s\": 1.0, "
             "\"kp_Nm_rad\": 20, \"kd_Nm_s_rad\": 2, \"step_rad\": [0, 0, 0.3], "
             "\"step_t_s\": 1.5, \"sine_axis\": [2, 0, 0], \"sine_amplitude_rad\": 0.2, "
             "\"sine_freq_hz\": 0.5, \"sine_t_s\": 3.0, \"sine_t_stop_s\": 6.0}]}"),
        CB_OK);
    double E[9], w[3], kp, kd;
    int64_t t0;
    assert_int_equal(op_script_orient_target(&g_s, 1, 900000, E, w, &kp, &kd, &t0), 0);
    assert_int_equal(op_script_orient_target(&g_s, 0, 2000000, E, w, &kp, &kd, &t0), 0);
    assert_int_equal(op_script_orient_target(&g_s, 1, 1200000, E, w, &kp, &kd, &t0), 1);
    assert_near(kp, 20.0, 0.0);
    assert_near(kd, 2.0, 0.0);
    assert_true(t0 == 1000000);
    for (int i = 0; i < 9; ++i) { /* before the step: hold (identity) */
        assert_near(E[i], (i % 4 == 0) ? 1.0 : 0.0, 1e-15);
    }
    assert_int_equal(op_script_orient_target(&g_s, 1, 2000000, E, w, &kp, &kd, &t0), 1);
    assert_near(E[3], sin(0.3), 1e-12); /* Rz(0.3) */
    assert_near(E[0], cos(0.3), 1e-12);
    assert_near(w[0], 0.0, 0.0);
    const int64_t tq = 3300000, h = 1000; /* during the sine */
    double Ep[9], Em[9], D[9], W[9], wq[3], wd[3];
    assert_int_equal(op_script_orient_target(&g_s, 1, tq + h, Ep, wd, &kp, &kd, &t0), 1);
    assert_int_equal(op_script_orient_target(&g_s, 1, tq - h, Em, wd, &kp, &kd, &t0), 1);
    assert_int_equal(op_script_orient_target(&g_s, 1, tq, E, wq, &kp, &kd, &t0), 1);
    for (int i = 0; i < 9; ++i) {
        D[i] = (Ep[i] - Em[i]) / (2e-6 * (double)h);
    }
    cb_m3_mul_t(D, E, W);
    const double wfd[3] = {0.5 * (W[7] - W[5]), 0.5 * (W[2] - W[6]), 0.5 * (W[3] - W[1])};
    const double expect = 0.2 * 2.0 * M_PI * 0.5 * cos(2.0 * M_PI * 0.5 * 0.3);
    assert_near(wq[0], expect, 1e-12); /* the axis was normalised */
    for (int i = 0; i < 3; ++i) {
        assert_near(wq[i], wfd[i], 1e-6); /* O(h^2) */
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_task_velocity_is_the_derivative_of_the_target),
        cmocka_unit_test(test_known_force_profile_and_cop_box),
        cmocka_unit_test(test_malformed_keys_are_refused),
        cmocka_unit_test(test_orient_target_and_its_rate),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
