/* Kinematics of the CB tree (P1, §II-D). See wbc_kin.h. */
#include "wbc_kin.h"

#include <math.h>
#include <string.h>

/* Joint frames carry no rotation and axes are signed unit x/y/z vectors (cb_model.h), so
 * R_child = R_parent * Rot(axis, q) is a rotation of two columns, and the joint axis in the
 * base frame is a column of R_parent times the axis sign. */
static int axis_index(const double axis[3])
{
    return (axis[0] != 0.0) ? 0 : (axis[1] != 0.0) ? 1 : 2;
}

static int is_zero3(const double v[3])
{
    return v[0] == 0.0 && v[1] == 0.0 && v[2] == 0.0;
}

/* columns (x, y) of the rows of R rotated by (c, s): x' = c x + s y, y' = -s x + c y */
#define WBC_ROT_COLS(x0, y0, x1, y1, x2, y2)                                                       \
    do {                                                                                           \
        const double u0 = x0, u1 = x1, u2 = x2, v0 = y0, v1 = y1, v2 = y2;                         \
        x0 = cs * u0 + sn * v0, y0 = -sn * u0 + cs * v0;                                           \
        x1 = cs * u1 + sn * v1, y1 = -sn * u1 + cs * v1;                                           \
        x2 = cs * u2 + sn * v2, y2 = -sn * u2 + cs * v2;                                           \
    } while (0)

