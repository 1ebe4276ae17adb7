/* The portable WBC board (firmware/wbc_board) against a fake port: the detection times and
 * reactions docs/faults.md promises, read off the frames the board sends and the reports it
 * makes (not its internal state): a silent arm board is reported 2 ms after its first
 * missing frame and leaves the WBC (velocity-mode damping) while actuating; a leg board lost
 * for 10 ms is a locked joint, two of them start the balance-aware DESCENT (torque frames,
 * locked joints OFF, the CoM target lowered; issue 21); the supply monitor scales the torque
 * limits; a command without the robot key is refused before the mode machine. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <string.h>

#include <cmocka.h>

#include "wbc_board/wbc_board.h"

/* ---- the fake port: a bus of stand-in boards, a frame log, a fault log ---- */
#define MAX_RX 16
static struct {
    cb_can_frame_t rx[CB_CAN_N_BUSES][MAX_RX];
    int64_t rx_t[CB_CAN_N_BUSES][MAX_RX];
    int n_rx[CB_CAN_N_BUSES], rd[CB_CAN_N_BUSES];
    cb_can_frame_t sent[CB_CAN_N_BUSES]; /* last command frame per bus */
    int n_sent;
    cb_board_wbc_fault_t fault[64];
    int n_fault;
} P;

int cb_board_wbc_can_recv(int bus, cb_can_frame_t *f, int64_t *t_us)
{
    if (P.rd[bus] >= P.n_rx[bus]) {
        return 0;
    }
    *f = P.rx[bus][P.rd[bus]];
    *t_us = P.rx_t[bus][P.rd[bus]++];
    return 1;
}

void cb_board_wbc_can_send(int bus, const cb_can_frame_t *f, int64_t now_us)
{
    (void)now_us;
    P.sent[bus] = *f;
    P.n_sent++;
}

void cb_board_wbc_sample(cb_board_wbc_sensors_t *s)
{
    memset(s, 0, sizeof *s);
}

void cb_board_wbc_fault(const cb_board_wbc_fault_t *f)
{
    if (P.n_fault < 64) {
        P.fault[P.n_fault] = *f;
        P.fault[P.n_fault].text = NULL; /* the strings live for the call only */
        P.fault[P.n_fault].target_name = NULL;
        P.n_fault++;
    }
}

static wbc_board_t B;
static const uint8_t KEY[CMD_AUTH_KEY_LEN] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
static const int64_t NONCE = 0x1234567;
static uint8_t s_seq[CB_N_JOINTS];
static int s_silent = -1;  /* joint whose board stops answering */
static int s_silent2 = -1; /* a second one */
static double s_supply_Pa = CB_SUPPLY_PA;

/* every board answers (state frame, OFF, at rest), except s_silent */
static void boards_answer(int64_t now_us)
{
    memset(P.n_rx, 0, sizeof P.n_rx);
    memset(P.rd, 0, sizeof P.rd);
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        if (j == s_silent || j == s_silent2) {
            continue;
        }
        cb_can_state_t st;
        memset(&st, 0, sizeof st);
        st.seq = s_seq[j]++;
        st.mode = CB_CAN_MODE_OFF;
        const int b = cb_can_bus_of_joint(j);
        assert_int_equal(cb_can_encode_state(j, &st, &P.rx[b][P.n_rx[b]]), CB_OK);
        P.rx_t[b][P.n_rx[b]++] = now_us - 100;
    }
}

/* one 1 kHz tick of the board, in cb_wbc_fw's order */
static void tick(int k, const cb_command_t *c)
{
    const int64_t now_us = (int64_t)k * CB_WBC_PERIOD_US;
    boards_answer(now_us);
    cb_board_wbc_sensors_t s;
    memset(&s, 0, sizeof s);
    s.accel_m_s2[2] = CB_GRAVITY_M_S2;
    s.supply_Pa = s_supply_Pa;
    wbc_board_sense(&B, now_us, k > 2, &s);
    if (c != NULL) {
        cmd_result_t r;
        (void)wbc_board_command(&B, c, now_us, &r);
    }
    wbc_board_prepare(&B, now_us);
    wbc_board_control(&B, now_us);
    wbc_board_actuate(&B, now_us);
}

