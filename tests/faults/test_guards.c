/* Issue 11: the last guards before a value leaves an image (firmware/can/cb_can_guard.h) and
 * where a failed CB_ASSERT goes (firmware/common/cb_assert.h). References: IEEE 754 (every
 * NaN / +-Inf bit pattern is caught, every finite value passes untouched, bit for bit) and the
 * CAN codec itself (a guarded command or state always encodes; an unguarded NaN does not). */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "can/cb_can_frames.h"
#include "can/cb_can_guard.h"
#include "cb_assert.h"
#include "cb_test.h"

static float from_bits(uint32_t u)
{
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}

/* NaNs with several payloads and both signs, the two infinities */
static const uint32_t s_bad_bits[] = {0x7fc00000u, 0xffc00000u, 0x7f800001u, 0x7fbfffffu,
                                      0xffffffffu, 0x7f800000u, 0xff800000u};
#define N_BAD (sizeof s_bad_bits / sizeof s_bad_bits[0])

static void fill_cmd(cb_can_cmd_t *c, int n)
{
    memset(c, 0, sizeof *c);
    c->seq = 7;
    for (int s = 0; s < n; ++s) {
        c->slot[s].mode = CB_CAN_MODE_TORQUE;
        c->slot[s].tau_des_Nm = 10.5f + (float)s;
        c->slot[s].q_des_rad = -0.25f * (float)s;
        c->slot[s].dq_des_rad_s = 0.125f;
    }
}

static void test_finite_commands_pass_untouched(void **st)
{
    (void)st;
    cb_can_cmd_t c, ref;
    fill_cmd(&c, CB_CAN_SLOTS_PER_BUS);
    c.slot[2].tau_des_Nm = 3.4e38f;      /* largest finite values and subnormals are finite */
    c.slot[3].q_des_rad = from_bits(1u); /* smallest subnormal */
    ref = c;
    assert_int_equal(cb_can_guard_cmd(&c, CB_CAN_SLOTS_PER_BUS), 0);
    assert_memory_equal(&c, &ref, sizeof c);
    assert_int_equal(cb_can_guard_cmd(NULL, 3), 0);
}

static void test_every_nan_and_inf_becomes_board_damping(void **st)
{
    (void)st;
    for (size_t b = 0; b < N_BAD; ++b) {
        for (int field = 0; field < 3; ++field) {
            for (int slot = 0; slot < CB_CAN_SLOTS_PER_BUS; ++slot) {
                cb_can_cmd_t c;
                fill_cmd(&c, CB_CAN_SLOTS_PER_BUS);
                float *f[3] = {&c.slot[slot].tau_des_Nm, &c.slot[slot].q_des_rad,
                               &c.slot[slot].dq_des_rad_s};
                *f[field] = from_bits(s_bad_bits[b]);
                /* the codec refuses the raw NaN/Inf (it would never reach the bus) */
                cb_can_frame_t fr;
                assert_int_not_equal(cb_can_encode_cmd(0, &c, &fr), CB_OK);
                const cb_can_cmd_t before = c;
                assert_int_equal(cb_can_guard_cmd(&c, CB_CAN_SLOTS_PER_BUS), 1);
                assert_int_equal(c.slot[slot].mode, CB_CAN_MODE_VELOCITY);
                assert_true(c.slot[slot].tau_des_Nm == 0.0f && c.slot[slot].q_des_rad == 0.0f &&
                            c.slot[slot].dq_des_rad_s == 0.0f);
                for (int o = 0; o < CB_CAN_SLOTS_PER_BUS; ++o) { /* the others untouched */
                    if (o != slot) {
                        assert_memory_equal(&c.slot[o], &before.slot[o], sizeof c.slot[o]);
                    }
                }
                assert_int_equal(c.seq, 7);
                /* the guarded command encodes and decodes to damping */
                assert_int_equal(cb_can_encode_cmd(0, &c, &fr), CB_OK);
                int bus = -1;
                cb_can_cmd_t back;
                assert_int_equal(cb_can_decode_cmd(&fr, &bus, &back, NULL), CB_OK);
                assert_int_equal(back.slot[slot].mode, CB_CAN_MODE_VELOCITY);
                assert_true(back.slot[slot].dq_des_rad_s == 0.0f);
            }
        }
    }
    /* only the first n_slots are looked at; n_slots is clamped */
    cb_can_cmd_t c;
    fill_cmd(&c, CB_CAN_SLOTS_PER_BUS);
    c.slot[5].tau_des_Nm = NAN;
    assert_int_equal(cb_can_guard_cmd(&c, 5), 0);
    assert_int_equal(cb_can_guard_cmd(&c, 1000), 1);
    c.slot[0].tau_des_Nm = INFINITY;
    c.slot[1].dq_des_rad_s = -INFINITY;
    assert_int_equal(cb_can_guard_cmd(&c, -3), 0);
    assert_int_equal(cb_can_guard_cmd(&c, CB_CAN_SLOTS_PER_BUS), 2);
}