void wbc_kin_fk(wbc_kin_t *k, const double q_rad[CB_N_JOINTS])
{
    double cq[CB_N_JOINTS], sq[CB_N_JOINTS];
    for (int j = 0; j < CB_N_JOINTS; ++j) { /* independent of the tree walk below */
        cq[j] = cos(q_rad[j]);
        sq[j] = sin(q_rad[j]);
    }
    /* The pose (R, o) of the current link's parent, as scalars: most links hang from the
     * previous link (the chains of a limb), so it is carried over in registers instead of
     * being stored and loaded back (that round trip per joint would set the pace of the
     * recursion). Row-major R = [r0 r1 r2; r3 r4 r5; r6 r7 r8]. */
    double r0 = 1.0, r1 = 0.0, r2 = 0.0, r3 = 0.0, r4 = 1.0, r5 = 0.0, r6 = 0.0, r7 = 0.0, r8 = 1.0,
           o0 = 0.0, o1 = 0.0, o2 = 0.0;
    for (int l = 0; l < CB_N_LINKS; ++l) {
        if (l > 0) {
            const int j = l - 1;
            const cb_joint_desc_t *jd = &cb_joints[j];
            const int p = jd->parent_link;
            if (p != j) { /* a limb root */
                const double *Rp = k->R_b[p];
                r0 = Rp[0], r1 = Rp[1], r2 = Rp[2], r3 = Rp[3], r4 = Rp[4], r5 = Rp[5];
                r6 = Rp[6], r7 = Rp[7], r8 = Rp[8];
                o0 = k->o_b_m[p][0], o1 = k->o_b_m[p][1], o2 = k->o_b_m[p][2];
            }
            /* o += R_p origin with the zero components of the origin skipped (most joint
             * origins and link CoMs of the model have one nonzero component or none): the
             * terms left are summed in the order of cb_m3_mul_v, so the bits are the same
             * (up to the sign of a zero) */
            const double *v = jd->origin_m;
            double d0 = 0.0, d1 = 0.0, d2 = 0.0;
            if (v[0] != 0.0) {
                d0 = r0 * v[0], d1 = r3 * v[0], d2 = r6 * v[0];
            }
            if (v[1] != 0.0) {
                d0 += r1 * v[1], d1 += r4 * v[1], d2 += r7 * v[1];
            }
            if (v[2] != 0.0) {
                d0 += r2 * v[2], d1 += r5 * v[2], d2 += r8 * v[2];
            }
            o0 += d0, o1 += d1, o2 += d2;
            const int ax = axis_index(jd->axis);
            const double sgn = jd->axis[ax]; /* +-1: a_b = R_p axis exactly */
            const double cs = cq[j], sn = sgn * sq[j];
            double *a = k->a_b[j];
            switch (ax) { /* R <- R Rot(e_ax, q): column ax kept, the next two rotated */
            case 0:
                a[0] = sgn * r0, a[1] = sgn * r3, a[2] = sgn * r6;
                WBC_ROT_COLS(r1, r2, r4, r5, r7, r8);
                break;
            case 1:
                a[0] = sgn * r1, a[1] = sgn * r4, a[2] = sgn * r7;
                WBC_ROT_COLS(r2, r0, r5, r3, r8, r6);
                break;
            default:
                a[0] = sgn * r2, a[1] = sgn * r5, a[2] = sgn * r8;
                WBC_ROT_COLS(r0, r1, r3, r4, r6, r7);
                break;
            }
        }
        double *R = k->R_b[l];
        R[0] = r0, R[1] = r1, R[2] = r2, R[3] = r3, R[4] = r4, R[5] = r5;
        R[6] = r6, R[7] = r7, R[8] = r8;
        k->o_b_m[l][0] = o0, k->o_b_m[l][1] = o1, k->o_b_m[l][2] = o2;
        /* link CoM (zero components of the offset skipped) and its own mass moment (the
         * subtree sums start there) */
        const double *v = cb_links[l].com_m, m = cb_links[l].mass_kg;
        double d0 = 0.0, d1 = 0.0, d2 = 0.0;
        if (v[0] != 0.0) {
            d0 = r0 * v[0], d1 = r3 * v[0], d2 = r6 * v[0];
        }
        if (v[1] != 0.0) {
            d0 += r1 * v[1], d1 += r4 * v[1], d2 += r7 * v[1];
        }
        if (v[2] != 0.0) {
            d0 += r2 * v[2], d1 += r5 * v[2], d2 += r8 * v[2];
        }
        const double c0 = o0 + d0, c1 = o1 + d1, c2 = o2 + d2;
        k->c_b_m[l][0] = c0, k->c_b_m[l][1] = c1, k->c_b_m[l][2] = c2;
        k->ssub_b[l][0] = m * c0, k->ssub_b[l][1] = m * c1, k->ssub_b[l][2] = m * c2;
        k->msub_kg[l] = m;
    }
    /* subtree sums: children have larger indices than parents (topological order); a link's
     * sums go to its parent in registers when that is the next link down (as in
     * wbc_kin_jtf) */
    double cm = 0.0, c0 = 0.0, c1 = 0.0, c2 = 0.0;
    for (int l = CB_N_LINKS - 1; l >= 1; --l) {
        const int p = cb_joints[l - 1].parent_link;
        const double m = k->msub_kg[l] + cm, s0 = k->ssub_b[l][0] + c0, s1 = k->ssub_b[l][1] + c1,
                     s2 = k->ssub_b[l][2] + c2;
        k->msub_kg[l] = m;
        k->ssub_b[l][0] = s0, k->ssub_b[l][1] = s1, k->ssub_b[l][2] = s2;
        if (p == l - 1) {
            cm = m, c0 = s0, c1 = s1, c2 = s2;
        } else {
            k->msub_kg[p] += m;
            k->ssub_b[p][0] += s0, k->ssub_b[p][1] += s1, k->ssub_b[p][2] += s2;
            cm = c0 = c1 = c2 = 0.0;
        }
    }
    k->msub_kg[0] += cm;
    k->ssub_b[0][0] += c0, k->ssub_b[0][1] += c1, k->ssub_b[0][2] += c2;
    for (int i = 0; i < 3; ++i) {
        k->com_b_m[i] = k->ssub_b[0][i] / k->msub_kg[0];
    }
}
#undef WBC_ROT_COLS

