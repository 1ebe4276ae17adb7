/**
 * @file operator_faults.h
 * @brief The operator side of CB_CMD inside the WBC image for scenario runs (issue 11):
 *        signing of the scripted commands with the run's key, and the operator faults of the
 *        scenario's `faults` list (cb_fault_plan.h, layer OPERATOR) injected at their scripted
 *        times. Every command made here goes through cmd_auth_check + cmd_sm_handle exactly
 *        like one received on LCM; only its source differs. Host port code, static allocation.
 *
 * Faults (docs/faults.md "Who may command the robot"):
 *  - cmd_flood (rate_hz): commands at rate_hz from t_s for dur_s; each one is, by a
 *    deterministic draw, either a validly signed harmless command (KEEP + SET_DAMPING with the
 *    current damping, which the controller does not use) or one with a forged signature (the
 *    costly case for the robot: a full HMAC, then a rejection). Beyond CMD_AUTH_MAX_PER_TICK
 *    per tick they are shed and counted (never even signed, as a network flood costs the robot
 *    nothing it does not read).
 *  - cmd_stale (age_ms): at 10 Hz, a validly signed harmless command stamped age_ms in the
 *    past (rejected CMD_AUTH_STALE if age_ms > 500 ms, accepted otherwise).
 *  - cmd_replay: at 10 Hz, the last accepted signed command sent again, verbatim (rejected
 *    CMD_AUTH_REPLAY).
 *  - cmd_range_edge: once at t_s, for every setpoint group the current mode accepts (gains,
 *    damping; in BALANCE also the CoM height and the tasks): one command with every field of
 *    the group at its upper limit of cmd_limits_t, one at its lower limit (both must be
 *    accepted), then for each element of those one command with that element one ulp beyond
 *    the limit (must be rejected whole, CMD_REJ_RANGE); finally the setpoints before the probe
 *    are restored, in the same tick, so the controller never runs with an edge value.
 *    Outcomes that differ from these expectations are counted (edge_mismatch) and printed.
 */
#ifndef OPERATOR_FAULTS_H
#define OPERATOR_FAULTS_H

#include <stdint.h>

#include "command/cmd_auth.h"
#include "command/cmd_sm.h"
#include "port/hil/cb_fault_plan.h"
#include "wbc/wbc.h"

/** Probe commands of one cmd_range_edge fault (at-limit, one-ulp-beyond, restore). */
#define OPF_MAX_PROBES 400

typedef struct {
    cb_fault_plan_t plan;
    int n_ops;          /**< operator faults in the plan */
    cmd_hmac_key_t key; /**< the operator's (= the run's) key */
    int have_key;
    int64_t next_us[CB_FAULT_MAX]; /**< stale/replay: next injection */
    uint64_t n_sent[CB_FAULT_MAX]; /**< flood: commands due so far (sent or shed) */
    int edge_done[CB_FAULT_MAX];
    cb_command_t last_ok; /**< last accepted signed command (for cmd_replay) */
    int have_last;
    /* range-edge probe in progress: queued commands and the expected outcome of each */
    cb_command_t probe[OPF_MAX_PROBES];
    int8_t probe_expect[OPF_MAX_PROBES]; /**< 1 accept (then restore), 0 reject CMD_REJ_RANGE */
    int8_t probe_field[OPF_MAX_PROBES];  /**< cmd_field_t the rejection must name */
    int n_probe, next_probe;
    cb_command_t restore; /**< setpoints before an at-limit probe, handed out right after it */
    int have_restore;
    int32_t pending_seq; /**< seq of the probe just handed out */
    int pending;         /**< 1 while its outcome is not yet observed */
    int8_t pending_expect, pending_field;
    /* counters (exit line, timing.json "commands") */
    uint32_t injected[CB_FAULT_N_KINDS];
    uint32_t edge_probes, edge_mismatch;
} op_faults_t;

/** Read the scenario's fault plan (NULL: none) and keep the operator faults. key NULL: the
 *  injected commands go out unsigned. CB_ERR_* with a message in err. */
cb_status_t op_faults_load(op_faults_t *f, const char *scenario, const uint8_t *key, char *err,
                           int err_len);
/** The same from a fault plan already read (the scenario parsed once, cb_scenario.h). */
void op_faults_init(op_faults_t *f, const cb_fault_plan_t *plan, const uint8_t *key);

/** Operator side of a scripted command: a seq newer than the WBC's last authenticated one
 *  (what CB_WBC publishes as cmd_seq), the WBC's nonce, the signature. Unsigned if no key. */
void op_faults_sign(const op_faults_t *f, const cmd_auth_t *auth, cb_command_t *c);

/** Next injected command due at now_us: 1 and *c filled, 0 when none is left this tick.
 *  budget: commands the WBC still handles this tick; at 0, the rest of a flood that is due is
 *  counted into auth->st.shed instead (and 0 returned). sm, in: the current mode machine and
 *  controller command (harmless payloads, range limits, restoring after a probe). */
int op_faults_due(op_faults_t *f, int64_t now_us, int budget, cmd_auth_t *auth, const cmd_sm_t *sm,
                  const wbc_input_t *in, cb_command_t *c);

/** Every handled command's outcome (any source): keeps the last accepted signed command for
 *  cmd_replay and checks range-edge expectations. */
void op_faults_observe(op_faults_t *f, const cb_command_t *c, const cmd_result_t *r);

/** Build the range-edge probe for the current state into f (exposed for the unit test).
 *  Returns the number of probe commands queued. */
int op_faults_build_edge_probe(op_faults_t *f, const cmd_sm_t *sm, const wbc_input_t *in,
                               int64_t now_us);

#endif /* OPERATOR_FAULTS_H */
