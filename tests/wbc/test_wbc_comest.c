/* CoM offset / mass estimator (firmware/wbc/wbc_comest.c, issue 26) against a synthetic robot
 * with a known ground reaction: corner forces on both soles (random, positive, with friction-
 * sized horizontal parts, internal forces between the feet) define the true weight and the
 * true CoM (over their CoP, statically); the joint torques that hold them are built by an
 * independent path (the O(n) J^T f of wbc_kin_jtf over the corner points and the hung G-comp of
 * wbc_kin_gravity_comp, both checked against Pinocchio in test_wbc_pinocchio.py), not by the
 * estimator's per-leg statics. Then:
 *  - measure: each foot's resultant force, the total force and the CoP are recovered (1e-6);
 *    the residual of a consistent leg is ~0 and a single biased load pin of any leg joint
 *    shows in it;
 *  - update: d -> CoP - model CoM and M -> F_z / g (load-pin mass), within 0.1 mm / 0.01 kg;
 *    the rate limit and the bound hold at every tick; gyro motion, a contact change, a
 *    lift-off freeze it; a NaN, a biased or a stuck load pin latches FAULT and the estimate
 *    returns to the model;
 *  - wbc_step: with cfg.comest.enable = 0 the output does not depend on the measured torques
 *    (any value, NaN included), i.e. it is the paper controller. */
#include <math.h>
#include <string.h>

#include "cb_test.h"

#include "math/cb_math3.h"
#include "wbc/wbc.h"
#include "wbc/wbc_comest.h"

static double urand(unsigned *s, double lo, double hi)
{
    *s = *s * 1103515245u + 12345u;
    return lo + (hi - lo) * ((double)((*s >> 8) & 0xffffff) / 16777215.0);
}

typedef struct {
    double q[CB_N_JOINTS];
    double R_wb[9], org_w[3];
    wbc_kin_t k;
    double f_w[CB_N_CONTACTS][3]; /* corner forces on the robot (world), the ground reaction */
    double tau[CB_N_JOINTS];
    double F_foot[CB_N_SOLES][3];
    double F_tot[3], cop[2], mass_true;
    double com_model_w[3];
} synth_t;

/* Σ_W as wbc.c builds it: R_wb = attitude (yaw removed), origin at the mean sole centre.
 * fx_net_N: a net horizontal ground force along world x added on top (spread over the corners):
 * what accelerates the CoM of a balancer in recovery. */
