/* Command validation and mode state machine (firmware/command/cmd_sm.h).
 * References: the transition table and validation rules written in docs/lcm.md (restated
 * here as `expect_allowed`), the LCM wire constants generated from proto/lcm/command.lcm,
 * and a support-function test of convex-hull membership independent of the hull code. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cb_status.h"
#include "cb_test.h"
#include "command/cmd_sm.h"
#include "lcm/c/cblcm_command.h"
#include "lcm/c/cblcm_command_ack.h"

#define T0 1000000 /* 1 s of simulated time */

/* Two feet flat, soles 0.27 x 0.12 m centred at y = +-0.10 m: 8 corners (Fig. 4a). */
static void two_feet(cmd_support_t *s)
{
    const double xs[2] = {0.135, -0.135}, ys[2] = {0.06, -0.06}, fy[2] = {-0.10, 0.10};
    s->n = 0;
    for (int f = 0; f < 2; f++)
        for (int i = 0; i < 2; i++)
            for (int j = 0; j < 2; j++) {
                s->xy_m[s->n][0] = xs[i];
                s->xy_m[s->n][1] = fy[f] + ys[j];
                s->n++;
            }
}

static void right_foot_only(cmd_support_t *s)
{
    two_feet(s);
    s->n = 4; /* corners 0..3 are the right foot (y = -0.10) */
}

static cb_command_t cmd(int8_t mode, int32_t seq)
{
    cb_command_t c;
    memset(&c, 0, sizeof c);
    c.t_us = T0;
    c.seq = seq;
    c.mode = mode;
    c.arm_key = CMD_ARM_KEY;
    return c;
}

static int send(cmd_sm_t *sm, const cb_command_t *c, const cmd_support_t *sup, cmd_result_t *r)
{
    return cmd_sm_handle(sm, c, sup, T0, r);
}

/* Drive a fresh machine into mode m along allowed paths. */
static void goto_mode(cmd_sm_t *sm, cmd_mode_t m, const cmd_support_t *sup)
{
    cmd_result_t r;
    assert_int_equal(cmd_sm_init(sm, NULL, T0), CB_OK);
    int32_t seq = 1;
    cb_command_t c;
    switch (m) {
    case CMD_MODE_IDLE: break;
    case CMD_MODE_GCOMP_HUNG:
        c = cmd(CMD_MODE_GCOMP_HUNG, seq++);
        assert_int_equal(send(sm, &c, NULL, &r), CB_OK);
        break;
    case CMD_MODE_BALANCE:
        c = cmd(CMD_MODE_GCOMP, seq++);
        assert_int_equal(send(sm, &c, sup, &r), CB_OK);
        c = cmd(CMD_MODE_BALANCE, seq++);
        assert_int_equal(send(sm, &c, sup, &r), CB_OK);
        break;
    case CMD_MODE_GCOMP:
        c = cmd(CMD_MODE_GCOMP, seq++);
        assert_int_equal(send(sm, &c, sup, &r), CB_OK);
        break;
    case CMD_MODE_FAULT:
        c = cmd(CMD_MODE_FAULT, seq++);
        assert_int_equal(send(sm, &c, sup, &r), CB_OK);
        break;
    case CMD_MODE_DESCENT:
        c = cmd(CMD_MODE_GCOMP, seq++);
        assert_int_equal(send(sm, &c, sup, &r), CB_OK);
        c = cmd(CMD_MODE_DESCENT, seq++);
        assert_int_equal(send(sm, &c, sup, &r), CB_OK);
        break;
    default: fail();
    }
    assert_int_equal(cmd_sm_mode(sm), m);
}

static void test_wire_constants_match_lcm(void **st)
{
    (void)st;
    assert_int_equal(CMD_MODE_KEEP, CBLCM_COMMAND_MODE_KEEP);
    assert_int_equal(CMD_MODE_IDLE, CBLCM_COMMAND_MODE_IDLE);
    assert_int_equal(CMD_MODE_GCOMP_HUNG, CBLCM_COMMAND_MODE_GCOMP_HUNG);
    assert_int_equal(CMD_MODE_GCOMP, CBLCM_COMMAND_MODE_GCOMP);
    assert_int_equal(CMD_MODE_BALANCE, CBLCM_COMMAND_MODE_BALANCE);
    assert_int_equal(CMD_MODE_FAULT, CBLCM_COMMAND_MODE_FAULT);
    assert_int_equal(CMD_MODE_DESCENT, CBLCM_COMMAND_MODE_DESCENT);
    assert_int_equal(CMD_SET_COM, CBLCM_COMMAND_SET_COM);
    assert_int_equal(CMD_SET_GAINS, CBLCM_COMMAND_SET_GAINS);
    assert_int_equal(CMD_SET_DAMPING, CBLCM_COMMAND_SET_DAMPING);
    assert_int_equal(CMD_SET_TASKS, CBLCM_COMMAND_SET_TASKS);
    assert_int_equal(CMD_ARM_KEY, CBLCM_COMMAND_ARM_KEY);
    cblcm_command_ack ack;
    assert_int_equal(CMD_TEXT_LEN, sizeof ack.text);
    cblcm_command lc;
    assert_int_equal(sizeof lc.damping_Nm_s_rad / sizeof(double), CB_N_JOINTS);
    assert_int_equal(sizeof lc.task_link / sizeof lc.task_link[0], CB_MAX_TASKS);
}

