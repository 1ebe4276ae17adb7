/* Receive validator (firmware/can/cb_can_rx.h): every bad-frame case is rejected with its own
 * reason, counted, and never applied (output untouched, sequence state unchanged). */
#include "cb_test.h"

#include <string.h>

#include "can/cb_can_rx.h"

#define T0 1000000

typedef struct {
    cb_can_rx_t rx;
    cb_can_msg_t out;
    cb_can_msg_t untouched;
} fx_t;

static int setup_wbc(void **state)
{
    static fx_t fx;
    cb_can_rx_config_t cfg;
    assert_int_equal(cb_can_rx_default_config(&cfg, CB_CAN_BUS_L_LEG, CB_CAN_ROLE_WBC), CB_OK);
    assert_int_equal(cb_can_rx_init(&fx.rx, &cfg), CB_OK);
    memset(&fx.out, 0xA5, sizeof(fx.out));
    fx.untouched = fx.out;
    *state = &fx;
    return 0;
}

static int setup_board(void **state)
{
    static fx_t fx;
    cb_can_rx_config_t cfg;
    assert_int_equal(cb_can_rx_default_config(&cfg, CB_CAN_BUS_R_ARM, CB_CAN_ROLE_BOARD), CB_OK);
    assert_int_equal(cb_can_rx_init(&fx.rx, &cfg), CB_OK);
    memset(&fx.out, 0xA5, sizeof(fx.out));
    fx.untouched = fx.out;
    *state = &fx;
    return 0;
}

static cb_can_frame_t knee_state(uint8_t seq, float q)
{
    const cb_can_state_t s = {
        .seq = seq, .mode = CB_CAN_MODE_TORQUE, .q_rad = q, .tau_Nm = 40.0f, .rod_force_N = 900.0f};
    cb_can_frame_t f;
    assert_int_equal(cb_can_encode_state(CB_J_L_KNEE, &s, &f), CB_OK);
    return f;
}

static cb_can_frame_t arm_cmd(uint8_t seq, float tau_elbow)
{
    cb_can_cmd_t c;
    memset(&c, 0, sizeof(c));
    c.seq = seq;
    const int k = cb_can_slot_of_joint(CB_J_R_ELBOW);
    c.slot[k] = (cb_can_joint_cmd_t){CB_CAN_MODE_TORQUE, tau_elbow, -1.0f, 0.5f};
    cb_can_frame_t f;
    assert_int_equal(cb_can_encode_cmd(CB_CAN_BUS_R_ARM, &c, &f), CB_OK);
    return f;
}

/* Expects a rejection for `reason`, nothing applied, exactly one more count. */
static void expect_reject(fx_t *fx, const cb_can_frame_t *f, int64_t t, int64_t now,
                          cb_can_reject_t reason)
{
    const uint32_t before = fx->rx.stats.rejected[reason];
    const uint32_t total = fx->rx.stats.rejected_total;
    const uint32_t acc = fx->rx.stats.accepted;
    cb_can_reject_t why = CB_CAN_REJ_COUNT;
    assert_int_equal(cb_can_rx_process(&fx->rx, f, t, now, &fx->out, &why), CB_ERR_FRAME);
    assert_int_equal(why, reason);
    assert_int_equal(fx->rx.stats.last_reason, reason);
    assert_int_equal(fx->rx.stats.last_reject_id, f->can_id);
    assert_int_equal(fx->rx.stats.rejected[reason], before + 1);
    assert_int_equal(fx->rx.stats.rejected_total, total + 1);
    assert_int_equal(fx->rx.stats.accepted, acc);
    assert_memory_equal(&fx->out, &fx->untouched, sizeof(fx->out));
}

static void expect_accept(fx_t *fx, const cb_can_frame_t *f, int64_t t, int64_t now)
{
    cb_can_msg_t m;
    assert_int_equal(cb_can_rx_process(&fx->rx, f, t, now, &m, NULL), CB_CAN_RX_ACCEPTED);
}

static void test_accepts_valid_state(void **state)
{
    fx_t *fx = *state;
    const cb_can_frame_t f = knee_state(10, 1.2f);
    cb_can_msg_t m;
    assert_int_equal(cb_can_rx_process(&fx->rx, &f, T0, T0 + 100, &m, NULL), CB_CAN_RX_ACCEPTED);
    assert_int_equal(m.kind, CB_CAN_MSG_STATE);
    assert_int_equal(m.joint, CB_J_L_KNEE);
    assert_int_equal(m.bus, CB_CAN_BUS_L_LEG);
    assert_int_equal(m.t_us, T0);
    assert_near(m.state.q_rad, 1.2, 1e-6);
    assert_near(m.state.tau_Nm, 40.0, 1e-4);
    assert_int_equal(fx->rx.stats.accepted, 1);
    assert_int_equal(fx->rx.stats.resyncs, 1);
}

