/* Exhaustive bit-flip test of the E2E protection (docs/can.md "End-to-end protection").
 *
 * For every frame type (the 5 command frames, the 34 state frames), every single-bit flip and
 * every double-bit flip of the bits a CAN controller hands over (the 11 ID bits, the 4 DLC
 * bits, every payload bit) is fed to the receive validator of the consuming role; 0 may be
 * accepted. A flip that moves the frame to another ID is fed to the validators of all five
 * buses, each source unprimed (its first frame would be accepted as a new start: the most
 * permissive state). The candidate frame is the valid successor of an accepted one, so any
 * flip the validator missed would be accepted.
 *
 * Controls that show the harness can see an acceptance: the unflipped frame is accepted, and
 * the same single flips *resealed* (the CRC recomputed, as if there were no CRC) are counted:
 * a large share of them is accepted, as before the E2E header (76 % of command flips, 88 % of
 * state flips were accepted with no checksum). */
#include "cb_test.h"

#include <stdio.h>
#include <string.h>

#include "can/cb_can_rx.h"

#define T0 5000000
#define NPOS_MAX (11 + 4 + 8 * CB_CAN_FD_MAX_DLEN)

static const uint8_t dlc_len[16] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};

static int len_to_dlc(int len)
{
    for (int c = 0; c < 16; ++c) {
        if (dlc_len[c] == len) {
            return c;
        }
    }
    return -1;
}

typedef struct {
    cb_can_rx_t rx[CB_CAN_N_BUSES]; /* consuming role, unprimed */
    cb_can_rx_t own;                /* consuming role on the frame's bus, primed */
    long tried, accepted, resealed_tried, resealed_accepted;
} harness_t;

static harness_t H;

/* Applies flip position p (0..10 ID, 11..14 DLC, 15.. payload) to f. */
static void flip(cb_can_frame_t *f, int p)
{
    if (p < 11) {
        f->can_id ^= 1u << p;
    } else if (p < 15) {
        const int code = len_to_dlc(f->len) ^ (1 << (p - 11));
        const int nl = dlc_len[code];
        for (int i = f->len; i < nl; ++i) {
            f->data[i] = 0; /* bytes a longer frame would carry: zero (the codec's padding) */
        }
        f->len = (uint8_t)nl;
    } else {
        const int b = p - 15;
        f->data[b / 8] ^= (uint8_t)(1u << (b % 8));
    }
}

/* Feeds g to the validators; returns the number that accepted it (state restored). */
static int feed(const cb_can_frame_t *g, int id_flipped, int64_t t)
{
    int acc = 0;
    cb_can_msg_t m;
    if (!id_flipped) {
        cb_can_rx_source_t save[CB_CAN_SLOTS_PER_BUS];
        memcpy(save, H.own.src, sizeof save);
        acc += cb_can_rx_process(&H.own, g, t, t, &m, NULL) == CB_CAN_RX_ACCEPTED;
        memcpy(H.own.src, save, sizeof save);
        return acc;
    }
    for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
        acc += cb_can_rx_process(&H.rx[b], g, t, t, &m, NULL) == CB_CAN_RX_ACCEPTED;
        memset(H.rx[b].src, 0, sizeof H.rx[b].src);
    }
    return acc;
}

static void setup_role(cb_can_role_t role, int bus)
{
    cb_can_rx_config_t cfg;
    for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
        assert_int_equal(cb_can_rx_default_config(&cfg, b, role), CB_OK);
        assert_int_equal(cb_can_rx_init(&H.rx[b], &cfg), CB_OK);
    }
    assert_int_equal(cb_can_rx_default_config(&cfg, bus, role), CB_OK);
    assert_int_equal(cb_can_rx_init(&H.own, &cfg), CB_OK);
}

/* prev: the accepted predecessor, f: the candidate (its successor). */
static void exhaust(const cb_can_frame_t *prev, const cb_can_frame_t *f)
{
    cb_can_msg_t m;
    assert_int_equal(cb_can_rx_process(&H.own, prev, T0, T0, &m, NULL), CB_CAN_RX_ACCEPTED);
    const int64_t t = T0 + CB_WBC_PERIOD_US;
    /* control 1: the candidate itself is accepted */
    assert_int_equal(feed(f, 0, t), 1);
    const int npos = 15 + 8 * f->len;
    assert_true(npos <= NPOS_MAX);
    for (int i = 0; i < npos; ++i) {
        cb_can_frame_t g = *f;
        flip(&g, i);
        const int a = feed(&g, i < 11, t);
        H.tried++;
        H.accepted += a;
        if (a) {
            printf("ACCEPTED: id 0x%03x single flip %d\n", (unsigned)f->can_id, i);
        }
        /* control 2: the same flip resealed (payload bits outside the CRC only) */
        if (i >= 15 + 16) {
            cb_can_e2e_seal(&g);
            H.resealed_tried++;
            H.resealed_accepted += feed(&g, 0, t);
        }
        for (int j = i + 1; j < npos; ++j) {
            cb_can_frame_t h = *f;
            flip(&h, i);
            flip(&h, j);
            const int a2 = feed(&h, i < 11 || j < 11, t);
            H.tried++;
            H.accepted += a2;
            if (a2) {
                printf("ACCEPTED: id 0x%03x flips %d %d\n", (unsigned)f->can_id, i, j);
            }
        }
    }
}