static void synth_build_fx(synth_t *y, unsigned seed, double roll, double pitch, double fx_net_N)
{
    unsigned s = seed;
    memset(y, 0, sizeof *y);
    y->q[CB_J_R_HIP_FLEX] = y->q[CB_J_L_HIP_FLEX] = -0.25 + urand(&s, -0.1, 0.1);
    y->q[CB_J_R_KNEE] = y->q[CB_J_L_KNEE] = 0.5 + urand(&s, -0.1, 0.1);
    y->q[CB_J_R_ANKLE_FLEX] = y->q[CB_J_L_ANKLE_FLEX] = -0.25 + urand(&s, -0.1, 0.1);
    y->q[CB_J_R_HIP_ABD] = urand(&s, -0.05, 0.05);
    y->q[CB_J_L_HIP_ABD] = -y->q[CB_J_R_HIP_ABD];
    y->q[CB_J_TORSO_FLEX] = urand(&s, -0.2, 0.2);
    y->q[CB_J_R_ELBOW] = y->q[CB_J_L_ELBOW] = -0.3;
    wbc_kin_fk(&y->k, y->q);
    const double cr = cos(roll), sr = sin(roll), cp = cos(pitch), sp = sin(pitch);
    const double R[9] = {cp, sp * sr, sp * cr, 0, cr, -sr, -sp, cp * sr, cp * cr}; /* Ry Rx */
    memcpy(y->R_wb, R, sizeof R);
    double org_b[3] = {0, 0, 0};
    for (int sl = 0; sl < CB_N_SOLES; ++sl) {
        const double pl[3] = {cb_soles[sl].center_m[0], cb_soles[sl].center_m[1],
                              cb_soles[sl].center_m[2] - 0.5 * cb_soles[sl].size_m[2]};
        double pb[3];
        wbc_kin_point_b(&y->k, cb_soles[sl].link, pl, pb);
        for (int i = 0; i < 3; ++i) {
            org_b[i] += 0.5 * pb[i];
        }
    }
    cb_m3_mul_v(y->R_wb, org_b, y->org_w);
    double cw[3];
    cb_m3_mul_v(y->R_wb, y->k.com_b_m, cw);
    for (int i = 0; i < 3; ++i) {
        y->com_model_w[i] = cw[i] - y->org_w[i];
    }
    /* the ground reaction: random corner loads (300-700 N total per foot), horizontal forces
     * of up to 8 % of the load, opposite between the feet (internal) plus a small net part */
    int link[CB_N_CONTACTS];
    double pb[CB_N_CONTACTS][3], sx = 0, sy = 0;
    for (int c = 0; c < CB_N_CONTACTS; ++c) {
        link[c] = cb_contacts[c].link;
        wbc_kin_point_b(&y->k, link[c], cb_contacts[c].pos_m, pb[c]);
        const double fz = urand(&s, 60.0, 180.0);
        const double sgn = c < 4 ? 1.0 : -1.0;
        y->f_w[c][0] = sgn * urand(&s, 0.0, 0.08) * fz + fx_net_N / CB_N_CONTACTS;
        y->f_w[c][1] = sgn * urand(&s, -0.05, 0.05) * fz;
        y->f_w[c][2] = fz;
        double pw[3];
        cb_m3_mul_v(y->R_wb, pb[c], pw);
        for (int i = 0; i < 3; ++i) {
            pw[i] -= y->org_w[i];
            y->F_tot[i] += y->f_w[c][i];
            y->F_foot[c < 4 ? 0 : 1][i] += y->f_w[c][i];
        }
        /* CoP on z = 0 of Σ_W (the corner points lie on the sole plane) */
        sx += pw[0] * fz - pw[2] * y->f_w[c][0];
        sy += pw[1] * fz - pw[2] * y->f_w[c][1];
    }
    /* the total load: the model weight +-5 % (a mass error the estimator must find) */
    const double scale = CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2 * urand(&s, 0.95, 1.05) / y->F_tot[2];
    for (int c = 0; c < CB_N_CONTACTS; ++c) {
        for (int i = 0; i < 3; ++i) {
            y->f_w[c][i] *= scale;
        }
    }
    for (int i = 0; i < 3; ++i) {
        y->F_tot[i] *= scale;
        y->F_foot[0][i] *= scale;
        y->F_foot[1][i] *= scale;
    }
    sx *= scale;
    sy *= scale;
    y->cop[0] = sx / y->F_tot[2];
    y->cop[1] = sy / y->F_tot[2];
    y->mass_true = y->F_tot[2] / CB_GRAVITY_M_S2;
    /* joint torques holding it: tau = -(gravity torque of each subtree) - J^T f_applied-on-
     * robot... as the boards measure them: the torque on the child link about the axis. With
     * the reaction f on the robot, statics of the subtree give tau = -G_sub - (J^T f)_j. */
    double t[WBC_NDOF];
    memset(t, 0, sizeof t);
    const double g_w[3] = {0.0, 0.0, -CB_GRAVITY_M_S2};
    wbc_kin_gravity_comp(&y->k, y->R_wb, g_w, t); /* t_j = -G_sub_j */
    double jt[WBC_NDOF];
    wbc_kin_jtf(&y->k, y->R_wb, CB_N_CONTACTS, link, (const double(*)[3])pb,
                (const double(*)[3])y->f_w, 0, 0, jt);
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        y->tau[j] = t[3 + j] - jt[3 + j];
    }
}

static void synth_build(synth_t *y, unsigned seed, double roll, double pitch)
{
    synth_build_fx(y, seed, roll, pitch, 0.0);
}