static void test_unknown_id(void **state)
{
    fx_t *fx = *state;
    cb_can_frame_t f = knee_state(1, 0.5f);
    f.can_id = 0x123; /* not a CB ID */
    expect_reject(fx, &f, T0, T0, CB_CAN_REJ_UNKNOWN_ID);
    f = knee_state(1, 0.5f);
    f.can_id = cb_can_state_id(CB_J_R_KNEE); /* a valid joint, but on another bus */
    expect_reject(fx, &f, T0, T0, CB_CAN_REJ_UNKNOWN_ID);
    f = knee_state(1, 0.5f);
    f.can_id |= CB_CAN_EFF_FLAG; /* 29-bit ID */
    expect_reject(fx, &f, T0, T0, CB_CAN_REJ_UNKNOWN_ID);
    f.can_id = cb_can_cmd_id(CB_CAN_BUS_R_LEG); /* a command of another bus */
    expect_reject(fx, &f, T0, T0, CB_CAN_REJ_UNKNOWN_ID);
}

static void test_own_bus_command_is_ignored_by_wbc(void **state)
{
    fx_t *fx = *state;
    cb_can_cmd_t c;
    memset(&c, 0, sizeof(c));
    cb_can_frame_t f;
    assert_int_equal(cb_can_encode_cmd(CB_CAN_BUS_L_LEG, &c, &f), CB_OK);
    assert_int_equal(cb_can_rx_process(&fx->rx, &f, T0, T0, &fx->out, NULL), CB_CAN_RX_IGNORED);
    assert_int_equal(fx->rx.stats.ignored, 1);
    assert_int_equal(fx->rx.stats.rejected_total, 0);
    assert_memory_equal(&fx->out, &fx->untouched, sizeof(fx->out));
}

static void test_wrong_length(void **state)
{
    fx_t *fx = *state;
    const uint8_t lens[] = {0, 8, 12, 15, 20, 64};
    for (size_t i = 0; i < sizeof(lens); ++i) {
        cb_can_frame_t f = knee_state(1, 0.5f);
        f.len = lens[i];
        expect_reject(fx, &f, T0, T0, CB_CAN_REJ_LENGTH);
    }
}

static void test_format(void **state)
{
    fx_t *fx = *state;
    cb_can_frame_t f = knee_state(1, 0.5f);
    f.flags = 0; /* a classic CAN frame with the right ID */
    f.len = 8;
    expect_reject(fx, &f, T0, T0, CB_CAN_REJ_FORMAT);
    f = knee_state(1, 0.5f);
    f.can_id |= CB_CAN_RTR_FLAG;
    expect_reject(fx, &f, T0, T0, CB_CAN_REJ_FORMAT);
}

static void test_stale(void **state)
{
    fx_t *fx = *state;
    const cb_can_frame_t f = knee_state(1, 0.5f);
    const int64_t age = fx->rx.cfg.max_age_us + 1;
    expect_reject(fx, &f, T0, T0 + age, CB_CAN_REJ_STALE);
    expect_accept(fx, &f, T0, T0 + age - 1); /* same frame, fresh enough: accepted */
}

static void test_duplicate_and_out_of_order(void **state)
{
    fx_t *fx = *state;
    cb_can_frame_t f = knee_state(250, 0.5f);
    expect_accept(fx, &f, T0, T0);
    expect_reject(fx, &f, T0 + 1000, T0 + 1000, CB_CAN_REJ_DUPLICATE);
    f = knee_state(249, 0.5f);
    expect_reject(fx, &f, T0 + 1000, T0 + 1000, CB_CAN_REJ_OUT_OF_ORDER);
    f = knee_state(100, 0.5f); /* 150 behind 250 (mod 256) */
    expect_reject(fx, &f, T0 + 1000, T0 + 1000, CB_CAN_REJ_OUT_OF_ORDER);
    /* gaps up to CB_CAN_E2E_MAX_DELTA are accepted and counted; the wrap 255 -> 0 is in order */
    f = knee_state(253, 0.5f);
    expect_accept(fx, &f, T0 + 2000, T0 + 2000);
    f = knee_state(2, 0.5f);
    expect_accept(fx, &f, T0 + 3000, T0 + 3000);
    f = knee_state(2 + CB_CAN_E2E_MAX_DELTA, 0.5f);
    expect_accept(fx, &f, T0 + 4000, T0 + 4000);
    assert_int_equal(fx->rx.stats.lost, 2 + 4 + (CB_CAN_E2E_MAX_DELTA - 1));
    f = knee_state(3 + 2 * CB_CAN_E2E_MAX_DELTA, 0.5f); /* one more than allowed: a jump */
    expect_reject(fx, &f, T0 + 5000, T0 + 5000, CB_CAN_REJ_OUT_OF_ORDER);
    /* other boards have their own counters */
    const cb_can_state_t s = {.seq = 2, .q_rad = 0.1f};
    cb_can_frame_t g;
    assert_int_equal(cb_can_encode_state(CB_J_L_HIP_FLEX, &s, &g), CB_OK);
    expect_accept(fx, &g, T0 + 3000, T0 + 3000);
}