static void test_every_command_frame(void **state)
{
    (void)state;
    memset(&H, 0, sizeof H);
    long tried_before = 0;
    for (int bus = 0; bus < CB_CAN_N_BUSES; ++bus) {
        setup_role(CB_CAN_ROLE_BOARD, bus);
        cb_can_cmd_t c;
        memset(&c, 0, sizeof c);
        for (int k = 0; k < CB_CAN_SLOTS_PER_BUS; ++k) {
            const int j = cb_can_joint_of_slot(bus, k);
            if (j < 0) {
                continue;
            }
            /* a balancing command: torque mode, moderate torques inside the joint's limits */
            c.slot[k].mode = k == 3 ? CB_CAN_MODE_POSITION : CB_CAN_MODE_TORQUE;
            c.slot[k].tau_des_Nm = (float)cb_joints[j].effort_Nm * (0.1f + 0.05f * (float)k);
            c.slot[k].q_des_rad = 0.5f * (float)(cb_joints[j].lower_rad + cb_joints[j].upper_rad);
            c.slot[k].dq_des_rad_s = 0.01f * (float)(k - 3);
        }
        cb_can_frame_t prev, f;
        c.seq = 254;
        assert_int_equal(cb_can_encode_cmd(bus, &c, &prev), CB_OK);
        c.seq = 255;
        assert_int_equal(cb_can_encode_cmd(bus, &c, &f), CB_OK);
        exhaust(&prev, &f);
        const long np = 15 + 8 * CB_CAN_CMD_LEN;
        assert_int_equal(H.tried - tried_before, np + np * (np - 1) / 2);
        tried_before = H.tried;
    }
    printf("command frames: %ld single+double flips, %ld accepted; resealed single flips (no "
           "CRC): %ld of %ld accepted (%.1f %%)\n",
           H.tried, H.accepted, H.resealed_accepted, H.resealed_tried,
           100.0 * (double)H.resealed_accepted / (double)H.resealed_tried);
    assert_int_equal(H.accepted, 0);
    assert_true(H.resealed_accepted > H.resealed_tried / 2); /* the harness sees acceptance */
}

static void test_every_state_frame(void **state)
{
    (void)state;
    memset(&H, 0, sizeof H);
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        setup_role(CB_CAN_ROLE_WBC, cb_can_bus_of_joint(j));
        const float qm = 0.5f * (float)(cb_joints[j].lower_rad + cb_joints[j].upper_rad);
        cb_can_state_t s = {.seq = (uint8_t)(17 * j),
                            .mode = CB_CAN_MODE_TORQUE,
                            .faults = 0,
                            .q_rad = qm,
                            .dq_rad_s = 0.2f,
                            .tau_Nm = 0.2f * (float)cb_joints[j].effort_Nm,
                            .rod_force_N = 1500.0f};
        cb_can_frame_t prev, f;
        assert_int_equal(cb_can_encode_state(j, &s, &prev), CB_OK);
        s.seq++;
        s.q_rad += 0.001f;
        assert_int_equal(cb_can_encode_state(j, &s, &f), CB_OK);
        exhaust(&prev, &f);
    }
    const long np = 15 + 8 * CB_CAN_STATE_LEN;
    assert_int_equal(H.tried, CB_N_JOINTS * (np + np * (np - 1) / 2));
    printf("state frames: %ld single+double flips, %ld accepted; resealed single flips (no "
           "CRC): %ld of %ld accepted (%.1f %%)\n",
           H.tried, H.accepted, H.resealed_accepted, H.resealed_tried,
           100.0 * (double)H.resealed_accepted / (double)H.resealed_tried);
    assert_int_equal(H.accepted, 0);
    assert_true(H.resealed_accepted > H.resealed_tried / 2);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_every_command_frame),
        cmocka_unit_test(test_every_state_frame),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
