/* Contact-force distribution (§II-C) and the supporting hull. See wbc_dist.h. */
#include "wbc_dist.h"

#include <math.h>
#include <string.h>

#define MAXR 5

/* max(a, b) for b not NaN: a NaN a gives b (as fmax), without a libm call */
static double maxd(double a, double b)
{
    return a > b ? a : b;
}

/* Solves G x = b (m x m, m <= MAXR) by Gaussian elimination with partial pivoting. */
static cb_status_t solve_small(int m, double G[MAXR][MAXR], double b[MAXR], double x[MAXR])
{
    double scale = 0.0;
    for (int i = 0; i < m; ++i) {
        scale = maxd(fabs(G[i][i]), scale);
    }
    if (!(scale > 0.0)) {
        return CB_ERR_SINGULAR;
    }
    for (int c = 0; c < m; ++c) {
        int p = c;
        for (int r = c + 1; r < m; ++r) {
            if (fabs(G[r][c]) > fabs(G[p][c])) {
                p = r;
            }
        }
        if (!(fabs(G[p][c]) > 1e-12 * scale)) {
            return CB_ERR_SINGULAR;
        }
        if (p != c) {
            for (int k = 0; k < m; ++k) {
                double t = G[c][k];
                G[c][k] = G[p][k];
                G[p][k] = t;
            }
            double t = b[c];
            b[c] = b[p];
            b[p] = t;
        }
        for (int r = c + 1; r < m; ++r) {
            double f = G[r][c] / G[c][c];
            for (int k = c; k < m; ++k) {
                G[r][k] -= f * G[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    for (int r = m - 1; r >= 0; --r) {
        double s = b[r];
        for (int k = r + 1; k < m; ++k) {
            s -= G[r][k] * x[k];
        }
        x[r] = s / G[r][r];
    }
    return CB_OK;
}

cb_status_t wbc_minnorm(int rows, int n, const double *A, const double *winv, const double *b,
                        double *f)
{
    double G[MAXR][MAXR], bb[MAXR], lam[MAXR];
    if (rows < 1 || rows > MAXR || n < 1) {
        return CB_ERR_ARG;
    }
    /* G = A W^-1 A^T (a product with winv_k = 1 is skipped: the same bits) */
    for (int i = 0; i < rows; ++i) {
        const double *Ai = A + i * n;
        for (int j = 0; j <= i; ++j) {
            const double *Aj = A + j * n;
            double s = 0.0;
            if (winv) {
                for (int k = 0; k < n; ++k) {
                    s += Ai[k] * Aj[k] * winv[k];
                }
            } else {
                for (int k = 0; k < n; ++k) {
                    s += Ai[k] * Aj[k];
                }
            }
            G[i][j] = G[j][i] = s;
        }
        bb[i] = b[i];
    }
    cb_status_t st = solve_small(rows, G, bb, lam);
    if (st != CB_OK) {
        memset(f, 0, (size_t)n * sizeof *f);
        return st;
    }
    for (int k = 0; k < n; ++k) {
        double s = 0.0;
        for (int i = 0; i < rows; ++i) {
            s += A[i * n + k] * lam[i];
        }
        f[k] = winv ? s * winv[k] : s;
    }
    return CB_OK;
}

cb_status_t wbc_dist_normal(int n, const double x[], const double y[], const double *winv,
                            double x_P, double y_P, double f_zP, double f_z[])
{
    double A[3 * CB_MAX_CONTACTS];
    if (n < 1 || n > CB_MAX_CONTACTS) {
        return CB_ERR_ARG;
    }
    for (int k = 0; k < n; ++k) { /* (21) A_z */
        A[k] = x[k];
        A[n + k] = y[k];
        A[2 * n + k] = 1.0;
    }
    double b[3] = {x_P * f_zP, y_P * f_zP, f_zP};
    return wbc_minnorm(3, n, A, winv, b, f_z); /* (22) */
}

cb_status_t wbc_dist_horizontal(int n, const double x[], const double y[], const double *winv,
                                double x_P, double y_P, double f_xP, double f_yP, double f_x[],
                                double f_y[])
{
    double A[2 * CB_MAX_CONTACTS];
    if (n < 1 || n > CB_MAX_CONTACTS) {
        return CB_ERR_ARG;
    }
    for (int k = 0; k < n; ++k) { /* (23) A_x */
        A[k] = x[k];
        A[n + k] = 1.0;
    }
    double bx[2] = {x_P * f_xP, f_xP};
    cb_status_t st = wbc_minnorm(2, n, A, winv, bx, f_x); /* (25) */
    for (int k = 0; k < n; ++k) {                         /* (24) A_y */
        A[k] = y[k];
    }
    double by[2] = {y_P * f_yP, f_yP};
    cb_status_t st2 = wbc_minnorm(2, n, A, winv, by, f_y); /* (26) */
    return st != CB_OK ? st : st2;
}

cb_status_t wbc_dist_yaw(int n, const double x[], const double y[], const double *winv, double x_P,
                         double y_P, double f_xP, double f_yP, double T_z, double f_x[],
                         double f_y[])
{
    double A[5 * 2 * CB_MAX_CONTACTS], w2[2 * CB_MAX_CONTACTS], f[2 * CB_MAX_CONTACTS];
    if (n < 1 || n > CB_MAX_CONTACTS) {
        return CB_ERR_ARG;
    }
    int m = 2 * n;
    memset(A, 0, sizeof(double) * 5 * (size_t)m);
    for (int k = 0; k < n; ++k) { /* (38): C = [A_x 0; 0 A_y; B], B from (37) */
        A[0 * m + k] = x[k];
        A[1 * m + k] = 1.0;
        A[2 * m + n + k] = y[k];
        A[3 * m + n + k] = 1.0;
        A[4 * m + k] = -y[k];
        A[4 * m + n + k] = x[k];
        if (winv) {
            w2[k] = w2[n + k] = winv[k];
        }
    }
    double b[5] = {x_P * f_xP, f_xP, y_P * f_yP, f_yP, T_z};
    cb_status_t st = wbc_minnorm(5, m, A, winv ? w2 : NULL, b, f); /* (39) */
    for (int k = 0; k < n; ++k) {
        f_x[k] = f[k];
        f_y[k] = f[n + k];
    }
    return st;
}

/* ---- unilateral normal distribution --------------------------------------------------- */
/* Dual of min 1/2 g^T W g, A_z g = c, g >= 0 (W = diag(1 / winv), winv NULL = identity):
 * phi(lam) = c^T lam - 1/2 sum_k winv_k max(0, a_k^T lam)^2, primal g = winv max(0, A^T lam). */
static double dual_obj(int n, const double x[], const double y[], const double *winv,
                       const double c[3], const double lam[3])
{
    double phi = c[0] * lam[0] + c[1] * lam[1] + c[2] * lam[2];
    for (int k = 0; k < n; ++k) {
        double g = x[k] * lam[0] + y[k] * lam[1] + lam[2];
        if (g > 0.0) {
            phi -= 0.5 * g * (winv ? winv[k] * g : g);
        }
    }
    return phi;
}

static void dual_residual(int n, const double x[], const double y[], const double *winv,
                          const double c[3], const double lam[3], double r[3])
{
    r[0] = c[0];
    r[1] = c[1];
    r[2] = c[2];
    for (int k = 0; k < n; ++k) {
        double g = x[k] * lam[0] + y[k] * lam[1] + lam[2];
        if (g > 0.0) {
            if (winv) {
                g *= winv[k];
            }
            r[0] -= x[k] * g;
            r[1] -= y[k] * g;
            r[2] -= g;
        }
    }
}

cb_status_t wbc_dist_normal_unilateral(int n, const double x[], const double y[], double x_P,
                                       double y_P, double f_zP, double f_z[], int *redistributed)
{
    return wbc_dist_normal_unilateral_w(n, x, y, NULL, x_P, y_P, f_zP, f_z, redistributed);
}

cb_status_t wbc_dist_normal_unilateral_w(int n, const double x[], const double y[],
                                         const double *winv, double x_P, double y_P, double f_zP,
                                         double f_z[], int *redistributed)
{
    if (redistributed) {
        *redistributed = 0;
    }
    if (n < 1 || n > CB_MAX_CONTACTS) {
        return CB_ERR_ARG;
    }
    double F = -f_zP; /* primal g = -f_z >= 0 with A_z g = c */
    if (!(F > 0.0)) {
        memset(f_z, 0, (size_t)n * sizeof *f_z);
        return CB_ERR_RANGE;
    }
    for (int k = 0; winv && k < n; ++k) {
        if (!(winv[k] >= 0.0) || !isfinite(winv[k])) {
            memset(f_z, 0, (size_t)n * sizeof *f_z);
            return CB_ERR_ARG;
        }
    }
    /* Coordinates centred at the desired CoP (a row operation on A_z: same solution, better
     * conditioned): then c = [0, 0, F]. */
    double xs[CB_MAX_CONTACTS], ys[CB_MAX_CONTACTS];
    for (int k = 0; k < n; ++k) {
        xs[k] = x[k] - x_P;
        ys[k] = y[k] - y_P;
    }
    x = xs;
    y = ys;
    double c[3] = {0.0, 0.0, F};
    double G[MAXR][MAXR], b[MAXR], lam[MAXR];
    double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0, sw = (double)n; /* A_z W^-1 A_z^T */
    if (winv) {
        sw = 0.0;
        for (int k = 0; k < n; ++k) {
            sx += winv[k] * x[k];
            sy += winv[k] * y[k];
            sxx += winv[k] * x[k] * x[k];
            syy += winv[k] * y[k] * y[k];
            sxy += winv[k] * x[k] * y[k];
            sw += winv[k];
        }
    } else {
        for (int k = 0; k < n; ++k) {
            sx += x[k];
            sy += y[k];
            sxx += x[k] * x[k];
            syy += y[k] * y[k];
            sxy += x[k] * y[k];
        }
    }
    double G0[3][3] = {{sxx, sxy, sx}, {sxy, syy, sy}, {sx, sy, sw}};
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            G[i][j] = G0[i][j];
        }
        b[i] = c[i];
    }
    if (solve_small(3, G, b, lam) != CB_OK) { /* (22) needs A_z A_z^T invertible */
        memset(f_z, 0, (size_t)n * sizeof *f_z);
        return CB_ERR_SINGULAR;
    }
    int pulling = 0;
    for (int k = 0; k < n; ++k) {
        if ((!winv || winv[k] > 0.0) && x[k] * lam[0] + y[k] * lam[1] + lam[2] < 0.0) {
            pulling = 1;
        }
    }
    if (pulling) {
        /* semismooth Newton on the dual gradient r(lam) = c - A max(0, A^T lam) */
        double xsc = 1.0 + sqrt(fmax(sxx, syy) / sw);
        double tol_goal = 1e-14 * F * xsc, tol_ok = 1e-10 * F * xsc;
        double reg = 1e-14 * (sxx + syy + sw);
        double r[3];
        dual_residual(n, x, y, winv, c, lam, r);
        double rn = fabs(r[0]) + fabs(r[1]) + fabs(r[2]);
        for (int it = 0; it < 60 && rn > tol_goal; ++it) {
            double H[3][3] = {{reg, 0, 0}, {0, reg, 0}, {0, 0, reg}};
            for (int k = 0; k < n; ++k) {
                double g = x[k] * lam[0] + y[k] * lam[1] + lam[2];
                if (g > 0.0) {
                    double a[3] = {x[k], y[k], 1.0}, wk = winv ? winv[k] : 1.0;
                    for (int i = 0; i < 3; ++i) {
                        for (int j = 0; j < 3; ++j) {
                            H[i][j] += wk * a[i] * a[j];
                        }
                    }
                }
            }
            double d[MAXR];
            for (int i = 0; i < 3; ++i) {
                for (int j = 0; j < 3; ++j) {
                    G[i][j] = H[i][j];
                }
                b[i] = r[i];
            }
            if (solve_small(3, G, b, d) != CB_OK) {
                d[0] = r[0]; /* no active contact: steepest ascent */
                d[1] = r[1];
                d[2] = r[2];
            }
            /* backtracking: accept when the dual objective rises or the residual falls */
            double phi0 = dual_obj(n, x, y, winv, c, lam);
            double slope = r[0] * d[0] + r[1] * d[1] + r[2] * d[2];
            double t = 1.0, ltry[3], rt[3], rtn = rn;
            int accepted = 0;
            for (int ls = 0; ls < 50; ++ls) {
                for (int i = 0; i < 3; ++i) {
                    ltry[i] = lam[i] + t * d[i];
                }
                dual_residual(n, x, y, winv, c, ltry, rt);
                rtn = fabs(rt[0]) + fabs(rt[1]) + fabs(rt[2]);
                if (rtn < rn || dual_obj(n, x, y, winv, c, ltry) >= phi0 + 1e-4 * t * slope) {
                    accepted = 1;
                    break;
                }
                t *= 0.5;
            }
            if (!accepted) {
                break; /* stalled at rounding level */
            }
            memcpy(lam, ltry, sizeof ltry);
            memcpy(r, rt, sizeof rt);
            rn = rtn;
        }
        if (!(rn <= tol_ok)) {
            memset(f_z, 0, (size_t)n * sizeof *f_z);
            return CB_ERR_SINGULAR;
        }
        if (redistributed) {
            *redistributed = 1;
        }
    }
    for (int k = 0; k < n; ++k) {
        double g = x[k] * lam[0] + y[k] * lam[1] + lam[2];
        f_z[k] = pulling ? -maxd(g, 0.0) : -g;
        if (winv) {
            f_z[k] *= winv[k];
        }
    }
    return CB_OK;
}
