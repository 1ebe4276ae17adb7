/* §III-C orientation task of a hand ("implemented similarly to (33)", wbc.h
 * wbc_orient_task_cmd_t): the log map of cb_math3.h against Rodrigues, the angular-Jacobian
 * product wbc_kin_jtm against central finite differences of the forward kinematics, the
 * task torque of wbc_step against J_w^T m̄_F built from those differences, (35) balancing the
 * task moment, a closed loop that drives the orientation error to zero, and the rejection of
 * bad commands with nothing applied. Tolerances stated per assertion. */
#include <math.h>
#include <string.h>

#include "cb_test.h"

#include "math/cb_math3.h"
#include "wbc/wbc.h"

static wbc_t g_w;
static wbc_config_t g_cfg;
static wbc_input_t g_in;
static wbc_output_t g_out;

#define T_RHAND 0 /* default task slot 0: r_hand_point (wbc_config_default) */

static void pose(double q[CB_N_JOINTS])
{
    memset(q, 0, sizeof(double) * CB_N_JOINTS);
    for (int b = 0; b <= 7; b += 7) { /* flat feet: hip -0.3, knee 0.6, ankle -0.3 */
        q[b + 0] = -0.3;
        q[b + 3] = 0.6;
        q[b + 5] = -0.3;
    }
    /* a generic arm posture (no joint at a singular zero) */
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        if (cb_joints[j].cls == CB_JOINT_CLASS_ARM) {
            q[j] = 0.2 + 0.07 * j;
        }
    }
    q[CB_J_R_ELBOW] = q[CB_J_L_ELBOW] = -0.6;
}

static int setup(void **state)
{
    (void)state;
    wbc_config_default(&g_cfg);
    assert_int_equal(wbc_init(&g_w, &g_cfg), CB_OK);
    wbc_input_default(&g_in, &g_cfg);
    pose(g_in.q_rad);
    g_in.att_override = 1;
    g_in.t_us = 1000;
    return 0;
}

static cb_status_t step(void)
{
    g_in.t_us += CB_WBC_PERIOD_US;
    return wbc_step(&g_w, &g_in, &g_out);
}

/* vee of a skew matrix S (row-major): (S21, S02, S10), antisymmetrised */
static void vee(const double S[9], double w[3])
{
    w[0] = 0.5 * (S[7] - S[5]);
    w[1] = 0.5 * (S[2] - S[6]);
    w[2] = 0.5 * (S[3] - S[1]);
}

/* Angular Jacobian column of `link` for joint j, base frame, by central differences of the
 * forward kinematics: dR/dq_j R^T = [a]x (h = 1e-6, truncation O(h^2)). */
static void fd_column(const double q[CB_N_JOINTS], int link, int j, double col_b[3])
{
    static wbc_kin_t kp, km, k0;
    double qp[CB_N_JOINTS], qm[CB_N_JOINTS];
    const double h = 1e-6;
    memcpy(qp, q, sizeof qp);
    memcpy(qm, q, sizeof qm);
    qp[j] += h;
    qm[j] -= h;
    wbc_kin_fk(&kp, qp);
    wbc_kin_fk(&km, qm);
    wbc_kin_fk(&k0, q);
    double D[9], S[9];
    for (int i = 0; i < 9; ++i) {
        D[i] = (kp.R_b[link][i] - km.R_b[link][i]) / (2.0 * h);
    }
    cb_m3_mul_t(D, k0.R_b[link], S);
    vee(S, col_b);
}

/* tau = J_w^T m (world m, rotation R_wb) from the finite-difference Jacobian */
static void fd_jtm(const double q[CB_N_JOINTS], const double R_wb[9], int link, const double m_w[3],
                   double tau[WBC_NDOF])
{
    double m_b[3];
    cb_m3t_mul_v(R_wb, m_w, m_b);
    tau[0] = m_w[0], tau[1] = m_w[1], tau[2] = m_w[2]; /* base attitude: omega_w itself */
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        double c[3];
        fd_column(q, link, j, c);
        tau[3 + j] = cb_v3_dot(c, m_b);
    }
}

