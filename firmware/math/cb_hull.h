/**
 * @file cb_hull.h
 * @brief The one convex hull of the project (the support polygon): built by the WBC for the
 *        CoP-constrained balancer (29)-(32) and by the command layer for its CoM-target check
 *        (cmd_sm). Pure C11, no heap. Part of the 3-D math layer (cb_math3.h).
 */
#ifndef CB_HULL_H
#define CB_HULL_H

#include "cb_config.h"

/** Convex hull of n <= CB_MAX_CONTACTS points (x, y), counter-clockwise, collinear points
 *  dropped. */
typedef struct {
    int n;
    double x[CB_MAX_CONTACTS], y[CB_MAX_CONTACTS];
    double area_m2;
} cb_hull_t;

/** Builds the hull (Andrew's monotone chain). */
void cb_hull_build(cb_hull_t *h, int n, const double x[], const double y[]);

/**
 * Clamps (x, y) into the hull shrunk by margin_m (edges moved inward; if the shrunk polygon
 * is empty the hull itself is used). Returns 1 if the point moved. Hulls with n < 3 clamp to
 * the segment / point.
 */
int cb_hull_clamp(const cb_hull_t *h, double margin_m, double *x, double *y);

/** 1 if (x, y) is inside the hull (boundary within tol_m counts as inside). */
int cb_hull_contains(const cb_hull_t *h, double x, double y, double tol_m);

#endif /* CB_HULL_H */
