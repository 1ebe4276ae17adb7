/* WBC kinematics (P1): Jacobians vs central finite differences of the FK (1e-6), the O(n)
 * J^T f path vs explicit Jacobians (1e-10), G-comp vs per-link Jacobians, velocities vs J nu,
 * the inertia matrix vs the kinetic energy summed link by link, the CRBA inertia and the
 * tree-sparse (9) solve vs the former O(n^2) construction and dense Cholesky
 * (wbc_inertia_ref.c, 1e-12), the weighted Jacobian sum vs explicit Jacobians. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cb_test.h"

#include "wbc/wbc_kin.h"
#include "wbc_inertia_ref.h"

static double urand(unsigned *s, double lo, double hi)
{
    *s = *s * 1103515245u + 12345u;
    return lo + (hi - lo) * ((double)((*s >> 8) & 0xffffff) / 16777215.0);
}

static void random_posture(unsigned *s, double q[CB_N_JOINTS], double quat[4])
{
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        q[j] = urand(s, cb_joints[j].lower_rad, cb_joints[j].upper_rad);
    }
    double n = 0;
    for (int i = 0; i < 4; ++i) {
        quat[i] = urand(s, -1, 1);
        n += quat[i] * quat[i];
    }
    for (int i = 0; i < 4; ++i) {
        quat[i] /= sqrt(n);
    }
}

/* q' = exp(h e_axis) * q (a world-frame rotation of the base) */
static void quat_rotate_world(const double q[4], int axis, double h, double out[4])
{
    double d[4] = {cos(0.5 * h), 0, 0, 0};
    d[1 + axis] = sin(0.5 * h);
    out[0] = d[0] * q[0] - d[1] * q[1] - d[2] * q[2] - d[3] * q[3];
    out[1] = d[0] * q[1] + d[1] * q[0] + d[2] * q[3] - d[3] * q[2];
    out[2] = d[0] * q[2] - d[1] * q[3] + d[2] * q[0] + d[3] * q[1];
    out[3] = d[0] * q[3] + d[1] * q[2] - d[2] * q[1] + d[3] * q[0];
}

/* FK of a point relative to the CoM (or to the base origin), world frame */
static void fk_point(const double q[CB_N_JOINTS], const double quat[4], int link,
                     const double pl[3], int com_rel, double out[3])
{
    static wbc_kin_t k;
    double R[9], pb[3];
    wbc_kin_fk(&k, q);
    cb_quat_to_R(quat, R);
    wbc_kin_point_b(&k, link, pl, pb);
    for (int i = 0; i < 3; ++i) {
        pb[i] -= com_rel ? k.com_b_m[i] : 0.0;
    }
    cb_m3_mul_v(R, pb, out);
}

static void fd_check(int link, const double pl[3], int com_rel, unsigned seed)
{
    static wbc_kin_t k;
    double q[CB_N_JOINTS], quat[4], R[9], J[3 * WBC_NDOF];
    unsigned s = seed;
    random_posture(&s, q, quat);
    wbc_kin_fk(&k, q);
    cb_quat_to_R(quat, R);
    wbc_kin_jacobian(&k, R, link, pl, com_rel, J);
    const double h = 1e-6;
    for (int d = 0; d < WBC_NDOF; ++d) {
        double pp[3], pm[3];
        if (d < 3) {
            double qp[4], qm[4];
            quat_rotate_world(quat, d, h, qp);
            quat_rotate_world(quat, d, -h, qm);
            fk_point(q, qp, link, pl, com_rel, pp);
            fk_point(q, qm, link, pl, com_rel, pm);
        } else {
            double q2[CB_N_JOINTS];
            memcpy(q2, q, sizeof q2);
            q2[d - 3] = q[d - 3] + h;
            fk_point(q2, quat, link, pl, com_rel, pp);
            q2[d - 3] = q[d - 3] - h;
            fk_point(q2, quat, link, pl, com_rel, pm);
        }
        for (int r = 0; r < 3; ++r) {
            assert_near(J[r * WBC_NDOF + d], (pp[r] - pm[r]) / (2 * h), 1e-6);
        }
    }
}

static void test_contact_jacobians_match_fd(void **state)
{
    (void)state;
    for (int c = 0; c < CB_N_CONTACTS; ++c) {
        fd_check(cb_contacts[c].link, cb_contacts[c].pos_m, 1, 100u + (unsigned)c);
        fd_check(cb_contacts[c].link, cb_contacts[c].pos_m, 0, 200u + (unsigned)c);
    }
}

