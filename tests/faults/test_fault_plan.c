/* Scenario fault plan (firmware/port/hil/cb_fault_plan.h): parsing, errors, activity windows,
 * deterministic draws. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "cb_test.h"
#include "can/cb_can_frames.h"
#include "cb_model.h"
#include "port/hil/cb_fault_plan.h"

static char s_json[4096];

static cb_status_t parse(cb_fault_plan_t *p, const char *faults, char *err)
{
    snprintf(s_json, sizeof s_json, "{\"seed\": 7, \"faults\": %s}", faults);
    return cb_fault_plan_parse(p, s_json, err, 200);
}

static void test_every_kind_round_trips(void **st)
{
    (void)st;
    /* every kind of the table parses with its target and its parameters at their defaults */
    for (int k = 1; k < CB_FAULT_N_KINDS; ++k) {
        const cb_fault_kind_info_t *ki = cb_fault_kind_info((cb_fault_kind_t)k);
        assert_non_null(ki);
        assert_int_equal(cb_fault_kind_by_name(ki->name), k);
        char entry[256];
        const char *tgt = ki->target == CB_FAULT_TARGET_BUS     ? ", \"bus\": \"%s\""
                          : ki->target == CB_FAULT_TARGET_JOINT ? ", \"joint\": \"%s\""
                          : ki->target == CB_FAULT_TARGET_AXIS  ? ", \"axis\": \"%s\""
                                                                : "%s";
        const char *tname = ki->target == CB_FAULT_TARGET_BUS     ? cb_can_bus_name(2)
                            : ki->target == CB_FAULT_TARGET_JOINT ? cb_joints[5].name
                            : ki->target == CB_FAULT_TARGET_AXIS  ? "y"
                                                                  : "";
        char tpart[96];
        snprintf(tpart, sizeof tpart, tgt, tname);
        snprintf(entry, sizeof entry, "[{\"kind\": \"%s\", \"t_s\": 1.5, \"dur_s\": 0.25%s}]",
                 ki->name, tpart);
        cb_fault_plan_t p;
        char err[200] = "";
        assert_int_equal(parse(&p, entry, err), CB_OK);
        assert_int_equal(p.n, 1);
        assert_int_equal(p.f[0].kind, k);
        assert_true(p.f[0].t0_us == 1500000 && p.f[0].t1_us == 1750000);
        int want = ki->target == CB_FAULT_TARGET_BUS     ? 2
                   : ki->target == CB_FAULT_TARGET_JOINT ? 5
                   : ki->target == CB_FAULT_TARGET_AXIS  ? 1
                                                         : -1;
        assert_int_equal(p.f[0].target, want);
        for (int i = 0; i < ki->n_params; ++i) {
            assert_true(p.f[0].p[i] == ki->def[i]);
            assert_true(ki->lo[i] <= ki->def[i] && ki->def[i] <= ki->hi[i]);
        }
    }
}

static void test_params_and_windows(void **st)
{
    (void)st;
    cb_fault_plan_t p;
    char err[200] = "";
    assert_int_equal(parse(&p,
                           "[{\"kind\": \"can_loss\", \"t_s\": 2, \"dur_s\": 1, \"bus\": \"r_leg\","
                           " \"rate\": 0.25, \"burst\": 3},"
                           " {\"kind\": \"supply_drop\", \"t_s\": 3, \"to_MPa\": 15}]",
                           err),
                     CB_OK);
    assert_int_equal(p.n, 2);
    assert_true(p.f[0].p[0] == 0.25 && p.f[0].p[1] == 3);
    assert_true(p.f[1].p[0] == 15 && p.f[1].p[1] == 0); /* ramp_s default: sudden */
    assert_true(p.f[1].t1_us == INT64_MAX);             /* no dur_s: to the end */
    int bus = 0;
    while (strcmp(cb_can_bus_name(bus), "r_leg") != 0) {
        ++bus;
    }
    assert_null(cb_fault_active(&p, CB_FAULT_CAN_LOSS, bus, 1999999));
    assert_ptr_equal(cb_fault_active(&p, CB_FAULT_CAN_LOSS, bus, 2000000), &p.f[0]);
    assert_ptr_equal(cb_fault_active(&p, CB_FAULT_CAN_LOSS, -1, 2999999), &p.f[0]);
    assert_null(cb_fault_active(&p, CB_FAULT_CAN_LOSS, bus, 3000000)); /* end exclusive */
    assert_null(cb_fault_active(&p, CB_FAULT_CAN_LOSS, bus + 1, 2500000));
    assert_ptr_equal(cb_fault_active(&p, CB_FAULT_SUPPLY_DROP, -1, 1000000000), &p.f[1]);
    assert_true(cb_fault_plan_has_layer(&p, CB_FAULT_LAYER_CAN));
    assert_true(cb_fault_plan_has_layer(&p, CB_FAULT_LAYER_HYDRAULIC));
    assert_false(cb_fault_plan_has_layer(&p, CB_FAULT_LAYER_COMPUTE));
}

/* Issue 21: wbc_die's restart_after_s (0 by default: no restart), read into p[0]. */
static void test_wbc_die_restart_after(void **st)
{
    (void)st;
    cb_fault_plan_t p;
    char err[200] = "";
    assert_int_equal(parse(&p, "[{\"kind\": \"wbc_die\", \"t_s\": 1.5}]", err), CB_OK);
    assert_int_equal(p.n, 1);
    assert_true(p.f[0].p[0] == 0.0);
    assert_int_equal(
        parse(&p, "[{\"kind\": \"wbc_die\", \"t_s\": 1.5, \"restart_after_s\": 1.25}]", err),
        CB_OK);
    assert_int_equal(p.f[0].kind, CB_FAULT_WBC_DIE);
    assert_int_equal(p.f[0].t0_us, 1500000);
    assert_true(p.f[0].p[0] == 1.25);
}

