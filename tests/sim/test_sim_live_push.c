/* Live pushes (cbsim_add_push, the emulator side of CB_PUSH): a push added while running acts
 * exactly like the same push configured from the start (truth bytes identical every step), a
 * start in the past starts at the current step, bad pushes change nothing, and the 16 slots
 * are reused once their pushes are over. */
#include <math.h>
#include <string.h>

#include "cb_test.h"

#include "cbsim.h"

static const cbsim_push_t k_push = {.link = CB_L_CHEST,
                                    .point_l = {0, 0, 0.25},
                                    .force_w = {-80, 10, 0},
                                    .t_start_s = 0.03,
                                    .duration_s = 0.05,
                                    .profile = CBSIM_PROFILE_HALF_SINE};

static void run(int scripted, int add_at_step, cbsim_truth_t *out, int n_steps)
{
    static cbsim_config_t cfg;
    cbsim_config_default(&cfg);
    if (scripted) {
        cfg.n_pushes = 1;
        cfg.pushes[0] = k_push;
    }
    cbsim_t sim;
    assert_int_equal(cbsim_init(&sim, &cfg), CB_OK);
    static cbsim_actuation_t act;
    memset(&act, 0, sizeof act);
    for (int k = 0; k < n_steps; ++k) {
        if (!scripted && k == add_at_step) {
            int slot = -1;
            assert_int_equal(cbsim_add_push(&sim, &k_push, &slot), CB_OK);
            assert_int_equal(slot, 0);
        }
        assert_int_equal(cbsim_step(&sim, &act, NULL, &out[k]), CB_OK);
    }
    cbsim_destroy(&sim);
}

#define N_STEPS 500 /* 0.1 s */
static cbsim_truth_t s_a[N_STEPS], s_b[N_STEPS];

static void test_live_equals_scripted(void **st)
{
    (void)st;
    run(1, 0, s_a, N_STEPS);
    run(0, 100, s_b, N_STEPS); /* added at t = 0.02 s, before its start (0.03 s) */
    int acted = 0;
    for (int k = 0; k < N_STEPS; ++k) {
        if (k < 100) { /* before the add only the (idle) push slot's reported point differs */
            assert_memory_equal(s_a[k].q_rad, s_b[k].q_rad, sizeof s_a[k].q_rad);
            assert_memory_equal(s_a[k].base_pos_w, s_b[k].base_pos_w, sizeof s_a[k].base_pos_w);
            assert_memory_equal(s_a[k].com_w, s_b[k].com_w, sizeof s_a[k].com_w);
        } else {
            assert_memory_equal(&s_a[k], &s_b[k], sizeof s_a[k]);
        }
        acted += s_b[k].push_force_w[0][0] != 0.0;
    }
    /* half-sine over 0.05 s = 250 steps, zero only at its first step */
    assert_int_equal(acted, 249);
}

static void test_past_start_acts_from_now_and_bad_pushes_change_nothing(void **st)
{
    (void)st;
    static cbsim_config_t cfg;
    cbsim_config_default(&cfg);
    cbsim_t sim;
    assert_int_equal(cbsim_init(&sim, &cfg), CB_OK);
    static cbsim_actuation_t act;
    static cbsim_truth_t tr;
    memset(&act, 0, sizeof act);
    for (int k = 0; k < 50; ++k) {
        assert_int_equal(cbsim_step(&sim, &act, NULL, &tr), CB_OK);
    }
    cbsim_push_t bad[5] = {k_push, k_push, k_push, k_push, k_push};
    bad[0].link = -1;
    bad[1].link = CB_N_LINKS;
    bad[2].duration_s = 0.0;
    bad[3].force_w[1] = NAN;
    bad[4].profile = (cbsim_push_profile_t)7;
    for (int i = 0; i < 5; ++i) {
        int slot = 99;
        assert_int_equal(cbsim_add_push(&sim, &bad[i], &slot), CB_ERR_ARG);
        assert_int_equal(slot, 99);
    }
    cbsim_push_t p = k_push;
    p.t_start_s = 0.0; /* in the past: starts at the next step (t = 0.01 s) */
    p.profile = CBSIM_PROFILE_STEP;
    int slot = -1;
    assert_int_equal(cbsim_add_push(&sim, &p, &slot), CB_OK);
    assert_int_equal(slot, 0); /* the bad ones took no slot */
    assert_int_equal(cbsim_step(&sim, &act, NULL, &tr), CB_OK);
    for (int i = 0; i < 3; ++i) {
        assert_true(tr.push_force_w[0][i] == p.force_w[i]);
    }
    cbsim_destroy(&sim);
}

static void test_slots_are_reused_when_over(void **st)
{
    (void)st;
    static cbsim_config_t cfg;
    cbsim_config_default(&cfg);
    cbsim_t sim;
    assert_int_equal(cbsim_init(&sim, &cfg), CB_OK);
    static cbsim_actuation_t act;
    memset(&act, 0, sizeof act);
    cbsim_push_t p = k_push;
    p.t_start_s = 0.0;
    p.duration_s = 0.002; /* 10 steps */
    p.force_w[0] = -1.0;
    for (int i = 0; i < CBSIM_MAX_PUSHES; ++i) {
        int slot = -1;
        assert_int_equal(cbsim_add_push(&sim, &p, &slot), CB_OK);
        assert_int_equal(slot, i);
    }
    assert_int_equal(cbsim_add_push(&sim, &p, NULL), CB_ERR_RANGE); /* all active */
    for (int k = 0; k < 10; ++k) {
        assert_int_equal(cbsim_step(&sim, &act, NULL, NULL), CB_OK);
    }
    int slot = -1;
    assert_int_equal(cbsim_add_push(&sim, &p, &slot), CB_OK);
    assert_true(slot >= 0 && slot < CBSIM_MAX_PUSHES);
    cbsim_destroy(&sim);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_live_equals_scripted),
        cmocka_unit_test(test_past_start_acts_from_now_and_bad_pushes_change_nothing),
        cmocka_unit_test(test_slots_are_reused_when_over),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
