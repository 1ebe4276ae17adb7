/**
 * @file jctl_linkage.h
 * @brief Polynomial linkage kinematics of the joint image (paper §IV-A): rod length L(q),
 *        moment arm r(q) = dL/dq and the force-sensor maps of L2 (g) and L3 (h) as piecewise cubics
 * (<= CB_LINKAGE_MAX_SEG segments, each third order) from the generated tables
 * build/gen/cb_linkage_poly.{h,c} (tools/linkage/fit_linkage.py). Single precision, no state, no
 * I/O.
 */
#ifndef JCTL_LINKAGE_H
#define JCTL_LINKAGE_H

#include "cb_linkage_poly.h"

/** Rod length L(q) (m) of the linkage `lp` at joint angle q (rad). */
float jlink_rod_length_m(const cb_linkage_poly_t *lp, float q_rad);
/** Moment arm r(q) = dL/dq (m/rad): joint torque = r * rod force. */
float jlink_moment_arm_m(const cb_linkage_poly_t *lp, float q_rad);
/** Both at once (one segment lookup). */
void jlink_eval(const cb_linkage_poly_t *lp, float q_rad, float *len_m, float *arm_m);
/** L2 force-sensor gain g(q) = F_sensor / F_rod (1 for an in-line rod load cell). */
float jlink_sensor_gain(const cb_linkage_poly_t *lp, float q_rad);
/** L3 h(q) = F_rod / F_sensor (its own cubic, ~1 / g). */
float jlink_sensor_inv(const cb_linkage_poly_t *lp, float q_rad);
/** L, r, g, h at once (one segment lookup). */
void jlink_eval_all(const cb_linkage_poly_t *lp, float q_rad, float *len_m, float *arm_m,
                    float *gain, float *inv);

#endif /* JCTL_LINKAGE_H */