static void test_measure_recovers_the_ground_reaction(void **state)
{
    (void)state;
    for (unsigned seed = 1; seed <= 20; ++seed) {
        synth_t y;
        synth_build(&y, seed, 0.02 * ((int)seed % 3 - 1), 0.03 * ((int)seed % 5 - 2));
        wbc_comest_meas_t m;
        assert_int_equal(wbc_comest_measure(&y.k, y.R_wb, y.org_w, y.tau, &m), 1);
        for (int i = 0; i < 3; ++i) {
            assert_near(m.F_tot_w[i], y.F_tot[i], 1e-6);
            assert_near(m.F_w[0][i], y.F_foot[0][i], 1e-6);
            assert_near(m.F_w[1][i], y.F_foot[1][i], 1e-6);
        }
        assert_near(m.cop_w[0], y.cop[0], 1e-9);
        assert_near(m.cop_w[1], y.cop[1], 1e-9);
        assert_true(m.resid_Nm[0] < 1e-6 && m.resid_Nm[1] < 1e-6);
    }
}

/* One biased load pin (10 N m) shows in its leg's residual, except on the three parallel pitch
 * joints (hip flex, knee, ankle flex): they carry the sagittal wrench (F_x, F_z, M_y) exactly
 * determined, so the leg's one redundant equation does not see them (the static total-force
 * check does, test_tracked_bias_latches_fault). */
static void test_single_pin_bias_shows_in_residual(void **state)
{
    (void)state;
    synth_t y;
    synth_build(&y, 7, 0.0, 0.0);
    for (int j = CB_J_R_HIP_FLEX; j <= CB_J_L_ANKLE_ABD; ++j) {
        double tau[CB_N_JOINTS];
        memcpy(tau, y.tau, sizeof tau);
        tau[j] += 10.0;
        wbc_comest_meas_t m;
        assert_int_equal(wbc_comest_measure(&y.k, y.R_wb, y.org_w, tau, &m), 1);
        const int leg = j <= CB_J_R_ANKLE_ABD ? 0 : 1;
        print_message("bias on %-14s residual %.3f N m (other leg %.1e)\n", cb_joints[j].name,
                      m.resid_Nm[leg], m.resid_Nm[1 - leg]);
        const int pitch = j == CB_J_R_HIP_FLEX || j == CB_J_R_KNEE || j == CB_J_R_ANKLE_FLEX ||
                          j == CB_J_L_HIP_FLEX || j == CB_J_L_KNEE || j == CB_J_L_ANKLE_FLEX;
        if (pitch) {
            assert_true(m.resid_Nm[leg] < 1e-6);
        } else {
            assert_true(m.resid_Nm[leg] > 0.5);
        }
        assert_true(m.resid_Nm[1 - leg] < 1e-6);
    }
}

typedef struct {
    synth_t y;
    wbc_comest_config_t cfg;
    wbc_comest_t e;
    double gyro[3], acc_b[3], dq[CB_N_JOINTS], vcom[3], target[3];
    uint8_t valid[CB_N_JOINTS];
    uint32_t key;
    wbc_comest_in_t in;
} loop_t;

static void loop_init(loop_t *L, unsigned seed, int method)
{
    memset(L, 0, sizeof *L);
    synth_build(&L->y, seed, 0.01, -0.02);
    wbc_comest_config_default(&L->cfg);
    L->cfg.enable = 1;
    L->cfg.method = method;
    L->cfg.mass_source = WBC_COMEST_MASS_PINS;
    wbc_comest_reset(&L->e, CB_TOTAL_MASS_KG);
    const double g_w[3] = {0, 0, CB_GRAVITY_M_S2};
    cb_m3t_mul_v(L->y.R_wb, g_w, L->acc_b); /* at rest the accelerometer reads +g up */
    memset(L->valid, 1, sizeof L->valid);
    L->key = 0xffu;
    L->in = (wbc_comest_in_t){.dt_s = 0.001,
                              .standing = 1,
                              .mode = 3,
                              .contact_key = 0xffu,
                              .gyro_rad_s = L->gyro,
                              .accel_m_s2 = L->acc_b,
                              .dq_rad_s = L->dq,
                              .tau_meas_Nm = L->y.tau,
                              .tau_meas_valid = L->valid,
                              .com_model_w_m = L->y.com_model_w,
                              .com_vel_model_w_m_s = L->vcom,
                              .com_target_w_m = L->target};
}

