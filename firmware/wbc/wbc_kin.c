/* Kinematics of the CB tree (P1, §II-D). See wbc_kin.h. */
#include "wbc_kin.h"

#include <math.h>
#include <string.h>

/* Joint frames carry no rotation and axes are unit x/y/z (cb_model.h), so
 * R_child = R_parent * Rot(axis, q) is a rotation of two columns. */
static void rot_cols(const double Rp[9], const double axis[3], double q, double Rc[9])
{
    int ax = (axis[0] != 0.0) ? 0 : (axis[1] != 0.0) ? 1 : 2;
    double sgn = axis[ax] > 0.0 ? 1.0 : -1.0;
    double c = cos(q), s = sgn * sin(q);
    int i1 = (ax + 1) % 3, i2 = (ax + 2) % 3;
    for (int r = 0; r < 3; ++r) {
        double u = Rp[3 * r + i1], v = Rp[3 * r + i2];
        Rc[3 * r + ax] = Rp[3 * r + ax];
        Rc[3 * r + i1] = c * u + s * v;
        Rc[3 * r + i2] = -s * u + c * v;
    }
}

void wbc_quat_to_R(const double q[4], double R[9])
{
    double w = q[0], x = q[1], y = q[2], z = q[3];
    R[0] = 1 - 2 * (y * y + z * z);
    R[1] = 2 * (x * y - w * z);
    R[2] = 2 * (x * z + w * y);
    R[3] = 2 * (x * y + w * z);
    R[4] = 1 - 2 * (x * x + z * z);
    R[5] = 2 * (y * z - w * x);
    R[6] = 2 * (x * z - w * y);
    R[7] = 2 * (y * z + w * x);
    R[8] = 1 - 2 * (x * x + y * y);
}

void wbc_kin_fk(wbc_kin_t *k, const double q_rad[CB_N_JOINTS])
{
    static const double I3[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    memcpy(k->R_b[0], I3, sizeof I3);
    k->o_b_m[0][0] = k->o_b_m[0][1] = k->o_b_m[0][2] = 0.0;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        const cb_joint_desc_t *jd = &cb_joints[j];
        int p = jd->parent_link, l = jd->child_link;
        double d[3];
        wbc_m3_mul_v(k->R_b[p], jd->origin_m, d);
        for (int i = 0; i < 3; ++i) {
            k->o_b_m[l][i] = k->o_b_m[p][i] + d[i];
        }
        wbc_m3_mul_v(k->R_b[p], jd->axis, k->a_b[j]);
        rot_cols(k->R_b[p], jd->axis, q_rad[j], k->R_b[l]);
    }
    for (int l = 0; l < CB_N_LINKS; ++l) {
        double d[3];
        wbc_m3_mul_v(k->R_b[l], cb_links[l].com_m, d);
        double m = cb_links[l].mass_kg;
        for (int i = 0; i < 3; ++i) {
            k->c_b_m[l][i] = k->o_b_m[l][i] + d[i];
            k->ssub_b[l][i] = m * k->c_b_m[l][i];
        }
        k->msub_kg[l] = m;
    }
    /* subtree sums: children have larger indices than parents (topological order) */
    for (int l = CB_N_LINKS - 1; l >= 1; --l) {
        int p = cb_joints[l - 1].parent_link;
        k->msub_kg[p] += k->msub_kg[l];
        for (int i = 0; i < 3; ++i) {
            k->ssub_b[p][i] += k->ssub_b[l][i];
        }
    }
    for (int i = 0; i < 3; ++i) {
        k->com_b_m[i] = k->ssub_b[0][i] / k->msub_kg[0];
    }
}

void wbc_kin_vel(wbc_kin_t *k, const double w_base_b_rad_s[3], const double dq_rad_s[CB_N_JOINTS])
{
    for (int i = 0; i < 3; ++i) {
        k->w_b_rad_s[0][i] = w_base_b_rad_s[i];
        k->v_b_m_s[0][i] = 0.0;
    }
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        int p = cb_joints[j].parent_link, l = j + 1;
        double d[3], wxd[3];
        for (int i = 0; i < 3; ++i) {
            d[i] = k->o_b_m[l][i] - k->o_b_m[p][i];
        }
        wbc_v3_cross(k->w_b_rad_s[p], d, wxd);
        for (int i = 0; i < 3; ++i) {
            k->v_b_m_s[l][i] = k->v_b_m_s[p][i] + wxd[i];
            k->w_b_rad_s[l][i] = k->w_b_rad_s[p][i] + k->a_b[j][i] * dq_rad_s[j];
        }
    }
}