static void test_init_defaults(void **st)
{
    (void)st;
    cmd_sm_t sm;
    assert_int_equal(cmd_sm_init(&sm, NULL, T0), CB_OK);
    assert_int_equal(cmd_sm_mode(&sm), CMD_MODE_IDLE);
    const cmd_setpoints_t *sp = cmd_sm_setpoints(&sm);
    assert_int_equal(sp->valid_mask, 0);
    /* paper (29): horizontal (100, 50), vertical (5000, 500); (15): legs 2, torso 8 */
    assert_near(sp->kp_com_N_m[0], 100.0, 0.0);
    assert_near(sp->kd_com_N_s_m[1], 50.0, 0.0);
    assert_near(sp->kp_com_N_m[2], 5000.0, 0.0);
    assert_near(sp->kd_com_N_s_m[2], 500.0, 0.0);
    assert_near(sp->damping_Nm_s_rad[CB_J_R_KNEE], 2.0, 0.0);
    assert_near(sp->damping_Nm_s_rad[CB_J_TORSO_FLEX], 8.0, 0.0);
    assert_int_equal(cmd_sm_init(NULL, NULL, 0), CB_ERR_ARG);
    cmd_limits_t bad;
    cmd_limits_default(&bad);
    bad.com_z_min_m = 2.0;
    assert_int_equal(cmd_sm_init(&sm, &bad, 0), CB_ERR_ARG);
}

/* Spec table (docs/lcm.md), written independently of cmd_sm.c. */
static int expect_allowed(cmd_mode_t from, cmd_mode_t to)
{
    if (from == to || to == CMD_MODE_FAULT || to == CMD_MODE_IDLE)
        return 1;
    if (to == CMD_MODE_DESCENT) /* from any actuating mode (issue 11) */
        return from == CMD_MODE_GCOMP_HUNG || from == CMD_MODE_GCOMP || from == CMD_MODE_BALANCE;
    if (from == CMD_MODE_IDLE)
        return to == CMD_MODE_GCOMP || to == CMD_MODE_GCOMP_HUNG;
    if (from == CMD_MODE_GCOMP)
        return to == CMD_MODE_BALANCE;
    if (from == CMD_MODE_BALANCE)
        return to == CMD_MODE_GCOMP;
    return 0;
}

static void test_transition_matrix(void **st)
{
    (void)st;
    cmd_support_t sup;
    two_feet(&sup);
    int n_allowed = 0;
    for (int from = CMD_MODE_IDLE; from < CMD_MODE_COUNT; from++) {
        for (int to = CMD_MODE_IDLE; to < CMD_MODE_COUNT; to++) {
            cmd_sm_t sm;
            cmd_result_t r;
            goto_mode(&sm, (cmd_mode_t)from, &sup);
            cb_command_t c = cmd((int8_t)to, 100);
            int rc = send(&sm, &c, &sup, &r);
            int want = expect_allowed((cmd_mode_t)from, (cmd_mode_t)to);
            assert_int_equal(cmd_transition_allowed((cmd_mode_t)from, (cmd_mode_t)to), want);
            if (want) {
                assert_int_equal(rc, CB_OK);
                assert_true(r.accepted);
                assert_int_equal(r.mode_after, to);
                n_allowed++;
            } else {
                assert_int_equal(rc, CB_ERR_STATE);
                assert_false(r.accepted);
                assert_int_equal(r.reason, CMD_REJ_TRANSITION);
                assert_int_equal(r.mode_after, from);
                assert_int_equal(cmd_sm_mode(&sm), from);
                assert_non_null(strstr(r.text, "transition not allowed"));
            }
            assert_int_equal(r.mode_before, from);
        }
    }
    /* '=' + off-diagonal Y/arm per row (IDLE 3, HUNG 3, GCOMP 4, BALANCE 4, FAULT 1, DESCENT 2) */
    assert_int_equal(n_allowed, 6 + 3 + 3 + 4 + 4 + 1 + 2);
}

static void test_wbc_mapping(void **st)
{
    (void)st;
    assert_int_equal(cmd_mode_to_wbc(CMD_MODE_IDLE), CMD_WBC_IDLE);
    assert_int_equal(cmd_mode_to_wbc(CMD_MODE_GCOMP_HUNG), CMD_WBC_GCOMP_HUNG);
    assert_int_equal(cmd_mode_to_wbc(CMD_MODE_GCOMP), CMD_WBC_GCOMP);
    assert_int_equal(cmd_mode_to_wbc(CMD_MODE_BALANCE), CMD_WBC_BALANCE);
    assert_int_equal(cmd_mode_to_wbc(CMD_MODE_FAULT), CMD_WBC_IDLE);
    assert_int_equal(cmd_mode_to_wbc((cmd_mode_t)77), CMD_WBC_IDLE);
    assert_false(cmd_mode_actuates(CMD_MODE_IDLE));
    assert_false(cmd_mode_actuates(CMD_MODE_FAULT));
    assert_true(cmd_mode_actuates(CMD_MODE_BALANCE));
    assert_int_equal(cmd_mode_to_wbc(CMD_MODE_DESCENT), CMD_WBC_IDLE);
    assert_false(cmd_mode_actuates(CMD_MODE_DESCENT));
    assert_true(cmd_mode_damps(CMD_MODE_DESCENT));
    assert_false(cmd_mode_damps(CMD_MODE_BALANCE));
    assert_false(cmd_mode_damps(CMD_MODE_FAULT));
}