static void test_task_jacobians_match_fd(void **state)
{
    (void)state;
    for (int f = 0; f < CB_N_FRAMES; ++f) {
        fd_check(cb_frames[f].link, cb_frames[f].pos_m, 1, 300u + (unsigned)f);
    }
    const double head[3] = {0.05, 0.02, 0.1};
    fd_check(CB_L_HEAD, head, 1, 77u);
}

static void test_com_jacobian_matches_fd(void **state)
{
    (void)state;
    static wbc_kin_t k;
    double q[CB_N_JOINTS], quat[4], R[9], J[3 * WBC_NDOF];
    unsigned s = 9;
    random_posture(&s, q, quat);
    wbc_kin_fk(&k, q);
    cb_quat_to_R(quat, R);
    wbc_kin_com_jacobian(&k, R, J);
    const double h = 1e-6;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        double q2[CB_N_JOINTS], cp[3], cm[3];
        memcpy(q2, q, sizeof q2);
        q2[j] += h;
        wbc_kin_fk(&k, q2);
        cb_m3_mul_v(R, k.com_b_m, cp);
        q2[j] -= 2 * h;
        wbc_kin_fk(&k, q2);
        cb_m3_mul_v(R, k.com_b_m, cm);
        for (int r = 0; r < 3; ++r) {
            assert_near(J[r * WBC_NDOF + 3 + j], (cp[r] - cm[r]) / (2 * h), 1e-6);
        }
    }
}

static void jtf_vs_explicit(int com_rel, unsigned seed)
{
    static wbc_kin_t k;
    double q[CB_N_JOINTS], quat[4], R[9];
    unsigned s = seed;
    random_posture(&s, q, quat);
    wbc_kin_fk(&k, q);
    cb_quat_to_R(quat, R);
    enum { NP = CB_N_CONTACTS + 2 };
    int link[NP];
    double pl[NP][3], pb[NP][3], f[NP][3];
    for (int i = 0; i < NP; ++i) {
        const cb_point_desc_t *d =
            i < CB_N_CONTACTS ? &cb_contacts[i] : &cb_frames[i - CB_N_CONTACTS];
        link[i] = d->link;
        memcpy(pl[i], d->pos_m, sizeof pl[i]);
        wbc_kin_point_b(&k, link[i], pl[i], pb[i]);
        for (int c = 0; c < 3; ++c) {
            f[i][c] = urand(&s, -300, 300);
        }
    }
    double tau_fast[WBC_NDOF], tau_ref[WBC_NDOF] = {0};
    wbc_kin_jtf(&k, R, NP, link, (const double(*)[3])pb, (const double(*)[3])f, com_rel, 0,
                tau_fast);
    double J[3 * WBC_NDOF];
    for (int i = 0; i < NP; ++i) {
        wbc_kin_jacobian(&k, R, link[i], pl[i], com_rel, J);
        for (int d = 0; d < WBC_NDOF; ++d) {
            for (int r = 0; r < 3; ++r) {
                tau_ref[d] += J[r * WBC_NDOF + d] * f[i][r];
            }
        }
    }
    double scale = 0;
    for (int d = 0; d < WBC_NDOF; ++d) {
        scale = fmax(scale, fabs(tau_ref[d]));
    }
    for (int d = 0; d < WBC_NDOF; ++d) {
        assert_near(tau_fast[d], tau_ref[d], 1e-10 * scale);
    }
}

static void test_fast_jtf_matches_explicit(void **state)
{
    (void)state;
    for (unsigned s = 1; s <= 20; ++s) {
        jtf_vs_explicit(1, s);
        jtf_vs_explicit(0, 1000 + s);
    }
}

static void test_gravity_comp_matches_link_jacobians(void **state)
{
    (void)state;
    static wbc_kin_t k;
    double q[CB_N_JOINTS], quat[4], R[9];
    unsigned s = 4242;
    random_posture(&s, q, quat);
    wbc_kin_fk(&k, q);
    cb_quat_to_R(quat, R);
    double tau[WBC_NDOF] = {0}, ref[WBC_NDOF] = {0}, J[3 * WBC_NDOF];
    const double g[3] = {0, 0, -CB_GRAVITY_M_S2};
    wbc_kin_gravity_comp(&k, R, g, tau);
    for (int l = 0; l < CB_N_LINKS; ++l) {
        wbc_kin_jacobian(&k, R, l, cb_links[l].com_m, 0, J);
        for (int d = 0; d < WBC_NDOF; ++d) {
            for (int r = 0; r < 3; ++r) {
                ref[d] -= J[r * WBC_NDOF + d] * cb_links[l].mass_kg * g[r];
            }
        }
    }
    for (int d = 0; d < WBC_NDOF; ++d) {
        assert_near(tau[d], ref[d], 1e-10 * 1000);
    }
}