void wbc_kin_point_b(const wbc_kin_t *k, int link, const double p_local_m[3], double p_b_m[3])
{
    double d[3];
    wbc_m3_mul_v(k->R_b[link], p_local_m, d);
    for (int i = 0; i < 3; ++i) {
        p_b_m[i] = k->o_b_m[link][i] + d[i];
    }
}

void wbc_kin_point_vel_b(const wbc_kin_t *k, int link, const double p_b_m[3], double v_b_m_s[3])
{
    double d[3], wxd[3];
    for (int i = 0; i < 3; ++i) {
        d[i] = p_b_m[i] - k->o_b_m[link][i];
    }
    wbc_v3_cross(k->w_b_rad_s[link], d, wxd);
    for (int i = 0; i < 3; ++i) {
        v_b_m_s[i] = k->v_b_m_s[link][i] + wxd[i];
    }
}

void wbc_kin_com_vel_b(const wbc_kin_t *k, double v_b_m_s[3])
{
    double acc[3] = {0, 0, 0};
    for (int l = 0; l < CB_N_LINKS; ++l) {
        double v[3];
        wbc_kin_point_vel_b(k, l, k->c_b_m[l], v);
        for (int i = 0; i < 3; ++i) {
            acc[i] += cb_links[l].mass_kg * v[i];
        }
    }
    for (int i = 0; i < 3; ++i) {
        v_b_m_s[i] = acc[i] / k->msub_kg[0];
    }
}

int wbc_kin_is_ancestor(int joint, int link)
{
    int l = link;
    while (l > 0) {
        if (l == joint + 1) {
            return 1;
        }
        l = cb_joints[l - 1].parent_link;
    }
    return 0;
}

/* column of d(sum of subtree CoM)/dq_j / M for the CoM Jacobian: a x (s - m o) / M */
static void com_col_b(const wbc_kin_t *k, int j, double out[3])
{
    int l = j + 1;
    double d[3];
    for (int i = 0; i < 3; ++i) {
        d[i] = (k->ssub_b[l][i] - k->msub_kg[l] * k->o_b_m[l][i]) / k->msub_kg[0];
    }
    wbc_v3_cross(k->a_b[j], d, out);
}

void wbc_kin_com_jacobian(const wbc_kin_t *k, const double R_wb[9], double J[3 * WBC_NDOF])
{
    double c_w[3];
    wbc_m3_mul_v(R_wb, k->com_b_m, c_w);
    /* base rotation about the base origin: omega x c  ->  -[c]x */
    double S[9] = {0, c_w[2], -c_w[1], -c_w[2], 0, c_w[0], c_w[1], -c_w[0], 0};
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            J[r * WBC_NDOF + c] = S[3 * r + c];
        }
    }
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        double cb[3], cw[3];
        com_col_b(k, j, cb);
        wbc_m3_mul_v(R_wb, cb, cw);
        for (int r = 0; r < 3; ++r) {
            J[r * WBC_NDOF + 3 + j] = cw[r];
        }
    }
}

void wbc_kin_jacobian(const wbc_kin_t *k, const double R_wb[9], int link, const double p_local_m[3],
                      int com_relative, double J[3 * WBC_NDOF])
{
    double p_b[3], r_b[3], r_w[3];
    wbc_kin_point_b(k, link, p_local_m, p_b);
    for (int i = 0; i < 3; ++i) {
        r_b[i] = p_b[i] - (com_relative ? k->com_b_m[i] : 0.0);
    }
    wbc_m3_mul_v(R_wb, r_b, r_w);
    double S[9] = {0, r_w[2], -r_w[1], -r_w[2], 0, r_w[0], r_w[1], -r_w[0], 0};
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            J[r * WBC_NDOF + c] = S[3 * r + c];
        }
    }
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        double col_b[3] = {0, 0, 0}, col_w[3];
        if (wbc_kin_is_ancestor(j, link)) {
            double d[3];
            for (int i = 0; i < 3; ++i) {
                d[i] = p_b[i] - k->o_b_m[j + 1][i];
            }
            wbc_v3_cross(k->a_b[j], d, col_b);
        }
        if (com_relative) {
            double cc[3];
            com_col_b(k, j, cc);
            for (int i = 0; i < 3; ++i) {
                col_b[i] -= cc[i];
            }
        }
        wbc_m3_mul_v(R_wb, col_b, col_w);
        for (int r = 0; r < 3; ++r) {
            J[r * WBC_NDOF + 3 + j] = col_w[r];
        }
    }
}