static void test_stray_commands_cannot_start_actuation(void **st)
{
    (void)st;
    cmd_support_t sup;
    two_feet(&sup);
    cmd_sm_t sm;
    cmd_result_t r;
    cmd_sm_init(&sm, NULL, T0);
    cb_command_t z;
    memset(&z, 0, sizeof z);
    z.t_us = T0;
    assert_int_equal(send(&sm, &z, &sup, &r), CB_ERR_ARG); /* all-zero message */
    assert_int_equal(r.reason, CMD_REJ_EMPTY);
    cb_command_t c = cmd(CMD_MODE_GCOMP, 1);
    c.arm_key = 0;
    assert_int_equal(send(&sm, &c, &sup, &r), CB_ERR_STATE);
    assert_int_equal(r.reason, CMD_REJ_NOT_ARMED);
    assert_int_equal(r.field, CMD_F_ARM_KEY);
    c = cmd(CMD_MODE_BALANCE, 2); /* armed but skipping GCOMP */
    assert_int_equal(send(&sm, &c, &sup, &r), CB_ERR_STATE);
    assert_int_equal(r.reason, CMD_REJ_TRANSITION);
    c = cmd(CMD_MODE_GCOMP, 3); /* armed, but nothing to stand on */
    assert_int_equal(send(&sm, &c, NULL, &r), CB_ERR_STATE);
    assert_int_equal(r.reason, CMD_REJ_NO_SUPPORT);
    c = cmd(CMD_MODE_GCOMP, 4); /* replay of an old arming command */
    c.t_us = T0 - 3000000;
    assert_int_equal(send(&sm, &c, &sup, &r), CB_ERR_TIMEOUT);
    assert_int_equal(r.reason, CMD_REJ_STALE_TIME);
    assert_int_equal(cmd_sm_mode(&sm), CMD_MODE_IDLE);

    /* fuzz: random field contents (random arm key) never leave IDLE */
    srand(12345);
    for (int k = 0; k < 20000; k++) {
        cb_command_t f;
        unsigned char *p = (unsigned char *)&f;
        for (size_t i = 0; i < sizeof f; i++)
            p[i] = (unsigned char)rand();
        if (k % 2)
            f.t_us = T0; /* half with a fresh time */
        if (k % 4 == 1)
            f.mode = (int8_t)(rand() % 7 - 1); /* plausible modes */
        send(&sm, &f, &sup, &r);
        assert_false(cmd_mode_actuates(cmd_sm_mode(&sm)));
    }
}

static void test_plain_stop_always_accepted_and_latched(void **st)
{
    (void)st;
    cmd_support_t sup;
    two_feet(&sup);
    cmd_sm_t sm;
    cmd_result_t r;
    goto_mode(&sm, CMD_MODE_BALANCE, &sup);
    cb_command_t c = cmd(CMD_MODE_FAULT, -5); /* old seq, stale time, no key */
    c.t_us = 0;
    c.arm_key = 0;
    c.kp_com_N_m[0] = NAN; /* garbage in an unset group does not block a stop */
    assert_int_equal(send(&sm, &c, &sup, &r), CB_OK);
    assert_int_equal(cmd_sm_mode(&sm), CMD_MODE_FAULT);
    assert_int_equal(cmd_mode_to_wbc(cmd_sm_mode(&sm)), CMD_WBC_IDLE);
    /* latched: no direct way back to actuation */
    c = cmd(CMD_MODE_GCOMP, 10);
    assert_int_equal(send(&sm, &c, &sup, &r), CB_ERR_STATE);
    c = cmd(CMD_MODE_KEEP, 11);
    c.set_mask = CMD_SET_GAINS;
    c.kp_com_N_m[2] = 100.0;
    assert_int_equal(send(&sm, &c, &sup, &r), CB_ERR_STATE);
    assert_int_equal(r.reason, CMD_REJ_NOT_IN_MODE);
    c = cmd(CMD_MODE_IDLE, 12);
    assert_int_equal(send(&sm, &c, &sup, &r), CB_OK);
    c = cmd(CMD_MODE_GCOMP, 13);
    assert_int_equal(send(&sm, &c, &sup, &r), CB_OK);
    /* firmware-side fault from any mode */
    assert_int_equal(cmd_sm_fault(&sm, T0 + 5), CB_OK);
    assert_int_equal(cmd_sm_mode(&sm), CMD_MODE_FAULT);
    assert_int_equal(sm.mode_since_us, T0 + 5);
}