static void test_velocities_match_jacobian(void **state)
{
    (void)state;
    static wbc_kin_t k;
    double q[CB_N_JOINTS], quat[4], R[9], dq[CB_N_JOINTS], wb[3], nu[WBC_NDOF];
    unsigned s = 555;
    random_posture(&s, q, quat);
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        dq[j] = urand(&s, -2, 2);
    }
    for (int i = 0; i < 3; ++i) {
        wb[i] = urand(&s, -1, 1);
    }
    wbc_kin_fk(&k, q);
    cb_quat_to_R(quat, R);
    wbc_kin_vel(&k, wb, dq);
    cb_m3_mul_v(R, wb, nu);
    memcpy(nu + 3, dq, sizeof dq);
    double J[3 * WBC_NDOF];
    for (int f = 0; f < CB_N_FRAMES; ++f) {
        double pb[3], vb[3], vw[3];
        wbc_kin_point_b(&k, cb_frames[f].link, cb_frames[f].pos_m, pb);
        wbc_kin_point_vel_b(&k, cb_frames[f].link, pb, vb);
        cb_m3_mul_v(R, vb, vw);
        wbc_kin_jacobian(&k, R, cb_frames[f].link, cb_frames[f].pos_m, 0, J);
        for (int r = 0; r < 3; ++r) {
            double v = 0;
            for (int d = 0; d < WBC_NDOF; ++d) {
                v += J[r * WBC_NDOF + d] * nu[d];
            }
            assert_near(vw[r], v, 1e-12);
        }
    }
    double vc[3], vcw[3];
    wbc_kin_com_vel_b(&k, vc);
    cb_m3_mul_v(R, vc, vcw);
    wbc_kin_com_jacobian(&k, R, J);
    for (int r = 0; r < 3; ++r) {
        double v = 0;
        for (int d = 0; d < WBC_NDOF; ++d) {
            v += J[r * WBC_NDOF + d] * nu[d];
        }
        assert_near(vcw[r], v, 1e-12);
    }
}

/* 1/2 nu^T H nu equals sum over links of 1/2 (m |v_c|^2 + w^T I w) (base origin fixed);
 * the CoM-locked I(q) equals that minus 1/2 m |v_C|^2 (paper (3)). */
static void test_inertia_is_kinetic_energy(void **state)
{
    (void)state;
    static wbc_kin_t k;
    static double H[WBC_NDOF * WBC_NDOF], Ic[WBC_NDOF * WBC_NDOF];
    unsigned s = 31337;
    for (int trial = 0; trial < 5; ++trial) {
        double q[CB_N_JOINTS], quat[4], R[9], dq[CB_N_JOINTS], wb[3], nu[WBC_NDOF];
        random_posture(&s, q, quat);
        for (int j = 0; j < CB_N_JOINTS; ++j) {
            dq[j] = urand(&s, -2, 2);
        }
        for (int i = 0; i < 3; ++i) {
            wb[i] = urand(&s, -1, 1);
        }
        wbc_kin_fk(&k, q);
        cb_quat_to_R(quat, R);
        wbc_kin_vel(&k, wb, dq);
        cb_m3_mul_v(R, wb, nu);
        memcpy(nu + 3, dq, sizeof dq);
        double T = 0;
        for (int l = 0; l < CB_N_LINKS; ++l) {
            double v[3], wl[3];
            wbc_kin_point_vel_b(&k, l, k.c_b_m[l], v);
            /* omega in the link frame: R_l^T w */
            cb_m3t_mul_v(k.R_b[l], k.w_b_rad_s[l], wl);
            const double *in = cb_links[l].inertia_kgm2;
            double Iw[3] = {in[0] * wl[0] + in[3] * wl[1] + in[4] * wl[2],
                            in[3] * wl[0] + in[1] * wl[1] + in[5] * wl[2],
                            in[4] * wl[0] + in[5] * wl[1] + in[2] * wl[2]};
            T += 0.5 * cb_links[l].mass_kg * cb_v3_dot(v, v) + 0.5 * cb_v3_dot(wl, Iw);
        }
        static double work[WBC_KIN_INERTIA_WORK];
        wbc_kin_inertia(&k, R, 0, H, work);
        wbc_kin_inertia(&k, R, 1, Ic, work);
        double TH = 0, TI = 0;
        for (int a = 0; a < WBC_NDOF; ++a) {
            for (int b = 0; b < WBC_NDOF; ++b) {
                TH += 0.5 * nu[a] * H[a * WBC_NDOF + b] * nu[b];
                TI += 0.5 * nu[a] * Ic[a * WBC_NDOF + b] * nu[b];
                assert_near(H[a * WBC_NDOF + b], H[b * WBC_NDOF + a], 1e-12);
            }
        }
        double vc[3];
        wbc_kin_com_vel_b(&k, vc);
        double Tc = 0.5 * k.msub_kg[0] * cb_v3_dot(vc, vc);
        assert_rel_near(TH, T, 1e-11, 1e-9);
        assert_rel_near(TI, T - Tc, 1e-11, 1e-9);
    }
}

