/**
 * @file jctl_linkage.c
 * @brief Piecewise-cubic evaluation (Horner) of the generated linkage tables (paper §IV-A:
 *        "trigonometric functions ... approximated by up to third-order polynomials").
 */
#include "jctl_linkage.h"

/* Segment k and local coordinate t in [-1, 1]; outside the range the end segment extrapolates. */
static int seg_of(const cb_linkage_poly_t *lp, float q_rad, float *t)
{
    float u = (q_rad - lp->q_lo_rad) * lp->seg_per_rad;
    int k = (int)u; /* truncation toward zero; negative u is clamped below */
    if (u < 0.0f) {
        k = 0;
    }
    if (k > lp->n_seg - 1) {
        k = lp->n_seg - 1;
    }
    *t = 2.0f * (u - (float)k) - 1.0f;
    return k;
}

static float horner(const float c[4], float t)
{
    return c[0] + t * (c[1] + t * (c[2] + t * c[3]));
}

float jlink_rod_length_m(const cb_linkage_poly_t *lp, float q_rad)
{
    float t;
    int k = seg_of(lp, q_rad, &t);
    return horner(lp->len_m[k], t);
}

float jlink_moment_arm_m(const cb_linkage_poly_t *lp, float q_rad)
{
    float t;
    int k = seg_of(lp, q_rad, &t);
    return horner(lp->arm_m[k], t);
}

void jlink_eval(const cb_linkage_poly_t *lp, float q_rad, float *len_m, float *arm_m)
{
    float t;
    int k = seg_of(lp, q_rad, &t);
    *len_m = horner(lp->len_m[k], t);
    *arm_m = horner(lp->arm_m[k], t);
}

float jlink_sensor_gain(const cb_linkage_poly_t *lp, float q_rad)
{
    float t;
    int k = seg_of(lp, q_rad, &t);
    return horner(lp->sens_gain[k], t);
}

float jlink_sensor_inv(const cb_linkage_poly_t *lp, float q_rad)
{
    float t;
    int k = seg_of(lp, q_rad, &t);
    return horner(lp->sens_inv[k], t);
}

void jlink_eval_all(const cb_linkage_poly_t *lp, float q_rad, float *len_m, float *arm_m,
                    float *gain, float *inv)
{
    float t;
    int k = seg_of(lp, q_rad, &t);
    *len_m = horner(lp->len_m[k], t);
    *arm_m = horner(lp->arm_m[k], t);
    *gain = horner(lp->sens_gain[k], t);
    *inv = horner(lp->sens_inv[k], t);
}