/* Field pointers for the NaN / range sweep. */
typedef struct {
    size_t off;
    int n;
    cmd_field_t f;
    int32_t group;
    double lo, hi; /* default limits */
} fdesc_t;

#define FD(m, n, f, g, lo, hi)                                                                     \
    {                                                                                              \
        offsetof(cb_command_t, m), n, f, g, lo, hi                                                 \
    }
static const fdesc_t fields[] = {
    FD(com_target_w, 2, CMD_F_COM_TARGET, CMD_SET_COM, -0.5, 0.5),
    FD(kp_com_N_m, 3, CMD_F_KP_COM, CMD_SET_GAINS, 0.0, 20000.0),
    FD(kd_com_N_s_m, 3, CMD_F_KD_COM, CMD_SET_GAINS, 0.0, 2000.0),
    FD(kp_rot_Nm_rad, 3, CMD_F_KP_ROT, CMD_SET_GAINS, 0.0, 5000.0),
    FD(kd_rot_Nm_s_rad, 3, CMD_F_KD_ROT, CMD_SET_GAINS, 0.0, 500.0),
    FD(damping_Nm_s_rad, CB_N_JOINTS, CMD_F_DAMPING, CMD_SET_DAMPING, 0.0, 50.0),
    FD(task_pos_w, 3, CMD_F_TASK_POS, CMD_SET_TASKS, -2.0, 2.0),
    FD(task_kp_N_m, 1, CMD_F_TASK_KP, CMD_SET_TASKS, 0.0, 5000.0),
    FD(task_kd_N_s_m, 1, CMD_F_TASK_KD, CMD_SET_TASKS, 0.0, 500.0),
    FD(task_force_N, 3, CMD_F_TASK_FORCE, CMD_SET_TASKS, -500.0, 500.0),
};

/* A fully valid BALANCE command setting every group (support: two feet). */
static cb_command_t good_all(int32_t seq)
{
    cb_command_t c = cmd(CMD_MODE_KEEP, seq);
    c.set_mask = CMD_SET_ALL;
    c.com_target_w[0] = 0.02;
    c.com_target_w[2] = 0.85;
    for (int i = 0; i < 3; i++) {
        c.kp_com_N_m[i] = i == 2 ? 5000.0 : 100.0;
        c.kd_com_N_s_m[i] = i == 2 ? 500.0 : 50.0;
        c.kp_rot_Nm_rad[i] = 400.0;
        c.kd_rot_Nm_s_rad[i] = 40.0;
    }
    for (int k = 0; k < CB_N_JOINTS; k++)
        c.damping_Nm_s_rad[k] = 3.0;
    for (int j = 0; j < CB_MAX_TASKS; j++)
        c.task_link[j] = -1;
    c.task_link[0] = CB_L_R_HAND;
    c.task_pos_w[0][0] = 0.4;
    c.task_pos_w[0][2] = 1.0;
    c.task_kp_N_m[0] = 300.0;
    c.task_kd_N_s_m[0] = 30.0;
    return c;
}

static int same_state(const cmd_sm_t *a, const cmd_sm_t *b)
{
    return a->mode == b->mode && a->last_seq == b->last_seq &&
           memcmp(&a->sp, &b->sp, sizeof a->sp) == 0;
}

static void test_nan_inf_anywhere_rejects_whole(void **st)
{
    (void)st;
    cmd_support_t sup;
    two_feet(&sup);
    cmd_sm_t sm, before;
    cmd_result_t r;
    goto_mode(&sm, CMD_MODE_BALANCE, &sup);
    const double bad[3] = {NAN, INFINITY, -INFINITY};
    int n = 0;
    for (size_t fi = 0; fi < sizeof fields / sizeof fields[0]; fi++) {
        for (int i = 0; i < fields[fi].n; i++) {
            for (int b = 0; b < 3; b++) {
                cb_command_t c = good_all(1000 + n);
                ((double *)((char *)&c + fields[fi].off))[i] = bad[b];
                before = sm;
                assert_int_equal(send(&sm, &c, &sup, &r), CB_ERR_NAN);
                assert_int_equal(r.reason, CMD_REJ_NAN);
                assert_int_equal(r.field, fields[fi].f);
                assert_int_equal(r.index, i);
                assert_false(r.accepted);
                assert_int_equal(r.applied_mask, 0);
                assert_true(same_state(&sm, &before));
                assert_non_null(strstr(r.text, cmd_field_name(fields[fi].f)));
                n++;
            }
        }
    }
    assert_int_equal(sm.n_rejected, n);
    /* the same message without the NaN is accepted whole */
    cb_command_t c = good_all(5000);
    assert_int_equal(send(&sm, &c, &sup, &r), CB_OK);
    assert_int_equal(r.applied_mask, CMD_SET_ALL);
    assert_near(cmd_sm_setpoints(&sm)->damping_Nm_s_rad[5], 3.0, 0.0);
    assert_int_equal(cmd_sm_setpoints(&sm)->task_link[0], CB_L_R_HAND);
}