/* ticks of the loop; tracks the largest per-tick change of d and M */
static void loop_run(loop_t *L, int n, double *max_dd, double *max_dm)
{
    for (int i = 0; i < n; ++i) {
        const double d0[2] = {L->e.d_w_m[0], L->e.d_w_m[1]}, m0 = L->e.mass_kg;
        memcpy(L->e.tau_cmd_prev_Nm, L->y.tau, sizeof L->y.tau); /* a tracking board */
        L->e.tau_cmd_prev_valid = 1;
        wbc_comest_update(&L->e, &L->cfg, &L->y.k, L->y.R_wb, L->y.org_w, &L->in);
        const double dd = fmax(fabs(L->e.d_w_m[0] - d0[0]), fabs(L->e.d_w_m[1] - d0[1]));
        if (max_dd != NULL && dd > *max_dd) {
            *max_dd = dd;
        }
        if (max_dm != NULL && fabs(L->e.mass_kg - m0) > *max_dm) {
            *max_dm = fabs(L->e.mass_kg - m0);
        }
    }
}

static void test_ls_converges_to_the_true_offset_and_mass(void **state)
{
    (void)state;
    for (unsigned seed = 1; seed <= 5; ++seed) {
        loop_t L;
        loop_init(&L, seed, WBC_COMEST_LS);
        const double d_true[2] = {L.y.cop[0] - L.y.com_model_w[0], L.y.cop[1] - L.y.com_model_w[1]};
        double max_dd = 0.0, max_dm = 0.0;
        loop_run(&L, 30000, &max_dd, &max_dm); /* 30 s: the mass filter is slow by design */
        print_message("seed %u: d_true (%.4f, %.4f) est (%.4f, %.4f); M true %.2f est %.2f\n", seed,
                      d_true[0], d_true[1], L.e.d_w_m[0], L.e.d_w_m[1], L.y.mass_true, L.e.mass_kg);
        assert_int_equal(L.e.state, WBC_COMEST_ADAPT);
        if (fabs(d_true[0]) < L.cfg.d_max_m && fabs(d_true[1]) < L.cfg.d_max_m) {
            assert_near(L.e.d_w_m[0], d_true[0], 1e-4);
            assert_near(L.e.d_w_m[1], d_true[1], 1e-4);
        } else {
            assert_true(fabs(L.e.d_w_m[0]) <= L.cfg.d_max_m + 1e-15);
            assert_true(fabs(L.e.d_w_m[1]) <= L.cfg.d_max_m + 1e-15);
        }
        assert_near(L.e.mass_kg, L.y.mass_true, 0.01);
        assert_true(max_dd <= L.cfg.d_rate_m_s * 0.001 + 1e-15);
        assert_true(max_dm <= L.cfg.m_rate_rel_s * CB_TOTAL_MASS_KG * 0.001 + 1e-12);
    }
}

static void test_bound_holds(void **state)
{
    (void)state;
    loop_t L;
    loop_init(&L, 3, WBC_COMEST_LS);
    L.cfg.d_max_m = 0.002; /* below the synthetic offset */
    loop_run(&L, 3000, NULL, NULL);
    assert_near(fabs(L.e.d_w_m[0]), 0.002, 1e-12);
}

