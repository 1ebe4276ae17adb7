/**
 * @file scenario_cfg.h
 * @brief Scenario file (hil/scenarios/NAME.json, docs/scenarios.md) -> emulator configuration.
 *        Host code (cJSON). Every error names the offending key; nothing is half-applied:
 *        the config is written only when the whole file is valid.
 */
#ifndef SCENARIO_CFG_H
#define SCENARIO_CFG_H

#include "port/hil/cb_scenario.h"
#include "cbsim.h"

typedef struct {
    char name[64];
    double duration_s;  /**< the run length actually used (full or short) */
    int record_divisor; /**< truth record every N physics ticks */
    /** "gains": CoM PD of (29) {kp_xy, kd_xy, kp_z, kd_z}; NaN = controller default */
    double com_gains[4];
    cbsim_config_t sim;
} scenario_cfg_t;

/** Parse `path`; `short_run` selects short_duration_s. On failure returns CB_ERR_ARG /
 *  CB_ERR_RANGE / CB_ERR_IO and writes a message into err. */
cb_status_t scenario_cfg_load(const char *path, int short_run, scenario_cfg_t *out, char *err,
                              int err_len);
/** The same from the scenario parsed once (cb_scenario.h), e.g. with its fault plan. */
cb_status_t scenario_cfg_from_scenario(const cb_scenario_t *sc, int short_run, scenario_cfg_t *out,
                                       char *err, int err_len);

/** Index of a link / joint by name, or -1. */
int scenario_link_index(const char *name);
int scenario_joint_index(const char *name);

#endif /* SCENARIO_CFG_H */
