/**
 * @file wbc_dist.h
 * @brief Contact-force distribution (paper §II-C, (19)-(27), footnote 2, (36)-(39)) and the
 *        supporting convex hull used to clamp the desired CoP ((31)-(32)).
 *
 * Conventions: positions are world-frame x, y of contact points relative to the CoM (any
 * common origin gives the same result: the rows of A span the same space). Forces are the
 * GAF sense of the paper (what the robot applies to the ground: pushing is f_z < 0).
 * Pure functions, no heap, sizes bounded by CB_MAX_CONTACTS.
 */
#ifndef WBC_DIST_H
#define WBC_DIST_H

#include "cb_config.h"
#include "cb_status.h"
#include "math/cb_hull.h"

/**
 * Weighted minimum-norm solution of A f = b, f = W^-1 A^T (A W^-1 A^T)^-1 b (footnote 2;
 * W = I gives A# = A^T (A A^T)^-1 of (22)). A is rows x n (rows <= 5), row-major, winv the
 * diagonal of W^-1 (NULL = identity). Returns CB_ERR_SINGULAR if A W^-1 A^T is singular
 * (relative pivot below 1e-12); f is then zeroed.
 */
cb_status_t wbc_minnorm(int rows, int n, const double *A, const double *winv, const double *b,
                        double *f);

/** (22): normal forces for GAF f_zP (< 0 pushes) with CoP (x_P, y_P). f_z[n]. */
cb_status_t wbc_dist_normal(int n, const double x[], const double y[], const double *winv,
                            double x_P, double y_P, double f_zP, double f_z[]);

/** (25)-(26): horizontal forces for GAF f_xP, f_yP at CoP (x_P, y_P). */
cb_status_t wbc_dist_horizontal(int n, const double x[], const double y[], const double *winv,
                                double x_P, double y_P, double f_xP, double f_yP, double f_x[],
                                double f_y[]);

/** (38)-(39): horizontal forces that also produce the yaw moment T_z about the CoM
 *  (applied sense, T_z = sum x f_y - y f_x), with the matrix C = [A_x; A_y; B]. */
cb_status_t wbc_dist_yaw(int n, const double x[], const double y[], const double *winv, double x_P,
                         double y_P, double f_xP, double f_yP, double T_z, double f_x[],
                         double f_y[]);

/**
 * Unilateral normal distribution ("no pulling contacts"): the f_z of minimum norm with
 * A_z f_z = [x_P; y_P; 1] f_zP and every f_z <= 0, for f_zP < 0 and a CoP inside the hull.
 * Solved exactly by a semismooth Newton method on the 3-D dual (max(0, A^T lambda) is the
 * primal), starting at the unconstrained (22) solution, so when (22) already pushes
 * everywhere the result is (22). Sets *redistributed = 1 if (22) had a pulling contact.
 * Returns CB_ERR_SINGULAR if the problem is infeasible or degenerate (result zeroed).
 */
cb_status_t wbc_dist_normal_unilateral(int n, const double x[], const double y[], double x_P,
                                       double y_P, double f_zP, double f_z[], int *redistributed);

/**
 * The same with the weight of footnote 2: minimises f_z^T W f_z (W = diag(1 / winv)), so the
 * unconstrained solution is (22) with A_z# = W^-1 A_z^T (A_z W^-1 A_z^T)^-1 (= wbc_dist_normal
 * with winv) and the unilateral one its exact f_z <= 0 counterpart. A larger weight W_k
 * (smaller winv_k) takes load off contact k; winv_k = 0 unloads it completely. winv NULL is
 * wbc_dist_normal_unilateral (bitwise). CB_ERR_ARG if a winv_k is negative or not finite.
 */
cb_status_t wbc_dist_normal_unilateral_w(int n, const double x[], const double y[],
                                         const double *winv, double x_P, double y_P, double f_zP,
                                         double f_z[], int *redistributed);

#endif /* WBC_DIST_H */