void wbc_kin_vel(wbc_kin_t *k, const double w_base_b_rad_s[3], const double dq_rad_s[CB_N_JOINTS])
{
    /* w_l = w_p + a_j dq_j, v_l = v_p + w_p x (o_l - o_p). The parent of most links is the
     * previous link (the chains of a limb): its velocities are carried in registers instead
     * of being stored and loaded back (a store-to-load round trip per joint otherwise sets
     * the pace of this recursion). */
    double w0 = w_base_b_rad_s[0], w1 = w_base_b_rad_s[1], w2 = w_base_b_rad_s[2];
    double v0 = 0.0, v1 = 0.0, v2 = 0.0;
    k->w_b_rad_s[0][0] = w0, k->w_b_rad_s[0][1] = w1, k->w_b_rad_s[0][2] = w2;
    k->v_b_m_s[0][0] = v0, k->v_b_m_s[0][1] = v1, k->v_b_m_s[0][2] = v2;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        const int p = cb_joints[j].parent_link, l = j + 1;
        if (p != j) { /* a limb root: start from its parent's stored velocities */
            w0 = k->w_b_rad_s[p][0], w1 = k->w_b_rad_s[p][1], w2 = k->w_b_rad_s[p][2];
            v0 = k->v_b_m_s[p][0], v1 = k->v_b_m_s[p][1], v2 = k->v_b_m_s[p][2];
        }
        if (!is_zero3(cb_joints[j].origin_m)) { /* else the joint is at the parent's origin */
            const double d0 = k->o_b_m[l][0] - k->o_b_m[p][0], d1 = k->o_b_m[l][1] - k->o_b_m[p][1],
                         d2 = k->o_b_m[l][2] - k->o_b_m[p][2];
            v0 += w1 * d2 - w2 * d1;
            v1 += w2 * d0 - w0 * d2;
            v2 += w0 * d1 - w1 * d0;
        }
        const double dq = dq_rad_s[j];
        w0 += k->a_b[j][0] * dq;
        w1 += k->a_b[j][1] * dq;
        w2 += k->a_b[j][2] * dq;
        k->w_b_rad_s[l][0] = w0, k->w_b_rad_s[l][1] = w1, k->w_b_rad_s[l][2] = w2;
        k->v_b_m_s[l][0] = v0, k->v_b_m_s[l][1] = v1, k->v_b_m_s[l][2] = v2;
    }
}

/* the external definitions of the inline functions of wbc_kin.h (C11 6.7.4) */
extern inline void wbc_kin_point_b(const wbc_kin_t *k, int link, const double p_local_m[3],
                                   double p_b_m[3]);
extern inline void wbc_kin_point_vel_b(const wbc_kin_t *k, int link, const double p_b_m[3],
                                       double v_b_m_s[3]);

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
    cb_v3_cross(k->a_b[j], d, out);
}

void wbc_kin_com_jacobian(const wbc_kin_t *k, const double R_wb[9], double J[3 * WBC_NDOF])
{
    double c_w[3];
    cb_m3_mul_v(R_wb, k->com_b_m, c_w);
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
        cb_m3_mul_v(R_wb, cb, cw);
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
    cb_m3_mul_v(R_wb, r_b, r_w);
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
            cb_v3_cross(k->a_b[j], d, col_b);
        }
        if (com_relative) {
            double cc[3];
            com_col_b(k, j, cc);
            for (int i = 0; i < 3; ++i) {
                col_b[i] -= cc[i];
            }
        }
        cb_m3_mul_v(R_wb, col_b, col_w);
        for (int r = 0; r < 3; ++r) {
            J[r * WBC_NDOF + 3 + j] = col_w[r];
        }
    }
}

void wbc_kin_jtm(const wbc_kin_t *k, const double R_wb[9], int n, const int link[],
                 const double m_w_Nm[][3], int accumulate, double tau_out[WBC_NDOF])
{
    if (!accumulate) {
        memset(tau_out, 0, sizeof(double) * WBC_NDOF);
    }
    for (int i = 0; i < n; ++i) {
        double m_b[3];
        cb_m3t_mul_v(R_wb, m_w_Nm[i], m_b);
        tau_out[0] += m_w_Nm[i][0];
        tau_out[1] += m_w_Nm[i][1];
        tau_out[2] += m_w_Nm[i][2];
        for (int l = link[i]; l > 0; l = cb_joints[l - 1].parent_link) {
            tau_out[3 + l - 1] += cb_v3_dot(k->a_b[l - 1], m_b);
        }
    }
}