static double max_abs(const double *v, int n)
{
    double m = 0.0;
    for (int i = 0; i < n; ++i) {
        m = fmax(m, fabs(v[i]));
    }
    return m;
}

/* The CRBA wbc_kin_inertia equals the former pair-by-pair construction, H and I(q), on random
 * postures and attitudes (entries within 1e-12 of the matrix scale). */
static void test_crba_matches_reference(void **state)
{
    (void)state;
    static wbc_kin_t k;
    static double H[WBC_NDOF * WBC_NDOF], Hr[WBC_NDOF * WBC_NDOF], work[WBC_KIN_INERTIA_WORK];
    unsigned s = 4242;
    double worst = 0.0;
    for (int trial = 0; trial < 50; ++trial) {
        double q[CB_N_JOINTS], quat[4], R[9];
        random_posture(&s, q, quat);
        wbc_kin_fk(&k, q);
        cb_quat_to_R(quat, R);
        for (int locked = 0; locked <= 1; ++locked) {
            wbc_kin_inertia(&k, R, locked, H, work);
            ref_kin_inertia(&k, R, locked, Hr, work);
            const double scale = max_abs(Hr, WBC_NDOF * WBC_NDOF);
            assert_true(scale > 1.0); /* kg m^2 of a 100 kg robot */
            for (int i = 0; i < WBC_NDOF * WBC_NDOF; ++i) {
                assert_near(H[i], Hr[i], 1e-12 * scale);
                worst = fmax(worst, fabs(H[i] - Hr[i]) / scale);
            }
        }
    }
    print_message("CRBA vs O(n^2) inertia: worst entry difference %.2g of the scale\n", worst);
}

/* wbc_kin_jacobian_sum_b equals sum_i w_i J_i of explicit Jacobians (with R = 1 the world
 * and base frames coincide), for random points, weights, CoM-relative or not. */