static void test_resync_after_silence(void **state)
{
    fx_t *fx = *state;
    cb_can_frame_t f = knee_state(50, 0.5f);
    expect_accept(fx, &f, T0, T0);
    f = knee_state(10, 0.5f); /* the board rebooted: counter restarted */
    expect_reject(fx, &f, T0 + 1000, T0 + 1000, CB_CAN_REJ_OUT_OF_ORDER);
    const int64_t later = T0 + fx->rx.cfg.resync_us + 1;
    expect_accept(fx, &f, later, later);
    assert_int_equal(fx->rx.stats.resyncs, 2);
    /* without the silence: the jump is confirmed by the next frame, which is applied */
    f = knee_state(200, 0.5f);
    expect_reject(fx, &f, later + 1000, later + 1000, CB_CAN_REJ_OUT_OF_ORDER);
    f = knee_state(201, 0.5f);
    expect_accept(fx, &f, later + 2000, later + 2000);
    assert_int_equal(fx->rx.stats.resyncs, 3);
    assert_int_equal(fx->rx.src[cb_can_slot_of_joint(CB_J_L_KNEE)].seq, 201);
}

/* The hole of the old rule (any step of 1..127 accepted): a counter with bit 6 flipped (here
 * sealed, as if the CRC had missed it) was committed and the next 64 genuine frames were
 * rejected as out of order. Now the jump is held pending and the genuine frames go on. */
static void test_counter_jump_needs_confirmation(void **state)
{
    fx_t *fx = *state;
    cb_can_frame_t f = knee_state(20, 0.5f);
    expect_accept(fx, &f, T0, T0);
    f = knee_state(20 ^ 0x40, 0.5f);
    expect_reject(fx, &f, T0 + 500, T0 + 500, CB_CAN_REJ_OUT_OF_ORDER);
    for (int i = 1; i <= 64; ++i) {
        f = knee_state((uint8_t)(20 + i), 0.5f);
        expect_accept(fx, &f, T0 + 1000 * i, T0 + 1000 * i);
    }
    assert_int_equal(fx->rx.stats.lost, 0);
    assert_int_equal(fx->rx.stats.rejected_total, 1);
    /* two unrelated jumps do not confirm each other */
    f = knee_state(150, 0.5f);
    expect_reject(fx, &f, T0 + 70000, T0 + 70000, CB_CAN_REJ_OUT_OF_ORDER);
    f = knee_state(10, 0.5f);
    expect_reject(fx, &f, T0 + 71000, T0 + 71000, CB_CAN_REJ_OUT_OF_ORDER);
    /* a jump frame with a bad value is not remembered: its successor is still a jump */
    f = knee_state(150, 5.0f); /* q beyond the knee's plausible range */
    expect_reject(fx, &f, T0 + 72000, T0 + 72000, CB_CAN_REJ_OUT_OF_ORDER);
    f = knee_state(151, 0.5f);
    expect_reject(fx, &f, T0 + 73000, T0 + 73000, CB_CAN_REJ_OUT_OF_ORDER);
    f = knee_state(152, 0.5f); /* confirms 151 */
    expect_accept(fx, &f, T0 + 74000, T0 + 74000);
}

static void test_nan_raw_value(void **state)
{
    fx_t *fx = *state;
    cb_can_frame_t f = knee_state(1, 0.5f);
    f.data[10] = 0x00, f.data[11] = 0x80; /* tau raw -32768 */
    cb_can_e2e_seal(&f);
    expect_reject(fx, &f, T0, T0, CB_CAN_REJ_NAN);
}

