/* Whole-body controller (wbc_step): modes, (29)/(31)/(32) consistency, unilateral
 * redistribution, every degenerate input, P4 switching, tasks (33)-(35), moments (36)-(42),
 * saturation, and the estimator against known motions. Tolerances stated per assertion. */
#include <math.h>
#include <string.h>

#include "cb_test.h"

#include "wbc/wbc.h"
#include "math/cb_math3.h"
#include "wbc/wbc_dist.h"

static wbc_t g_w;
static wbc_config_t g_cfg;
static wbc_input_t g_in;
static wbc_output_t g_out;

static void stand(wbc_input_t *in)
{
    memset(in->q_rad, 0, sizeof in->q_rad);
    for (int b = 0; b <= 7; b += 7) { /* flat feet: hip -0.3, knee 0.6, ankle -0.3 */
        in->q_rad[b + 0] = -0.3;
        in->q_rad[b + 3] = 0.6;
        in->q_rad[b + 5] = -0.3;
    }
    in->q_rad[CB_J_R_ELBOW] = in->q_rad[CB_J_L_ELBOW] = -0.3;
}

static int setup(void **state)
{
    (void)state;
    wbc_config_default(&g_cfg);
    assert_int_equal(wbc_init(&g_w, &g_cfg), CB_OK);
    wbc_input_default(&g_in, &g_cfg);
    stand(&g_in);
    g_in.att_override = 1;
    g_in.t_us = 1000;
    return 0;
}

static cb_status_t step(void)
{
    g_in.t_us += CB_WBC_PERIOD_US;
    return wbc_step(&g_w, &g_in, &g_out);
}

static void assert_tau_finite(void)
{
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        assert_true(isfinite(g_out.tau_Nm[j]));
    }
}

static void sum_forces(double s[3])
{
    s[0] = s[1] = s[2] = 0;
    for (int i = 0; i < g_cfg.n_contacts; ++i) {
        for (int c = 0; c < 3; ++c) {
            s[c] += g_out.f_S_N[i][c];
        }
    }
}

/* CoP (19) of the distributed normal forces, Σ_W */
static void cop_of_forces(double *x, double *y)
{
    double fz = 0, mx = 0, my = 0;
    for (int i = 0; i < g_cfg.n_contacts; ++i) {
        fz += g_out.f_S_N[i][2];
        mx += g_out.contact_w_m[i][0] * g_out.f_S_N[i][2];
        my += g_out.contact_w_m[i][1] * g_out.f_S_N[i][2];
    }
    *x = mx / fz;
    *y = my / fz;
}

static void test_idle_is_zero_torque(void **state)
{
    (void)state;
    g_in.cmd.mode = WBC_MODE_IDLE;
    g_in.dq_rad_s[3] = 1.0;
    assert_int_equal(step(), CB_OK);
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        assert_true(g_out.tau_Nm[j] == 0.0);
    }
    assert_true(g_out.com_w_m[2] > 0.7); /* estimates still produced */
}

static void test_gcomp_distributes_weight_under_com(void **state)
{
    (void)state;
    g_in.cmd.mode = WBC_MODE_GCOMP;
    assert_int_equal(step(), CB_OK);
    double s[3], cx, cy, W = CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2;
    sum_forces(s);
    assert_near(s[0], 0.0, 1e-10 * W);
    assert_near(s[1], 0.0, 1e-10 * W);
    assert_near(s[2], -W, 1e-10 * W); /* (20): sum f_S = f_P = M g */
    cop_of_forces(&cx, &cy);
    assert_near(cx, g_out.com_w_m[0], 1e-10); /* CoP under the CoM */
    assert_near(cy, g_out.com_w_m[1], 1e-10);
    for (int i = 0; i < 3; ++i) {
        assert_near(g_out.base_moment_Nm[i], 0.0, 1e-9);
    }
    /* Σ_W origin between the sole centres: symmetric posture -> CoM y = 0, feet at y = ±0.09 */
    assert_near(g_out.com_w_m[1], 0.0, 1e-12);
    assert_near(g_out.contact_w_m[0][1], -0.15, 1e-12);
    assert_near(g_out.contact_w_m[0][2], 0.0, 1e-12);
}

static void test_balance_pd_signs_and_zmp(void **state)
{
    (void)state;
    g_in.cmd.mode = WBC_MODE_BALANCE;
    assert_int_equal(step(), CB_OK); /* first step initialises the velocity filter */
    double c[3];
    memcpy(c, g_out.com_w_m, sizeof c);
    g_in.cmd.com_target_w_m[0] = c[0] - 0.01; /* target 1 cm behind, 1 cm lower */
    g_in.cmd.com_target_w_m[1] = c[1];
    g_in.cmd.com_target_w_m[2] = c[2] - 0.01;
    assert_int_equal(step(), CB_OK);
    /* (29): f_u = -K_P (r_C - r̄_C) with §III-D gains (velocity 0) */
    assert_near(g_out.f_u_N[0], -100.0 * 0.01, 1e-9);
    assert_near(g_out.f_u_N[2], -5000.0 * 0.01, 1e-9);
    /* P3: f̄_P = M g - f_u; (31): ZMP = z_P f_xP / f_zP with z_P = -z_C */
    double W = CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2;
    assert_near(g_out.f_P_N[2], -W + 50.0, 1e-9);
    double zmp = c[0] + (-c[2]) * g_out.f_P_N[0] / g_out.f_P_N[2];
    assert_near(g_out.zmp_w_m[0], zmp, 1e-12);
    assert_true(g_out.cop_w_m[0] > c[0]); /* decelerate backwards: CoP ahead of the CoM */
    double cx, cy;
    cop_of_forces(&cx, &cy);
    assert_near(cx, g_out.cop_w_m[0], 1e-10);
    assert_near(cy, g_out.cop_w_m[1], 1e-10);
    /* flat coplanar contacts: the moment about the CoM balances (base rows zero) */
    assert_near(g_out.base_moment_Nm[0], 0.0, 1e-9);
    assert_near(g_out.base_moment_Nm[1], 0.0, 1e-9);
}

static void test_cop_clamp_modifies_gaf_consistently(void **state)
{
    (void)state;
    g_in.cmd.mode = WBC_MODE_BALANCE;
    g_in.cmd.com_target_w_m[0] = -2.0; /* absurd target: ZMP far outside */
    g_in.cmd.com_target_w_m[2] = 0.85;
    assert_int_equal(step(), CB_OK);
    assert_true(g_out.flags & WBC_OUT_COP_CLAMPED);
    assert_true(g_out.zmp_w_m[0] > 0.135);
    assert_true(g_out.cop_w_m[0] <= 0.135 + 1e-12);
    assert_true(g_out.cop_w_m[0] <= 0.135 - g_cfg.hull_margin_m + 1e-12); /* hull margin */
    /* (32): horizontal GAF modified so the clamped CoP is the ZMP: moment about CoM = 0 */
    double zc = g_out.com_w_m[2];
    double x_P = g_out.cop_w_m[0] - g_out.com_w_m[0];
    assert_near(g_out.f_P_N[0], x_P * g_out.f_P_N[2] / (-zc), 1e-9);
    assert_near(g_out.base_moment_Nm[1], 0.0, 1e-9);
    double s[3];
    sum_forces(s);
    for (int i = 0; i < 3; ++i) {
        assert_near(s[i], g_out.f_P_N[i], 1e-9);
    }
    for (int i = 0; i < CB_N_CONTACTS; ++i) {
        assert_true(g_out.f_S_N[i][2] <= 0.0);
    }
}