/* the mode joint j's board was sent in the last frame of its bus */
static cb_can_joint_cmd_t sent_slot(int j)
{
    const int b = cb_can_bus_of_joint(j);
    int bus = -1;
    cb_can_cmd_t c;
    assert_int_equal(cb_can_decode_cmd(&P.sent[b], &bus, &c, NULL), CB_OK);
    assert_int_equal(bus, b);
    return c.slot[cb_can_slot_of_joint(j)];
}

static int setup(void **state)
{
    (void)state;
    memset(&P, 0, sizeof P);
    memset(s_seq, 0, sizeof s_seq);
    s_silent = -1;
    s_silent2 = -1;
    s_supply_Pa = CB_SUPPLY_PA;
    static wbc_board_config_t cfg;
    memset(&cfg, 0, sizeof cfg);
    wbc_config_default(&cfg.wbc);
    posbal_config_default(&cfg.posbal_cfg);
    cfg.key = KEY;
    cfg.nonce = NONCE;
    assert_int_equal(wbc_board_init(&B, &cfg), CB_OK);
    return 0;
}

static cb_command_t gcomp(int64_t t_us, int signed_)
{
    cb_command_t c;
    memset(&c, 0, sizeof c);
    c.t_us = t_us;
    c.seq = 1;
    c.mode = CMD_MODE_GCOMP;
    c.arm_key = CMD_ARM_KEY;
    c.task_link[0] = c.task_link[1] = -1;
    if (signed_) {
        cmd_hmac_key_t k;
        cmd_hmac_key(&k, KEY, CMD_AUTH_KEY_LEN);
        cmd_auth_sign(&k, NONCE, &c);
    }
    return c;
}

static int count(int kind, int target)
{
    int n = 0;
    for (int i = 0; i < P.n_fault; ++i) {
        n += P.fault[i].kind == kind && P.fault[i].target == target;
    }
    return n;
}

static const cb_board_wbc_fault_t *first(int kind, int target)
{
    for (int i = 0; i < P.n_fault; ++i) {
        if (P.fault[i].kind == kind && P.fault[i].target == target) {
            return &P.fault[i];
        }
    }
    return NULL;
}

static void test_every_board_answers_no_fault_one_frame_per_bus(void **state)
{
    (void)state;
    for (int k = 0; k < 50; ++k) {
        tick(k, NULL);
    }
    assert_int_equal(P.n_fault, 0);
    assert_int_equal(P.n_sent, 50 * CB_CAN_N_BUSES);
    assert_int_equal(sent_slot(CB_J_L_KNEE).mode, CB_CAN_MODE_OFF); /* IDLE */
}

static void test_unsigned_command_refused_before_the_mode_machine(void **state)
{
    (void)state;
    tick(0, NULL);
    const cb_command_t c = gcomp(CB_WBC_PERIOD_US, 0);
    tick(1, &c);
    assert_int_equal(cmd_sm_mode(&B.sm), CMD_MODE_IDLE);
    assert_int_equal(B.sm.n_accepted, 0);
}