static void test_out_of_range_state(void **state)
{
    fx_t *fx = *state;
    const float qmax = (float)cb_joints[CB_J_L_KNEE].upper_rad + CB_CAN_STATE_Q_MARGIN_RAD;
    cb_can_frame_t f = knee_state(1, qmax + 0.01f);
    expect_reject(fx, &f, T0, T0, CB_CAN_REJ_RANGE);
    f = knee_state(1, (float)cb_joints[CB_J_L_KNEE].lower_rad - 0.3f);
    expect_reject(fx, &f, T0, T0, CB_CAN_REJ_RANGE);
    const cb_can_state_t s = {.seq = 1, .tau_Nm = 1500.0f}; /* > 2 x 600 N.m */
    assert_int_equal(cb_can_encode_state(CB_J_L_KNEE, &s, &f), CB_OK);
    expect_reject(fx, &f, T0, T0, CB_CAN_REJ_RANGE);
    f = knee_state(1, 0.5f);
    f.data[3] = (uint8_t)((f.data[3] & 0xF0) | 0x09); /* mode 9 */
    cb_can_e2e_seal(&f);
    expect_reject(fx, &f, T0, T0, CB_CAN_REJ_RANGE);
    /* a rejected frame does not advance the counter: seq 1 is still accepted */
    f = knee_state(1, 0.5f);
    expect_accept(fx, &f, T0, T0);
}

static void test_counters_per_reason(void **state)
{
    fx_t *fx = *state;
    cb_can_frame_t f = knee_state(1, 0.5f);
    f.len = 8;
    cb_can_msg_t m;
    for (int i = 0; i < 3; ++i) {
        assert_int_equal(cb_can_rx_process(&fx->rx, &f, T0, T0, &m, NULL), CB_ERR_FRAME);
    }
    f = knee_state(1, 0.5f);
    f.can_id = 0x7FF;
    assert_int_equal(cb_can_rx_process(&fx->rx, &f, T0, T0, &m, NULL), CB_ERR_FRAME);
    assert_int_equal(fx->rx.stats.rejected[CB_CAN_REJ_LENGTH], 3);
    assert_int_equal(fx->rx.stats.rejected[CB_CAN_REJ_UNKNOWN_ID], 1);
    assert_int_equal(fx->rx.stats.rejected_total, 4);
    assert_string_equal(cb_can_reject_str(fx->rx.stats.last_reason), "UNKNOWN_ID");
}

/* ---- board role: command frames ------------------------------------------------------- */
static void test_board_accepts_cmd_ignores_states(void **state)
{
    fx_t *fx = *state;
    const cb_can_frame_t f = arm_cmd(3, 50.0f);
    cb_can_msg_t m;
    assert_int_equal(cb_can_rx_process(&fx->rx, &f, T0, T0, &m, NULL), CB_CAN_RX_ACCEPTED);
    assert_int_equal(m.kind, CB_CAN_MSG_CMD);
    const int k = cb_can_slot_of_joint(CB_J_R_ELBOW);
    assert_int_equal(m.cmd.slot[k].mode, CB_CAN_MODE_TORQUE);
    assert_near(m.cmd.slot[k].tau_des_Nm, 50.0, 1e-4);
    assert_near(m.cmd.slot[k].q_des_rad, -1.0, 1e-4);
    /* another board's state frame on the same bus is normal traffic: ignored */
    const cb_can_state_t s = {.seq = 1};
    cb_can_frame_t g;
    assert_int_equal(cb_can_encode_state(CB_J_R_WRIST_ROT, &s, &g), CB_OK);
    assert_int_equal(cb_can_rx_process(&fx->rx, &g, T0, T0, &m, NULL), CB_CAN_RX_IGNORED);
    /* a state from another bus is not */
    assert_int_equal(cb_can_encode_state(CB_J_L_WRIST_ROT, &s, &g), CB_OK);
    expect_reject(fx, &g, T0, T0, CB_CAN_REJ_UNKNOWN_ID);
}