static void test_state_guard_zeroes_and_latches(void **st)
{
    (void)st;
    cb_can_state_t s = {.seq = 3,
                        .mode = CB_CAN_MODE_TORQUE,
                        .faults = 0,
                        .q_rad = 0.5f,
                        .dq_rad_s = -1.0f,
                        .tau_Nm = 20.0f,
                        .rod_force_N = 900.0f};
    const cb_can_state_t ref = s;
    assert_int_equal(cb_can_guard_state(&s), 0);
    assert_memory_equal(&s, &ref, sizeof s);
    for (size_t b = 0; b < N_BAD; ++b) {
        for (int field = 0; field < 4; ++field) {
            s = ref;
            float *f[4] = {&s.q_rad, &s.dq_rad_s, &s.tau_Nm, &s.rod_force_N};
            *f[field] = from_bits(s_bad_bits[b]);
            cb_can_frame_t fr;
            assert_int_not_equal(cb_can_encode_state(3, &s, &fr), CB_OK);
            assert_int_equal(cb_can_guard_state(&s), 1);
            assert_true(*f[field] == 0.0f);
            assert_true(s.faults & CB_CAN_FAULT_LATCHED);
            assert_int_equal(cb_can_encode_state(3, &s, &fr), CB_OK);
            int joint = -1;
            cb_can_state_t back;
            assert_int_equal(cb_can_decode_state(&fr, &joint, &back, NULL), CB_OK);
            assert_int_equal(joint, 3);
            assert_true(back.faults & CB_CAN_FAULT_LATCHED); /* the receiver drops the joint */
        }
    }
    assert_int_equal(cb_can_guard_state(NULL), 0);
}

static void test_valve_guard(void **st)
{
    (void)st;
    for (size_t b = 0; b < N_BAD; ++b) {
        float i = from_bits(s_bad_bits[b]);
        assert_int_equal(cb_guard_valve_current(&i), 1);
        assert_true(i == 0.0f && !signbit(i));
    }
    const float ok[] = {0.0f, -0.0f, 0.01f, -0.04f, 3.4e38f, from_bits(1u)};
    for (size_t k = 0; k < sizeof ok / sizeof ok[0]; ++k) {
        float i = ok[k];
        assert_int_equal(cb_guard_valve_current(&i), 0);
        assert_memory_equal(&i, &ok[k], sizeof i);
    }
    assert_int_equal(cb_guard_valve_current(NULL), 0);
}

static int s_calls;
static int s_line;
static const char *s_expr;
static void handler(const char *file, int line, const char *expr)
{
    (void)file;
    s_calls++;
    s_line = line;
    s_expr = expr;
}

static void test_assert_goes_to_the_handler(void **st)
{
    (void)st;
    cb_assert_reset();
    s_calls = 0;
    int line = -1;
    assert_null(cb_assert_last(&line));
    assert_int_equal(cb_assert_count(), 0);
    CB_ASSERT(1 + 1 == 2); /* holds: nothing happens */
    cb_assert_set_handler(handler);
    CB_ASSERT(1 + 1 == 2);
    assert_int_equal(s_calls, 0);
    const int here = __LINE__ + 1;
    CB_ASSERT(s_calls == 42);
    assert_int_equal(s_calls, 1);
    assert_int_equal(s_line, here);
    assert_string_equal(s_expr, "s_calls == 42");
    assert_int_equal(cb_assert_count(), 1);
    assert_non_null(strstr(cb_assert_last(&line), "test_guards.c"));
    assert_int_equal(line, here);
    assert_string_equal(cb_assert_last_expr(), "s_calls == 42");
    CB_ASSERT(0); /* a second failure: counted and handled, the first one stays recorded */
    assert_int_equal(s_calls, 2);
    assert_int_equal(cb_assert_count(), 2);
    assert_int_equal(line, here);
    cb_assert_last(&line);
    assert_int_equal(line, here);
    cb_assert_set_handler(NULL);
    CB_ASSERT(0);
    assert_int_equal(s_calls, 2); /* no handler: recorded and counted only */
    assert_int_equal(cb_assert_count(), 3);
    cb_assert_reset();
    assert_null(cb_assert_last(NULL));
    assert_null(cb_assert_last_expr());
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_finite_commands_pass_untouched),
        cmocka_unit_test(test_every_nan_and_inf_becomes_board_damping),
        cmocka_unit_test(test_state_guard_zeroes_and_latches),
        cmocka_unit_test(test_valve_guard),
        cmocka_unit_test(test_assert_goes_to_the_handler),
    };
    return cmocka_run_group_tests_name("fault guards", tests, NULL, NULL);
}
