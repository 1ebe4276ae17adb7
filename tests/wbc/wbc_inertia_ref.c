/* See wbc_inertia_ref.h: the former O(n^2) inertia and dense (9) solve, as references. */
#include "wbc_inertia_ref.h"

#include <math.h>
#include <string.h>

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

/* symmetric 3x3 stored full, row-major */
static void sym_add_point(double I[9], double m, const double c[3])
{
    double cc = cb_v3_dot(c, c);
    for (int r = 0; r < 3; ++r) {
        for (int s = 0; s < 3; ++s) {
            I[3 * r + s] += m * ((r == s ? cc : 0.0) - c[r] * c[s]);
        }
    }
}

void ref_kin_inertia(const wbc_kin_t *k, const double R_wb[9], int com_locked,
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
            cb_m3_mul_v(Io[Le], ud, Iu);
            cb_v3_cross(ud, od, uxo);
            cb_v3_cross(se, uxo, sxuo);
            for (int c = 0; c < 3; ++c) {
                d2[c] = se[c] - me * od[c];
            }
            cb_v3_cross(ud, d2, P);
            cb_v3_cross(oe, P, oexP);
            for (int c = 0; c < 3; ++c) {
                L[c] = Iu[c] - sxuo[c] - oexP[c];
            }
            double h = cb_v3_dot(ue, L);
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

/* Cholesky solve of the SPD system I X = B (m x m, 3 right-hand sides), in place. */
static int chol_solve3(int m, double *A, int lda, double (*B)[3])
{
    for (int j = 0; j < m; ++j) {
        double d = A[j * lda + j];
        for (int k = 0; k < j; ++k) {
            d -= A[j * lda + k] * A[j * lda + k];
        }
        if (!(d > 1e-12)) {
            return 0;
        }
        d = sqrt(d);
        A[j * lda + j] = d;
        for (int i = j + 1; i < m; ++i) {
            double s = A[i * lda + j];
            for (int k = 0; k < j; ++k) {
                s -= A[i * lda + k] * A[j * lda + k];
            }
            A[i * lda + j] = s / d;
        }
    }
    for (int c = 0; c < 3; ++c) {
        for (int i = 0; i < m; ++i) {
            double s = B[i][c];
            for (int k = 0; k < i; ++k) {
                s -= A[i * lda + k] * B[k][c];
            }
            B[i][c] = s / A[i * lda + i];
        }
        for (int i = m - 1; i >= 0; --i) {
            double s = B[i][c];
            for (int k = i + 1; k < m; ++k) {
                s -= A[k * lda + i] * B[k][c];
            }
            B[i][c] = s / A[i * lda + i];
        }
    }
    return 1;
}

int ref_inv_inertia_3(const wbc_kin_t *k, const double R_wb[9], int n, const int link[],
                      const double p_local[][3], const double w[], const uint8_t joint_active[],
                      double G[9])
{
    static double Ifull[WBC_NDOF * WBC_NDOF], I[WBC_NDOF * WBC_NDOF], Jc[3 * WBC_NDOF];
    static double JP[3][WBC_NDOF], X[WBC_NDOF][3];
    memset(JP, 0, sizeof JP);
    for (int i = 0; i < n; ++i) {
        wbc_kin_jacobian(k, R_wb, link[i], p_local[i], 1, Jc);
        for (int r = 0; r < 3; ++r) {
            for (int c = 0; c < WBC_NDOF; ++c) {
                JP[r][c] += w[i] * Jc[r * WBC_NDOF + c];
            }
        }
    }
    ref_kin_inertia(k, R_wb, 1, Ifull, I);
    int map[WBC_NDOF], m = 0;
    for (int d = 0; d < WBC_NDOF; ++d) {
        if (d < 3 || joint_active == NULL || joint_active[d - 3]) {
            map[m++] = d;
        }
    }
    for (int a = 0; a < m; ++a) {
        for (int b = 0; b < m; ++b) {
            I[a * m + b] = Ifull[map[a] * WBC_NDOF + map[b]];
        }
        for (int r = 0; r < 3; ++r) {
            X[a][r] = JP[r][map[a]];
        }
    }
    if (!chol_solve3(m, I, m, X)) {
        return 0;
    }
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            double s = 0.0;
            for (int a = 0; a < m; ++a) {
                s += JP[r][map[a]] * X[a][c];
            }
            G[3 * r + c] = s;
        }
    }
    return 1;
}
