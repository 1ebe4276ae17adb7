/**
 * @file cb_scenario.h
 * @brief The scenario file (hil/scenarios/NAME.json, docs/scenarios.md), read and parsed once per
 *        process. Every consumer takes its typed section from the one parsed document: the
 *        fault plan (cb_fault_plan_from_scenario: "seed", "faults"), the scripted operator
 *        (op_script_from_scenario: "commands", "trajectories", "gains", "wbc_flags",
 *        "normal_weights", ...), the operator faults (op_faults_init on that fault plan), the
 *        position-based baseline (posbal_app_from_scenario: "controller", "posbal") and the
 *        emulator (scenario_cfg_from_scenario: mount, pushes, ground, ...).
 *
 * HIL port code (cJSON allocates inside itself, once at start; never on the control path).
 * A NULL path is "no scenario": every section absent, every consumer at its defaults.
 */
#ifndef CB_SCENARIO_H
#define CB_SCENARIO_H

#include "cb_status.h"

struct cJSON;

/** Largest scenario file (bytes). */
#define CB_SCENARIO_MAX_BYTES ((1 << 18) - 1)

typedef struct {
    struct cJSON *root; /**< the document (a JSON object), NULL: no scenario */
    const char *path;   /**< as given (for messages), NULL: no scenario */
} cb_scenario_t;

/** Reads and parses `path` (NULL: no scenario). CB_OK; CB_ERR_IO (unreadable), CB_ERR_RANGE
 *  (larger than CB_SCENARIO_MAX_BYTES), CB_ERR_ARG (not a JSON object), with err set. */
cb_status_t cb_scenario_open(cb_scenario_t *s, const char *path, char *err, int err_len);

/** The same from text in memory (fuzzers, tests); path names it in messages. */
cb_status_t cb_scenario_from_text(cb_scenario_t *s, const char *text, const char *path, char *err,
                                  int err_len);

/** Frees the document (a closed or never opened one too). */
void cb_scenario_close(cb_scenario_t *s);

/** Member `key` of the document, NULL if absent (or no scenario). */
const struct cJSON *cb_scenario_get(const cb_scenario_t *s, const char *key);

#endif /* CB_SCENARIO_H */
