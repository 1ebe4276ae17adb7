/* Codec and bus map of firmware/can/cb_can_frames.h. Independent references: the model's joint
 * names and classes for the bus map, hand-computed byte vectors for the wire layout, and the
 * quantisation bound (scale / 2) for round trips. The DBC round trips (C <-> cantools) are in
 * tests/can/test_can_dbc.py. */
#include "cb_test.h"

#include <string.h>

#include "can/cb_can_frames.h"

static uint32_t rng_state = 12345u;
static float urand(float lo, float hi)
{
    rng_state = rng_state * 1664525u + 1013904223u;
    return lo + (hi - lo) * (float)(rng_state >> 8) / 16777216.0f;
}

static int expected_bus(int j)
{
    const char *n = cb_joints[j].name;
    switch (cb_joints[j].cls) {
    case CB_JOINT_CLASS_LEG: return n[0] == 'r' ? CB_CAN_BUS_R_LEG : CB_CAN_BUS_L_LEG;
    case CB_JOINT_CLASS_ARM: return n[0] == 'r' ? CB_CAN_BUS_R_ARM : CB_CAN_BUS_L_ARM;
    default: return CB_CAN_BUS_TORSO_NECK;
    }
}

static void test_bus_map_matches_model(void **state)
{
    (void)state;
    int count[CB_CAN_N_BUSES] = {0};
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        const int b = cb_can_bus_of_joint(j);
        assert_int_equal(b, expected_bus(j));
        const int k = cb_can_slot_of_joint(j);
        assert_true(k >= 0 && k < CB_CAN_SLOTS_PER_BUS);
        assert_int_equal(cb_can_joint_of_slot(b, k), j);
        count[b]++;
    }
    int total = 0;
    for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
        assert_int_equal(cb_can_bus_n_joints(b), count[b]);
        total += count[b];
    }
    assert_int_equal(total, CB_N_JOINTS);
    assert_int_equal(count[CB_CAN_BUS_TORSO_NECK], 6);
    assert_int_equal(cb_can_joint_of_slot(CB_CAN_BUS_TORSO_NECK, 6), -1);
    assert_int_equal(cb_can_bus_of_joint(-1), CB_ERR_ARG);
    assert_int_equal(cb_can_bus_of_joint(CB_N_JOINTS), CB_ERR_ARG);
    assert_int_equal(cb_can_cmd_id(3), 0x103);
    assert_int_equal(cb_can_state_id(33), 0x221);
    assert_string_equal(cb_can_bus_name(CB_CAN_BUS_TORSO_NECK), "torso_neck");
}

static void random_cmd(int bus, cb_can_cmd_t *c)
{
    memset(c, 0, sizeof(*c));
    c->seq = (uint8_t)(rng_state >> 3);
    for (int k = 0; k < CB_CAN_SLOTS_PER_BUS; ++k) {
        if (cb_can_joint_of_slot(bus, k) < 0) {
            continue;
        }
        c->slot[k].mode = (cb_can_mode_t)((int)urand(0.0f, 4.99f));
        c->slot[k].tau_des_Nm = urand(-1600.0f, 1600.0f);
        c->slot[k].q_des_rad = urand(-3.2f, 3.2f);
        c->slot[k].dq_des_rad_s = urand(-32.0f, 32.0f);
    }
}

static void test_cmd_round_trip(void **state)
{
    (void)state;
    for (int it = 0; it < 200; ++it) {
        const int bus = it % CB_CAN_N_BUSES;
        cb_can_cmd_t in, out;
        random_cmd(bus, &in);
        cb_can_frame_t f;
        assert_int_equal(cb_can_encode_cmd(bus, &in, &f), CB_OK);
        assert_int_equal(f.can_id, 0x100u + (uint32_t)bus);
        assert_int_equal(f.len, 48);
        assert_true(f.flags & CB_CAN_FL_FDF);
        assert_true(f.flags & CB_CAN_FL_BRS);
        int b = -1;
        cb_can_reject_t why = CB_CAN_REJ_COUNT;
        assert_int_equal(cb_can_decode_cmd(&f, &b, &out, &why), CB_OK);
        assert_int_equal(b, bus);
        assert_int_equal(out.seq, in.seq);
        for (int k = 0; k < CB_CAN_SLOTS_PER_BUS; ++k) {
            assert_int_equal(out.slot[k].mode, in.slot[k].mode);
            /* quantisation: half a step plus float rounding */
            assert_near(out.slot[k].tau_des_Nm, in.slot[k].tau_des_Nm, 0.025 + 2e-4);
            assert_near(out.slot[k].q_des_rad, in.slot[k].q_des_rad, 0.5e-4 + 1e-6);
            assert_near(out.slot[k].dq_des_rad_s, in.slot[k].dq_des_rad_s, 0.5e-3 + 1e-5);
        }
    }
}