static void test_jacobian_sum_matches_explicit(void **state)
{
    (void)state;
    static wbc_kin_t k;
    static const double I3[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    unsigned s = 777;
    for (int trial = 0; trial < 20; ++trial) {
        double q[CB_N_JOINTS], quat[4], w[6], pl[6][3], pb[6][3], JT[WBC_NDOF][3];
        double ref[3 * WBC_NDOF], J[3 * WBC_NDOF];
        int link[6];
        random_posture(&s, q, quat);
        wbc_kin_fk(&k, q);
        const int n = 1 + trial % 6, rel = trial % 2;
        memset(ref, 0, sizeof ref);
        for (int i = 0; i < n; ++i) {
            link[i] = (int)urand(&s, 0, CB_N_LINKS - 0.001);
            for (int c = 0; c < 3; ++c) {
                pl[i][c] = urand(&s, -0.2, 0.2);
            }
            w[i] = urand(&s, -1, 1);
            wbc_kin_point_b(&k, link[i], pl[i], pb[i]);
            wbc_kin_jacobian(&k, I3, link[i], pl[i], rel, J);
            for (int e = 0; e < 3 * WBC_NDOF; ++e) {
                ref[e] += w[i] * J[e];
            }
        }
        wbc_kin_jacobian_sum_b(&k, n, link, (const double(*)[3])pb, w, rel, JT);
        for (int r = 0; r < 3; ++r) {
            for (int d = 0; d < WBC_NDOF; ++d) {
                assert_near(JT[d][r], ref[r * WBC_NDOF + d], 1e-12);
            }
        }
    }
}

/* (9): G = J_P I(q)^-1 J_P^T by the tree-sparse L^T L factorization of the floating-base
 * inertia (wbc_kin_inv_inertia_3, O(n)) equals the former dense path (explicit Jacobians,
 * O(n^2) I(q), dense Cholesky), on random postures, attitudes, contact weights and sets of
 * locked joints (whole limbs, single joints, none), to 1e-12 of |G|. */
static void test_inv_inertia_matches_dense(void **state)
{
    (void)state;
    static wbc_kin_t k;
    static double work[WBC_KIN_INV_INERTIA_WORK];
    unsigned s = 2007;
    double worst = 0.0;
    for (int trial = 0; trial < 60; ++trial) {
        double q[CB_N_JOINTS], quat[4], R[9], w[CB_N_CONTACTS], pl[CB_N_CONTACTS][3];
        double pb[CB_N_CONTACTS][3], JT[WBC_NDOF][3], Gb[9], G[9], Gr[9], T[9];
        int link[CB_N_CONTACTS];
        uint8_t active[CB_N_JOINTS];
        random_posture(&s, q, quat);
        wbc_kin_fk(&k, q);
        cb_quat_to_R(quat, R);
        for (int j = 0; j < CB_N_JOINTS; ++j) {
            active[j] = trial % 3 == 0 ? 1 : urand(&s, 0, 1) < 0.8;
        }
        if (trial % 5 == 1) {
            for (int j = 17; j < 24; ++j) { /* the right arm locked */
                active[j] = 0;
            }
        }
        double wsum = 0.0;
        for (int i = 0; i < CB_N_CONTACTS; ++i) {
            link[i] = cb_contacts[i].link;
            memcpy(pl[i], cb_contacts[i].pos_m, sizeof pl[i]);
            w[i] = urand(&s, 0, 1);
            wsum += w[i];
        }
        for (int i = 0; i < CB_N_CONTACTS; ++i) {
            w[i] /= wsum; /* the normal-force weights of (9) */
            wbc_kin_point_b(&k, link[i], pl[i], pb[i]);
        }
        wbc_kin_jacobian_sum_b(&k, CB_N_CONTACTS, link, (const double(*)[3])pb, w, 1, JT);
        assert_int_equal(wbc_kin_inv_inertia_3(&k, trial % 7 == 3 ? NULL : active,
                                               (const double(*)[3])JT, Gb, work),
                         1);
        if (trial % 7 == 3) {
            memset(active, 1, sizeof active);
        }
        assert_int_equal(
            ref_inv_inertia_3(&k, R, CB_N_CONTACTS, link, (const double(*)[3])pl, w, active, Gr),
            1);
        for (int r = 0; r < 3; ++r) { /* G = R G_b R^T */
            for (int c = 0; c < 3; ++c) {
                T[3 * r + c] =
                    R[3 * r] * Gb[c] + R[3 * r + 1] * Gb[3 + c] + R[3 * r + 2] * Gb[6 + c];
            }
        }
        for (int r = 0; r < 3; ++r) {
            for (int c = 0; c < 3; ++c) {
                G[3 * r + c] =
                    T[3 * r] * R[3 * c] + T[3 * r + 1] * R[3 * c + 1] + T[3 * r + 2] * R[3 * c + 2];
            }
        }
        const double scale = max_abs(Gr, 9);
        assert_true(scale > 0.0);
        for (int i = 0; i < 9; ++i) {
            assert_near(G[i], Gr[i], 1e-12 * scale);
            worst = fmax(worst, fabs(G[i] - Gr[i]) / scale);
        }
    }
    print_message("sparse vs dense (9) solve: worst difference %.2g of |G|\n", worst);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_contact_jacobians_match_fd),
        cmocka_unit_test(test_task_jacobians_match_fd),
        cmocka_unit_test(test_com_jacobian_matches_fd),
        cmocka_unit_test(test_fast_jtf_matches_explicit),
        cmocka_unit_test(test_gravity_comp_matches_link_jacobians),
        cmocka_unit_test(test_velocities_match_jacobian),
        cmocka_unit_test(test_inertia_is_kinetic_energy),
        cmocka_unit_test(test_crba_matches_reference),
        cmocka_unit_test(test_jacobian_sum_matches_explicit),
        cmocka_unit_test(test_inv_inertia_matches_dense),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
