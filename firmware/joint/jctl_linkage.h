/**
 * @file jctl_linkage.h
 * @brief Polynomial linkage kinematics of the joint image (paper §IV-A): rod length L(q) and
 *        moment arm r(q) = dL/dq as piecewise cubics (<= CB_LINKAGE_MAX_SEG segments, each
 *        third order) from the generated tables build/gen/cb_linkage_poly.{h,c}
 *        (tools/linkage/fit_linkage.py). Single precision, no state, no I/O.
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

#endif /* JCTL_LINKAGE_H */