static void test_state_round_trip(void **state)
{
    (void)state;
    for (int it = 0; it < 200; ++it) {
        const int j = it % CB_N_JOINTS;
        cb_can_state_t in = {.seq = (uint8_t)it,
                             .mode = (cb_can_mode_t)(it % CB_CAN_N_MODES),
                             .faults = (uint16_t)((it * 37u) & CB_CAN_FAULT_MASK),
                             .q_rad = urand(-8.0f, 8.0f),
                             .dq_rad_s = urand(-32.0f, 32.0f),
                             .tau_Nm = urand(-1600.0f, 1600.0f),
                             .rod_force_N = urand(-32000.0f, 32000.0f)};
        cb_can_state_t out;
        cb_can_frame_t f;
        assert_int_equal(cb_can_encode_state(j, &in, &f), CB_OK);
        assert_int_equal(f.can_id, 0x200u + (uint32_t)j);
        assert_int_equal(f.len, 16);
        int jj = -1;
        assert_int_equal(cb_can_decode_state(&f, &jj, &out, NULL), CB_OK);
        assert_int_equal(jj, j);
        assert_int_equal(out.seq, in.seq);
        assert_int_equal(out.mode, in.mode);
        assert_int_equal(out.faults, in.faults);
        assert_near(out.q_rad, in.q_rad, 0.5e-6 + 1e-6);
        assert_near(out.dq_rad_s, in.dq_rad_s, 0.5e-3 + 1e-5);
        assert_near(out.tau_Nm, in.tau_Nm, 0.025 + 2e-4);
        assert_near(out.rod_force_N, in.rod_force_N, 0.5 + 4e-3);
    }
}

/* Hand-computed wire bytes (docs/can.md layout). The CRC bytes come from an independent
 * implementation: Python's binascii.crc_hqx(data[2:] + data_id.to_bytes(2, "little"), 0xFFFF),
 * which is CRC-16/CCITT-FALSE, the AUTOSAR Profile 5 CRC. */
static void test_state_wire_bytes(void **state)
{
    (void)state;
    const cb_can_state_t s = {.seq = 0x2A,
                              .mode = CB_CAN_MODE_TORQUE,
                              .faults = CB_CAN_FAULT_VALVE | CB_CAN_FAULT_LATCHED, /* 0x804 */
                              .q_rad = 1.0f,     /* raw 1000000 = 0x0F4240 */
                              .dq_rad_s = -0.5f, /* raw -500 = 0xFE0C */
                              .tau_Nm = -10.0f,  /* raw -200 = 0xFF38 */
                              .rod_force_N = 300.0f /* raw 300 = 0x012C */};
    cb_can_frame_t f;
    assert_int_equal(cb_can_encode_state(CB_J_L_KNEE, &s, &f), CB_OK);
    const uint8_t expect[16] = {0x14, 0x82, /* CRC 0x8214 */
                                0x2A, 0x41, 0x80, 0x40, 0x42, 0x0F, 0x0C,
                                0xFE, 0x38, 0xFF, 0x2C, 0x01, 0x00, 0x00};
    assert_memory_equal(f.data, expect, 16);
    assert_int_equal(f.can_id, 0x20A);
}

static void test_cmd_wire_bytes(void **state)
{
    (void)state;
    cb_can_cmd_t c;
    memset(&c, 0, sizeof(c));
    c.seq = 7;
    c.slot[0] = (cb_can_joint_cmd_t){CB_CAN_MODE_TORQUE, 12.5f, 0.1f, -0.002f};
    c.slot[6] = (cb_can_joint_cmd_t){CB_CAN_MODE_CLEAR_FAULTS, -0.05f, -1.0f, 0.0f};
    cb_can_frame_t f;
    assert_int_equal(cb_can_encode_cmd(CB_CAN_BUS_R_ARM, &c, &f), CB_OK);
    uint8_t expect[48] = {0};
    expect[0] = 0x93; /* CRC 0x2693 (little endian) */
    expect[1] = 0x26;
    expect[2] = 7;    /* counter */
    expect[3] = 0x01; /* slot 0 mode in bits 24..26 */
    expect[5] = 0x10; /* slot 6 mode 4 in bits 42..44: bit 44 = bit 4 of byte 5 */
    expect[6] = 0xFA; /* 12.5 / 0.05 = 250 */
    expect[8] = 0xE8; /* 0.1 / 1e-4 = 1000 = 0x03E8 */
    expect[9] = 0x03;
    expect[10] = 0xFE; /* -2 = 0xFFFE */
    expect[11] = 0xFF;
    expect[42] = 0xFF; /* -1 */
    expect[43] = 0xFF;
    expect[44] = 0xF0; /* -10000 = 0xD8F0 */
    expect[45] = 0xD8;
    assert_memory_equal(f.data, expect, 48);
}