static void test_log_map_inverts_rodrigues(void **state)
{
    (void)state;
    /* angles from 0 through the small-angle series, the atan2 branch and the near-pi branch */
    const double angles[] = {0.0, 1e-9, 5e-5, 1e-3, 0.3, 1.5, 2.9, 3.05, 3.14, M_PI - 1e-7};
    for (int a = 0; a < (int)(sizeof angles / sizeof angles[0]); ++a) {
        for (int ax = 0; ax < 5; ++ax) {
            double u[3] = {cos(0.9 * ax + 0.1), sin(1.3 * ax + 0.2), 0.4 * ax - 0.7};
            const double n = cb_v3_norm(u);
            u[0] /= n, u[1] /= n, u[2] /= n;
            double R[9], w[3];
            cb_rot_axis_angle(u, angles[a], R);
            cb_m3_log(R, w);
            double q[4], R2[9]; /* cb_R_to_quat inverts cb_quat_to_R on every branch */
            cb_R_to_quat(R, q);
            cb_quat_to_R(q, R2);
            assert_true(q[0] >= 0.0);
            for (int i = 0; i < 9; ++i) {
                assert_near(R2[i], R[i], 1e-14);
            }
            for (int i = 0; i < 3; ++i) { /* 1e-7 rad: sqrt(eps) at the pi branch */
                assert_near(w[i], angles[a] * u[i], 1e-7);
            }
        }
    }
}

static void test_jtm_matches_finite_differences(void **state)
{
    (void)state;
    static wbc_kin_t k;
    wbc_kin_fk(&k, g_in.q_rad);
    const double u[3] = {0.3, -0.5, 0.81};
    double R_wb[9];
    cb_rot_axis_angle(u, 0.4, R_wb); /* a tilted base (|u| ~ 1, R_wb need not be exact) */
    const int links[2] = {CB_L_R_HAND, cb_frames[CB_F_L_SOLE_CENTER].link};
    const double m[2][3] = {{3.0, -7.0, 11.0}, {-2.0, 5.0, 1.5}};
    for (int c = 0; c < 2; ++c) {
        double tau[WBC_NDOF], ref[WBC_NDOF];
        wbc_kin_jtm(&k, R_wb, 1, &links[c], &m[c], 0, tau);
        fd_jtm(g_in.q_rad, R_wb, links[c], m[c], ref);
        int moved = 0;
        for (int d = 0; d < WBC_NDOF; ++d) { /* FD error ~ h^2 |m| + eps/h |m| ~ 1e-8 N m */
            assert_near(tau[d], ref[d], 1e-6);
            moved += d >= 3 && fabs(ref[d]) > 1e-3;
        }
        assert_true(moved >= 3); /* the chain to the link carries the moment */
    }
    /* accumulate adds, two moments superpose */
    double t2[WBC_NDOF], t1[WBC_NDOF];
    wbc_kin_jtm(&k, R_wb, 2, links, m, 0, t2);
    wbc_kin_jtm(&k, R_wb, 1, &links[0], &m[0], 0, t1);
    wbc_kin_jtm(&k, R_wb, 1, &links[1], &m[1], 1, t1);
    for (int d = 0; d < WBC_NDOF; ++d) {
        assert_near(t1[d], t2[d], 1e-12);
    }
}

/* target = exp(rvec) R_now: the hand's orientation of the last step rotated by rvec (world) */
static void target_from_now(const double rvec[3], wbc_orient_task_cmd_t *oc, double kp, double kd)
{
    double R[9], E[9], Rt[9];
    assert_int_equal(wbc_link_orientation_w(&g_w, g_cfg.task[T_RHAND].link, R), 1);
    const double ang = cb_v3_norm(rvec);
    const double u[3] = {rvec[0] / ang, rvec[1] / ang, rvec[2] / ang};
    cb_rot_axis_angle(u, ang, E);
    cb_m3_mul(E, R, Rt);
    /* R -> quaternion (Shepperd, trace branch: the targets here are well inside it) */
    const double tr = Rt[0] + Rt[4] + Rt[8];
    assert_true(tr > 0.0);
    const double w = 0.5 * sqrt(1.0 + tr);
    memset(oc, 0, sizeof *oc);
    oc->active = 1;
    oc->target_quat_w[0] = w;
    oc->target_quat_w[1] = (Rt[7] - Rt[5]) / (4.0 * w);
    oc->target_quat_w[2] = (Rt[2] - Rt[6]) / (4.0 * w);
    oc->target_quat_w[3] = (Rt[3] - Rt[1]) / (4.0 * w);
    for (int i = 0; i < 3; ++i) {
        oc->kp_Nm_rad[i] = kp;
        oc->kd_Nm_s_rad[i] = kd;
    }
}

/* wbc_step, hung: the torque with the task minus without it is J_w^T m̄_F, m̄_F = -K_P e_F
 * (dq = 0), with e_F the rotation vector of the commanded step. */
