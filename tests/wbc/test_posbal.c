/* Position-based baseline (issue 14, firmware/wbc/posbal.h), against independent references:
 *  - (43): after the reference CoM has moved, the forward kinematics of the references
 *    (wbc_kin_fk, not posbal's own bookkeeping) put the CoM where it was asked relative to the
 *    soles, with both soles still where they were, in position and orientation;
 *  - the weighting W decides which joints do it (waist vs trunk compensation, §V-A);
 *  - the sensed ZMP equals the F_z-weighted CoP of the two soles, each CoP computed from the
 *    wrench by hand (-M_y/F_z, M_x/F_z) at the sole centre the FK gives;
 *  - non-finite inputs hold the references. */
#include <math.h>
#include <string.h>

#include "cb_test.h"

#include "wbc/posbal.h"

static void stance(double q[CB_N_JOINTS])
{
    memset(q, 0, sizeof(double) * CB_N_JOINTS);
    /* the emulator's default stance: slightly bent knees */
    q[CB_J_R_HIP_FLEX] = q[CB_J_L_HIP_FLEX] = -0.25;
    q[CB_J_R_KNEE] = q[CB_J_L_KNEE] = 0.5;
    q[CB_J_R_ANKLE_FLEX] = q[CB_J_L_ANKLE_FLEX] = -0.25;
}

static void sole_pt(int s, double p[3])
{
    p[0] = cb_soles[s].center_m[0];
    p[1] = cb_soles[s].center_m[1];
    p[2] = cb_soles[s].center_m[2] - 0.5 * cb_soles[s].size_m[2];
}

/* sole centres relative to the CoM (world-oriented with R) and sole orientations, by FK */
static void fk_soles(const double q[CB_N_JOINTS], const double R[9], double rel[2][3],
                     double Rs[2][9])
{
    static wbc_kin_t k;
    wbc_kin_fk(&k, q);
    for (int s = 0; s < 2; ++s) {
        double pl[3], pb[3], d[3];
        sole_pt(s, pl);
        wbc_kin_point_b(&k, cb_soles[s].link, pl, pb);
        for (int i = 0; i < 3; ++i) {
            d[i] = pb[i] - k.com_b_m[i];
        }
        cb_m3_mul_v(R, d, rel[s]);
        const double *Rl = k.R_b[cb_soles[s].link];
        for (int i = 0; i < 3; ++i) {
            for (int j = 0; j < 3; ++j) {
                Rs[s][3 * i + j] =
                    R[3 * i] * Rl[j] + R[3 * i + 1] * Rl[3 + j] + R[3 * i + 2] * Rl[6 + j];
            }
        }
    }
}

static void standing_input(posbal_input_t *in)
{
    memset(in, 0, sizeof *in);
    stance(in->q_rad);
    for (int s = 0; s < 2; ++s) {
        in->ft_force_N[s][2] = 0.5 * 93.7 * 9.81;
    }
    in->balance = 1;
}

/* only (43) and the reference filter: no ZMP feedback, ground force or inclination loops */
static void kinematic_only(posbal_config_t *c, posbal_weighting_t w)
{
    posbal_config_default(c);
    c->k_zmp = 0.0;
    c->fz_diff_gain_m_Ns = 0.0;
    c->foot_damping_Nms_rad = 1e9;
    c->body_kp_1_s = 0.0;
    c->null_kp_1_s = 0.0;
    c->weighting = w;
}

static posbal_t s_pb;

static void run_shift(posbal_weighting_t w, const double off[2], double q_out[CB_N_JOINTS],
                      double rel0[2][3], double rel1[2][3], double Rs0[2][9], double Rs1[2][9])
{
    posbal_config_t c;
    kinematic_only(&c, w);
    assert_int_equal(posbal_init(&s_pb, &c), CB_OK);
    posbal_input_t in;
    posbal_output_t out;
    standing_input(&in);
    in.t_us = 1000;
    assert_int_equal(posbal_step(&s_pb, &in, &out), CB_OK);
    fk_soles(in.q_rad, s_pb.R0, rel0, Rs0);
    const double com0[2] = {-(rel0[0][0] + rel0[1][0]) / 2, -(rel0[0][1] + rel0[1][1]) / 2};
    in.com_offset_m[0] = com0[0] + off[0];
    in.com_offset_m[1] = com0[1] + off[1];
    for (int k = 2; k <= 6000; ++k) { /* 6 s at 1 kHz */
        in.t_us = 1000 * k;
        assert_int_equal(posbal_step(&s_pb, &in, &out), CB_OK);
    }
    memcpy(q_out, out.q_des_rad, sizeof(double) * CB_N_JOINTS);
    fk_soles(out.q_des_rad, s_pb.R, rel1, Rs1);
}