static void test_encode_refuses_nan_and_range(void **state)
{
    (void)state;
    cb_can_cmd_t c;
    memset(&c, 0, sizeof(c));
    cb_can_frame_t f, before;
    memset(&f, 0x5A, sizeof(f));
    before = f;
    c.slot[2].tau_des_Nm = NAN;
    assert_int_equal(cb_can_encode_cmd(0, &c, &f), CB_ERR_NAN);
    c.slot[2].tau_des_Nm = INFINITY;
    assert_int_equal(cb_can_encode_cmd(0, &c, &f), CB_ERR_NAN);
    c.slot[2].tau_des_Nm = 1700.0f; /* > 32767 * 0.05 */
    assert_int_equal(cb_can_encode_cmd(0, &c, &f), CB_ERR_RANGE);
    c.slot[2].tau_des_Nm = -1638.4f; /* raw -32768 is the NaN marker: never produced */
    assert_int_equal(cb_can_encode_cmd(0, &c, &f), CB_ERR_RANGE);
    c.slot[2].tau_des_Nm = 0.0f;
    c.slot[2].mode = (cb_can_mode_t)9;
    assert_int_equal(cb_can_encode_cmd(0, &c, &f), CB_ERR_ARG);
    c.slot[2].mode = CB_CAN_MODE_OFF;
    /* unused slot of the torso/neck bus must stay zero */
    c.slot[6].tau_des_Nm = 1.0f;
    assert_int_equal(cb_can_encode_cmd(CB_CAN_BUS_TORSO_NECK, &c, &f), CB_ERR_ARG);
    assert_int_equal(cb_can_encode_cmd(CB_CAN_BUS_L_ARM, &c, &f), CB_OK); /* used there */
    assert_int_equal(cb_can_encode_cmd(5, &c, &before), CB_ERR_ARG);
    cb_can_state_t s = {.q_rad = 9.0f}; /* > 8.388607 */
    memset(&f, 0x5A, sizeof(f));
    before = f;
    assert_int_equal(cb_can_encode_state(0, &s, &f), CB_ERR_RANGE);
    s.q_rad = 0.0f;
    s.rod_force_N = NAN;
    assert_int_equal(cb_can_encode_state(0, &s, &f), CB_ERR_NAN);
    s.rod_force_N = 0.0f;
    s.faults = 0x1000;
    assert_int_equal(cb_can_encode_state(0, &s, &f), CB_ERR_ARG);
    assert_memory_equal(&f, &before, sizeof(f)); /* nothing written on failure */
}

/* The CRC against the standard check value of CRC-16/CCITT-FALSE (the AUTOSAR
 * Crc_CalculateCRC16 check value, "123456789" -> 0x29B1) and its continuation property. */
static void test_crc16_check_value(void **state)
{
    (void)state;
    const uint8_t msg[9] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
    assert_int_equal(cb_can_crc16(0xFFFFu, msg, 9), 0x29B1);
    assert_int_equal(cb_can_crc16(cb_can_crc16(0xFFFFu, msg, 4), msg + 4, 5), 0x29B1);
    assert_int_equal(cb_can_crc16(0xFFFFu, msg, 0), 0xFFFF);
    cb_can_frame_t f;
    memset(&f, 0, sizeof(f));
    assert_false(cb_can_e2e_ok(NULL));
    f.len = 2; /* too short for the header */
    assert_false(cb_can_e2e_ok(&f));
    cb_can_e2e_seal(&f);
    assert_int_equal(f.data[0], 0);
}

