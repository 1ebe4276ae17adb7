/* The support hull (cb_hull.h), moved here from firmware/wbc/wbc_dist.c unchanged. */
#include "math/cb_hull.h"

#include <math.h>
#include <string.h>

/* ---- convex hull ------------------------------------------------------------------------ */
static double cross3(double ox, double oy, double ax, double ay, double bx, double by)
{
    return (ax - ox) * (by - oy) - (ay - oy) * (bx - ox);
}

void cb_hull_build(cb_hull_t *h, int n, const double x[], const double y[])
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

int cb_hull_contains(const cb_hull_t *h, double x, double y, double tol_m)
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

int cb_hull_clamp(const cb_hull_t *h, double margin_m, double *x, double *y)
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