static void test_silent_arm_board_reported_2ms_after_and_damped(void **state)
{
    (void)state;
    for (int k = 0; k < 20; ++k) {
        const cb_command_t c = gcomp((int64_t)k * CB_WBC_PERIOD_US, 1);
        tick(k, k == 5 ? &c : NULL);
    }
    assert_int_equal(cmd_sm_mode(&B.sm), CMD_MODE_GCOMP);
    assert_int_equal(sent_slot(CB_J_R_ELBOW).mode, CB_CAN_MODE_TORQUE);
    s_silent = CB_J_R_ELBOW; /* its last frame arrives at tick 19 */
    for (int k = 20; k < 40; ++k) {
        tick(k, NULL);
    }
    const cb_board_wbc_fault_t *f = first(CB_WBC_FAULT_BOARD_SILENT, CB_J_R_ELBOW);
    assert_non_null(f);
    assert_int_equal(f->t_us, 22 * CB_WBC_PERIOD_US); /* 3 frames missing */
    assert_int_equal(f->latency_us, 2 * CB_WBC_PERIOD_US);
    assert_int_equal(f->reaction, CB_WBC_REACTION_JOINT_INACTIVE);
    assert_int_equal(sent_slot(CB_J_R_ELBOW).mode, CB_CAN_MODE_VELOCITY);
    assert_int_equal(sent_slot(CB_J_L_KNEE).mode, CB_CAN_MODE_TORQUE); /* the others balance */
    assert_int_equal(cmd_sm_mode(&B.sm), CMD_MODE_GCOMP);
    s_silent = -1;
    tick(40, NULL);
    assert_int_equal(count(CB_WBC_FAULT_BOARD_RECOVERED, CB_J_R_ELBOW), 1);
    assert_int_equal(sent_slot(CB_J_R_ELBOW).mode, CB_CAN_MODE_TORQUE);
}

/* issue 21, the loss rule by role: a leg board lost for 10 ms is a locked joint (its slot
 * OFF: valve null, the WBC keeps it rigid with dq = 0), the mode stays, no DESCENT. */
static void test_leg_board_lost_10ms_is_a_locked_joint(void **state)
{
    (void)state;
    for (int k = 0; k < 20; ++k) {
        const cb_command_t c = gcomp((int64_t)k * CB_WBC_PERIOD_US, 1);
        tick(k, k == 5 ? &c : NULL);
    }
    s_silent = CB_J_L_KNEE;
    for (int k = 20; k < 32; ++k) {
        tick(k, NULL);
        assert_int_equal(cmd_sm_mode(&B.sm), CMD_MODE_GCOMP);
        assert_int_equal(B.health[CB_J_L_KNEE].locked, 0); /* held while confirming */
    }
    tick(32, NULL); /* lost (3 frames missing) at tick 22; 10 ms later: locked */
    assert_int_equal(B.health[CB_J_L_KNEE].locked, 1);
    assert_true(B.in.dq_rad_s[CB_J_L_KNEE] == 0.0);
    const cb_board_wbc_fault_t *f = first(CB_WBC_FAULT_BOARD_SILENT, CB_J_L_KNEE);
    assert_non_null(f);
    assert_int_equal(f->reaction, CB_WBC_REACTION_NONE);
    for (int k = 33; k < 60; ++k) {
        tick(k, NULL);
    }
    assert_int_equal(cmd_sm_mode(&B.sm), CMD_MODE_GCOMP); /* no DESCENT for one locked joint */
    for (int i = 0; i < P.n_fault; ++i) {
        assert_int_not_equal(P.fault[i].reaction, CB_WBC_REACTION_DESCENT);
    }
    assert_int_equal(sent_slot(CB_J_L_KNEE).mode, CB_CAN_MODE_OFF);    /* valve null */
    assert_int_equal(sent_slot(CB_J_R_KNEE).mode, CB_CAN_MODE_TORQUE); /* the others work */
}

/* issue 21: two locked leg joints (> WBC_BOARD_MAX_LOCKED) while balancing: DESCENT keeps the
 * WBC balancing (torque frames, locked joints OFF) and lowers the CoM target at
 * WBC_BOARD_LOWER_V_M_S by WBC_BOARD_LOWER_DROP_M, with the paper's vertical gains */