static void test_step_torque_is_jt_of_pd_moment(void **state)
{
    (void)state;
    g_in.cmd.mode = WBC_MODE_GCOMP_HUNG;
    assert_int_equal(step(), CB_OK);
    double tau0[CB_N_JOINTS];
    memcpy(tau0, g_out.tau_Nm, sizeof tau0);
    const double rv[3] = {0.1, -0.2, 0.15};
    wbc_orient_task_cmd_t oc;
    target_from_now(rv, &oc, 40.0, 4.0);
    assert_int_equal(wbc_set_orient_task(&g_w, T_RHAND, &oc), CB_OK);
    assert_int_equal(step(), CB_OK);
    /* R_F = exp(-[rv]) R̄_F: e_F = -rv, m̄_F = 40 rv */
    const double m[3] = {40.0 * rv[0], 40.0 * rv[1], 40.0 * rv[2]};
    for (int i = 0; i < 3; ++i) {
        assert_near(g_w.orient_err_rad[T_RHAND][i], -rv[i], 1e-9);
        assert_near(g_w.orient_m_Nm[T_RHAND][i], m[i], 1e-7);
    }
    double ref[WBC_NDOF];
    fd_jtm(g_in.q_rad, g_w.R_wb_last, g_cfg.task[T_RHAND].link, m, ref);
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        assert_near(g_out.tau_Nm[j] - tau0[j], ref[3 + j], 1e-5);
    }
    /* clearing it restores the old torque exactly */
    oc.active = 0;
    assert_int_equal(wbc_set_orient_task(&g_w, T_RHAND, &oc), CB_OK);
    assert_int_equal(step(), CB_OK);
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        assert_true(g_out.tau_Nm[j] == tau0[j]);
    }
}

/* Closed loop (hung, quasi-static): the arm moves as D q̇ = tau_task (an overdamped arm, the
 * gravity compensation taken out); the PD law drives |e_F| from 0.35 rad to < 1e-4 rad,
 * never increasing (a gradient flow of K_P |e|^2 / 2 for small e). */
static void test_closed_loop_drives_error_to_zero(void **state)
{
    (void)state;
    g_in.cmd.mode = WBC_MODE_GCOMP_HUNG;
    assert_int_equal(step(), CB_OK);
    const double rv[3] = {0.2, 0.1, -0.27};
    wbc_orient_task_cmd_t oc;
    target_from_now(rv, &oc, 30.0, 0.0);
    const double dt = 0.002, d_virtual = 1.0; /* s, N m s/rad */
    double e_prev = cb_v3_norm(rv), e = e_prev;
    for (int it = 0; it < 3000 && e > 1e-5; ++it) {
        oc.active = 0;
        assert_int_equal(wbc_set_orient_task(&g_w, T_RHAND, &oc), CB_OK);
        assert_int_equal(step(), CB_OK);
        double tau0[CB_N_JOINTS];
        memcpy(tau0, g_out.tau_Nm, sizeof tau0);
        oc.active = 1;
        assert_int_equal(wbc_set_orient_task(&g_w, T_RHAND, &oc), CB_OK);
        assert_int_equal(step(), CB_OK);
        e = cb_v3_norm(g_w.orient_err_rad[T_RHAND]);
        assert_true(e <= e_prev + 1e-12);
        e_prev = e;
        for (int j = 0; j < CB_N_JOINTS; ++j) {
            g_in.q_rad[j] += dt * (g_out.tau_Nm[j] - tau0[j]) / d_virtual;
        }
    }
    assert_true(e < 1e-4);
}

/* (35) with the task moment: in BALANCE the ZMP shifts so that the contact forces balance
 * the task moment about the CoM: the unactuated base rows (x, y) go to 0 with
 * WBC_CMD_TASK_GAF_COMP and keep the moment without it. */
static void test_gaf_comp_balances_task_moment(void **state)
{
    (void)state;
    g_in.cmd.mode = WBC_MODE_BALANCE;
    assert_int_equal(step(), CB_OK);
    assert_int_equal(step(), CB_OK);
    const double base0[2] = {g_out.base_moment_Nm[0], g_out.base_moment_Nm[1]};
    wbc_orient_task_cmd_t oc;
    memset(&oc, 0, sizeof oc);
    oc.active = 1;
    oc.target_quat_w[0] = 1.0; /* gains 0: the feed-forward moment alone */
    oc.ff_moment_w_Nm[0] = 4.0;
    oc.ff_moment_w_Nm[1] = -6.0;
    assert_int_equal(wbc_set_orient_task(&g_w, T_RHAND, &oc), CB_OK);
    assert_int_equal(step(), CB_OK); /* without (35) */
    const double off[2] = {g_out.base_moment_Nm[0], g_out.base_moment_Nm[1]};
    const double x_off = g_out.cop_w_m[0], y_off = g_out.cop_w_m[1];
    g_in.cmd.flags |= WBC_CMD_TASK_GAF_COMP;
    assert_int_equal(step(), CB_OK); /* with (35) */
    const double with[2] = {g_out.base_moment_Nm[0], g_out.base_moment_Nm[1]};
    const double x_with = g_out.cop_w_m[0], y_with = g_out.cop_w_m[1];
    /* the moment reaches the base rows unbalanced without (35) ... (1e-6 N m: the posture
     * is the same, the CoM filter settled) */
    assert_near(off[0] - base0[0], 4.0, 1e-6);
    assert_near(off[1] - base0[1], -6.0, 1e-6);
    /* ... and is balanced by the contact forces with it */
    assert_near(with[0], base0[0], 1e-6);
    assert_near(with[1], base0[1], 1e-6);
    /* the CoP moves by (m_y, -m_x) / f_Pz, f_Pz = -M g: x +6.5 mm, y +4.4 mm */
    assert_near(x_with - x_off, -6.0 / g_out.f_P_N[2], 1e-6);
    assert_near(y_with - y_off, -4.0 / g_out.f_P_N[2], 1e-6);
}