static void test_motion_contact_change_liftoff_freeze(void **state)
{
    (void)state;
    loop_t L;
    loop_init(&L, 2, WBC_COMEST_LS);
    loop_run(&L, 600, NULL, NULL);
    /* a push: the body rotates */
    L.gyro[1] = 1.0;
    loop_run(&L, 100, NULL, NULL); /* the gyro filter (0.05 s) trips the gate within 0.1 s */
    const double d1[2] = {L.e.d_w_m[0], L.e.d_w_m[1]};
    loop_run(&L, 500, NULL, NULL);
    assert_int_equal(L.e.state, WBC_COMEST_FROZEN);
    assert_true(L.e.d_w_m[0] == d1[0] && L.e.d_w_m[1] == d1[1]);
    L.gyro[1] = 0.0;
    /* a contact change: frozen for hold + delay */
    loop_run(&L, 1000, NULL, NULL);
    L.in.contact_key = 0x7fu;
    loop_run(&L, 1, NULL, NULL);
    assert_int_equal(L.e.state, WBC_COMEST_FROZEN);
    L.in.contact_key = 0xffu;
    loop_run(&L, 100, NULL, NULL);
    assert_int_equal(L.e.state, WBC_COMEST_FROZEN);
    /* a lift-off: the left foot's load gone (its leg torques hold only the leg) */
    synth_t y2 = L.y;
    for (int c = 4; c < 8; ++c) {
        memset(y2.f_w[c], 0, sizeof y2.f_w[c]);
    }
    {
        double t[WBC_NDOF], jt[WBC_NDOF];
        int link[CB_N_CONTACTS];
        double pb[CB_N_CONTACTS][3];
        const double g_w[3] = {0.0, 0.0, -CB_GRAVITY_M_S2};
        memset(t, 0, sizeof t);
        for (int c = 0; c < CB_N_CONTACTS; ++c) {
            link[c] = cb_contacts[c].link;
            wbc_kin_point_b(&y2.k, link[c], cb_contacts[c].pos_m, pb[c]);
        }
        wbc_kin_gravity_comp(&y2.k, y2.R_wb, g_w, t);
        wbc_kin_jtf(&y2.k, y2.R_wb, CB_N_CONTACTS, link, (const double(*)[3])pb,
                    (const double(*)[3])y2.f_w, 0, 0, jt);
        for (int j = 0; j < CB_N_JOINTS; ++j) {
            L.y.tau[j] = t[3 + j] - jt[3 + j];
        }
    }
    const double d2[2] = {L.e.d_w_m[0], L.e.d_w_m[1]};
    loop_run(&L, 200, NULL, NULL);
    assert_true((L.e.gate_bits & 128u) != 0);
    assert_true(L.e.d_w_m[0] == d2[0] && L.e.d_w_m[1] == d2[1]);
}

static void check_fault_falls_back(int kind)
{
    loop_t L;
    loop_init(&L, 4, WBC_COMEST_LS);
    loop_run(&L, 3000, NULL, NULL);
    assert_true(fabs(L.e.d_w_m[0]) > 1e-3 || fabs(L.e.d_w_m[1]) > 1e-3);
    if (kind == 0) {
        L.y.tau[CB_J_L_KNEE] = NAN;
    } else if (kind == 1) {
        L.y.tau[CB_J_R_HIP_ABD] += 40.0; /* a biased pin that the board does not track */
    } else {
        L.valid[CB_J_R_ANKLE_FLEX] = 0; /* board lost */
    }
    double max_dd = 0.0;
    for (int i = 0; i < 5000; ++i) {
        const double d0 = L.e.d_w_m[0];
        wbc_comest_update(&L.e, &L.cfg, &L.y.k, L.y.R_wb, L.y.org_w, &L.in);
        max_dd = fmax(max_dd, fabs(L.e.d_w_m[0] - d0));
    }
    assert_int_equal(L.e.state, WBC_COMEST_FAULT);
    assert_true(L.e.fault_bits != 0);
    assert_near(L.e.d_w_m[0], 0.0, 1e-15); /* back to the model */
    assert_near(L.e.d_w_m[1], 0.0, 1e-15);
    assert_near(L.e.mass_kg, CB_TOTAL_MASS_KG, 1e-9);
    assert_true(max_dd <= L.cfg.d_rate_m_s * 0.001 + 1e-15);
}

static void test_nan_pin_latches_fault(void **state)
{
    (void)state;
    check_fault_falls_back(0);
}
static void test_untracked_bias_latches_fault(void **state)
{
    (void)state;
    check_fault_falls_back(1);
}
static void test_lost_board_latches_fault(void **state)
{
    (void)state;
    check_fault_falls_back(2);
}