static void test_two_locked_leg_joints_descend_balancing(void **state)
{
    (void)state;
    for (int k = 0; k < 20; ++k) {
        const cb_command_t c = gcomp((int64_t)k * CB_WBC_PERIOD_US, 1);
        tick(k, k == 5 ? &c : NULL);
    }
    cb_command_t bal = gcomp(20 * CB_WBC_PERIOD_US, 0);
    bal.seq = 2;
    bal.mode = CMD_MODE_BALANCE;
    cmd_hmac_key_t hk;
    cmd_hmac_key(&hk, KEY, CMD_AUTH_KEY_LEN);
    cmd_auth_sign(&hk, NONCE, &bal);
    for (int k = 20; k < 300; ++k) {
        tick(k, k == 20 ? &bal : NULL);
    }
    assert_int_equal(cmd_sm_mode(&B.sm), CMD_MODE_BALANCE);
    assert_int_equal(B.out.status, CB_OK);
    s_silent = CB_J_R_HIP_ROT;
    s_silent2 = CB_J_L_HIP_ROT;
    int k = 300;
    while (cmd_sm_mode(&B.sm) != CMD_MODE_DESCENT && k < 340) {
        tick(k++, NULL);
    }
    assert_int_equal(cmd_sm_mode(&B.sm), CMD_MODE_DESCENT);
    assert_true(k - 300 <= 14); /* lost at 3 ms, locked 10 ms later */
    assert_int_equal(B.lower, 1);
    const double z0 = B.lower_z0_m;
    const int k0 = k - 1; /* the tick DESCENT started in */
    for (; k < k0 + 500; ++k) {
        tick(k, NULL);
    }
    /* 0.5 s into the descent: 5 cm down, descending at 0.1 m/s, balancing */
    assert_int_equal(B.in.cmd.mode, WBC_MODE_BALANCE);
    assert_true(fabs(B.in.cmd.com_target_w_m[2] - (z0 - 0.499 * WBC_BOARD_LOWER_V_M_S)) < 2e-3);
    assert_true(B.in.cmd.com_vel_target_w_m_s[2] == -WBC_BOARD_LOWER_V_M_S);
    assert_true(B.in.cmd.kp_com_z_N_m == WBC_BOARD_LOWER_KP_Z_N_M);
    assert_int_equal(sent_slot(CB_J_R_KNEE).mode, CB_CAN_MODE_TORQUE);
    assert_int_equal(sent_slot(CB_J_R_HIP_ROT).mode, CB_CAN_MODE_OFF); /* locked: valve null */
    assert_int_equal(sent_slot(CB_J_L_HIP_ROT).mode, CB_CAN_MODE_OFF);
    for (; k < k0 + 1500; ++k) {
        tick(k, NULL);
    }
    /* past the drop: the crouch is held */
    assert_true(fabs(B.in.cmd.com_target_w_m[2] - (z0 - WBC_BOARD_LOWER_DROP_M)) < 1e-12);
    assert_true(B.in.cmd.com_vel_target_w_m_s[2] == 0.0);
    assert_int_equal(cmd_sm_mode(&B.sm), CMD_MODE_DESCENT);
}

static void test_low_supply_scales_the_torque_limits(void **state)
{
    (void)state;
    s_supply_Pa = 15.0e6;
    for (int k = 0; k < 40; ++k) {
        tick(k, NULL);
    }
    assert_int_equal(count(CB_WBC_FAULT_SUPPLY_LOW, -1), 1);
    assert_true(fabs(B.tau_scale - 15.0e6 / CB_SUPPLY_PA) < 1e-6);
    s_supply_Pa = CB_SUPPLY_PA;
    for (int k = 40; k < 80; ++k) {
        tick(k, NULL);
    }
    assert_int_equal(count(CB_WBC_FAULT_SUPPLY_OK, -1), 1);
    assert_true(B.tau_scale == 1.0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_every_board_answers_no_fault_one_frame_per_bus, setup),
        cmocka_unit_test_setup(test_unsigned_command_refused_before_the_mode_machine, setup),
        cmocka_unit_test_setup(test_silent_arm_board_reported_2ms_after_and_damped, setup),
        cmocka_unit_test_setup(test_leg_board_lost_10ms_is_a_locked_joint, setup),
        cmocka_unit_test_setup(test_low_supply_scales_the_torque_limits, setup),
        cmocka_unit_test_setup(test_two_locked_leg_joints_descend_balancing, setup),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
