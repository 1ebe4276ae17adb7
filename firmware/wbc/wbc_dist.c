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

/* ---- convex hull ------------------------------------------------------------------------ */
static double cross3(double ox, double oy, double ax, double ay, double bx, double by)
{
    return (ax - ox) * (by - oy) - (ay - oy) * (bx - ox);
}

void wbc_hull_build(wbc_hull_t *h, int n, const double x[], const double y[])
{
    double px[CB_MAX_CONTACTS] = {0.0}, py[CB_MAX_CONTACTS] = {0.0}; /* zeroed for cppcheck */
    if (n > CB_MAX_CONTACTS) {
        n = CB_MAX_CONTACTS;
    }
    h->n = 0;
    h->area_m2 = 0.0;
    if (n <= 0) {
        return;
    }
    for (int i = 0; i < n; ++i) { /* insertion sort by (x, y) */
        int j = i;
        while (j > 0 && (px[j - 1] > x[i] || (px[j - 1] == x[i] && py[j - 1] > y[i]))) {
            px[j] = px[j - 1];
            py[j] = py[j - 1];
            --j;
        }
        px[j] = x[i];
        py[j] = y[i];
    }
    /* drop exact duplicates */
    int m = 0;
    for (int i = 0; i < n; ++i) {
        if (m > 0 && fabs(px[i] - px[m - 1]) < 1e-12 && fabs(py[i] - py[m - 1]) < 1e-12) {
            continue;
        }
        px[m] = px[i];
        py[m] = py[i];
        ++m;
    }
    if (m <= 2) {
        for (int i = 0; i < m; ++i) {
            h->x[i] = px[i];
            h->y[i] = py[i];
        }
        h->n = m;
        return;
    }
    double hx[2 * CB_MAX_CONTACTS], hy[2 * CB_MAX_CONTACTS];
    int k = 0;
    const double eps = 1e-14;
    for (int i = 0; i < m; ++i) { /* lower chain */
        while (k >= 2 && cross3(hx[k - 2], hy[k - 2], hx[k - 1], hy[k - 1], px[i], py[i]) <= eps) {
            --k;
        }
        hx[k] = px[i];
        hy[k] = py[i];
        ++k;
    }
    for (int i = m - 2, t = k + 1; i >= 0; --i) { /* upper chain */
        while (k >= t && cross3(hx[k - 2], hy[k - 2], hx[k - 1], hy[k - 1], px[i], py[i]) <= eps) {
            --k;
        }
        hx[k] = px[i];
        hy[k] = py[i];
        ++k;
    }
    k -= 1;      /* last point repeats the first */
    if (k < 2) { /* all collinear: keep the two extremes */
        h->x[0] = px[0];
        h->y[0] = py[0];
        h->x[1] = px[m - 1];
        h->y[1] = py[m - 1];
        h->n = 2;
        return;
    }
    for (int i = 0; i < k; ++i) {
        h->x[i] = hx[i];
        h->y[i] = hy[i];
    }
    h->n = k;
    double a = 0.0;
    for (int i = 0; i < k; ++i) {
        int j = (i + 1) % k;
        a += h->x[i] * h->y[j] - h->x[j] * h->y[i];
    }
    h->area_m2 = 0.5 * a;
}

static void closest_on_segment(double ax, double ay, double bx, double by, double px, double py,
                               double *qx, double *qy)
{
    double dx = bx - ax, dy = by - ay;
    double l2 = dx * dx + dy * dy;
    double t = l2 > 0.0 ? ((px - ax) * dx + (py - ay) * dy) / l2 : 0.0;
    t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
    *qx = ax + t * dx;
    *qy = ay + t * dy;
}

/* closest point of a convex CCW polygon (nv >= 3) to p; returns 1 if p was outside */
static int clamp_poly(int nv, const double vx[], const double vy[], double tol, double *x,
                      double *y)
{
    int inside = 1;
    for (int i = 0; i < nv; ++i) {
        int j = (i + 1) % nv;
        if (cross3(vx[i], vy[i], vx[j], vy[j], *x, *y) < -tol) {
            inside = 0;
            break;
        }
    }
    if (inside) {
        return 0;
    }
    double bx = 0, by = 0, bd = INFINITY;
    for (int i = 0; i < nv; ++i) {
        int j = (i + 1) % nv;
        double qx, qy;
        closest_on_segment(vx[i], vy[i], vx[j], vy[j], *x, *y, &qx, &qy);
        double d = (qx - *x) * (qx - *x) + (qy - *y) * (qy - *y);
        if (d < bd) {
            bd = d;
            bx = qx;
            by = qy;
        }
    }
    *x = bx;
    *y = by;
    return 1;
}

