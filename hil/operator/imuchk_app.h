/**
 * @file imuchk_app.h
 * @brief HIL glue of the IMU cross-check (issue 21, firmware/wbc/wbc_imuchk.h) in the WBC
 *        image: reads the scenario's "imu_check" block into wbc_config_t.imuchk and, with
 *        "log": true, writes $CB_RUN_DIR/imuchk.csv every tick (t_s, fault, flat, the filtered
 *        rate residual x y z in rad/s; diagnostics, stdio-buffered like comest.csv).
 *
 *     "imu_check": {"enable": true, "rate_thr_deg_s": 2.86, "log": false}
 *
 * Absent: the firmware defaults (on, 0.05 rad/s = 2.86 deg/s). Format: docs/scenarios.md
 * "imu_check".
 */
#ifndef IMUCHK_APP_H
#define IMUCHK_APP_H

#include <stdint.h>

#include "cb_status.h"
#include "port/hil/cb_scenario.h"
#include "wbc/wbc.h"

/** CB_OK, or CB_ERR_ARG with err set and cfg untouched. */
cb_status_t imuchk_app_from_scenario(const cb_scenario_t *sc, wbc_imuchk_config_t *cfg, char *err,
                                     int err_len);

/** One WBC tick (after wbc_step): a CSV row when the log is on. */
void imuchk_app_log(int64_t t_us, const wbc_t *w, const wbc_output_t *out);

void imuchk_app_close(void);

#endif /* IMUCHK_APP_H */