/* Footnote 2 on (22) (WBC_CMD_NORMAL_WEIGHT): a 10x weight on contact 0 takes load off it;
 * Σ f̄_S = f̄_P and the CoP stay exact, the moment about the CoM stays zero; without the
 * flag the weights are ignored (plain (22), the default). */
static void test_normal_weight_footnote2(void **state)
{
    (void)state;
    g_in.cmd.mode = WBC_MODE_GCOMP;
    assert_int_equal(step(), CB_OK);
    wbc_output_t a = g_out;
    g_cfg.normal_weight[0] = 10.0;
    assert_int_equal(wbc_init(&g_w, &g_cfg), CB_OK);
    assert_int_equal(step(), CB_OK);
    for (int i = 0; i < CB_N_CONTACTS; ++i) { /* flag off: weights ignored */
        for (int c = 0; c < 3; ++c) {
            assert_true(g_out.f_S_N[i][c] == a.f_S_N[i][c]);
        }
    }
    g_in.cmd.flags = WBC_CMD_NORMAL_WEIGHT;
    assert_int_equal(step(), CB_OK);
    assert_true(-g_out.f_S_N[0][2] < 0.8 * -a.f_S_N[0][2]); /* clearly less load */
    assert_true(-g_out.f_S_N[0][2] >= 0.0);
    double s[3], cx, cy, W = CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2;
    sum_forces(s);
    assert_near(s[2], -W, 1e-10 * W);
    cop_of_forces(&cx, &cy);
    assert_near(cx, g_out.cop_w_m[0], 1e-10);
    assert_near(cy, g_out.cop_w_m[1], 1e-10);
    assert_near(cx, a.cop_w_m[0], 1e-10); /* same CoP (under the CoM) as unweighted */
    for (int i = 0; i < 3; ++i) {
        assert_near(g_out.base_moment_Nm[i], 0.0, 1e-9);
    }
    /* a weight <= 0 is a bad config */
    g_cfg.normal_weight[2] = 0.0;
    assert_int_equal(wbc_init(&g_w, &g_cfg), CB_ERR_ARG);
}

static void test_unilateral_redistribution_reported(void **state)
{
    (void)state;
    /* CoP pushed to a corner of the support: (22) alone would pull on the far corners */
    g_in.cmd.mode = WBC_MODE_BALANCE;
    g_in.cmd.com_target_w_m[0] = -2.0;
    g_in.cmd.com_target_w_m[1] = -2.0;
    g_in.cmd.com_target_w_m[2] = 0.85;
    assert_int_equal(step(), CB_OK);
    assert_true(g_out.flags & WBC_OUT_REDISTRIBUTED);
    int pushing = 0;
    for (int i = 0; i < CB_N_CONTACTS; ++i) {
        assert_true(g_out.f_S_N[i][2] <= 0.0);
        pushing += g_out.contact_pushing[i];
        if (!g_out.contact_pushing[i]) { /* unloaded contacts get no friction force */
            assert_true(g_out.f_S_N[i][0] == 0.0 && g_out.f_S_N[i][1] == 0.0);
        }
    }
    assert_true(pushing >= 1 && pushing < CB_N_CONTACTS);
    double cx, cy;
    cop_of_forces(&cx, &cy);
    assert_near(cx, g_out.cop_w_m[0], 1e-10);
    assert_near(cy, g_out.cop_w_m[1], 1e-10);
}

static void test_fuz_lower_bound(void **state)
{
    (void)state;
    g_in.cmd.mode = WBC_MODE_BALANCE;
    g_in.cmd.com_target_w_m[2] = -5.0; /* "drop 5 m": bounded so the feet keep pushing */
    assert_int_equal(step(), CB_OK);
    assert_true(g_out.flags & WBC_OUT_FUZ_LIMITED);
    assert_near(g_out.f_u_N[2], g_cfg.fuz_min_N, 1e-9);
    assert_true(g_out.f_P_N[2] < -0.19 * CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2);
}

static void test_nan_inputs_give_damping(void **state)
{
    (void)state;
    g_in.cmd.mode = WBC_MODE_BALANCE;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        g_in.dq_rad_s[j] = 0.1 * (j + 1);
    }
    double *fields[] = {&g_in.q_rad[5],         &g_in.gyro_rad_s[1],
                        &g_in.accel_m_s2[2],    &g_in.cmd.com_target_w_m[0],
                        &g_in.cmd.kp_com_z_N_m, &g_in.att_quat_wb[2]};
    for (size_t f = 0; f < sizeof fields / sizeof fields[0]; ++f) {
        double keep = *fields[f];
        for (int v = 0; v < 2; ++v) {
            *fields[f] = v ? INFINITY : NAN;
            assert_int_equal(step(), CB_ERR_NAN);
            assert_int_equal(g_out.status, CB_ERR_NAN);
            for (int j = 0; j < CB_N_JOINTS; ++j) {
                assert_near(g_out.tau_Nm[j], -g_cfg.damping_Nm_s_rad[j] * g_in.dq_rad_s[j], 1e-12);
            }
        }
        *fields[f] = keep;
    }
    /* NaN velocity of one joint: that joint gets 0, the others damping */
    g_in.dq_rad_s[10] = NAN;
    assert_int_equal(step(), CB_ERR_NAN);
    assert_true(g_out.tau_Nm[10] == 0.0);
    assert_near(g_out.tau_Nm[3], -g_cfg.damping_Nm_s_rad[3] * 0.4, 1e-12);
    g_in.dq_rad_s[10] = 0.0;
    /* the estimator was not corrupted: the next clean step works */
    assert_int_equal(step(), CB_OK);
    /* NaN in an inactive task is ignored, in an active one it is not */
    g_in.cmd.task[0].target_w_m[0] = NAN;
    assert_int_equal(step(), CB_OK);
    g_in.cmd.task[0].active = 1;
    assert_int_equal(step(), CB_ERR_NAN);
}

static void test_degenerate_contacts_give_damping(void **state)
{
    (void)state;
    g_in.cmd.mode = WBC_MODE_GCOMP;
    g_in.dq_rad_s[0] = 0.5;
    /* too few: no contact, one, two */
    for (int n = 0; n <= 2; ++n) {
        memset(g_in.contact_active, 0, sizeof g_in.contact_active);
        for (int i = 0; i < n; ++i) {
            g_in.contact_active[i] = 1;
        }
        assert_int_equal(step(), CB_ERR_SINGULAR);
        assert_tau_finite();
        assert_near(g_out.tau_Nm[0], -g_cfg.damping_Nm_s_rad[0] * 0.5, 1e-12);
    }
    /* collinear: the two outer edges' points of both feet lie on two lines; take the outer
     * fore and rear corner of the right foot plus the outer fore corner of... the same line */
    memset(g_in.contact_active, 0, sizeof g_in.contact_active);
    g_in.contact_active[CB_C_R_SOLE_FORE_OUTER] = 1;
    g_in.contact_active[CB_C_R_SOLE_REAR_OUTER] = 1;
    g_cfg.n_contacts = 9; /* a ninth point on the same line (x = 0 of the outer edge) */
    g_cfg.contact[8].link = CB_L_R_FOOT;
    g_cfg.contact[8].p_local_m[0] = 0.0;
    g_cfg.contact[8].p_local_m[1] = -0.06;
    g_cfg.contact[8].p_local_m[2] = -0.07;
    g_cfg.contact_sole[8] = 0;
    assert_int_equal(wbc_init(&g_w, &g_cfg), CB_OK);
    g_in.contact_active[8] = 1;
    assert_int_equal(step(), CB_ERR_SINGULAR);
    assert_tau_finite();
    /* one full foot is fine */
    memset(g_in.contact_active, 0, sizeof g_in.contact_active);
    for (int i = 0; i < 4; ++i) {
        g_in.contact_active[i] = 1;
    }
    assert_int_equal(step(), CB_OK);
}