void wbc_kin_jtf(const wbc_kin_t *k, const double R_wb[9], int n, const int link[],
                 const double p_b_m[][3], const double f_w_N[][3], int com_relative, int accumulate,
                 double tau_out[WBC_NDOF])
{
    /* Per-link force F and moment N = sum p x f (about the base origin) of the points on it,
     * accumulated over subtrees; joint j then sees tau_j = a_j . (N - o_j x F), the moment of
     * its subtree's forces about its axis. The CoM-relative Jacobian (J_S = dr_S/dq - dr_C/dq)
     * subtracts a_j . ((s - m o_j) x f_tot) / M: that is the same moment of the forces
     * -m_l f_tot / M at every link's CoM, so they start the per-link sums (F_0 then sums to
     * 0 and N_0 to sum (p - c) x f). One pass from the leaves: a link's sums are complete when
     * it is reached (children have larger indices), its joint's torque is taken there and
     * the sums are handed to the parent. */
    double F[CB_N_LINKS][3], N[CB_N_LINKS][3];
    if (com_relative) {
        double ft_w[3] = {0.0, 0.0, 0.0}, ft[3];
        for (int i = 0; i < n; ++i) {
            ft_w[0] += f_w_N[i][0];
            ft_w[1] += f_w_N[i][1];
            ft_w[2] += f_w_N[i][2];
        }
        cb_m3t_mul_v(R_wb, ft_w, ft);
        const double Minv = 1.0 / k->msub_kg[0];
        const double g[3] = {ft[0] * Minv, ft[1] * Minv, ft[2] * Minv};
        for (int l = 0; l < CB_N_LINKS; ++l) {
            const double m = cb_links[l].mass_kg;
            const double f[3] = {-m * g[0], -m * g[1], -m * g[2]};
            double n_l[3];
            cb_v3_cross(k->c_b_m[l], f, n_l);
            F[l][0] = f[0], F[l][1] = f[1], F[l][2] = f[2];
            N[l][0] = n_l[0], N[l][1] = n_l[1], N[l][2] = n_l[2];
        }
    } else {
        memset(F, 0, sizeof F);
        memset(N, 0, sizeof N);
    }
    for (int i = 0; i < n; ++i) {
        double f_b[3], m[3];
        cb_m3t_mul_v(R_wb, f_w_N[i], f_b);
        cb_v3_cross(p_b_m[i], f_b, m);
        const int l = link[i];
        F[l][0] += f_b[0], F[l][1] += f_b[1], F[l][2] += f_b[2];
        N[l][0] += m[0], N[l][1] += m[1], N[l][2] += m[2];
    }
    /* the sums of a link whose parent is the next link down are carried in registers (the
     * chains of a limb), the others are added to the parent's row */
    double cF[3] = {0.0, 0.0, 0.0}, cN[3] = {0.0, 0.0, 0.0};
    for (int l = CB_N_LINKS - 1; l >= 1; --l) {
        const int j = l - 1, p = cb_joints[j].parent_link;
        const double Fl[3] = {F[l][0] + cF[0], F[l][1] + cF[1], F[l][2] + cF[2]};
        const double Nl[3] = {N[l][0] + cN[0], N[l][1] + cN[1], N[l][2] + cN[2]};
        double oxF[3];
        cb_v3_cross(k->o_b_m[l], Fl, oxF);
        const double mom[3] = {Nl[0] - oxF[0], Nl[1] - oxF[1], Nl[2] - oxF[2]};
        const double t = cb_v3_dot(k->a_b[j], mom);
        tau_out[3 + j] = accumulate ? tau_out[3 + j] + t : t;
        if (p == l - 1) {
            memcpy(cF, Fl, sizeof cF);
            memcpy(cN, Nl, sizeof cN);
        } else {
            F[p][0] += Fl[0], F[p][1] += Fl[1], F[p][2] += Fl[2];
            N[p][0] += Nl[0], N[p][1] += Nl[1], N[p][2] += Nl[2];
            cF[0] = cF[1] = cF[2] = cN[0] = cN[1] = cN[2] = 0.0;
        }
    }
    for (int c = 0; c < 3; ++c) { /* the base link: what link 1 carried */
        F[0][c] += cF[c];
        N[0][c] += cN[c];
    }
    /* base attitude rows: sum (p - c) x f (com_relative) or sum p x f, in the world frame */
    double mw[3];
    cb_m3_mul_v(R_wb, N[0], mw);
    for (int c = 0; c < 3; ++c) {
        tau_out[c] = accumulate ? tau_out[c] + mw[c] : mw[c];
    }
}

void wbc_kin_gravity_comp(const wbc_kin_t *k, const double R_wb[9], const double g_w_m_s2[3],
                          double tau_out[WBC_NDOF])
{
    double g_b[3];
    cb_m3t_mul_v(R_wb, g_w_m_s2, g_b);
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        int l = j + 1;
        double d[3], dxg[3];
        for (int c = 0; c < 3; ++c) {
            d[c] = k->ssub_b[l][c] - k->msub_kg[l] * k->o_b_m[l][c];
        }
        cb_v3_cross(d, g_b, dxg);
        tau_out[3 + j] -= cb_v3_dot(k->a_b[j], dxg); /* -(gravity torque of the subtree) */
    }
    double cxg[3], cw[3];
    double mc[3] = {k->ssub_b[0][0], k->ssub_b[0][1], k->ssub_b[0][2]};
    cb_v3_cross(mc, g_b, cxg);
    cb_m3_mul_v(R_wb, cxg, cw);
    for (int c = 0; c < 3; ++c) {
        tau_out[c] -= cw[c];
    }
}