void wbc_kin_jtf(const wbc_kin_t *k, const double R_wb[9], int n, const int link[],
                 const double p_b_m[][3], const double f_w_N[][3], int com_relative, int accumulate,
                 double tau_out[WBC_NDOF])
{
    /* Per-link force F and moment N = sum p x f (about the base origin) of the points on it,
     * accumulated over subtrees; joint j then sees tau_j = a_j . (N - o_j x F) (the moment of
     * its subtree's forces about its axis), minus the CoM term a_j . ((s - m o) x f_tot) / M
     * of the CoM-relative Jacobian (J_S = dr_S/dq - dr_C/dq). */
    double F[CB_N_LINKS][3], N[CB_N_LINKS][3];
    memset(F, 0, sizeof F);
    memset(N, 0, sizeof N);
    for (int i = 0; i < n; ++i) {
        double f_b[3], m[3];
        wbc_m3t_mul_v(R_wb, f_w_N[i], f_b);
        wbc_v3_cross(p_b_m[i], f_b, m);
        int l = link[i];
        for (int c = 0; c < 3; ++c) {
            F[l][c] += f_b[c];
            N[l][c] += m[c];
        }
    }
    for (int l = CB_N_LINKS - 1; l >= 1; --l) {
        int p = cb_joints[l - 1].parent_link;
        for (int c = 0; c < 3; ++c) {
            F[p][c] += F[l][c];
            N[p][c] += N[l][c];
        }
    }
    const double *ftot = F[0];
    double Minv = 1.0 / k->msub_kg[0];
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        int l = j + 1;
        double oxF[3], mom[3];
        wbc_v3_cross(k->o_b_m[l], F[l], oxF);
        for (int c = 0; c < 3; ++c) {
            mom[c] = N[l][c] - oxF[c];
        }
        double t = wbc_v3_dot(k->a_b[j], mom);
        if (com_relative) {
            double d[3], dxf[3];
            for (int c = 0; c < 3; ++c) {
                d[c] = (k->ssub_b[l][c] - k->msub_kg[l] * k->o_b_m[l][c]) * Minv;
            }
            wbc_v3_cross(d, ftot, dxf);
            t -= wbc_v3_dot(k->a_b[j], dxf);
        }
        tau_out[3 + j] = accumulate ? tau_out[3 + j] + t : t;
    }
    /* base attitude rows: sum (p - c) x f (com_relative) or sum p x f, in the world frame */
    double mb[3], mw[3];
    for (int c = 0; c < 3; ++c) {
        mb[c] = N[0][c];
    }
    if (com_relative) {
        double cxf[3];
        wbc_v3_cross(k->com_b_m, ftot, cxf);
        for (int c = 0; c < 3; ++c) {
            mb[c] -= cxf[c];
        }
    }
    wbc_m3_mul_v(R_wb, mb, mw);
    for (int c = 0; c < 3; ++c) {
        tau_out[c] = accumulate ? tau_out[c] + mw[c] : mw[c];
    }
}