static void test_errors_name_the_entry_and_leave_the_plan(void **st)
{
    (void)st;
    static const struct {
        const char *faults, *msg;
    } bad[] = {
        {"[{\"kind\": \"can_los\", \"t_s\": 1}]", "faults[0]: unknown kind 'can_los'"},
        {"[{\"t_s\": 1}]", "faults[0]: 'kind' missing"},
        {"[{\"kind\": \"wbc_die\"}]", "faults[0] (wbc_die): 't_s' missing"},
        {"[{\"kind\": \"wbc_die\", \"t_s\": 1}, {\"kind\": \"can_loss\", \"t_s\": 1}]",
         "faults[1] (can_loss): 'bus' missing"},
        {"[{\"kind\": \"can_loss\", \"t_s\": 1, \"bus\": \"can9\"}]",
         "faults[0] (can_loss): unknown bus 'can9'"},
        {"[{\"kind\": \"board_dead\", \"t_s\": 1, \"joint\": \"NOSE\"}]",
         "faults[0] (board_dead): unknown joint 'NOSE'"},
        {"[{\"kind\": \"gyro_bias\", \"t_s\": 1, \"axis\": \"w\"}]",
         "faults[0] (gyro_bias): unknown axis 'w'"},
        {"[{\"kind\": \"supply_drop\", \"t_s\": 1, \"to_MPa\": 30}]",
         "faults[0] (supply_drop): 'to_MPa' = 30 outside [0, 21]"},
        {"[{\"kind\": \"supply_drop\", \"t_s\": 1, \"to_MPa\": \"low\"}]",
         "faults[0] (supply_drop): 'to_MPa' must be a number"},
        {"[{\"kind\": \"supply_drop\", \"t_s\": 1, \"rate\": 0.1}]",
         "faults[0] (supply_drop): unknown key 'rate'"},
        {"[{\"kind\": \"wbc_die\", \"t_s\": -1}]", "faults[0] (wbc_die): 't_s' = -1 outside"},
        {"{\"kind\": \"wbc_die\"}", "'faults' must be a list"},
        {"[3]", "faults[0]: not an object"},
        /* issue 21: a restarted WBC */
        {"[{\"kind\": \"wbc_die\", \"t_s\": 1, \"restart_after_s\": -0.5}]",
         "faults[0] (wbc_die): 'restart_after_s' = -0.5 outside [0, 600]"},
        {"[{\"kind\": \"wbc_die\", \"t_s\": 1, \"restart_after_s\": \"soon\"}]",
         "faults[0] (wbc_die): 'restart_after_s' must be a number"},
        {"[{\"kind\": \"wbc_die\", \"t_s\": 1, \"restart_after_s\": 1}, {\"kind\": "
         "\"wbc_die\", \"t_s\": 3}]",
         "faults[0] (wbc_die): 'restart_after_s' needs it to be the only wbc_die (2 found)"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        cb_fault_plan_t p;
        memset(&p, 0x5a, sizeof p);
        p.n = 99;
        char err[200] = "";
        assert_int_not_equal(parse(&p, bad[i].faults, err), CB_OK);
        if (strstr(err, bad[i].msg) == NULL) {
            print_error("case %zu: got '%s', want '%s'\n", i, err, bad[i].msg);
            fail();
        }
        assert_int_equal(p.n, 99); /* untouched */
    }
    cb_fault_plan_t p;
    char err[200];
    assert_int_equal(cb_fault_plan_parse(&p, "not json", err, sizeof err), CB_ERR_ARG);
    assert_int_equal(cb_fault_plan_parse(&p, "{}", err, sizeof err), CB_OK);
    assert_int_equal(p.n, 0);
    assert_int_equal(cb_fault_plan_load(&p, "/nonexistent/x.json", err, sizeof err), CB_ERR_IO);
}

static void test_rand_is_deterministic_and_uniform(void **st)
{
    (void)st;
    cb_fault_plan_t a, b;
    char err[200];
    const char *two = "[{\"kind\": \"can_loss\", \"t_s\": 0, \"bus\": \"r_leg\"},"
                      " {\"kind\": \"can_loss\", \"t_s\": 0, \"bus\": \"l_leg\"}]";
    assert_int_equal(parse(&a, two, err), CB_OK);
    assert_int_equal(parse(&b, two, err), CB_OK);
    double sum = 0, sum2 = 0;
    int same_as_other = 0;
    const int n = 100000;
    for (int i = 0; i < n; ++i) {
        double u = cb_fault_rand(&a.f[0], (uint64_t)i);
        assert_true(u >= 0.0 && u < 1.0);
        assert_true(u == cb_fault_rand(&b.f[0], (uint64_t)i)); /* same scenario, same draws */
        same_as_other += u == cb_fault_rand(&a.f[1], (uint64_t)i);
        sum += u;
        sum2 += u * u;
    }
    /* U(0,1): mean 1/2, variance 1/12; 5 sigma of the sample mean is 0.0046 */
    assert_near(sum / n, 0.5, 0.005);
    assert_near(sum2 / n - (sum / n) * (sum / n), 1.0 / 12.0, 0.002);
    assert_true(same_as_other < 5); /* two faults draw independent sequences */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_every_kind_round_trips),
        cmocka_unit_test(test_params_and_windows),
        cmocka_unit_test(test_errors_name_the_entry_and_leave_the_plan),
        cmocka_unit_test(test_wbc_die_restart_after),
        cmocka_unit_test(test_rand_is_deterministic_and_uniform),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