/* ---- inertia (composite rigid bodies) ------------------------------------------------ */
/* Rotational inertia about the base origin of each link's subtree, base frame (symmetric,
 * stored full): R I_l R^T + m (|c|^2 1 - c c^T) per link, summed over subtrees. With the
 * subtree's mass k->msub_kg and first moment k->ssub_b it is the composite rigid body of
 * CRBA, all about one point in one frame, so no spatial transforms are needed. */
static void composite_inertia(const wbc_kin_t *k, double Io[][9])
{
    for (int l = 0; l < CB_N_LINKS; ++l) {
        const double *in = cb_links[l].inertia_kgm2; /* ixx iyy izz ixy ixz iyz */
        const double Il[9] = {in[0], in[3], in[4], in[3], in[1], in[5], in[4], in[5], in[2]};
        const double *R = k->R_b[l], *c = k->c_b_m[l];
        const double m = cb_links[l].mass_kg, cc = cb_v3_dot(c, c);
        double T[9];
        for (int r = 0; r < 3; ++r) { /* T = R Il */
            for (int s = 0; s < 3; ++s) {
                T[3 * r + s] =
                    R[3 * r] * Il[s] + R[3 * r + 1] * Il[3 + s] + R[3 * r + 2] * Il[6 + s];
            }
        }
        for (int r = 0; r < 3; ++r) { /* R Il R^T + point mass, upper triangle mirrored */
            for (int s = r; s < 3; ++s) {
                double v =
                    T[3 * r] * R[3 * s] + T[3 * r + 1] * R[3 * s + 1] + T[3 * r + 2] * R[3 * s + 2];
                v += m * ((r == s ? cc : 0.0) - c[r] * c[s]);
                Io[l][3 * r + s] = v;
                Io[l][3 * s + r] = v;
            }
        }
    }
    for (int l = CB_N_LINKS - 1; l >= 1; --l) {
        const int p = cb_joints[l - 1].parent_link;
        for (int i = 0; i < 9; ++i) {
            Io[p][i] += Io[l][i];
        }
    }
}

/* Momentum (about the base origin, base frame) of the composite body of joint j's subtree
 * moving with unit rate of joint j: motion S_j = (a, v), v = o x a the velocity of the point
 * at the base origin; L = Io a + s x v, P = m v - s x a. The CRBA entry of an ancestor dof
 * d with motion (a_d, v_d) is then H_jd = a_d . L + v_d . P. */
static void joint_momentum(const wbc_kin_t *k, const double Io[][9], int j, const double v[3],
                           double L[3], double P[3])
{
    const int l = j + 1;
    const double *a = k->a_b[j], *s = k->ssub_b[l];
    const double m = k->msub_kg[l];
    double Ia[3], sxv[3], sxa[3];
    cb_m3_mul_v(Io[l], a, Ia);
    cb_v3_cross(s, v, sxv);
    cb_v3_cross(s, a, sxa);
    for (int c = 0; c < 3; ++c) {
        L[c] = Ia[c] + sxv[c];
        P[c] = m * v[c] - sxa[c];
    }
}

