/* The WBC board's stop policy (issue 21, wbc_board.h, docs/faults.md "Stop policy"), through
 * the real board code (wbc_board.c: cmd_auth, cmd_sm, wbc_step, the CAN schedule) with a
 * recording port: an unauthenticated plain stop is a protective stop that keeps the joints
 * in torque mode (the robot held up) and refuses commands until one signed re-arm; an
 * authenticated stop is FAULT (every slot OFF); the opt-in operator heartbeat; a signed
 * heartbeat changes nothing. The frames are read back with the CAN decoder, the reports
 * through cb_board_wbc_fault. */
#include <math.h>
#include <string.h>

#include "cb_status.h"
#include "cb_test.h"
#include "command/cmd_auth.h"
#include "wbc_board/wbc_board.h"

static const uint8_t KEY[CMD_AUTH_KEY_LEN] = "0123456789abcdef0123456789abcdef";
#define NONCE 0x1234567887654321LL
#define HB_US 500000

/* ---- the recording port (cb_board_wbc.h) -------------------------------------------------- */
static cb_can_cmd_t s_sent[CB_CAN_N_BUSES];
static int s_n_sent;
static int s_pstop_reports, s_rearm_reports, s_last_why;

void cb_board_wbc_sample(cb_board_wbc_sensors_t *s)
{
    memset(s, 0, sizeof *s);
}
int cb_board_wbc_can_recv(int bus, cb_can_frame_t *f, int64_t *t_us)
{
    (void)bus, (void)f, (void)t_us;
    return 0; /* no joint states: health is not checked here (startup_done = 0) */
}
void cb_board_wbc_can_send(int bus, const cb_can_frame_t *f, int64_t now_us)
{
    (void)now_us;
    int b = -1;
    assert_int_equal(cb_can_decode_cmd(f, &b, &s_sent[bus], NULL), CB_OK);
    assert_int_equal(b, bus);
    s_n_sent++;
}
void cb_board_wbc_fault(const cb_board_wbc_fault_t *f)
{
    if (f->kind == CB_WBC_FAULT_PROTECTIVE_STOP) {
        if (f->reaction == CB_WBC_REACTION_HOLD) {
            s_pstop_reports++;
            s_last_why = (int)f->detail;
        } else if (f->reaction == CB_WBC_REACTION_REARMED) {
            s_rearm_reports++;
        }
    }
}

/* ---- helpers ------------------------------------------------------------------------------ */
static wbc_board_t B; /* large: static, as in the images */
static cmd_hmac_key_t HK;
static int64_t s_now;
static int32_t s_seq = 100;

static void tick(void)
{
    cb_board_wbc_sensors_t s;
    memset(&s, 0, sizeof s);
    s.accel_m_s2[2] = 9.81; /* standing still */
    s.supply_Pa = 21e6;
    wbc_board_sense(&B, s_now, 0, &s);
    wbc_board_prepare(&B, s_now);
    wbc_board_control(&B, s_now);
    wbc_board_actuate(&B, s_now);
    s_now += CB_WBC_PERIOD_US;
}

static cb_command_t base_cmd(int mode, int32_t mask)
{
    cb_command_t c;
    memset(&c, 0, sizeof c);
    c.t_us = s_now;
    c.seq = ++s_seq;
    c.mode = (int8_t)mode;
    c.set_mask = mask;
    for (int k = 0; k < 3; ++k) {
        c.kp_com_N_m[k] = 400.0;
        c.kd_com_N_s_m[k] = 300.0;
        c.kp_rot_Nm_rad[k] = 500.0;
        c.kd_rot_Nm_s_rad[k] = 50.0;
    }
    for (int t = 0; t < CB_MAX_TASKS; ++t)
        c.task_link[t] = -1;
    return c;
}

static cb_command_t signed_cmd(int mode, int32_t mask, int32_t arm)
{
    cb_command_t c = base_cmd(mode, mask);
    c.arm_key = arm;
    cmd_auth_sign(&HK, NONCE, &c);
    return c;
}

static int send(const cb_command_t *c, cmd_result_t *r)
{
    return wbc_board_command(&B, c, s_now, r);
}