/* Bad commands: each error leaves the previous task in place (nothing applied half-way). */
static void test_set_rejects_bad_commands(void **state)
{
    (void)state;
    wbc_orient_task_cmd_t good = {0};
    good.active = 1;
    good.target_quat_w[0] = 2.0; /* |q| outside [0.9, 1.1] */
    assert_int_equal(wbc_set_orient_task(&g_w, T_RHAND, &good), CB_ERR_RANGE);
    assert_int_equal(g_w.orient_task[T_RHAND].active, 0);
    good.target_quat_w[0] = 1.05;
    good.kp_Nm_rad[2] = 10.0;
    assert_int_equal(wbc_set_orient_task(&g_w, T_RHAND, &good), CB_OK);
    assert_near(g_w.orient_task[T_RHAND].target_quat_w[0], 1.0, 1e-15);
    wbc_orient_task_cmd_t bad = good;
    bad.kp_Nm_rad[0] = NAN;
    assert_int_equal(wbc_set_orient_task(&g_w, T_RHAND, &bad), CB_ERR_NAN);
    bad = good;
    bad.target_quat_w[3] = INFINITY;
    assert_int_equal(wbc_set_orient_task(&g_w, T_RHAND, &bad), CB_ERR_NAN);
    bad = good;
    bad.kd_Nm_s_rad[1] = -1.0;
    assert_int_equal(wbc_set_orient_task(&g_w, T_RHAND, &bad), CB_ERR_RANGE);
    bad = good;
    bad.kp_Nm_rad[1] = WBC_ORIENT_GAIN_MAX * 1.01;
    assert_int_equal(wbc_set_orient_task(&g_w, T_RHAND, &bad), CB_ERR_RANGE);
    bad = good;
    bad.target_w_rad_s[0] = WBC_ORIENT_RATE_MAX + 1.0;
    assert_int_equal(wbc_set_orient_task(&g_w, T_RHAND, &bad), CB_ERR_RANGE);
    bad = good;
    bad.ff_moment_w_Nm[2] = -WBC_ORIENT_FF_MAX - 1.0;
    assert_int_equal(wbc_set_orient_task(&g_w, T_RHAND, &bad), CB_ERR_RANGE);
    assert_int_equal(wbc_set_orient_task(&g_w, CB_MAX_TASKS, &good), CB_ERR_ARG);
    assert_int_equal(wbc_set_orient_task(&g_w, -1, &good), CB_ERR_ARG);
    assert_int_equal(wbc_set_orient_task(NULL, 0, &good), CB_ERR_ARG);
    assert_int_equal(wbc_set_orient_task(&g_w, 0, NULL), CB_ERR_ARG);
    /* the good task is still there, unchanged */
    assert_int_equal(g_w.orient_task[T_RHAND].active, 1);
    assert_near(g_w.orient_task[T_RHAND].kp_Nm_rad[2], 10.0, 0.0);
    assert_near(g_w.orient_task[T_RHAND].kp_Nm_rad[0], 0.0, 0.0);
    /* no orientation before the first step */
    double R[9];
    assert_int_equal(wbc_link_orientation_w(&g_w, CB_L_R_HAND, R), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_log_map_inverts_rodrigues, setup),
        cmocka_unit_test_setup(test_jtm_matches_finite_differences, setup),
        cmocka_unit_test_setup(test_step_torque_is_jt_of_pd_moment, setup),
        cmocka_unit_test_setup(test_closed_loop_drives_error_to_zero, setup),
        cmocka_unit_test_setup(test_gaf_comp_balances_task_moment, setup),
        cmocka_unit_test_setup(test_set_rejects_bad_commands, setup),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