void wbc_kin_inertia(const wbc_kin_t *k, const double R_wb[9], int com_locked,
                     double H[WBC_NDOF * WBC_NDOF], double work[WBC_KIN_INERTIA_WORK])
{
    /* composite inertias in the caller's work; H_b is built in place in the caller's H (no
     * 11 KB stack local: the WBC stack budget of the bare-metal images, docs/mcu.md) */
    double(*Io)[9] = (double(*)[9])work;
    composite_inertia(k, Io);
    double *Hb = H;
    memset(Hb, 0, sizeof(double) * WBC_NDOF * WBC_NDOF);
    /* base attitude dofs (unit base axes through the base origin, whole body): Io_0 */
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            Hb[r * WBC_NDOF + c] = Io[0][3 * r + c];
        }
    }
    /* CRBA: joint e against itself, its ancestor joints and the base attitude dofs */
    for (int e = 0; e < CB_N_JOINTS; ++e) {
        double v[3], L[3], P[3];
        cb_v3_cross(k->o_b_m[e + 1], k->a_b[e], v);
        joint_momentum(k, (const double(*)[9])Io, e, v, L, P);
        const int row = 3 + e;
        for (int d = e, l = e + 1; l > 0; l = cb_joints[l - 1].parent_link, d = l - 1) {
            double vd[3];
            cb_v3_cross(k->o_b_m[l], k->a_b[d], vd);
            const double h = cb_v3_dot(k->a_b[d], L) + cb_v3_dot(vd, P);
            Hb[row * WBC_NDOF + 3 + d] = h;
            Hb[(3 + d) * WBC_NDOF + row] = h;
        }
        for (int c = 0; c < 3; ++c) {
            Hb[row * WBC_NDOF + c] = L[c];
            Hb[c * WBC_NDOF + row] = L[c];
        }
    }
    if (com_locked) {
        /* I(q) = H - m Jc^T Jc, Jc = d r_C / d nu (base origin fixed), base frame */
        double(*Jc)[WBC_NDOF] = (double(*)[WBC_NDOF])(work + CB_N_LINKS * 9);
        for (int d = 0; d < 3; ++d) {
            double u[3] = {0, 0, 0}, col[3];
            u[d] = 1.0;
            cb_v3_cross(u, k->com_b_m, col);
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

void wbc_kin_jacobian_sum_b(const wbc_kin_t *k, int n, const int link[], const double p_b_m[][3],
                            const double w[], int com_relative, double JT[WBC_NDOF][3])
{
    /* sum_i w_i J_i: column of joint j = a_j x (S - W o_j) over the points below it (S = sum
     * w p, W = sum w), minus W_tot a_j x (s - m o_j) / M (the CoM column, com_relative);
     * accumulated from the leaves as in wbc_kin_jtf */
    double S[CB_N_LINKS][3], W[CB_N_LINKS];
    double wt = 0.0;
    memset(S, 0, sizeof S);
    memset(W, 0, sizeof W);
    for (int i = 0; i < n; ++i) {
        const int l = link[i];
        for (int c = 0; c < 3; ++c) {
            S[l][c] += w[i] * p_b_m[i][c];
        }
        W[l] += w[i];
        wt += w[i];
    }
    const double wc = com_relative ? wt / k->msub_kg[0] : 0.0;
    for (int l = CB_N_LINKS - 1; l >= 1; --l) {
        const int j = l - 1, p = cb_joints[j].parent_link;
        const double *o = k->o_b_m[l], *s = k->ssub_b[l];
        const double ml = k->msub_kg[l], Wl = W[l];
        double X[3];
        for (int c = 0; c < 3; ++c) {
            X[c] = S[l][c] - Wl * o[c] - wc * (s[c] - ml * o[c]);
            S[p][c] += S[l][c];
        }
        W[p] += Wl;
        cb_v3_cross(k->a_b[j], X, JT[3 + j]);
    }
    /* base attitude columns: e_d x (S - W_tot c) */
    double r[3];
    for (int c = 0; c < 3; ++c) {
        r[c] = S[0][c] - (com_relative ? wt * k->com_b_m[c] : 0.0);
    }
    JT[0][0] = 0.0, JT[0][1] = -r[2], JT[0][2] = r[1];
    JT[1][0] = r[2], JT[1][1] = 0.0, JT[1][2] = -r[0];
    JT[2][0] = -r[1], JT[2][1] = r[0], JT[2][2] = 0.0;
}

int wbc_kin_inv_inertia_3(const wbc_kin_t *k, const uint8_t joint_active[CB_N_JOINTS],
                          const double JT[WBC_NDOF][3], double G[9],
                          double work[WBC_KIN_INV_INERTIA_WORK])
{
    enum { NF = WBC_KIN_FB_NDOF };
    double(*Io)[9] = (double(*)[9])work;
    double *A = work + CB_N_LINKS * 9;                    /* A[i * NF + k], k an ancestor of i */
    double(*V)[3] = (double(*)[3])(A + NF * NF);          /* v = o x a of each joint dof */
    double(*Y)[3] = (double(*)[3])(A + NF * NF + 3 * NF); /* right-hand sides, then L^-T B */
    int lam[NF], jof[NF], dof_of_link[CB_N_LINKS];
    /* dof tree: 0..2 base translation (base-frame axes), 3..5 base attitude, then the active
     * joints in index order (parents first); lam = parent dof, an inactive joint's subtree
     * hangs from its nearest active ancestor */
    for (int i = 0; i < 6; ++i) {
        lam[i] = i - 1;
        jof[i] = -1;
    }
    dof_of_link[0] = 5;
    int m = 6;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        const int l = j + 1, p = cb_joints[j].parent_link;
        if (joint_active == NULL || joint_active[j]) {
            lam[m] = dof_of_link[p];
            jof[m] = j;
            dof_of_link[l] = m++;
        } else {
            dof_of_link[l] = dof_of_link[p];
        }
    }
    /* floating-base inertia over (v_base, omega_b, dq_active): CRBA entries of ancestor pairs
     * (the ones the factorization reads); the translation block m 1, the translation-attitude
     * block the momentum P = e_r x s of a base rotation, the attitude block Io_0 */
    composite_inertia(k, Io);
    const double M = k->msub_kg[0], *s0 = k->ssub_b[0];
    for (int t = 0; t < 3; ++t) {
        for (int u = 0; u <= t; ++u) {
            A[t * NF + u] = t == u ? M : 0.0;
        }
    }
    for (int r = 0; r < 3; ++r) {
        double e[3] = {0.0, 0.0, 0.0}, P[3];
        e[r] = 1.0;
        cb_v3_cross(e, s0, P);
        for (int t = 0; t < 3; ++t) {
            A[(3 + r) * NF + t] = P[t];
        }
        for (int u = 0; u <= r; ++u) {
            A[(3 + r) * NF + 3 + u] = Io[0][3 * r + u];
        }
    }
    for (int i = 6; i < m; ++i) {
        const int j = jof[i];
        double L[3], P[3];
        cb_v3_cross(k->o_b_m[j + 1], k->a_b[j], V[i]);
        joint_momentum(k, (const double(*)[9])Io, j, V[i], L, P);
        for (int d = i; d >= 6; d = lam[d]) { /* parents before children: V[d] is set */
            A[i * NF + d] = cb_v3_dot(k->a_b[jof[d]], L) + cb_v3_dot(V[d], P);
        }
        for (int c = 0; c < 3; ++c) {
            A[i * NF + c] = P[c];
            A[i * NF + 3 + c] = L[c];
        }
    }
    /* H = L^T L from the leaves (RBDA Table 6.3): no fill-in outside the ancestor pairs */
    for (int i = m - 1; i >= 0; --i) {
        double *Ai = A + i * NF;
        if (!(Ai[i] > 1e-12)) {
            return 0;
        }
        const double lii = sqrt(Ai[i]);
        Ai[i] = lii;
        for (int a = lam[i]; a >= 0; a = lam[a]) {
            Ai[a] /= lii;
        }
        for (int a = lam[i]; a >= 0; a = lam[a]) {
            const double la = Ai[a];
            double *Aa = A + a * NF;
            for (int b = a; b >= 0; b = lam[b]) {
                Aa[b] -= la * Ai[b];
            }
        }
    }
    /* B = [0; J^T] over the dofs; L^T Y = B from the leaves; G = B^T H^-1 B = Y^T Y */
    for (int i = 0; i < m; ++i) {
        const double *src = i < 3 ? NULL : i < 6 ? JT[i - 3] : JT[3 + jof[i]];
        for (int c = 0; c < 3; ++c) {
            Y[i][c] = src ? src[c] : 0.0;
        }
    }
    for (int i = m - 1; i >= 0; --i) {
        const double *Ai = A + i * NF;
        for (int c = 0; c < 3; ++c) {
            Y[i][c] /= Ai[i];
        }
        for (int a = lam[i]; a >= 0; a = lam[a]) {
            for (int c = 0; c < 3; ++c) {
                Y[a][c] -= Ai[a] * Y[i][c];
            }
        }
    }
    for (int r = 0; r < 3; ++r) {
        for (int c = r; c < 3; ++c) {
            double g = 0.0;
            for (int i = 0; i < m; ++i) {
                g += Y[i][r] * Y[i][c];
            }
            G[3 * r + c] = g;
            G[3 * c + r] = g;
        }
    }
    return 1;
}