static void test_decode_structure_errors(void **state)
{
    (void)state;
    cb_can_state_t s = {.q_rad = 0.5f};
    cb_can_frame_t f, g;
    assert_int_equal(cb_can_encode_state(5, &s, &f), CB_OK);
    cb_can_state_t out;
    memset(&out, 0xA5, sizeof(out));
    const cb_can_state_t untouched = out;
    int j = -1;
    cb_can_reject_t why;
    g = f;
    g.len = 12;
    assert_int_equal(cb_can_decode_state(&g, &j, &out, &why), CB_ERR_FRAME);
    assert_int_equal(why, CB_CAN_REJ_LENGTH);
    g = f;
    g.data[9] ^= 0x10; /* one bit flipped: the E2E CRC no longer matches */
    assert_int_equal(cb_can_decode_state(&g, &j, &out, &why), CB_ERR_FRAME);
    assert_int_equal(why, CB_CAN_REJ_CRC);
    g = f;
    g.can_id = 0x206; /* a frame of joint 5 under joint 6's ID: data ID differs */
    assert_int_equal(cb_can_decode_state(&g, &j, &out, &why), CB_ERR_FRAME);
    assert_int_equal(why, CB_CAN_REJ_CRC);
    g = f;
    g.data[15] = 1; /* reserved byte (sealed: only the reserved check can see it) */
    cb_can_e2e_seal(&g);
    assert_int_equal(cb_can_decode_state(&g, &j, &out, &why), CB_ERR_FRAME);
    assert_int_equal(why, CB_CAN_REJ_FORMAT);
    g = f;
    g.flags = 0; /* classic frame */
    assert_int_equal(cb_can_decode_state(&g, &j, &out, &why), CB_ERR_FRAME);
    assert_int_equal(why, CB_CAN_REJ_FORMAT);
    g = f;
    g.can_id = 0x222; /* joint 34 does not exist */
    assert_int_equal(cb_can_decode_state(&g, &j, &out, &why), CB_ERR_FRAME);
    assert_int_equal(why, CB_CAN_REJ_UNKNOWN_ID);
    g = f;
    g.can_id |= CB_CAN_EFF_FLAG;
    assert_int_equal(cb_can_decode_state(&g, &j, &out, &why), CB_ERR_FRAME);
    assert_int_equal(why, CB_CAN_REJ_UNKNOWN_ID);
    g = f;
    g.data[5] = 0x00, g.data[6] = 0x00, g.data[7] = 0x80; /* raw -2^23: NaN marker */
    cb_can_e2e_seal(&g);
    assert_int_equal(cb_can_decode_state(&g, &j, &out, &why), CB_ERR_FRAME);
    assert_int_equal(why, CB_CAN_REJ_NAN);
    g = f;
    g.data[3] = 0x07; /* mode 7 */
    cb_can_e2e_seal(&g);
    assert_int_equal(cb_can_decode_state(&g, &j, &out, &why), CB_ERR_FRAME);
    assert_int_equal(why, CB_CAN_REJ_RANGE);
    assert_memory_equal(&out, &untouched, sizeof(out));

    cb_can_cmd_t c;
    memset(&c, 0, sizeof(c));
    assert_int_equal(cb_can_encode_cmd(CB_CAN_BUS_TORSO_NECK, &c, &f), CB_OK);
    cb_can_cmd_t cout;
    int b;
    g = f;
    g.data[5] = 0x20; /* reserved bits 45..47 */
    cb_can_e2e_seal(&g);
    assert_int_equal(cb_can_decode_cmd(&g, &b, &cout, &why), CB_ERR_FRAME);
    assert_int_equal(why, CB_CAN_REJ_FORMAT);
    g = f;
    g.data[5] = 0x20; /* the same, not sealed: the CRC sees it first */
    assert_int_equal(cb_can_decode_cmd(&g, &b, &cout, &why), CB_ERR_FRAME);
    assert_int_equal(why, CB_CAN_REJ_CRC);
    g = f;
    g.data[3] = 0x07; /* slot 0 mode 7 (3 bits) */
    cb_can_e2e_seal(&g);
    assert_int_equal(cb_can_decode_cmd(&g, &b, &cout, &why), CB_ERR_FRAME);
    assert_int_equal(why, CB_CAN_REJ_RANGE);
    g = f;
    g.data[43] = 1; /* unused slot 6 of torso_neck carries data */
    cb_can_e2e_seal(&g);
    assert_int_equal(cb_can_decode_cmd(&g, &b, &cout, &why), CB_ERR_FRAME);
    assert_int_equal(why, CB_CAN_REJ_FORMAT);
    g = f;
    g.len = 64;
    assert_int_equal(cb_can_decode_cmd(&g, &b, &cout, &why), CB_ERR_FRAME);
    assert_int_equal(why, CB_CAN_REJ_LENGTH);
    g = f;
    g.can_id = 0x105;
    assert_int_equal(cb_can_decode_cmd(&g, &b, &cout, &why), CB_ERR_FRAME);
    assert_int_equal(why, CB_CAN_REJ_UNKNOWN_ID);
    g = f;
    g.can_id |= CB_CAN_RTR_FLAG;
    assert_int_equal(cb_can_decode_cmd(&g, &b, &cout, &why), CB_ERR_FRAME);
    assert_int_equal(why, CB_CAN_REJ_FORMAT);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bus_map_matches_model),
        cmocka_unit_test(test_cmd_round_trip),
        cmocka_unit_test(test_state_round_trip),
        cmocka_unit_test(test_state_wire_bytes),
        cmocka_unit_test(test_crc16_check_value),
        cmocka_unit_test(test_cmd_wire_bytes),
        cmocka_unit_test(test_encode_refuses_nan_and_range),
        cmocka_unit_test(test_decode_structure_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