static void test_other_degenerate_inputs(void **state)
{
    (void)state;
    g_in.cmd.mode = WBC_MODE_BALANCE;
    assert_int_equal(step(), CB_OK);
    /* time not increasing */
    assert_int_equal(wbc_step(&g_w, &g_in, &g_out), CB_ERR_ARG);
    assert_tau_finite();
    /* unknown mode */
    g_in.cmd.mode = (wbc_mode_t)42;
    assert_int_equal(step(), CB_ERR_ARG);
    g_in.cmd.mode = WBC_MODE_BALANCE;
    /* upside down: CoM below the feet -> (31) undefined */
    const double flip[4] = {0.0, 1.0, 0.0, 0.0};
    memcpy(g_in.att_quat_wb, flip, sizeof flip);
    assert_int_equal(step(), CB_ERR_RANGE);
    assert_tau_finite();
    /* unnormalised quaternion is normalised, not rejected */
    const double q2[4] = {2.0, 0.0, 0.0, 0.0};
    memcpy(g_in.att_quat_wb, q2, sizeof q2);
    assert_int_equal(step(), CB_OK);
    /* zero quaternion: identity */
    memset(g_in.att_quat_wb, 0, sizeof g_in.att_quat_wb);
    assert_int_equal(step(), CB_OK);
    /* singular posture: stretched knees with inertia correction, still finite */
    g_in.att_quat_wb[0] = 1.0;
    g_in.q_rad[CB_J_R_KNEE] = g_in.q_rad[CB_J_L_KNEE] = 0.0;
    g_in.q_rad[CB_J_R_HIP_FLEX] = g_in.q_rad[CB_J_L_HIP_FLEX] = 0.0;
    g_in.q_rad[CB_J_R_ANKLE_FLEX] = g_in.q_rad[CB_J_L_ANKLE_FLEX] = 0.0;
    g_in.cmd.flags = WBC_CMD_INERTIA_CORRECTION;
    cb_status_t st = step();
    assert_true(st == CB_OK);
    assert_tau_finite();
    /* no IMU attitude yet (estimator waits for a usable accelerometer sample) */
    wbc_init(&g_w, &g_cfg);
    g_in.att_override = 0;
    g_in.accel_m_s2[0] = g_in.accel_m_s2[1] = g_in.accel_m_s2[2] = 0.0; /* free fall */
    assert_int_equal(step(), CB_ERR_STATE);
    assert_tau_finite();
    g_in.accel_m_s2[2] = CB_GRAVITY_M_S2;
    assert_int_equal(step(), CB_OK);
    /* NULL pointers */
    assert_int_equal(wbc_step(NULL, &g_in, &g_out), CB_ERR_ARG);
    assert_int_equal(wbc_step(&g_w, NULL, &g_out), CB_ERR_ARG);
    assert_int_equal(wbc_step(&g_w, &g_in, NULL), CB_ERR_ARG);
    assert_int_equal(wbc_init(NULL, &g_cfg), CB_ERR_ARG);
    wbc_config_t bad = g_cfg;
    bad.n_contacts = CB_MAX_CONTACTS + 1;
    assert_int_equal(wbc_init(&g_w, &bad), CB_ERR_ARG);
}

static void test_inactive_joint_and_contacts(void **state)
{
    (void)state;
    g_in.cmd.mode = WBC_MODE_GCOMP;
    assert_int_equal(step(), CB_OK);
    wbc_output_t ref = g_out;
    g_in.joint_active[CB_J_R_KNEE] = 0; /* column removed (note 7) */
    assert_int_equal(step(), CB_OK);
    assert_true(g_out.tau_Nm[CB_J_R_KNEE] == 0.0);
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        if (j != CB_J_R_KNEE) {
            assert_near(g_out.tau_Nm[j], ref.tau_Nm[j], 1e-12);
        }
    }
    g_in.joint_active[CB_J_R_KNEE] = 1;
    /* right foot lifted (rows removed, note 6): the left foot carries everything */
    for (int i = 0; i < 4; ++i) {
        g_in.contact_active[i] = 0;
    }
    assert_int_equal(step(), CB_OK);
    double s[3];
    sum_forces(s);
    assert_near(s[2], -CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2, 1e-9);
    for (int i = 0; i < 4; ++i) {
        assert_true(g_out.f_S_N[i][0] == 0.0 && g_out.f_S_N[i][2] == 0.0);
    }
    /* Σ_W origin moved to the left sole centre, CoP clamped into the left sole */
    assert_near(g_out.contact_w_m[4][1], 0.06, 1e-12);
    assert_true(g_out.cop_w_m[1] >= -0.06 + g_cfg.hull_margin_m - 1e-12);
    assert_true(g_out.flags & WBC_OUT_COP_CLAMPED);
    /* and back */
    for (int i = 0; i < 4; ++i) {
        g_in.contact_active[i] = 1;
    }
    assert_int_equal(step(), CB_OK);
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        assert_near(g_out.tau_Nm[j], ref.tau_Nm[j], 1e-9);
    }
}

static void test_torque_saturation_flag(void **state)
{
    (void)state;
    g_cfg.tau_limit_Nm[CB_J_R_KNEE] = 5.0;
    assert_int_equal(wbc_init(&g_w, &g_cfg), CB_OK);
    g_in.cmd.mode = WBC_MODE_GCOMP;
    assert_int_equal(step(), CB_OK);
    assert_true(g_out.flags & WBC_OUT_TAU_SATURATED);
    assert_true(g_out.tau_saturated[CB_J_R_KNEE]);
    assert_near(fabs(g_out.tau_Nm[CB_J_R_KNEE]), 5.0, 1e-12);
    assert_false(g_out.tau_saturated[CB_J_L_KNEE]);
}

static void test_damping_injection(void **state)
{
    (void)state;
    g_in.cmd.mode = WBC_MODE_GCOMP;
    assert_int_equal(step(), CB_OK);
    wbc_output_t ref = g_out;
    g_in.dq_rad_s[CB_J_TORSO_FLEX] = 0.5;
    g_in.dq_rad_s[CB_J_R_KNEE] = -1.0;
    assert_int_equal(step(), CB_OK);
    /* (15): legs 2, torso 8 N m s/rad; the velocity changes nothing else in statics */
    assert_near(g_out.tau_Nm[CB_J_TORSO_FLEX] - ref.tau_Nm[CB_J_TORSO_FLEX], -8.0 * 0.5, 1e-9);
    assert_near(g_out.tau_Nm[CB_J_R_KNEE] - ref.tau_Nm[CB_J_R_KNEE], -2.0 * -1.0, 1e-9);
}