static void test_out_of_range_rejects_whole(void **st)
{
    (void)st;
    cmd_support_t sup;
    two_feet(&sup);
    cmd_sm_t sm, before;
    cmd_result_t r;
    goto_mode(&sm, CMD_MODE_BALANCE, &sup);
    int32_t seq = 100;
    for (size_t fi = 0; fi < sizeof fields / sizeof fields[0]; fi++) {
        for (int i = 0; i < fields[fi].n; i++) {
            for (int side = 0; side < 2; side++) {
                cb_command_t c = good_all(seq++);
                double lim = side ? fields[fi].hi : fields[fi].lo;
                double *p = (double *)((char *)&c + fields[fi].off) + i;
                *p = lim; /* the limit itself is valid ... */
                if (fields[fi].f == CMD_F_COM_TARGET) {
                    /* ... except that +-0.5 m is outside the feet: use a wide support */
                    cmd_support_t wide = {{{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}, 4};
                    assert_int_equal(send(&sm, &c, &wide, &r), CB_OK);
                } else {
                    assert_int_equal(send(&sm, &c, &sup, &r), CB_OK);
                }
                c.seq = seq++;
                *p = lim + (side ? 1e-9 : -1e-9) * fmax(1.0, fabs(lim)); /* ... just past */
                before = sm;
                assert_int_equal(send(&sm, &c, &sup, &r), CB_ERR_RANGE);
                assert_int_equal(r.reason, CMD_REJ_RANGE);
                assert_int_equal(r.field, fields[fi].f);
                assert_true(same_state(&sm, &before));
            }
        }
    }
    /* CoM height, task link index */
    cb_command_t c = good_all(seq++);
    c.com_target_w[2] = 0.3;
    assert_int_equal(send(&sm, &c, &sup, &r), CB_ERR_RANGE);
    assert_int_equal(r.index, 2);
    c = good_all(seq++);
    c.task_link[1] = CB_N_LINKS;
    assert_int_equal(send(&sm, &c, &sup, &r), CB_ERR_RANGE);
    assert_int_equal(r.field, CMD_F_TASK_LINK);
    c = good_all(seq++);
    c.task_link[1] = -2;
    assert_int_equal(send(&sm, &c, &sup, &r), CB_ERR_RANGE);
    /* values in groups that are not set are not range checked (but still NaN checked) */
    c = good_all(seq++);
    c.set_mask = CMD_SET_GAINS;
    c.damping_Nm_s_rad[0] = 1e6;
    c.com_target_w[2] = -7.0;
    assert_int_equal(send(&sm, &c, &sup, &r), CB_OK);
    assert_near(cmd_sm_setpoints(&sm)->damping_Nm_s_rad[0], 3.0, 0.0);
}

static void test_unknown_mode_and_mask(void **st)
{
    (void)st;
    cmd_support_t sup;
    two_feet(&sup);
    cmd_sm_t sm;
    cmd_result_t r;
    goto_mode(&sm, CMD_MODE_GCOMP, &sup);
    const int8_t modes[] = {7, 8, 127, -1, -128};
    for (size_t i = 0; i < sizeof modes; i++) {
        cb_command_t c = cmd(modes[i], 50 + (int32_t)i);
        assert_int_equal(send(&sm, &c, &sup, &r), CB_ERR_RANGE);
        assert_int_equal(r.reason, CMD_REJ_MODE_UNKNOWN);
        assert_int_equal(r.field, CMD_F_MODE);
        assert_non_null(strstr(r.text, "unknown mode"));
    }
    cb_command_t c = cmd(CMD_MODE_KEEP, 60);
    c.set_mask = CMD_SET_GAINS | 16;
    c.kp_com_N_m[2] = 10.0;
    assert_int_equal(send(&sm, &c, &sup, &r), CB_ERR_RANGE);
    assert_int_equal(r.reason, CMD_REJ_MASK_UNKNOWN);
    assert_int_equal(cmd_sm_mode(&sm), CMD_MODE_GCOMP);
    assert_near(cmd_sm_setpoints(&sm)->kp_com_N_m[2], 5000.0, 0.0);
}

/* Independent hull membership: p in conv(S) iff for every direction u, u.p <= max_s u.s
 * (support function), sampled over 3600 directions. */
static int support_fn_inside(const cmd_support_t *s, double x, double y)
{
    for (int k = 0; k < 3600; k++) {
        double a = 2.0 * M_PI * k / 3600.0, ux = cos(a), uy = sin(a), mx = -1e9;
        for (int i = 0; i < s->n; i++)
            mx = fmax(mx, ux * s->xy_m[i][0] + uy * s->xy_m[i][1]);
        if (ux * x + uy * y > mx + 1e-12)
            return 0;
    }
    return 1;
}

static void test_com_target_outside_hull(void **st)
{
    (void)st;
    cmd_support_t sup, one;
    two_feet(&sup);
    right_foot_only(&one);
    cmd_sm_t sm, before;
    cmd_result_t r;
    goto_mode(&sm, CMD_MODE_BALANCE, &sup);
    int32_t seq = 10;
    /* random targets against the support-function reference, away from the boundary */
    srand(7);
    int n_in = 0, n_out = 0;
    for (int k = 0; k < 400; k++) {
        const cmd_support_t *s = (k % 2) ? &sup : &one;
        double x = -0.3 + 0.6 * rand() / (double)RAND_MAX;
        double y = -0.3 + 0.6 * rand() / (double)RAND_MAX;
        int ref = support_fn_inside(s, x, y);
        /* skip points within 1 mm of the boundary (reference is sampled) */
        int ref_in = support_fn_inside(s, x + 1e-3, y) && support_fn_inside(s, x - 1e-3, y) &&
                     support_fn_inside(s, x, y + 1e-3) && support_fn_inside(s, x, y - 1e-3);
        if (ref != ref_in)
            continue;
        cb_command_t c = cmd(CMD_MODE_KEEP, seq++);
        c.set_mask = CMD_SET_COM;
        c.com_target_w[0] = x;
        c.com_target_w[1] = y;
        c.com_target_w[2] = 0.8;
        before = sm;
        int rc = send(&sm, &c, s, &r);
        if (ref) {
            assert_int_equal(rc, CB_OK);
            n_in++;
        } else {
            assert_int_equal(rc, CB_ERR_RANGE);
            assert_int_equal(r.reason, CMD_REJ_HULL);
            assert_non_null(strstr(r.text, "outside support hull"));
            assert_true(same_state(&sm, &before));
            n_out++;
        }
    }
    assert_true(n_in > 50 && n_out > 50);
    /* between the feet: inside with both feet down, outside on one foot */
    cb_command_t c = cmd(CMD_MODE_KEEP, seq++);
    c.set_mask = CMD_SET_COM;
    c.com_target_w[2] = 0.8;
    assert_int_equal(send(&sm, &c, &sup, &r), CB_OK);
    c.seq = seq++;
    assert_int_equal(send(&sm, &c, &one, &r), CB_ERR_RANGE);
    /* margin: 1 cm inside the toe edge passes a 5 mm margin, 2 mm inside does not */
    cmd_limits_t lim;
    cmd_limits_default(&lim);
    lim.hull_margin_m = 0.005;
    cmd_sm_init(&sm, &lim, T0);
    c = cmd(CMD_MODE_GCOMP, 1);
    send(&sm, &c, &sup, &r);
    c = cmd(CMD_MODE_BALANCE, 2);
    c.set_mask = CMD_SET_COM;
    c.com_target_w[0] = 0.135 - 0.002;
    c.com_target_w[2] = 0.8;
    assert_int_equal(send(&sm, &c, &sup, &r), CB_ERR_RANGE);
    assert_int_equal(cmd_sm_mode(&sm), CMD_MODE_GCOMP); /* mode change rejected too */
    c.com_target_w[0] = 0.135 - 0.010;
    assert_int_equal(send(&sm, &c, &sup, &r), CB_OK);
    assert_int_equal(cmd_sm_mode(&sm), CMD_MODE_BALANCE);
    assert_near(cmd_sm_setpoints(&sm)->com_target_w[0], 0.125, 1e-15);
}

static void test_degenerate_support(void **st)
{
    (void)st;
    cmd_support_t line = {{{0, 0}, {0.1, 0}, {0.2, 0}, {0.3, 0}}, 4};
    cmd_support_t two = {{{0, 0}, {0.1, 0.1}}, 2};
    cmd_support_t nan = {{{0, 0}, {0.1, 0}, {0, NAN}}, 3};
    assert_int_equal(cmd_point_in_support(&line, 0.1, 0, 0, 1e-4), -1);
    assert_int_equal(cmd_point_in_support(&two, 0.05, 0.05, 0, 1e-4), -1);
    assert_int_equal(cmd_point_in_support(&nan, 0.01, 0.01, 0, 1e-4), -1);
    assert_int_equal(cmd_point_in_support(NULL, 0, 0, 0, 1e-4), -1);
    cmd_sm_t sm;
    cmd_result_t r;
    cmd_sm_init(&sm, NULL, T0);
    cb_command_t c = cmd(CMD_MODE_GCOMP, 1);
    assert_int_equal(send(&sm, &c, &line, &r), CB_ERR_STATE);
    assert_int_equal(r.reason, CMD_REJ_NO_SUPPORT);
    /* hanging needs no support */
    c = cmd(CMD_MODE_GCOMP_HUNG, 2);
    assert_int_equal(send(&sm, &c, NULL, &r), CB_OK);
    /* duplicate points and a triangle: hull still right */
    cmd_support_t tri = {{{0, 0}, {1, 0}, {0, 1}, {0, 0}, {1, 0}, {0.2, 0.2}}, 6};
    assert_int_equal(cmd_point_in_support(&tri, 0.3, 0.3, 0, 1e-4), 1);
    assert_int_equal(cmd_point_in_support(&tri, 0.6, 0.6, 0, 1e-4), 0);
    assert_int_equal(cmd_point_in_support(&tri, 0.3, 0.3, 0.1, 1e-4), 1); /* dist 0.283 */
    assert_int_equal(cmd_point_in_support(&tri, 0.3, 0.3, 0.3, 1e-4), 0);
}

static void test_setpoints_allowed_per_mode(void **st)
{
    (void)st;
    cmd_support_t sup;
    two_feet(&sup);
    cmd_sm_t sm;
    cmd_result_t r;
    goto_mode(&sm, CMD_MODE_IDLE, &sup);
    cb_command_t c = cmd(CMD_MODE_KEEP, 1);
    c.set_mask = CMD_SET_COM;
    c.com_target_w[2] = 0.8;
    assert_int_equal(send(&sm, &c, &sup, &r), CB_ERR_STATE);
    assert_int_equal(r.reason, CMD_REJ_NOT_IN_MODE);
    c.set_mask = CMD_SET_GAINS; /* gains may be configured before arming */
    c.kp_com_N_m[2] = 4000.0;
    assert_int_equal(send(&sm, &c, &sup, &r), CB_OK);
    assert_int_equal(cmd_sm_mode(&sm), CMD_MODE_IDLE);
    goto_mode(&sm, CMD_MODE_GCOMP, &sup);
    c = cmd(CMD_MODE_KEEP, 10);
    c.set_mask = CMD_SET_TASKS;
    for (int j = 0; j < CB_MAX_TASKS; j++)
        c.task_link[j] = -1;
    assert_int_equal(send(&sm, &c, &sup, &r), CB_ERR_STATE);
    /* mode change and CoM target in one message: checked against the target mode */
    c = cmd(CMD_MODE_BALANCE, 11);
    c.set_mask = CMD_SET_COM;
    c.com_target_w[2] = 0.8;
    assert_int_equal(send(&sm, &c, &sup, &r), CB_OK);
    assert_int_equal(cmd_sm_setpoints(&sm)->valid_mask & CMD_SET_COM, CMD_SET_COM);
    /* IDLE forgets CoM target and tasks */
    c = cmd(CMD_MODE_IDLE, 12);
    assert_int_equal(send(&sm, &c, &sup, &r), CB_OK);
    assert_int_equal(cmd_sm_setpoints(&sm)->valid_mask & CMD_SET_COM, 0);
}

static void test_sequence_and_time(void **st)
{
    (void)st;
    cmd_support_t sup;
    two_feet(&sup);
    cmd_sm_t sm;
    cmd_result_t r;
    goto_mode(&sm, CMD_MODE_GCOMP, &sup); /* last seq 1 */
    cb_command_t c = cmd(CMD_MODE_KEEP, 1);
    c.set_mask = CMD_SET_GAINS;
    c.kp_com_N_m[2] = 10;
    assert_int_equal(send(&sm, &c, &sup, &r), CB_ERR_FRAME);
    assert_int_equal(r.reason, CMD_REJ_STALE_SEQ);
    c.seq = 2;
    assert_int_equal(send(&sm, &c, &sup, &r), CB_OK);
    /* rejected commands do not advance the sequence */
    c.seq = 1000;
    c.kp_com_N_m[0] = -1.0;
    assert_int_equal(send(&sm, &c, &sup, &r), CB_ERR_RANGE);
    c.seq = 3;
    c.kp_com_N_m[0] = 1.0;
    assert_int_equal(send(&sm, &c, &sup, &r), CB_OK);
    /* time window +-2 s around now */
    c.seq = 4;
    c.t_us = T0 + 2000001;
    assert_int_equal(send(&sm, &c, &sup, &r), CB_ERR_TIMEOUT);
    c.t_us = T0 - 2000000;
    assert_int_equal(send(&sm, &c, &sup, &r), CB_OK);
    /* in IDLE a restarted operator tool may start again from seq 1 */
    c = cmd(CMD_MODE_IDLE, 5);
    assert_int_equal(send(&sm, &c, &sup, &r), CB_OK);
    c = cmd(CMD_MODE_GCOMP, 1);
    assert_int_equal(send(&sm, &c, &sup, &r), CB_OK);
    assert_int_equal(r.n_accepted, sm.n_accepted);
    assert_int_equal(r.n_rejected, 3);
}

static void test_result_text(void **st)
{
    (void)st;
    cmd_sm_t sm;
    cmd_result_t r;
    cmd_sm_init(&sm, NULL, T0);
    cb_command_t c = cmd(CMD_MODE_BALANCE, 1);
    send(&sm, &c, NULL, &r);
    assert_string_equal(r.text, "rejected: transition not allowed IDLE -> BALANCE: mode");
    assert_int_equal(cmd_sm_handle(&sm, NULL, NULL, T0, &r), CB_ERR_ARG);
    assert_int_equal(cmd_sm_handle(&sm, &c, NULL, T0, NULL), CB_ERR_ARG);
    c = cmd(CMD_MODE_GCOMP_HUNG, 2);
    send(&sm, &c, NULL, &r);
    assert_string_equal(r.text, "accepted: IDLE -> GCOMP_HUNG");
    c = cmd(CMD_MODE_KEEP, 3);
    c.set_mask = CMD_SET_DAMPING;
    c.damping_Nm_s_rad[33] = 51.0;
    send(&sm, &c, NULL, &r);
    assert_string_equal(r.text, "rejected: out of range: damping_Nm_s_rad[33]");
    assert_true(strlen(r.text) < CMD_TEXT_LEN);
    assert_string_equal(cmd_reason_name(CMD_REJ_HULL), "CMD_REJ_HULL");
    assert_string_equal(cmd_mode_name(99), "UNKNOWN");
}

/* Issue 11: the firmware's controlled descent. Entered from every actuating mode only,
 * latched (no setpoint, no mode but IDLE / FAULT leaves it), forgets the CoM target. */
static void test_descent_from_firmware(void **st)
{
    (void)st;
    cmd_support_t sup;
    two_feet(&sup);
    static const cmd_mode_t from[] = {CMD_MODE_IDLE,    CMD_MODE_GCOMP_HUNG, CMD_MODE_GCOMP,
                                      CMD_MODE_BALANCE, CMD_MODE_FAULT,      CMD_MODE_DESCENT};
    for (size_t i = 0; i < sizeof from / sizeof from[0]; i++) {
        cmd_sm_t sm;
        goto_mode(&sm, from[i], &sup);
        const int changes = cmd_mode_actuates(from[i]);
        assert_int_equal(cmd_sm_descent(&sm, T0 + 5), changes);
        assert_int_equal(cmd_sm_mode(&sm), changes ? CMD_MODE_DESCENT : from[i]);
        if (changes)
            assert_int_equal(sm.mode_since_us, T0 + 5);
    }
    assert_int_equal(cmd_sm_descent(NULL, 0), CB_ERR_ARG);

    /* BALANCE with a CoM target -> DESCENT: the target is forgotten, nothing is accepted but
     * IDLE or a stop; a second descent changes nothing */
    cmd_sm_t sm;
    cmd_result_t r;
    goto_mode(&sm, CMD_MODE_BALANCE, &sup);
    cb_command_t c = cmd(CMD_MODE_KEEP, 50);
    c.set_mask = CMD_SET_COM;
    c.com_target_w[2] = 0.8;
    assert_int_equal(send(&sm, &c, &sup, &r), CB_OK);
    assert_true(cmd_sm_setpoints(&sm)->valid_mask & CMD_SET_COM);
    assert_int_equal(cmd_sm_descent(&sm, T0), 1);
    assert_false(cmd_sm_setpoints(&sm)->valid_mask & CMD_SET_COM);
    assert_int_equal(cmd_sm_descent(&sm, T0 + 1), 0);
    c = cmd(CMD_MODE_KEEP, 51);
    c.set_mask = CMD_SET_GAINS;
    assert_int_equal(send(&sm, &c, &sup, &r), CB_ERR_STATE);
    assert_int_equal(r.reason, CMD_REJ_NOT_IN_MODE);
    static const cmd_mode_t refused[] = {CMD_MODE_GCOMP, CMD_MODE_BALANCE, CMD_MODE_GCOMP_HUNG};
    for (size_t i = 0; i < sizeof refused / sizeof refused[0]; i++) {
        c = cmd(refused[i], 60 + (int32_t)i);
        assert_int_equal(send(&sm, &c, &sup, &r), CB_ERR_STATE);
        assert_int_equal(r.reason, CMD_REJ_TRANSITION);
        assert_int_equal(cmd_sm_mode(&sm), CMD_MODE_DESCENT);
    }
    assert_string_equal(cmd_mode_name(CMD_MODE_DESCENT), "DESCENT");
    c = cmd(CMD_MODE_IDLE, 70);
    assert_int_equal(send(&sm, &c, &sup, &r), CB_OK);
    assert_int_equal(cmd_sm_mode(&sm), CMD_MODE_IDLE);
    /* a stop also holds over a descent, and the firmware's stop over a descent too */
    goto_mode(&sm, CMD_MODE_GCOMP, &sup);
    assert_int_equal(cmd_sm_descent(&sm, T0), 1);
    assert_int_equal(cmd_sm_fault(&sm, T0 + 1), CB_OK);
    assert_int_equal(cmd_sm_mode(&sm), CMD_MODE_FAULT);
    assert_int_equal(cmd_sm_descent(&sm, T0 + 2), 0);
    assert_int_equal(cmd_sm_mode(&sm), CMD_MODE_FAULT);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_wire_constants_match_lcm),
        cmocka_unit_test(test_init_defaults),
        cmocka_unit_test(test_transition_matrix),
        cmocka_unit_test(test_wbc_mapping),
        cmocka_unit_test(test_stray_commands_cannot_start_actuation),
        cmocka_unit_test(test_plain_stop_always_accepted_and_latched),
        cmocka_unit_test(test_nan_inf_anywhere_rejects_whole),
        cmocka_unit_test(test_out_of_range_rejects_whole),
        cmocka_unit_test(test_unknown_mode_and_mask),
        cmocka_unit_test(test_com_target_outside_hull),
        cmocka_unit_test(test_degenerate_support),
        cmocka_unit_test(test_setpoints_allowed_per_mode),
        cmocka_unit_test(test_sequence_and_time),
        cmocka_unit_test(test_result_text),
        cmocka_unit_test(test_descent_from_firmware),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