void wbc_kin_gravity_comp(const wbc_kin_t *k, const double R_wb[9], const double g_w_m_s2[3],
                          double tau_out[WBC_NDOF])
{
    double g_b[3];
    wbc_m3t_mul_v(R_wb, g_w_m_s2, g_b);
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        int l = j + 1;
        double d[3], dxg[3];
        for (int c = 0; c < 3; ++c) {
            d[c] = k->ssub_b[l][c] - k->msub_kg[l] * k->o_b_m[l][c];
        }
        wbc_v3_cross(d, g_b, dxg);
        tau_out[3 + j] -= wbc_v3_dot(k->a_b[j], dxg); /* -(gravity torque of the subtree) */
    }
    double cxg[3], cw[3];
    double mc[3] = {k->ssub_b[0][0], k->ssub_b[0][1], k->ssub_b[0][2]};
    wbc_v3_cross(mc, g_b, cxg);
    wbc_m3_mul_v(R_wb, cxg, cw);
    for (int c = 0; c < 3; ++c) {
        tau_out[c] -= cw[c];
    }
}

/* ---- inertia (composite rigid bodies) ------------------------------------------------ */
/* symmetric 3x3 stored full, row-major */
static void sym_add_point(double I[9], double m, const double c[3])
{
    double cc = wbc_v3_dot(c, c);
    for (int r = 0; r < 3; ++r) {
        for (int s = 0; s < 3; ++s) {
            I[3 * r + s] += m * ((r == s ? cc : 0.0) - c[r] * c[s]);
        }
    }
}