static void test_board_rejects_bad_commands(void **state)
{
    fx_t *fx = *state;
    cb_can_frame_t f = arm_cmd(3, 50.0f);
    expect_accept(fx, &f, T0, T0);
    expect_reject(fx, &f, T0 + 1000, T0 + 1000, CB_CAN_REJ_DUPLICATE);
    /* tau_des beyond the elbow's effort limit (100 N.m): the whole frame is rejected */
    f = arm_cmd(4, 120.0f);
    expect_reject(fx, &f, T0 + 1000, T0 + 1000, CB_CAN_REJ_RANGE);
    /* q_des outside the joint limits of another joint in the frame */
    f = arm_cmd(4, 10.0f);
    f.data[6 + 6 * 0 + 2] = 0x10, f.data[6 + 6 * 0 + 3] = 0x27; /* shoulder q_des = 1.0 > 0.8 */
    cb_can_e2e_seal(&f);
    expect_reject(fx, &f, T0 + 1000, T0 + 1000, CB_CAN_REJ_RANGE);
    f = arm_cmd(4, 10.0f);
    f.data[3] = (uint8_t)((f.data[3] & ~0x07u) | 0x06u); /* mode 6 in slot 0 */
    cb_can_e2e_seal(&f);
    expect_reject(fx, &f, T0 + 1000, T0 + 1000, CB_CAN_REJ_RANGE);
    f = arm_cmd(4, 10.0f);
    f.data[6] = 0x00, f.data[7] = 0x80; /* tau_des raw -32768: NaN */
    cb_can_e2e_seal(&f);
    expect_reject(fx, &f, T0 + 1000, T0 + 1000, CB_CAN_REJ_NAN);
    f = arm_cmd(4, 10.0f);
    f.data[6] = 0x00, f.data[7] = 0x80; /* the same, not sealed */
    expect_reject(fx, &f, T0 + 1000, T0 + 1000, CB_CAN_REJ_CRC);
    f = arm_cmd(4, 10.0f);
    f.len = 32;
    expect_reject(fx, &f, T0 + 1000, T0 + 1000, CB_CAN_REJ_LENGTH);
    f = arm_cmd(4, 10.0f);
    f.data[5] |= 0xE0; /* reserved bits 45..47 */
    cb_can_e2e_seal(&f);
    expect_reject(fx, &f, T0 + 1000, T0 + 1000, CB_CAN_REJ_FORMAT);
    f = arm_cmd(4, 10.0f);
    expect_accept(fx, &f, T0 + 1000, T0 + 1000);
    f = arm_cmd(3, 10.0f);
    expect_reject(fx, &f, T0 + 2000, T0 + 2000, CB_CAN_REJ_OUT_OF_ORDER);
    expect_reject(fx, &f, T0, T0 + 2000 + fx->rx.cfg.max_age_us, CB_CAN_REJ_STALE);
}

static void test_init_validates(void **state)
{
    (void)state;
    cb_can_rx_config_t cfg;
    cb_can_rx_t rx;
    assert_int_equal(cb_can_rx_default_config(&cfg, 5, CB_CAN_ROLE_WBC), CB_OK);
    assert_int_equal(cb_can_rx_init(&rx, &cfg), CB_ERR_ARG);
    assert_int_equal(cb_can_rx_default_config(&cfg, 0, CB_CAN_ROLE_WBC), CB_OK);
    cfg.cmd_limits[3].q_min_rad = NAN;
    assert_int_equal(cb_can_rx_init(&rx, &cfg), CB_ERR_ARG);
    assert_int_equal(cb_can_rx_default_config(&cfg, 0, CB_CAN_ROLE_WBC), CB_OK);
    assert_near(cfg.cmd_limits[CB_J_R_KNEE].tau_max_Nm, cb_joints[CB_J_R_KNEE].effort_Nm, 1e-3);
    /* 1.5 x 21 MPa x pi/4 x (32 mm)^2 = 25.3 kN */
    assert_near(cfg.state_limits[CB_J_R_KNEE].rod_force_max_N, 25334.0, 5.0);
    assert_int_equal(cb_can_rx_init(&rx, &cfg), CB_OK);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_accepts_valid_state, setup_wbc),
        cmocka_unit_test_setup(test_unknown_id, setup_wbc),
        cmocka_unit_test_setup(test_own_bus_command_is_ignored_by_wbc, setup_wbc),
        cmocka_unit_test_setup(test_wrong_length, setup_wbc),
        cmocka_unit_test_setup(test_format, setup_wbc),
        cmocka_unit_test_setup(test_stale, setup_wbc),
        cmocka_unit_test_setup(test_duplicate_and_out_of_order, setup_wbc),
        cmocka_unit_test_setup(test_resync_after_silence, setup_wbc),
        cmocka_unit_test_setup(test_counter_jump_needs_confirmation, setup_wbc),
        cmocka_unit_test_setup(test_nan_raw_value, setup_wbc),
        cmocka_unit_test_setup(test_out_of_range_state, setup_wbc),
        cmocka_unit_test_setup(test_counters_per_reason, setup_wbc),
        cmocka_unit_test_setup(test_board_accepts_cmd_ignores_states, setup_board),
        cmocka_unit_test_setup(test_board_rejects_bad_commands, setup_board),
        cmocka_unit_test(test_init_validates),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