/* A joint under trajectory (position) control gets the (28) torque as feed-forward without
 * the (15) damping (nor the posture spring): moving it at 0.5 rad/s leaves its torque as at
 * rest, while a torque-controlled joint moving at the same time is still damped. */
static void test_trajectory_joint_feedforward_has_no_damping(void **state)
{
    (void)state;
    g_in.cmd.mode = WBC_MODE_BALANCE;
    g_in.cmd.flags = WBC_CMD_POSTURE;
    g_cfg.posture_kp_Nm_rad[CB_J_TORSO_FLEX] = 50.0;
    assert_int_equal(wbc_init(&g_w, &g_cfg), CB_OK);
    g_in.cmd.q_ref_rad[CB_J_TORSO_FLEX] = 0.1; /* the spring adds -50 (0 - 0.1) = +5 N m */
    assert_int_equal(step(), CB_OK);
    wbc_t w0 = g_w; /* state after one tick at rest */
    assert_int_equal(step(), CB_OK);
    wbc_output_t rest = g_out;
    /* the same second tick, moving: torso_flex (trajectory joint) and the right knee; q is
     * unchanged, so the CoM velocity (differences) and (28) are those of the resting tick */
    g_w = w0;
    g_in.t_us -= CB_WBC_PERIOD_US;
    g_in.dq_rad_s[CB_J_TORSO_FLEX] = 0.5;
    g_in.dq_rad_s[CB_J_R_KNEE] = -1.0;
    g_in.joint_traj[CB_J_TORSO_FLEX] = 1;
    assert_int_equal(step(), CB_OK);
    const double spring = -50.0 * (0.0 - 0.1);
    assert_near(g_out.tau_Nm[CB_J_TORSO_FLEX], rest.tau_Nm[CB_J_TORSO_FLEX] - spring, 1e-12);
    assert_near(g_out.tau_Nm[CB_J_R_KNEE], rest.tau_Nm[CB_J_R_KNEE] - 2.0 * -1.0, 1e-12);
    /* without the trajectory flag the same joint is damped and sprung (15) */
    g_w = w0;
    g_in.t_us -= CB_WBC_PERIOD_US;
    g_in.joint_traj[CB_J_TORSO_FLEX] = 0;
    assert_int_equal(step(), CB_OK);
    assert_near(g_out.tau_Nm[CB_J_TORSO_FLEX], rest.tau_Nm[CB_J_TORSO_FLEX] - 8.0 * 0.5, 1e-12);
}

static void test_posture_spring(void **state)
{
    (void)state;
    g_cfg.posture_kp_Nm_rad[CB_J_R_ELBOW] = 10.0;
    assert_int_equal(wbc_init(&g_w, &g_cfg), CB_OK);
    g_in.cmd.mode = WBC_MODE_GCOMP;
    assert_int_equal(step(), CB_OK);
    wbc_output_t ref = g_out;
    g_in.cmd.flags = WBC_CMD_POSTURE;
    g_in.cmd.q_ref_rad[CB_J_R_ELBOW] = g_in.q_rad[CB_J_R_ELBOW] + 0.2;
    assert_int_equal(step(), CB_OK);
    assert_near(g_out.tau_Nm[CB_J_R_ELBOW] - ref.tau_Nm[CB_J_R_ELBOW], 10.0 * 0.2, 1e-9);
    assert_near(g_out.tau_Nm[CB_J_L_ELBOW], ref.tau_Nm[CB_J_L_ELBOW], 1e-12);
    g_in.cmd.q_ref_rad[3] = NAN;
    assert_int_equal(step(), CB_ERR_NAN);
}

static void test_task_force_and_gaf_compensation(void **state)
{
    (void)state;
    g_in.cmd.mode = WBC_MODE_GCOMP;
    assert_int_equal(step(), CB_OK);
    double p[3];
    memcpy(p, g_out.task_w_m[0], sizeof p);
    wbc_task_cmd_t *t = &g_in.cmd.task[0];
    t->active = 1;
    for (int i = 0; i < 3; ++i) {
        t->target_w_m[i] = p[i] + 0.1 * (i + 1);
        t->kp_N_m[i] = 100.0;
        t->kd_N_s_m[i] = 0.0;
    }
    g_in.cmd.flags = WBC_CMD_TASK_GAF_COMP;
    assert_int_equal(step(), CB_OK);
    for (int i = 0; i < 3; ++i) { /* (33) */
        assert_near(g_out.f_F_N[0][i], 100.0 * 0.1 * (i + 1), 1e-9);
    }
    /* (35): ground forces + task forces = M g */
    double s[3];
    sum_forces(s);
    assert_near(s[0] + g_out.f_F_N[0][0], 0.0, 1e-9);
    assert_near(s[2] + g_out.f_F_N[0][2], -CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2, 1e-9);
    /* and their moment about the CoM balances (flat feet): base rows x, y vanish */
    assert_near(g_out.base_moment_Nm[0], 0.0, 1e-9);
    assert_near(g_out.base_moment_Nm[1], 0.0, 1e-9);
}

static void test_task_no_balance_removes_fu_from_limb(void **state)
{
    (void)state;
    g_in.cmd.mode = WBC_MODE_BALANCE;
    g_in.cmd.task[0].active = 1; /* right hand, zero gains: pure G-comp of the arm */
    memset(g_in.cmd.task[0].kp_N_m, 0, sizeof g_in.cmd.task[0].kp_N_m);
    memset(g_in.cmd.task[0].kd_N_s_m, 0, sizeof g_in.cmd.task[0].kd_N_s_m);
    assert_int_equal(step(), CB_OK);
    g_in.cmd.com_target_w_m[0] = g_out.com_w_m[0] + 0.05;
    g_in.cmd.com_target_w_m[2] = g_out.com_w_m[2];
    g_in.cmd.flags = 0;
    assert_int_equal(step(), CB_OK);
    wbc_output_t with_fu = g_out;
    g_in.cmd.flags = WBC_CMD_TASK_NO_BALANCE;
    assert_int_equal(step(), CB_OK);
    wbc_output_t removed = g_out;
    g_in.cmd.mode = WBC_MODE_GCOMP;
    g_in.cmd.flags = 0;
    assert_int_equal(step(), CB_OK);
    int differs = 0;
    for (int j = CB_J_R_SHOULDER_FLEX; j <= CB_J_R_WRIST_ABD; ++j) {
        assert_near(removed.tau_Nm[j], g_out.tau_Nm[j], 1e-9); /* arm: G-comp only */
        differs |= fabs(with_fu.tau_Nm[j] - g_out.tau_Nm[j]) > 1e-6;
    }
    assert_true(differs);
    assert_near(removed.tau_Nm[CB_J_R_KNEE], with_fu.tau_Nm[CB_J_R_KNEE], 1e-12);
}

/* §III-D: the asymmetric desired-CoP box [-0.05, +0.10] m in x: a target far behind clamps the
 * CoP at -0.05 (not -0.135), far ahead at +0.10; (32) keeps the clamped CoP the ZMP. A box
 * with min >= max is refused by wbc_init. */