static void test_43_moves_com_keeps_feet(void **st)
{
    (void)st;
    static const double off[2] = {0.03, -0.02};
    double q[CB_N_JOINTS], rel0[2][3], rel1[2][3], Rs0[2][9], Rs1[2][9];
    run_shift(POSBAL_WEIGHT_WAIST, off, q, rel0, rel1, Rs0, Rs1);
    for (int i = 0; i < 3; ++i) {
        /* the soles relative to the CoM moved by -offset (r_P of (43)), the same for both:
         * the feet did not move relative to each other */
        const double want = i < 2 ? -off[i] : 0.0;
        assert_near(rel1[0][i] - rel0[0][i], want, 1e-3);
        assert_near(rel1[1][i] - rel0[1][i], want, 1e-3);
    }
    for (int s = 0; s < 2; ++s) {
        for (int k = 0; k < 9; ++k) {
            assert_near(Rs1[s][k], Rs0[s][k], 2e-3); /* soles keep their orientation */
        }
    }
    /* the pelvis attitude is held too (waist compensation moves the waist, not the trunk) */
    for (int k = 0; k < 9; ++k) {
        assert_near(s_pb.R[k], s_pb.R0[k], 2e-3);
    }
    for (int j = CB_J_R_SHOULDER_FLEX; j < CB_N_JOINTS; ++j) {
        assert_near(q[j], 0.0, 1e-12); /* arms, neck: held */
    }
}

static double torso_motion(const double q[CB_N_JOINTS])
{
    return fabs(q[CB_J_TORSO_FLEX]) + fabs(q[CB_J_TORSO_ABD]) + fabs(q[CB_J_TORSO_ROT]);
}

static double leg_motion(const double q[CB_N_JOINTS])
{
    double q0[CB_N_JOINTS], s = 0.0;
    stance(q0);
    for (int j = 0; j < 14; ++j) {
        s += fabs(q[j] - q0[j]);
    }
    return s;
}

static void test_weighting_selects_compensating_joints(void **st)
{
    (void)st;
    static const double off[2] = {0.03, 0.0};
    double qw[CB_N_JOINTS], qt[CB_N_JOINTS], a[2][3], b[2][3], Ra[2][9], Rb[2][9];
    run_shift(POSBAL_WEIGHT_WAIST, off, qw, a, b, Ra, Rb);
    run_shift(POSBAL_WEIGHT_TRUNK, off, qt, a, b, Ra, Rb);
    /* both reach the CoM target (checked above for waist); the trunk weighting bends the
     * torso instead of the legs */
    assert_near(b[0][0] - a[0][0], -off[0], 1e-3);
    assert_true(torso_motion(qt) > 10.0 * torso_motion(qw));
    assert_true(leg_motion(qw) > 1.5 * leg_motion(qt));
}

static void test_sensed_zmp_is_weighted_sole_cop(void **st)
{
    (void)st;
    posbal_config_t c;
    kinematic_only(&c, POSBAL_WEIGHT_WAIST);
    assert_int_equal(posbal_init(&s_pb, &c), CB_OK);
    posbal_input_t in;
    posbal_output_t out;
    standing_input(&in);
    /* right sole: 500 N with its CoP at (+0.03, -0.01) of its centre; left: 300 N at (-0.02,
     * +0.015) (foot frame, the stance's feet are level: foot axes = world axes) */
    const double F[2] = {500.0, 300.0}, cop[2][2] = {{0.03, -0.01}, {-0.02, 0.015}};
    for (int s = 0; s < 2; ++s) {
        in.ft_force_N[s][2] = F[s];
        in.ft_moment_Nm[s][0] = cop[s][1] * F[s];  /* M_x = y F_z */
        in.ft_moment_Nm[s][1] = -cop[s][0] * F[s]; /* M_y = -x F_z */
    }
    in.t_us = 1000;
    in.balance = 0;
    assert_int_equal(posbal_step(&s_pb, &in, &out), CB_OK);
    assert_true(out.zmp_valid);
    double rel[2][3], Rs[2][9];
    static const double I3[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    fk_soles(in.q_rad, I3, rel, Rs);
    for (int i = 0; i < 2; ++i) {
        const double mid = 0.5 * (rel[0][i] + rel[1][i]);
        const double want =
            (F[0] * (rel[0][i] - mid + cop[0][i]) + F[1] * (rel[1][i] - mid + cop[1][i])) /
            (F[0] + F[1]);
        assert_near(out.zmp_sensed_m[i], want, 1e-6);
    }
    /* no ground contact sensed: no ZMP */
    in.ft_force_N[0][2] = in.ft_force_N[1][2] = 5.0;
    in.t_us = 2000;
    assert_int_equal(posbal_step(&s_pb, &in, &out), CB_OK);
    assert_false(out.zmp_valid);
}

static void test_nan_holds_references(void **st)
{
    (void)st;
    assert_int_equal(posbal_init(&s_pb, NULL), CB_OK);
    posbal_input_t in;
    posbal_output_t out;
    standing_input(&in);
    in.t_us = 1000;
    assert_int_equal(posbal_step(&s_pb, &in, &out), CB_OK);
    double q1[CB_N_JOINTS];
    memcpy(q1, out.q_des_rad, sizeof q1);
    in.ft_moment_Nm[0][1] = NAN;
    in.t_us = 2000;
    assert_int_equal(posbal_step(&s_pb, &in, &out), CB_ERR_NAN);
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        assert_near(out.q_des_rad[j], q1[j], 1e-12);
        assert_near(out.dq_des_rad_s[j], 0.0, 0.0);
    }
    posbal_config_t bad;
    posbal_config_default(&bad);
    bad.k_zmp = -1.0;
    assert_int_equal(posbal_init(&s_pb, &bad), CB_ERR_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_43_moves_com_keeps_feet),
        cmocka_unit_test(test_weighting_selects_compensating_joints),
        cmocka_unit_test(test_sensed_zmp_is_weighted_sole_cop),
        cmocka_unit_test(test_nan_holds_references),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