/* every slot of every bus in this tick's frames has mode m */
static void assert_all_slots(int m)
{
    for (int bus = 0; bus < CB_CAN_N_BUSES; ++bus)
        for (int k = 0; k < cb_can_bus_n_joints(bus); ++k)
            assert_int_equal(s_sent[bus].slot[k].mode, m);
}

static void to_balance(int64_t hb_us)
{
    wbc_board_config_t bc;
    memset(&bc, 0, sizeof bc);
    wbc_config_default(&bc.wbc);
    posbal_config_default(&bc.posbal_cfg);
    bc.key = KEY;
    bc.nonce = NONCE;
    bc.heartbeat_timeout_us = hb_us;
    assert_int_equal(wbc_board_init(&B, &bc), CB_OK);
    cmd_hmac_key(&HK, KEY, sizeof KEY);
    s_now = 0;
    s_pstop_reports = s_rearm_reports = 0;
    for (int i = 0; i < 5; ++i)
        tick();
    cmd_result_t r;
    cb_command_t c = signed_cmd(CMD_MODE_GCOMP, 0, CMD_ARM_KEY);
    assert_int_equal(send(&c, &r), CMD_AUTH_OK);
    assert_true(r.accepted);
    tick();
    c = signed_cmd(CMD_MODE_BALANCE, 0, 0);
    assert_int_equal(send(&c, &r), CMD_AUTH_OK);
    assert_true(r.accepted);
    tick();
    assert_int_equal(cmd_sm_mode(&B.sm), CMD_MODE_BALANCE);
    assert_all_slots(CB_CAN_MODE_TORQUE);
}

/* ---- tests -------------------------------------------------------------------------------- */

static void test_keyless_stop_holds_and_one_signed_rearm(void **state)
{
    (void)state;
    to_balance(0);
    cmd_result_t r;
    /* an unsigned plain stop, and one with garbage in sig: protective, not FAULT */
    cb_command_t stop = base_cmd(CMD_MODE_FAULT, 0);
    assert_int_equal(send(&stop, &r), CMD_AUTH_ESTOP);
    assert_true(r.accepted);
    assert_int_equal(r.mode_after, CMD_MODE_BALANCE);
    assert_non_null(strstr(r.text, "protective stop"));
    stop.sig[5] = 0x42;
    assert_int_equal(send(&stop, &r), CMD_AUTH_ESTOP);
    assert_int_equal(s_pstop_reports, 1); /* reported once per stop */
    assert_int_equal(s_last_why, WBC_PSTOP_KEYLESS);
    tick();
    assert_int_equal(cmd_sm_mode(&B.sm), CMD_MODE_BALANCE);
    assert_all_slots(CB_CAN_MODE_TORQUE); /* held up: the WBC's torques still drive */
    /* a signed command without arm_key is refused whole, nothing changed */
    const cmd_setpoints_t before = *cmd_sm_setpoints(&B.sm);
    cb_command_t g = signed_cmd(CMD_MODE_KEEP, CMD_SET_GAINS, 0);
    g.kp_com_N_m[0] = 123.0;
    cmd_auth_sign(&HK, NONCE, &g);
    assert_int_equal(send(&g, &r), CMD_AUTH_OK);
    assert_false(r.accepted);
    assert_int_equal(r.reason, CMD_REJ_PSTOP);
    assert_memory_equal(cmd_sm_setpoints(&B.sm), &before, sizeof before);
    /* a signed heartbeat is accepted and changes nothing, still stopped */
    cb_command_t hb = signed_cmd(CMD_MODE_KEEP, 0, 0);
    assert_int_equal(send(&hb, &r), CMD_AUTH_OK);
    assert_true(r.accepted);
    assert_int_equal(B.pstop, 1);
    /* a forged re-arm does nothing */
    cb_command_t fr = signed_cmd(CMD_MODE_KEEP, 0, CMD_ARM_KEY);
    fr.sig[0] ^= 1;
    assert_int_equal(send(&fr, &r), CMD_AUTH_BAD_SIG);
    assert_int_equal(B.pstop, 1);
    /* one signed re-arm (with a setpoint in the same command): cleared and applied */
    g = signed_cmd(CMD_MODE_KEEP, CMD_SET_GAINS, CMD_ARM_KEY);
    g.kp_com_N_m[0] = 350.0;
    cmd_auth_sign(&HK, NONCE, &g);
    assert_int_equal(send(&g, &r), CMD_AUTH_OK);
    assert_true(r.accepted);
    assert_int_equal(B.pstop, 0);
    assert_int_equal(s_rearm_reports, 1);
    assert_true(cmd_sm_setpoints(&B.sm)->kp_com_N_m[0] == 350.0);
    tick();
    assert_all_slots(CB_CAN_MODE_TORQUE);
}