/* A load-pin bias the board tracks (the command follows the biased reading) shows only in the
 * statics: the leg residual (any joint but those the left-null vector misses) or the total
 * horizontal force latch the fault. */
static void test_tracked_bias_latches_fault(void **state)
{
    (void)state;
    loop_t L;
    loop_init(&L, 5, WBC_COMEST_LS);
    loop_run(&L, 2000, NULL, NULL);
    L.y.tau[CB_J_R_KNEE] += 30.0;   /* a pitch joint: only the total force sees it */
    loop_run(&L, 2000, NULL, NULL); /* loop_run copies tau into the command: tracked */
    assert_int_equal(L.e.state, WBC_COMEST_FAULT);
    assert_true((L.e.fault_bits & (WBC_COMEST_F_RESID | WBC_COMEST_F_STATIC)) != 0);
}

/* A horizontal ground force of 9 % of the weight is a load-pin fault only if the CoM does not
 * accelerate with it (Newton: F_h = M x''_C). The same step of F_h: with the CoM accelerating
 * at F_h / M (its velocity ramps, as the kinematics would report) no fault may latch; with
 * the CoM still, F_STATIC latches. (The bare |F_h| bound latched in both: a balancer
 * recovering its CoM froze its own estimator, and could latch FAULT, in the HIL.) */
static void check_accelerating_com(int accelerates)
{
    loop_t L;
    loop_init(&L, 3, WBC_COMEST_LS);
    loop_run(&L, 1500, NULL, NULL);
    assert_int_equal(L.e.state, WBC_COMEST_ADAPT);
    const double fx0 = L.y.F_tot[0], M = L.y.mass_true;
    synth_build_fx(&L.y, 3, 0.01, -0.02, 0.09 * M * CB_GRAVITY_M_S2);
    const double a = (L.y.F_tot[0] - fx0) / M; /* the extra force's acceleration, world x */
    print_message("F_h step %.1f N (%.1f %% of M g), a = %.3f m/s^2\n", L.y.F_tot[0] - fx0,
                  100.0 * (L.y.F_tot[0] - fx0) / (M * CB_GRAVITY_M_S2), a);
    uint32_t seen = 0;
    for (int i = 0; i < 600; ++i) { /* 0.6 s: the CoM reaches 0.3 m/s, far past the gates */
        if (accelerates) {
            L.vcom[0] += a * 0.001;
        }
        loop_run(&L, 1, NULL, NULL);
        seen |= L.e.fault_now;
    }
    if (accelerates) {
        assert_true((seen & WBC_COMEST_F_STATIC) == 0);
        assert_true(L.e.state != WBC_COMEST_FAULT);
    } else {
        assert_int_equal(L.e.state, WBC_COMEST_FAULT);
        assert_true((L.e.fault_bits & WBC_COMEST_F_STATIC) != 0);
    }
}

static void test_accelerating_com_is_not_a_pin_fault(void **state)
{
    (void)state;
    check_accelerating_com(1);
}

static void test_unexplained_horizontal_force_latches_fault(void **state)
{
    (void)state;
    check_accelerating_com(0);
}

/* COP_INTEGRAL integrates the (LIPM-corrected, filtered) CoP's error against the target. */
static void test_cop_integral_direction(void **state)
{
    (void)state;
    loop_t L;
    loop_init(&L, 6, WBC_COMEST_COP_INTEGRAL);
    L.target[0] = L.y.cop[0] - 0.005; /* CoP 5 mm ahead of the target */
    L.target[1] = L.y.cop[1];
    loop_run(&L, 1000, NULL, NULL);
    const double d1 = L.e.d_w_m[0];
    int n_adapt = 0;
    for (int i = 0; i < 1000; ++i) {
        loop_run(&L, 1, NULL, NULL);
        n_adapt += L.e.state == WBC_COMEST_ADAPT;
    }
    print_message("adapting %d of 1000 ticks, gates 0x%x, faults 0x%x\n", n_adapt,
                  (unsigned)L.e.gate_bits, (unsigned)L.e.fault_now);
    assert_true(d1 > 0.0 && L.e.d_w_m[0] > d1);
    /* ki * 5 mm = 1.5 cm/s < d_rate_m_s (and below d_max_m), so 1 s adds ki * 0.005 */
    assert_int_equal(n_adapt, 1000);
    assert_near(L.e.d_w_m[0] - d1, L.cfg.ki_1_s * 0.005, 2e-4);
    assert_near(L.e.d_w_m[1], 0.0, 1e-6);
}