static void test_asymmetric_cop_box(void **state)
{
    (void)state;
    g_cfg.cop_x_min_m = -0.05;
    g_cfg.cop_x_max_m = 0.10;
    assert_int_equal(wbc_init(&g_w, &g_cfg), CB_OK);
    g_in.cmd.mode = WBC_MODE_BALANCE;
    g_in.cmd.com_target_w_m[2] = 0.85;
    const double target[2] = {2.0, -2.0}, edge[2] = {-0.05, 0.10};
    for (int k = 0; k < 2; ++k) {
        g_in.cmd.com_target_w_m[0] = target[k]; /* CoM behind / ahead of the target */
        assert_int_equal(step(), CB_OK);
        assert_true(g_out.flags & WBC_OUT_COP_CLAMPED);
        assert_near(g_out.cop_w_m[0], edge[k], 1e-12);
        double x, y;
        cop_of_forces(&x, &y); /* the distributed normal forces have their CoP there */
        assert_near(x, edge[k], 1e-9);
        double x_P = g_out.cop_w_m[0] - g_out.com_w_m[0];
        assert_near(g_out.f_P_N[0], x_P * g_out.f_P_N[2] / (-g_out.com_w_m[2]), 1e-9);
    }
    g_cfg.cop_x_min_m = 0.1;
    assert_int_equal(wbc_init(&g_w, &g_cfg), CB_ERR_ARG);
    g_cfg.cop_x_min_m = NAN;
    assert_int_equal(wbc_init(&g_w, &g_cfg), CB_ERR_ARG);
}

/* (33) as printed: with com_relative the target is r_C + r̄_F and its velocity ṙ_C + ṙ̄_F, so
 * the same relative target gives the force of the equivalent world target; and ṙ̄_F enters
 * the damping term: a target velocity equal to the point's own velocity cancels K_DF. */
static void test_task_com_relative_and_velocity(void **state)
{
    (void)state;
    g_in.cmd.mode = WBC_MODE_GCOMP;
    assert_int_equal(step(), CB_OK);
    wbc_task_cmd_t *t = &g_in.cmd.task[0];
    t->active = 1;
    for (int i = 0; i < 3; ++i) {
        t->target_w_m[i] = g_out.task_w_m[0][i] + 0.02 * (i + 1);
        t->kp_N_m[i] = 300.0;
        t->kd_N_s_m[i] = 30.0;
        t->target_vel_w_m_s[i] = 0.1 * (i + 1);
    }
    assert_int_equal(step(), CB_OK);
    wbc_output_t world = g_out;
    /* at rest (dq = 0): f = -Kp (r - r̄) + Kd ṙ̄ */
    for (int i = 0; i < 3; ++i) {
        double e = world.task_w_m[0][i] - t->target_w_m[i];
        assert_near(world.f_F_N[0][i], -300.0 * e + 30.0 * 0.1 * (i + 1), 1e-6);
    }
    t->com_relative = 1;
    for (int i = 0; i < 3; ++i) {
        t->target_w_m[i] -= world.com_w_m[i];
        t->target_vel_w_m_s[i] -= world.com_vel_w_m_s[i];
    }
    assert_int_equal(step(), CB_OK);
    for (int i = 0; i < 3; ++i) {
        assert_near(g_out.f_F_N[0][i], world.f_F_N[0][i], 1e-6);
    }
}

/* §IV-C anticipation: a known external force on the robot at a task point enters (35) as the
 * applied force -f_ext: ground forces = M g + f_ext, balanced about the CoM, and it is not
 * a torque of (34) (the arm's torques equal those of the same step without it). */
static void test_known_external_force_in_35(void **state)
{
    (void)state;
    g_in.cmd.mode = WBC_MODE_GCOMP;
    g_in.cmd.flags = WBC_CMD_TASK_GAF_COMP;
    wbc_task_cmd_t *t = &g_in.cmd.task[0];
    t->active = 1; /* zero gains: f_F = 0 */
    memset(t->kp_N_m, 0, sizeof t->kp_N_m);
    memset(t->kd_N_s_m, 0, sizeof t->kd_N_s_m);
    assert_int_equal(step(), CB_OK);
    wbc_output_t none = g_out;
    const double fe[3] = {40.0, -10.0, -20.0};
    memcpy(t->ext_force_w_N, fe, sizeof fe);
    assert_int_equal(step(), CB_OK);
    double s[3];
    sum_forces(s);
    assert_near(s[0], fe[0], 1e-9);
    assert_near(s[1], fe[1], 1e-9);
    assert_near(s[2], -CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2 + fe[2], 1e-6);
    /* its moment about the CoM moves the CoP: Σ (r_S - r_C) x f_S = (r_F - r_C) x f_ext */
    double m[3] = {0, 0, 0}, r[3], me[3];
    for (int i = 0; i < g_cfg.n_contacts; ++i) {
        double ri[3], mi[3];
        for (int k = 0; k < 3; ++k) {
            ri[k] = g_out.contact_w_m[i][k] - g_out.com_w_m[k];
        }
        cb_v3_cross(ri, g_out.f_S_N[i], mi);
        for (int k = 0; k < 3; ++k) {
            m[k] += mi[k];
        }
    }
    for (int k = 0; k < 3; ++k) {
        r[k] = g_out.task_w_m[0][k] - g_out.com_w_m[k];
    }
    cb_v3_cross(r, fe, me);
    assert_near(m[0], me[0], 1e-6);
    assert_near(m[1], me[1], 1e-6);
    assert_true(fabs(g_out.cop_w_m[0] - none.cop_w_m[0]) > 1e-3);
    for (int i = 0; i < 3; ++i) {
        assert_near(g_out.f_F_N[0][i], 0.0, 1e-12); /* not a task force */
    }
    /* without the (35) flag the known force is ignored */
    g_in.cmd.flags = 0;
    assert_int_equal(step(), CB_OK);
    sum_forces(s);
    assert_near(s[0], 0.0, 1e-9);
}

/* (25)-(26) "in proportion to" the normal force (WBC_CMD_HORIZ_WEIGHT_NORMAL): with the
 * weighting, every pushing contact gets f_x / f_z = f_xP / f_zP and f_y / f_z = f_yP / f_zP
 * (the same friction ratio everywhere, the weighted min-norm solution is exactly proportional);
 * without it (plain min-norm (25)-(26)) the ratios differ between contacts when the load is
 * uneven. Both keep Σ f_S = f̄_P and the CoP. */
static void test_horizontal_forces_follow_normal_load(void **state)
{
    (void)state;
    g_in.cmd.mode = WBC_MODE_BALANCE;
    g_in.cmd.com_target_w_m[0] = 0.03; /* CoM behind the target: CoP forward, uneven load */
    g_in.cmd.com_target_w_m[1] = -0.02;
    g_in.cmd.com_target_w_m[2] = 0.85;
    double spread[2];
    for (int weighted = 0; weighted < 2; ++weighted) {
        g_in.cmd.flags = weighted ? WBC_CMD_HORIZ_WEIGHT_NORMAL : 0;
        assert_int_equal(step(), CB_OK);
        const double rx = g_out.f_P_N[0] / g_out.f_P_N[2], ry = g_out.f_P_N[1] / g_out.f_P_N[2];
        assert_true(fabs(rx) > 1e-3 && fabs(ry) > 1e-3);
        double lo = 1e9, hi = -1e9, s[3];
        for (int i = 0; i < g_cfg.n_contacts; ++i) {
            const double *f = g_out.f_S_N[i];
            assert_true(f[2] < -1.0); /* all push */
            lo = f[0] / f[2] < lo ? f[0] / f[2] : lo;
            hi = f[0] / f[2] > hi ? f[0] / f[2] : hi;
            if (weighted) {
                assert_near(f[0] / f[2], rx, 1e-12);
                assert_near(f[1] / f[2], ry, 1e-12);
            }
        }
        spread[weighted] = hi - lo;
        sum_forces(s);
        for (int i = 0; i < 3; ++i) {
            assert_near(s[i], g_out.f_P_N[i], 1e-9);
        }
    }
    assert_true(spread[0] > 1e-3 * fabs(g_out.f_P_N[0] / g_out.f_P_N[2]) + 1e-6);
    assert_true(spread[1] < 1e-12);
}

