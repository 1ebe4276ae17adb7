/**
 * @file comest_app.h
 * @brief HIL glue of the CoM / mass estimator (issue 26, firmware/wbc/wbc_comest.h) in the WBC
 *        image: reads the scenario's "com_estimator" block into wbc_config_t.comest and logs
 *        the estimate to $CB_RUN_DIR/comest.csv at 100 Hz (diagnostics, stdio-buffered, like
 *        posbal.csv). Format: docs/scenarios.md "com_estimator".
 */
#ifndef COMEST_APP_H
#define COMEST_APP_H

#include <stdint.h>

#include "cb_status.h"
#include "port/hil/cb_scenario.h"
#include "wbc/wbc.h"

/** Reads "com_estimator" from the parsed scenario (none or absent: cfg untouched, estimator
 *  off). CB_OK, or CB_ERR_ARG with err set and cfg untouched. */
cb_status_t comest_app_from_scenario(const cb_scenario_t *sc, wbc_comest_config_t *cfg, char *err,
                                     int err_len);

/** One WBC tick (after wbc_step): a CSV row every 10 ticks while the estimator is on. */
void comest_app_log(int64_t t_us, const wbc_t *w, const wbc_output_t *out);

/** Flushes and closes the log. */
void comest_app_close(void);

#endif /* COMEST_APP_H */