/* enable = 0: wbc_step's output does not depend on the measured torques at all. */
static void test_off_ignores_measured_torques(void **state)
{
    (void)state;
    static wbc_t a, b;
    wbc_config_t cfg;
    wbc_config_default(&cfg);
    assert_int_equal(cfg.comest.enable, 0);
    assert_int_equal(wbc_init(&a, &cfg), CB_OK);
    assert_int_equal(wbc_init(&b, &cfg), CB_OK);
    static wbc_input_t in;
    wbc_input_default(&in, &cfg);
    in.cmd.mode = WBC_MODE_BALANCE;
    in.cmd.flags = WBC_CMD_RECOMMENDED;
    in.q_rad[CB_J_R_HIP_FLEX] = in.q_rad[CB_J_L_HIP_FLEX] = -0.25;
    in.q_rad[CB_J_R_KNEE] = in.q_rad[CB_J_L_KNEE] = 0.5;
    in.q_rad[CB_J_R_ANKLE_FLEX] = in.q_rad[CB_J_L_ANKLE_FLEX] = -0.25;
    unsigned s = 9;
    for (int t = 0; t < 200; ++t) {
        in.t_us = 1000 * (t + 1);
        static wbc_input_t in2;
        in2 = in;
        for (int j = 0; j < CB_N_JOINTS; ++j) {
            in.tau_meas_Nm[j] = urand(&s, -100, 100);
            in.tau_meas_valid[j] = (uint8_t)(t & 1);
            in2.tau_meas_Nm[j] = (t % 3 == 0) ? NAN : urand(&s, -500, 500);
            in2.tau_meas_valid[j] = 1;
        }
        static wbc_output_t oa, ob;
        wbc_step(&a, &in, &oa);
        wbc_step(&b, &in2, &ob);
        assert_int_equal(oa.status, CB_OK);
        assert_memory_equal(&oa, &ob, sizeof oa);
    }
}

static void test_config_validation(void **state)
{
    (void)state;
    wbc_comest_config_t c;
    wbc_comest_config_default(&c);
    assert_true(wbc_comest_config_valid(&c));
    c.tau_s = NAN;
    assert_false(wbc_comest_config_valid(&c));
    wbc_comest_config_default(&c);
    c.method = 7;
    assert_false(wbc_comest_config_valid(&c));
    wbc_comest_config_default(&c);
    c.d_max_m = -0.01;
    assert_false(wbc_comest_config_valid(&c));
    static wbc_t w;
    wbc_config_t cfg;
    wbc_config_default(&cfg);
    cfg.comest.enable = 2;
    assert_int_equal(wbc_init(&w, &cfg), CB_ERR_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_measure_recovers_the_ground_reaction),
        cmocka_unit_test(test_single_pin_bias_shows_in_residual),
        cmocka_unit_test(test_ls_converges_to_the_true_offset_and_mass),
        cmocka_unit_test(test_bound_holds),
        cmocka_unit_test(test_motion_contact_change_liftoff_freeze),
        cmocka_unit_test(test_nan_pin_latches_fault),
        cmocka_unit_test(test_untracked_bias_latches_fault),
        cmocka_unit_test(test_lost_board_latches_fault),
        cmocka_unit_test(test_tracked_bias_latches_fault),
        cmocka_unit_test(test_accelerating_com_is_not_a_pin_fault),
        cmocka_unit_test(test_unexplained_horizontal_force_latches_fault),
        cmocka_unit_test(test_cop_integral_direction),
        cmocka_unit_test(test_off_ignores_measured_torques),
        cmocka_unit_test(test_config_validation),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