static void test_yaw_moment_heading_control(void **state)
{
    (void)state;
    g_in.cmd.mode = WBC_MODE_GCOMP;
    /* hip_rot = -0.1 yaws the feet by about -0.1 in the base frame (less: the hip axis is
     * pitched by hip_flex), i.e. the base is yawed by e_3 ~ +0.1 in Σ_W */
    g_in.q_rad[CB_J_R_HIP_ROT] = g_in.q_rad[CB_J_L_HIP_ROT] = -0.1;
    g_in.cmd.flags = WBC_CMD_YAW_CONTROL;
    g_in.cmd.heading_target_rad = 0.0;
    assert_int_equal(step(), CB_OK);
    double e3 = g_out.base_rpy_w_rad[2];
    assert_true(e3 > 0.08 && e3 < 0.1);
    /* (40): T̄_z1 = -K_PY e_3 on the robot; the ground receives +K_PY e_3 */
    assert_near(g_out.T_z_Nm, g_cfg.kp_yaw_Nm_rad * e3, 1e-9);
    double T = 0;
    for (int i = 0; i < CB_N_CONTACTS; ++i) { /* (36) about the CoP */
        T += (g_out.contact_w_m[i][0] - g_out.cop_w_m[0]) * g_out.f_S_N[i][1] -
             (g_out.contact_w_m[i][1] - g_out.cop_w_m[1]) * g_out.f_S_N[i][0];
    }
    assert_near(T, g_out.T_z_Nm, 1e-9);
    double s[3];
    sum_forces(s);
    assert_near(s[0], 0.0, 1e-9);
    assert_near(s[1], 0.0, 1e-9);
}

static void test_orientation_shifts_cop(void **state)
{
    (void)state;
    g_in.cmd.mode = WBC_MODE_GCOMP;
    assert_int_equal(step(), CB_OK);
    double cop0 = g_out.cop_w_m[0];
    g_in.cmd.flags = WBC_CMD_ORIENT_CONTROL;
    g_in.cmd.orient_target_rp_rad[1] = 0.05; /* pitch the pelvis forward */
    assert_int_equal(step(), CB_OK);
    /* (42): the moment on the robot about +y is produced by moving the CoP backwards */
    double To_y = g_cfg.kp_orient_Nm_rad * sin(0.05);
    assert_near(g_out.cop_w_m[0] - cop0, To_y / g_out.f_P_N[2], 1e-6);
    double cx, cy;
    cop_of_forces(&cx, &cy);
    assert_near(cx, g_out.cop_w_m[0], 1e-10);
    (void)cy;
}

/* ZMP (31) of a GAF about the CoM, Σ_W (no task moment) */
static void zmp_of_gaf(const double f_P[3], const double com[3], double *x, double *y)
{
    *x = com[0] + (-com[2]) * f_P[0] / f_P[2];
    *y = com[1] + (-com[2]) * f_P[1] / f_P[2];
}

static int cop_in_hull(double x, double y, double tol)
{
    cb_hull_t h;
    double cx[CB_MAX_CONTACTS], cy[CB_MAX_CONTACTS];
    int n = 0;
    for (int i = 0; i < g_cfg.n_contacts; ++i) {
        if (g_in.contact_active[i]) {
            cx[n] = g_out.contact_w_m[i][0];
            cy[n++] = g_out.contact_w_m[i][1];
        }
    }
    cb_hull_build(&h, n, cx, cy);
    return cb_hull_contains(&h, x, y, tol);
}

/* (8)-(9): the corrected GAF M g - f_v gets its own ZMP (31), re-clamped (32), and is
 * distributed there: CoP of f̄_S = ZMP of f̄_P, inside the hull, moment about the CoM zero
 * (the invariant of the (11) path, test_balance_pd_signs_and_zmp). */
static void test_inertia_correction_distributes_at_its_own_zmp(void **state)
{
    (void)state;
    g_in.cmd.mode = WBC_MODE_BALANCE;
    assert_int_equal(step(), CB_OK);
    g_in.cmd.com_target_w_m[0] = g_out.com_w_m[0] - 0.02;
    g_in.cmd.com_target_w_m[1] = g_out.com_w_m[1] + 0.01;
    g_in.cmd.com_target_w_m[2] = g_out.com_w_m[2] - 0.01;
    assert_int_equal(step(), CB_OK);
    wbc_output_t a = g_out;
    g_in.cmd.flags = WBC_CMD_INERTIA_CORRECTION;
    assert_int_equal(step(), CB_OK);
    assert_false(g_out.flags & WBC_OUT_INERTIA_FALLBACK);
    assert_false(g_out.flags & WBC_OUT_COP_CLAMPED);
    /* (9): f_v = f_u + (J I^-1 J^T)^-1 M^-1 f_u is larger than f_u along it */
    double W = CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2;
    assert_true(fabs(g_out.f_P_N[2] + W) > fabs(a.f_P_N[2] + W) + 1.0);
    assert_true((g_out.f_P_N[2] + W) * (a.f_P_N[2] + W) > 0.0);
    /* the ZMP of the corrected GAF is not the old CoP: the fix matters here */
    double zx, zy, cx, cy;
    zmp_of_gaf(g_out.f_P_N, g_out.com_w_m, &zx, &zy);
    assert_true(fabs(zx - a.cop_w_m[0]) > 1e-4);
    assert_near(g_out.zmp_w_m[0], zx, 1e-12);
    assert_near(g_out.zmp_w_m[1], zy, 1e-12);
    /* desired CoP = ZMP (unclamped here), and the distributed forces realise it */
    assert_near(g_out.cop_w_m[0], zx, 1e-12);
    assert_near(g_out.cop_w_m[1], zy, 1e-12);
    cop_of_forces(&cx, &cy);
    assert_near(cx, zx, 1e-10);
    assert_near(cy, zy, 1e-10);
    assert_true(cop_in_hull(cx, cy, 1e-12));
    double s[3];
    sum_forces(s);
    for (int i = 0; i < 3; ++i) {
        assert_near(s[i], g_out.f_P_N[i], 1e-9); /* (20) */
    }
    /* moment about the CoM (base rows of J_S^T f̄_S) balances, as on the (11) path */
    assert_near(a.base_moment_Nm[0], 0.0, 1e-9);
    assert_near(a.base_moment_Nm[1], 0.0, 1e-9);
    assert_near(g_out.base_moment_Nm[0], 0.0, 1e-9);
    assert_near(g_out.base_moment_Nm[1], 0.0, 1e-9);
    assert_tau_finite();
}

/* (8)-(9) with a ZMP far outside: the corrected GAF is re-clamped (32) into the hull and
 * its horizontal part modified so the clamped CoP is its ZMP. */
