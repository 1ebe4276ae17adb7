/**
 * @file posbal_app.h
 * @brief HIL glue of the position-based baseline (issue 14) in the WBC image: selects it from
 *        the scenario ("controller": "position"), reads its gains ("posbal": {...}), feeds it
 *        the measured joint angles, the estimator's attitude and the SENSED foot F/T wrenches
 *        (the lockstep wiring's per-sole 6-axis sensor block) through the WBC board, which runs
 *        it and fills the boards' position commands. The controller itself is
 *        firmware/wbc/posbal.h.
 */
#ifndef POSBAL_APP_H
#define POSBAL_APP_H

#include <stdint.h>

#include "cb_status.h"
#include "port/hil/cb_scenario.h"
#include "wbc/posbal.h"
#include "wbc_board/wbc_board.h"

/** The scenario's "controller" and "posbal" sections (no scenario: compliant controller): *enabled
 * = 1 when it selects the position-based balancer, *cfg its gains (defaults where not given;
 * posbal_init, in the WBC board, checks them). Opens DIR/posbal.csv ($CB_RUN_DIR) for the
 * diagnostics log. CB_OK, or CB_ERR_ARG / CB_ERR_IO with err set. */
cb_status_t posbal_app_from_scenario(const cb_scenario_t *sc, int *enabled, posbal_config_t *cfg,
                                     char *err, int err_len);

/** After wbc_board_actuate: one line of DIR/posbal.csv every 10 ticks the baseline ran. */
void posbal_app_log(const wbc_board_t *b, int64_t t_us);

#endif /* POSBAL_APP_H */
