/**
 * @file cb_math3.h
 * @brief The project's one small 3-D math layer: vectors, 3x3 matrices (row-major double[9]),
 *        unit quaternions (w, x, y, z), rotations. Header-only, static inline, pure C11, no
 *        heap; used by the WBC (wbc_kin, wbc_est, wbc, posbal) and the emulator (hil/sim).
 *        The convex hull of the support is cb_hull.h.
 *
 * Every function computes into temporaries first, so an output may alias an input, and sums
 * in index order: code that spelled these products out gets the same bits from them.
 */
#ifndef CB_MATH3_H
#define CB_MATH3_H

#include <math.h>
#include <string.h>

/** out = a x b */
static inline void cb_v3_cross(const double a[3], const double b[3], double out[3])
{
    double x = a[1] * b[2] - a[2] * b[1];
    double y = a[2] * b[0] - a[0] * b[2];
    double z = a[0] * b[1] - a[1] * b[0];
    out[0] = x;
    out[1] = y;
    out[2] = z;
}

/** a . b */
static inline double cb_v3_dot(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/** |v| */
static inline double cb_v3_norm(const double v[3])
{
    return sqrt(cb_v3_dot(v, v));
}

/** out = R v */
static inline void cb_m3_mul_v(const double R[9], const double v[3], double out[3])
{
    double x = R[0] * v[0] + R[1] * v[1] + R[2] * v[2];
    double y = R[3] * v[0] + R[4] * v[1] + R[5] * v[2];
    double z = R[6] * v[0] + R[7] * v[1] + R[8] * v[2];
    out[0] = x;
    out[1] = y;
    out[2] = z;
}

/** out = R^T v */
static inline void cb_m3t_mul_v(const double R[9], const double v[3], double out[3])
{
    double x = R[0] * v[0] + R[3] * v[1] + R[6] * v[2];
    double y = R[1] * v[0] + R[4] * v[1] + R[7] * v[2];
    double z = R[2] * v[0] + R[5] * v[1] + R[8] * v[2];
    out[0] = x;
    out[1] = y;
    out[2] = z;
}

/** C = A B (C may be A or B) */
static inline void cb_m3_mul(const double A[9], const double B[9], double C[9])
{
    double T[9];
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            T[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
        }
    }
    memcpy(C, T, sizeof T);
}

/** R of a unit quaternion q = (w, x, y, z): v_outer = R v_inner. */
static inline void cb_quat_to_R(const double q[4], double R[9])
{
    const double w = q[0], x = q[1], y = q[2], z = q[3];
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

/** Rodrigues: R of the rotation by `angle` (rad) about the unit axis u. */
static inline void cb_rot_axis_angle(const double u[3], double angle, double R[9])
{
    const double c = cos(angle), s = sin(angle), v = 1.0 - c;
    R[0] = c + u[0] * u[0] * v;
    R[1] = u[0] * u[1] * v - u[2] * s;
    R[2] = u[0] * u[2] * v + u[1] * s;
    R[3] = u[1] * u[0] * v + u[2] * s;
    R[4] = c + u[1] * u[1] * v;
    R[5] = u[1] * u[2] * v - u[0] * s;
    R[6] = u[2] * u[0] * v - u[1] * s;
    R[7] = u[2] * u[1] * v + u[0] * s;
    R[8] = c + u[2] * u[2] * v;
}

/** C = A B^T (C may be A or B) */
static inline void cb_m3_mul_t(const double A[9], const double B[9], double C[9])
{
    double T[9];
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            T[3 * i + j] =
                A[3 * i] * B[3 * j] + A[3 * i + 1] * B[3 * j + 1] + A[3 * i + 2] * B[3 * j + 2];
        }
    }
    memcpy(C, T, sizeof T);
}

/** Log map of a rotation matrix: the rotation vector w = angle * axis, angle in [0, pi], with
 *  R = exp([w]x) (Rodrigues). angle = atan2(|v|, (tr R - 1) / 2) from the skew part v
 *  (v = sin(angle) axis) is well conditioned up to about 3 rad; beyond, the axis comes from
 *  the symmetric part (R + R^T) / 2 = cos(angle) I + (1 - cos(angle)) u u^T, its sign from v. */
static inline void cb_m3_log(const double R[9], double w[3])
{
    const double v[3] = {0.5 * (R[7] - R[5]), 0.5 * (R[2] - R[6]), 0.5 * (R[3] - R[1])};
    const double s = cb_v3_norm(v);
    double c = 0.5 * (R[0] + R[4] + R[8] - 1.0);
    c = c > 1.0 ? 1.0 : (c < -1.0 ? -1.0 : c);
    const double angle = atan2(s, c);
    if (angle < 3.0) {
        /* angle / sin(angle), its series below 1e-4 rad (relative error < 1e-17) */
        const double k = angle < 1e-4 ? 1.0 + angle * angle / 6.0 : angle / s;
        w[0] = k * v[0];
        w[1] = k * v[1];
        w[2] = k * v[2];
        return;
    }
    const double d[3] = {R[0], R[4], R[8]};
    const int i = d[0] >= d[1] && d[0] >= d[2] ? 0 : (d[1] >= d[2] ? 1 : 2);
    double u[3];
    const double ui = sqrt((d[i] - c) / (1.0 - c)); /* >= 1/sqrt(3) for the largest */
    for (int j = 0; j < 3; ++j) {
        u[j] = j == i ? ui : 0.5 * (R[3 * i + j] + R[3 * j + i]) / ((1.0 - c) * ui);
    }
    if (cb_v3_dot(u, v) < 0.0) {
        u[0] = -u[0], u[1] = -u[1], u[2] = -u[2];
    }
    w[0] = angle * u[0];
    w[1] = angle * u[1];
    w[2] = angle * u[2];
}

/** Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix R (v_outer = R v_inner), the
 *  inverse of cb_quat_to_R: Shepperd's method (the largest of w, x, y, z first, so no
 *  division by a small number). */
static inline void cb_R_to_quat(const double R[9], double q[4])
{
    const double tr = R[0] + R[4] + R[8];
    double w, x, y, z;
    if (tr >= R[0] && tr >= R[4] && tr >= R[8]) {
        const double r = sqrt(1.0 + tr), f = 0.5 / r;
        w = 0.5 * r, x = (R[7] - R[5]) * f, y = (R[2] - R[6]) * f, z = (R[3] - R[1]) * f;
    } else if (R[0] >= R[4] && R[0] >= R[8]) {
        const double r = sqrt(1.0 + R[0] - R[4] - R[8]), f = 0.5 / r;
        x = 0.5 * r, w = (R[7] - R[5]) * f, y = (R[1] + R[3]) * f, z = (R[2] + R[6]) * f;
    } else if (R[4] >= R[8]) {
        const double r = sqrt(1.0 + R[4] - R[0] - R[8]), f = 0.5 / r;
        y = 0.5 * r, w = (R[2] - R[6]) * f, x = (R[1] + R[3]) * f, z = (R[5] + R[7]) * f;
    } else {
        const double r = sqrt(1.0 + R[8] - R[0] - R[4]), f = 0.5 / r;
        z = 0.5 * r, w = (R[3] - R[1]) * f, x = (R[2] + R[6]) * f, y = (R[5] + R[7]) * f;
    }
    const double sgn = w < 0.0 ? -1.0 : 1.0;
    q[0] = sgn * w, q[1] = sgn * x, q[2] = sgn * y, q[3] = sgn * z;
}

#endif /* CB_MATH3_H */