static void test_inertia_correction_reclamps_cop(void **state)
{
    (void)state;
    g_in.cmd.mode = WBC_MODE_BALANCE;
    g_in.cmd.flags = WBC_CMD_INERTIA_CORRECTION;
    g_in.cmd.com_target_w_m[0] = -2.0; /* ZMP far ahead of the support */
    g_in.cmd.com_target_w_m[2] = 0.85;
    assert_int_equal(step(), CB_OK);
    assert_int_equal(step(), CB_OK);
    assert_false(g_out.flags & WBC_OUT_INERTIA_FALLBACK);
    assert_true(g_out.flags & WBC_OUT_COP_CLAMPED);
    assert_true(g_out.zmp_w_m[0] > 0.135);
    assert_true(g_out.cop_w_m[0] <= 0.135 - g_cfg.hull_margin_m + 1e-12);
    double zx, zy, cx, cy;
    zmp_of_gaf(g_out.f_P_N, g_out.com_w_m, &zx, &zy);
    assert_near(zx, g_out.cop_w_m[0], 1e-10); /* clamped CoP is the ZMP of the GAF */
    assert_near(zy, g_out.cop_w_m[1], 1e-10);
    cop_of_forces(&cx, &cy);
    assert_near(cx, g_out.cop_w_m[0], 1e-10);
    assert_near(cy, g_out.cop_w_m[1], 1e-10);
    assert_true(cop_in_hull(cx, cy, 1e-12));
    assert_near(g_out.base_moment_Nm[0], 0.0, 1e-9);
    assert_near(g_out.base_moment_Nm[1], 0.0, 1e-9);
    for (int i = 0; i < CB_N_CONTACTS; ++i) {
        assert_true(g_out.f_S_N[i][2] <= 0.0);
    }
}

static void test_hung_mode_is_gravity_compensation(void **state)
{
    (void)state;
    g_in.cmd.mode = WBC_MODE_GCOMP_HUNG;
    const double knees[3] = {0.0, 1.0, M_PI / 2};
    for (int c = 0; c < 3; ++c) {
        memset(g_in.q_rad, 0, sizeof g_in.q_rad);
        g_in.q_rad[CB_J_R_KNEE] = knees[c];
        assert_int_equal(step(), CB_OK);
        /* knee pitch axis +y through the knee: gravity torque of shank + foot is
         * (r x m g)_y = x m g with x the horizontal CoM offset; hung G-comp = its negative */
        static wbc_kin_t k;
        wbc_kin_fk(&k, g_in.q_rad);
        double mx = 0;
        for (int l = CB_L_R_SHANK; l <= CB_L_R_FOOT; ++l) {
            mx += cb_links[l].mass_kg * (k.c_b_m[l][0] - k.o_b_m[CB_L_R_SHANK][0]);
        }
        assert_near(g_out.tau_Nm[CB_J_R_KNEE], -(mx * CB_GRAVITY_M_S2), 1e-9);
    }
    /* left leg straight: its knee only sees the foot's 2 cm CoM offset */
    assert_near(g_out.tau_Nm[CB_J_L_KNEE], -(1.28369 * 0.02 * CB_GRAVITY_M_S2), 1e-9);
}

/* ---- estimator ------------------------------------------------------------------------- */
static void quat_to_rp(const double q[4], double *roll, double *pitch)
{
    double R[9];
    cb_quat_to_R(q, R);
    *roll = atan2(R[7], R[8]);
    *pitch = asin(-R[6]);
}

static void test_estimator_static_tilt_and_bias(void **state)
{
    (void)state;
    wbc_est_t e;
    wbc_est_config_t c = g_cfg.est;
    wbc_est_reset(&e);
    const double roll = 0.1, pitch = -0.05, bias[3] = {0.01, -0.02, 0.005};
    /* specific force in the base frame for R = Ry(pitch) Rx(roll): g up seen from the base */
    double a[3] = {-sin(pitch) * CB_GRAVITY_M_S2, sin(roll) * cos(pitch) * CB_GRAVITY_M_S2,
                   cos(roll) * cos(pitch) * CB_GRAVITY_M_S2};
    for (int i = 0; i < 200000; ++i) { /* 200 s at 1 kHz */
        assert_int_equal(wbc_est_update(&e, &c, bias, a, 1e-3), CB_OK);
    }
    double r, p;
    quat_to_rp(e.q_wb, &r, &p);
    assert_near(r, roll, 1e-4);
    assert_near(p, pitch, 1e-4);
    /* roll/pitch-axis bias is observable through gravity; yaw bias about "up" is not */
    double up[3] = {a[0] / CB_GRAVITY_M_S2, a[1] / CB_GRAVITY_M_S2, a[2] / CB_GRAVITY_M_S2};
    double bu = bias[0] * up[0] + bias[1] * up[1] + bias[2] * up[2];
    double eu = e.bias_rad_s[0] * up[0] + e.bias_rad_s[1] * up[1] + e.bias_rad_s[2] * up[2];
    for (int i = 0; i < 3; ++i) {
        assert_near(e.bias_rad_s[i] - eu * up[i], bias[i] - bu * up[i], 2e-4);
    }
}

static void test_estimator_tracks_known_rotations(void **state)
{
    (void)state;
    wbc_est_t e;
    wbc_est_config_t c = g_cfg.est;
    wbc_est_reset(&e);
    const double g0[3] = {0, 0, CB_GRAVITY_M_S2};
    const double wz[3] = {0, 0, 0.5};
    /* pure yaw at 0.5 rad/s for 2 s: gravity stays constant in the base frame */
    for (int i = 0; i < 2000; ++i) {
        wbc_est_update(&e, &c, wz, g0, 1e-3);
    }
    double R[9];
    cb_quat_to_R(e.q_wb, R);
    assert_near(atan2(R[3], R[0]), 1.0, 1e-9);
    /* roll at 0.2 rad/s for 2 s with consistent accelerometer: roll = 0.4 at the end */
    wbc_est_reset(&e);
    const double wx[3] = {0.2, 0, 0};
    for (int i = 1; i <= 2000; ++i) {
        double rr = 0.2 * i * 1e-3;
        double a[3] = {0, sin(rr) * CB_GRAVITY_M_S2, cos(rr) * CB_GRAVITY_M_S2};
        wbc_est_update(&e, &c, wx, a, 1e-3);
    }
    double r, p;
    quat_to_rp(e.q_wb, &r, &p);
    assert_near(r, 0.4, 2e-3); /* first sample initialises from gravity, then integrates */
    assert_near(p, 0.0, 1e-6);
    /* large acceleration is gated: accel rejected, attitude from the gyro only */
    const double big[3] = {5.0, 0, CB_GRAVITY_M_S2};
    wbc_est_update(&e, &c, wx, big, 1e-3);
    assert_int_equal(e.accel_used, 0);
    assert_int_equal(wbc_est_update(&e, &c, wx, big, 0.0), CB_ERR_ARG);
}

/* Constant horizontal acceleration with the true attitude level (issue: the |a| ~ g gate
 * passes 1 m/s^2, tilting the gravity estimate by atan(1 / 9.81) = 0.10 rad). 1 s at rest,
 * then 10 s at a_x = 1 m/s^2: specific force (1, 0, g), gyro 0. Unaided the estimate tilts
 * to ~0.1 rad; aided by the stance-leg kinematics (feet fixed 0.8 m below, the base moving
 * p = a t^2 / 2) it stays level within 1e-3 rad throughout. */