void wbc_kin_inertia(const wbc_kin_t *k, const double R_wb[9], int com_locked,
                     double H[WBC_NDOF * WBC_NDOF], double work[WBC_KIN_INERTIA_WORK])
{
    /* composite inertia of each subtree about the base origin, base frame (caller's work) */
    double(*Io)[9] = (double(*)[9])work;
    for (int l = 0; l < CB_N_LINKS; ++l) {
        const double *in = cb_links[l].inertia_kgm2; /* ixx iyy izz ixy ixz iyz */
        double Il[9] = {in[0], in[3], in[4], in[3], in[1], in[5], in[4], in[5], in[2]};
        const double *R = k->R_b[l];
        double T[9];
        for (int r = 0; r < 3; ++r) { /* T = R Il */
            for (int s = 0; s < 3; ++s) {
                T[3 * r + s] =
                    R[3 * r] * Il[s] + R[3 * r + 1] * Il[3 + s] + R[3 * r + 2] * Il[6 + s];
            }
        }
        for (int r = 0; r < 3; ++r) { /* R Il R^T */
            for (int s = 0; s < 3; ++s) {
                Io[l][3 * r + s] =
                    T[3 * r] * R[3 * s] + T[3 * r + 1] * R[3 * s + 1] + T[3 * r + 2] * R[3 * s + 2];
            }
        }
        sym_add_point(Io[l], cb_links[l].mass_kg, k->c_b_m[l]);
    }
    for (int l = CB_N_LINKS - 1; l >= 1; --l) {
        int p = cb_joints[l - 1].parent_link;
        for (int i = 0; i < 9; ++i) {
            Io[p][i] += Io[l][i];
        }
    }
    /* dof d: axis u_d, point o_d on the axis, subtree root link L_d. Base dofs 0..2 are the
     * base-frame unit axes through the base origin with the whole body as subtree. For d
     * an ancestor-or-equal of e: H_ed = u_e . (Io_e u_d - o_e x (m_e u_d x (cc_e ... )))
     * written with the subtree's momentum about the origin for unit rate of dof d:
     *   P = m_e u_d x (cc_e - o_d),  L_0 = Io_e u_d - m_e o_d x (u_d x cc_e) ...
     * computed below as the angular momentum about o_e of subtree e moving with dof d. */
    /* H_b is built in place in the caller's H (no 11 KB stack local: the WBC stack budget of
     * the bare-metal images, docs/mcu.md); the frame change at the end works in place. */
    double *Hb = H;
    memset(Hb, 0, sizeof(double) * WBC_NDOF * WBC_NDOF);
    for (int e = 0; e < WBC_NDOF; ++e) {
        int Le = e < 3 ? 0 : e - 3 + 1;
        double ue[3] = {0, 0, 0};
        const double *oe = k->o_b_m[Le];
        if (e < 3) {
            ue[e] = 1.0;
        } else {
            memcpy(ue, k->a_b[e - 3], sizeof ue);
        }
        double me = k->msub_kg[Le];
        const double *se = k->ssub_b[Le];
        for (int d = 0; d <= e; ++d) {
            int Ld = d < 3 ? 0 : d - 3 + 1;
            if (d >= 3 && !(Ld == Le || wbc_kin_is_ancestor(d - 3, Le))) {
                continue;
            }
            double ud[3] = {0, 0, 0};
            const double *od = k->o_b_m[Ld];
            if (d < 3) {
                ud[d] = 1.0;
            } else {
                memcpy(ud, k->a_b[d - 3], sizeof ud);
            }
            /* velocity field v(x) = ud x (x - od), omega = ud. Angular momentum about the
             * base origin: Io ud - (sum m x) x (ud x od)... use
             * L_0 = sum [I_l ud + m x_l x (ud x (x_l - od))] = Io ud - s x (ud x od)
             * (because sum m x x (ud x x) = -[sum m (x.x)I - x x^T] ud ... included in Io).
             * Then about oe: L_oe = L_0 - oe x P, P = ud x (s - me od). */
            double Iu[3], uxo[3], sxuo[3], P[3], d2[3], oexP[3], L[3];
            wbc_m3_mul_v(Io[Le], ud, Iu);
            wbc_v3_cross(ud, od, uxo);
            wbc_v3_cross(se, uxo, sxuo);
            for (int c = 0; c < 3; ++c) {
                d2[c] = se[c] - me * od[c];
            }
            wbc_v3_cross(ud, d2, P);
            wbc_v3_cross(oe, P, oexP);
            for (int c = 0; c < 3; ++c) {
                L[c] = Iu[c] - sxuo[c] - oexP[c];
            }
            double h = wbc_v3_dot(ue, L);
            Hb[e * WBC_NDOF + d] = h;
            Hb[d * WBC_NDOF + e] = h;
        }
    }
    if (com_locked) {
        /* I(q) = H - m Jc^T Jc, Jc = d r_C / d nu (base origin fixed), base frame */
        double(*Jc)[WBC_NDOF] = (double(*)[WBC_NDOF])(work + CB_N_LINKS * 9);
        for (int d = 0; d < 3; ++d) {
            double u[3] = {0, 0, 0}, col[3];
            u[d] = 1.0;
            wbc_v3_cross(u, k->com_b_m, col);
            for (int r = 0; r < 3; ++r) {
                Jc[r][d] = col[r];
            }
        }
        for (int j = 0; j < CB_N_JOINTS; ++j) {
            double col[3];
            com_col_b(k, j, col);
            for (int r = 0; r < 3; ++r) {
                Jc[r][3 + j] = col[r];
            }
        }
        double m = k->msub_kg[0];
        for (int a = 0; a < WBC_NDOF; ++a) {
            for (int b = 0; b < WBC_NDOF; ++b) {
                Hb[a * WBC_NDOF + b] -=
                    m * (Jc[0][a] * Jc[0][b] + Jc[1][a] * Jc[1][b] + Jc[2][a] * Jc[2][b]);
            }
        }
    }
    /* base columns from base-frame axes to world-frame angular velocity:
     * omega_b = R^T omega_w, so H_w = T^T H_b T with T = diag(R^T, I). */
    for (int a = 0; a < WBC_NDOF; ++a) { /* columns 0..2: H[:,0:3] = Hb[:,0:3] R^T (row a
                                          * read before it is written: in place is exact) */
        double row[3];
        for (int c = 0; c < 3; ++c) {
            row[c] = Hb[a * WBC_NDOF] * R_wb[3 * c] + Hb[a * WBC_NDOF + 1] * R_wb[3 * c + 1] +
                     Hb[a * WBC_NDOF + 2] * R_wb[3 * c + 2];
        }
        for (int c = 0; c < 3; ++c) {
            H[a * WBC_NDOF + c] = row[c];
        }
    }
    for (int b = 0; b < WBC_NDOF; ++b) { /* rows 0..2: R H[0:3,:] */
        double col[3];
        for (int r = 0; r < 3; ++r) {
            col[r] = R_wb[3 * r] * H[b] + R_wb[3 * r + 1] * H[WBC_NDOF + b] +
                     R_wb[3 * r + 2] * H[2 * WBC_NDOF + b];
        }
        for (int r = 0; r < 3; ++r) {
            H[r * WBC_NDOF + b] = col[r];
        }
    }
}