int wbc_hull_contains(const wbc_hull_t *h, double x, double y, double tol_m)
{
    if (h->n == 0) {
        return 0;
    }
    if (h->n < 3) {
        double qx, qy;
        int j = h->n - 1;
        closest_on_segment(h->x[0], h->y[0], h->x[j], h->y[j], x, y, &qx, &qy);
        return hypot(qx - x, qy - y) <= tol_m;
    }
    for (int i = 0; i < h->n; ++i) {
        int j = (i + 1) % h->n;
        double ex = h->x[j] - h->x[i], ey = h->y[j] - h->y[i];
        double len = hypot(ex, ey);
        if (cross3(h->x[i], h->y[i], h->x[j], h->y[j], x, y) / len < -tol_m) {
            return 0;
        }
    }
    return 1;
}

int wbc_hull_clamp(const wbc_hull_t *h, double margin_m, double *x, double *y)
{
    if (h->n == 0) {
        return 0;
    }
    if (h->n < 3) {
        double qx, qy;
        int j = h->n - 1;
        closest_on_segment(h->x[0], h->y[0], h->x[j], h->y[j], *x, *y, &qx, &qy);
        int moved = (qx != *x || qy != *y);
        *x = qx;
        *y = qy;
        return moved;
    }
    if (margin_m > 0.0) {
        /* fast exit: already at least margin_m inside every edge */
        int inside = 1;
        for (int e = 0; e < h->n && inside; ++e) {
            int f = (e + 1) % h->n;
            double ex = h->x[f] - h->x[e], ey = h->y[f] - h->y[e];
            inside = cross3(h->x[e], h->y[e], h->x[f], h->y[f], *x, *y) >=
                     margin_m * sqrt(ex * ex + ey * ey); /* hypot within an ulp, inline */
        }
        if (inside) {
            return 0;
        }
        /* shrink: clip the hull by each edge's half-plane moved inward (Sutherland-Hodgman) */
        double ax[4 * CB_MAX_CONTACTS], ay[4 * CB_MAX_CONTACTS];
        double bx[4 * CB_MAX_CONTACTS], by[4 * CB_MAX_CONTACTS];
        int na = h->n;
        for (int i = 0; i < na; ++i) {
            ax[i] = h->x[i];
            ay[i] = h->y[i];
        }
        for (int e = 0; e < h->n && na > 0; ++e) {
            int f = (e + 1) % h->n;
            double ex = h->x[f] - h->x[e], ey = h->y[f] - h->y[e];
            double len = hypot(ex, ey);
            double nx = -ey / len, ny = ex / len; /* inward normal of a CCW edge */
            double c0 = nx * h->x[e] + ny * h->y[e] + margin_m;
            int nb = 0;
            for (int i = 0; i < na; ++i) {
                int j = (i + 1) % na;
                double di = nx * ax[i] + ny * ay[i] - c0;
                double dj = nx * ax[j] + ny * ay[j] - c0;
                if (di >= 0.0) {
                    bx[nb] = ax[i];
                    by[nb] = ay[i];
                    ++nb;
                }
                if ((di >= 0.0) != (dj >= 0.0) && nb < 4 * CB_MAX_CONTACTS) {
                    double t = di / (di - dj);
                    bx[nb] = ax[i] + t * (ax[j] - ax[i]);
                    by[nb] = ay[i] + t * (ay[j] - ay[i]);
                    ++nb;
                }
            }
            na = nb < 2 * CB_MAX_CONTACTS ? nb : 2 * CB_MAX_CONTACTS;
            for (int i = 0; i < na; ++i) {
                ax[i] = bx[i];
                ay[i] = by[i];
            }
        }
        if (na >= 3) {
            return clamp_poly(na, ax, ay, 0.0, x, y);
        }
    }
    return clamp_poly(h->n, h->x, h->y, 0.0, x, y);
}
