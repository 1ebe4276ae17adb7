/* Scripted operator (firmware/apps/operator_script.c), issue 22's keys: the analytic task
 * target velocity of (33) against a central difference of the streamed targets, the known
 * force profile of §IV-C, the asymmetric CoP box of §III-D, CoM-relative task targets, and a
 * clear refusal of every malformed value (nothing loaded half-way). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cb_test.h"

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
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        assert_int_equal(load(SCRIPT), CB_OK);
        assert_int_equal(load(bad[i]), CB_ERR_RANGE);
        assert_true(strlen(g_err) > 10);
        /* nothing applied half-way: a refused file leaves the empty default script */
        assert_int_equal(g_s.n_cmds, 0);
        assert_int_equal(g_s.n_traj, 0);
        assert_int_equal(g_s.n_known, 0);
        assert_near(g_s.wbc_defaults.cop_x_min_m, -g_s.wbc_defaults.cop_limit_x_m, 0.0);
        assert_near(g_s.wbc_defaults.cop_x_max_m, g_s.wbc_defaults.cop_limit_x_m, 0.0);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_task_velocity_is_the_derivative_of_the_target),
        cmocka_unit_test(test_known_force_profile_and_cop_box),
        cmocka_unit_test(test_malformed_keys_are_refused),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