static void test_step_down_allowed_in_protective_stop(void **state)
{
    (void)state;
    to_balance(0);
    cmd_result_t r;
    cb_command_t stop = base_cmd(CMD_MODE_FAULT, 0);
    send(&stop, &r);
    assert_int_equal(B.pstop, 1);
    /* the operator's own (authenticated) stop: FAULT, every slot OFF */
    cb_command_t fs = signed_cmd(CMD_MODE_FAULT, 0, 0);
    assert_int_equal(send(&fs, &r), CMD_AUTH_OK);
    assert_true(r.accepted);
    assert_int_equal(cmd_sm_mode(&B.sm), CMD_MODE_FAULT);
    tick();
    assert_all_slots(CB_CAN_MODE_OFF);
    /* the same signed stop again is a replay: still a stop, the keyless one (no change) */
    assert_int_equal(send(&fs, &r), CMD_AUTH_ESTOP);
    assert_int_equal(cmd_sm_mode(&B.sm), CMD_MODE_FAULT);
}

static void test_heartbeat_loss_is_protective_stop(void **state)
{
    (void)state;
    to_balance(HB_US);
    cmd_result_t r;
    const int64_t t_last = s_now - CB_WBC_PERIOD_US; /* the BALANCE command's tick */
    /* heartbeats every 400 ms: no stop for 2 s */
    for (int i = 0; i < 2000; ++i) {
        if (i % 400 == 0) {
            cb_command_t hb = signed_cmd(CMD_MODE_KEEP, 0, 0);
            assert_int_equal(send(&hb, &r), CMD_AUTH_OK);
            assert_true(r.accepted);
        }
        tick();
    }
    assert_int_equal(B.pstop, 0);
    (void)t_last;
    /* last heartbeat at i = 1600: silent since; the stop comes just after 500 ms */
    const int64_t t_hb = B.hb_last_us;
    while (!B.pstop && s_now < t_hb + 2 * HB_US)
        tick();
    assert_int_equal(B.pstop, 1);
    assert_int_equal(s_last_why, WBC_PSTOP_HEARTBEAT);
    assert_true(B.pstop_since_us > t_hb + HB_US);
    assert_true(B.pstop_since_us <= t_hb + HB_US + CB_WBC_PERIOD_US);
    tick();
    assert_int_equal(cmd_sm_mode(&B.sm), CMD_MODE_BALANCE);
    assert_all_slots(CB_CAN_MODE_TORQUE);
    /* unsigned and forged heartbeats do not count */
    cb_command_t u = base_cmd(CMD_MODE_KEEP, CMD_SET_GAINS);
    assert_int_equal(send(&u, &r), CMD_AUTH_UNSIGNED);
    assert_int_equal(B.hb_last_us, t_hb);
    /* re-armed by one signed command */
    cb_command_t ra = signed_cmd(CMD_MODE_KEEP, 0, CMD_ARM_KEY);
    assert_int_equal(send(&ra, &r), CMD_AUTH_OK);
    assert_true(r.accepted);
    assert_int_equal(B.pstop, 0);
}

static void test_no_heartbeat_required_by_default(void **state)
{
    (void)state;
    to_balance(0);
    for (int i = 0; i < 3000; ++i)
        tick();
    assert_int_equal(B.pstop, 0);
    assert_int_equal(s_pstop_reports, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_keyless_stop_holds_and_one_signed_rearm),
        cmocka_unit_test(test_step_down_allowed_in_protective_stop),
        cmocka_unit_test(test_heartbeat_loss_is_protective_stop),
        cmocka_unit_test(test_no_heartbeat_required_by_default),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
