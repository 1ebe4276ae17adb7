/**
 * @file posbal_app.h
 * @brief HIL glue of the position-based baseline (issue 14) in the WBC image: selects it from
 *        the scenario ("controller": "position"), reads its gains ("posbal": {...}), feeds it
 *        the measured joint angles, the estimator's attitude and the SENSED foot F/T wrenches
 *        (the lockstep wiring's per-sole 6-axis sensor block), and fills the boards' position
 *        commands. The controller itself is firmware/wbc/posbal.h.
 */
#ifndef POSBAL_APP_H
#define POSBAL_APP_H

#include <stdint.h>

#include "can/cb_can_frames.h"
#include "cb_status.h"

/** Reads the scenario (NULL: compliant controller). CB_OK, or CB_ERR_ARG with err set. */
cb_status_t posbal_app_load(const char *scenario_path, char *err, int err_len);
/** 1 when the scenario selects the position-based balancer. */
int posbal_app_enabled(void);

/** One WBC tick. actuating: the mode machine actuates (GCOMP/BALANCE); balance: BALANCE.
 *  ft_force/ft_moment: sensed foot wrenches (foot frame, about the sole centre). */
void posbal_app_step(int actuating, int balance, int64_t t_us, const double q_rad[CB_N_JOINTS],
                     const double base_rpy_rad[3], const double com_target_xy_m[2],
                     const double ft_force_N[2][3], const double ft_moment_Nm[2][3]);

/** While actuating: the board command of joint j (position mode, no torque feed-forward).
 *  Returns 1 if it filled *slot, 0 if the compliant path should be used. */
int posbal_app_slot(int joint, cb_can_joint_cmd_t *slot);

#endif /* POSBAL_APP_H */