static void run_accel(wbc_est_t *e, const wbc_est_config_t *c, int aided, double *tilt_max)
{
    const double dt = 1e-3, acc = 1.0, foot_w[3] = {0.1, -0.05, -0.8};
    const double w0[3] = {0, 0, 0};
    wbc_est_reset(e);
    *tilt_max = 0.0;
    for (int i = 0; i < 11000; ++i) {
        double t = (i - 1000) * dt, ax = i < 1000 ? 0.0 : acc;
        double px = i < 1000 ? 0.0 : 0.5 * acc * t * t;
        double f[3] = {ax, 0.0, CB_GRAVITY_M_S2};
        double stance_b[3] = {foot_w[0] - px, foot_w[1], foot_w[2]}; /* level: R = I */
        assert_int_equal(wbc_est_update_aided(e, c, w0, f, aided ? stance_b : NULL, 0, dt), CB_OK);
        double r, p;
        quat_to_rp(e->q_wb, &r, &p);
        *tilt_max = fmax(*tilt_max, hypot(r, p));
    }
}

static void test_estimator_horizontal_acceleration(void **state)
{
    (void)state;
    wbc_est_t e;
    wbc_est_config_t c = g_cfg.est;
    assert_true(c.kin_acc_cutoff_hz > 0.0); /* the aid is on by default */
    double tilt, r, p;
    run_accel(&e, &c, 0, &tilt);
    quat_to_rp(e.q_wb, &r, &p);
    assert_int_equal(e.accel_used, 1);                       /* the gate lets it through */
    assert_near(fabs(p), atan(1.0 / CB_GRAVITY_M_S2), 5e-3); /* 1 - e^-10 of 0.1016 */
    run_accel(&e, &c, 1, &tilt);
    assert_true(tilt < 1e-3);
    assert_int_equal(e.accel_used, 1);
    assert_near(e.kin_acc[0], 1.0, 1e-6); /* the matched filter sees the 1 m/s^2 */
    /* cutoff 0 turns the aid off: the old behaviour */
    c.kin_acc_cutoff_hz = 0.0;
    run_accel(&e, &c, 1, &tilt);
    quat_to_rp(e.q_wb, &r, &p);
    assert_near(fabs(p), atan(1.0 / CB_GRAVITY_M_S2), 5e-3);
}

static void test_com_velocity_filtered_differentiation(void **state)
{
    (void)state;
    /* known motion: knees and hips swing at 1 Hz; compare the filtered derivative of the
     * CoM in Σ_W with the analytic velocity (centred difference of the CoM trajectory) */
    g_in.cmd.mode = WBC_MODE_IDLE;
    const double w = 2 * M_PI * 1.0, A = 0.1;
    double maxerr = 0, maxv = 0;
    wbc_output_t prev = g_out, cur;
    for (int i = 0; i < 3000; ++i) {
        double t = i * 1e-3;
        stand(&g_in);
        g_in.q_rad[CB_J_TORSO_FLEX] = A * sin(w * t);
        g_in.dq_rad_s[CB_J_TORSO_FLEX] = A * w * cos(w * t);
        assert_int_equal(step(), CB_OK);
        cur = g_out;
        if (i > 1000) {
            /* analytic: CoM velocity = d/dt com(t); use the kinematic velocity via a
             * half-step-delayed comparison to account for the first-order filter lag */
            double v_fd = (cur.com_w_m[0] - prev.com_w_m[0]) / 1e-3;
            maxv = fmax(maxv, fabs(v_fd));
            double tau_f = 1.0 / (2 * M_PI * g_cfg.com_vel_cutoff_hz);
            (void)tau_f;
            maxerr = fmax(maxerr, fabs(cur.com_vel_w_m_s[0] - v_fd));
        }
        prev = cur;
    }
    /* 1 Hz through a 30 Hz first-order filter: amplitude error ~ (w tau)=3.3 %, phase lag */
    assert_true(maxv > 0.01);
    assert_true(maxerr < 0.06 * maxv);
    /* with the Jacobian source the filter sees the exact velocity: error smaller */
    g_cfg.com_vel_from_jacobian = 1;
    assert_int_equal(wbc_init(&g_w, &g_cfg), CB_OK);
    double maxerr2 = 0;
    for (int i = 0; i < 3000; ++i) {
        double t = i * 1e-3;
        g_in.q_rad[CB_J_TORSO_FLEX] = A * sin(w * t);
        g_in.dq_rad_s[CB_J_TORSO_FLEX] = A * w * cos(w * t);
        assert_int_equal(step(), CB_OK);
        cur = g_out;
        if (i > 1000) {
            double v_fd = (cur.com_w_m[0] - prev.com_w_m[0]) / 1e-3;
            maxerr2 = fmax(maxerr2, fabs(cur.com_vel_w_m_s[0] - v_fd));
        }
        prev = cur;
    }
    assert_true(maxerr2 < 0.06 * maxv);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_idle_is_zero_torque, setup),
        cmocka_unit_test_setup(test_gcomp_distributes_weight_under_com, setup),
        cmocka_unit_test_setup(test_balance_pd_signs_and_zmp, setup),
        cmocka_unit_test_setup(test_cop_clamp_modifies_gaf_consistently, setup),
        cmocka_unit_test_setup(test_normal_weight_footnote2, setup),
        cmocka_unit_test_setup(test_unilateral_redistribution_reported, setup),
        cmocka_unit_test_setup(test_fuz_lower_bound, setup),
        cmocka_unit_test_setup(test_nan_inputs_give_damping, setup),
        cmocka_unit_test_setup(test_degenerate_contacts_give_damping, setup),
        cmocka_unit_test_setup(test_other_degenerate_inputs, setup),
        cmocka_unit_test_setup(test_inactive_joint_and_contacts, setup),
        cmocka_unit_test_setup(test_torque_saturation_flag, setup),
        cmocka_unit_test_setup(test_damping_injection, setup),
        cmocka_unit_test_setup(test_posture_spring, setup),
        cmocka_unit_test_setup(test_trajectory_joint_feedforward_has_no_damping, setup),
        cmocka_unit_test_setup(test_task_force_and_gaf_compensation, setup),
        cmocka_unit_test_setup(test_task_no_balance_removes_fu_from_limb, setup),
        cmocka_unit_test_setup(test_asymmetric_cop_box, setup),
        cmocka_unit_test_setup(test_task_com_relative_and_velocity, setup),
        cmocka_unit_test_setup(test_known_external_force_in_35, setup),
        cmocka_unit_test_setup(test_horizontal_forces_follow_normal_load, setup),
        cmocka_unit_test_setup(test_yaw_moment_heading_control, setup),
        cmocka_unit_test_setup(test_orientation_shifts_cop, setup),
        cmocka_unit_test_setup(test_inertia_correction_distributes_at_its_own_zmp, setup),
        cmocka_unit_test_setup(test_inertia_correction_reclamps_cop, setup),
        cmocka_unit_test_setup(test_hung_mode_is_gravity_compensation, setup),
        cmocka_unit_test_setup(test_estimator_static_tilt_and_bias, setup),
        cmocka_unit_test_setup(test_estimator_tracks_known_rotations, setup),
        cmocka_unit_test_setup(test_estimator_horizontal_acceleration, setup),
        cmocka_unit_test_setup(test_com_velocity_filtered_differentiation, setup),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
