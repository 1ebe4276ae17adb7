/**
 * @file cb_fault_plan.h
 * @brief A scenario's scripted faults (issue 11, docs/faults.md): the `faults` list of a
 *        scenario file, parsed once at start into a static table that every HIL process
 *        (emulator, joint boards, WBC) reads for the faults it injects.
 *
 * Scenario syntax (docs/scenarios.md):
 *
 *   "faults": [
 *     {"kind": "can_loss", "t_s": 2.0, "dur_s": 1.0, "bus": "r_leg", "rate": 0.1, "burst": 3},
 *     {"kind": "board_dead", "t_s": 2.0, "joint": "R_ELBOW"},
 *     {"kind": "supply_drop", "t_s": 2.0, "to_MPa": 15, "ramp_s": 0.5}
 *   ]
 *
 * Every fault has a kind, a start time t_s and a duration dur_s (absent or 0: until the end of
 * the run), a target when its kind has one ("bus": CAN bus name, "joint": joint name, "axis":
 * "x"/"y"/"z") and the numeric parameters of its kind (cb_fault_kind_info()). Unknown keys,
 * unknown kinds, targets and out-of-range values are errors that name the entry and the key;
 * nothing is half-loaded (the plan is written only when the whole list is valid).
 *
 * Who injects what (the `layer` of a kind):
 *  - CAN: the CAN port layer of the sending process, for both backends (vbus and SocketCAN);
 *  - SENSOR, HYDRAULIC: the emulator (the wiring it writes, the hydraulic model);
 *  - COMPUTE: the process that fails (WBC overrun or death, joint-board process death, one
 *    board dead);
 *  - OPERATOR: the WBC's scripted command path (the operator's side of CB_CMD).
 *
 * This is HIL port code (host, cJSON), not control code: the firmware's control libraries
 * never see a fault plan, only the faults' effects. Static allocation (the file is read into
 * a static buffer), as everywhere under firmware/.
 */
#ifndef CB_FAULT_PLAN_H
#define CB_FAULT_PLAN_H

#include <stdint.h>

#include "cb_status.h"
#include "port/hil/cb_scenario.h"

typedef enum {
    CB_FAULT_NONE = 0,
    /* CAN, per bus (port layer of the sender) */
    CB_FAULT_CAN_LOSS,      /**< frames lost at `rate`, in bursts of `burst` frames */
    CB_FAULT_CAN_CORRUPT,   /**< payload bit flipped (crc = 0) or the E2E CRC byte (crc = 1) */
    CB_FAULT_CAN_DUPLICATE, /**< frames sent twice at `rate` */
    CB_FAULT_CAN_REORDER,   /**< a frame held back behind the next one at `rate` */
    CB_FAULT_CAN_DELAY,     /**< every frame delayed by delay_ms + U(0, jitter_ms) */
    CB_FAULT_BOARD_SILENT,  /**< one board stops sending (still controls its valve) */
    CB_FAULT_BOARD_BABBLE,  /**< one board floods its bus with junk frames at rate_hz */
    CB_FAULT_BUS_OFF,       /**< the bus passes no frames; recovers recovery_ms after dur_s */
    /* sensors (emulator) */
    CB_FAULT_ENCODER_STUCK,     /**< encoder frozen at its value at t_s */
    CB_FAULT_ENCODER_SPIKE,     /**< +-amp_deg spikes on `rate` of the samples */
    CB_FAULT_LOADCELL_SATURATE, /**< rod force clipped at +-limit_N */
    CB_FAULT_LOADCELL_OFFSET,   /**< rod force + offset_N */
    CB_FAULT_LOADCELL_NAN,      /**< rod force NaN */
    CB_FAULT_GYRO_BIAS,         /**< gyro axis + bias_deg_s (a step at t_s) */
    CB_FAULT_IMU_DROPOUT,       /**< gyro and accelerometer frozen (nan = 0) or NaN (nan = 1) */
    CB_FAULT_ACCEL_SATURATE,    /**< accelerometer clipped at +-limit_m_s2 per axis */
    /* hydraulics (emulator) */
    CB_FAULT_SUPPLY_DROP,      /**< supply pressure 21 MPa -> to_MPa over ramp_s (0: sudden) */
    CB_FAULT_VALVE_NULL_SHIFT, /**< valve null offset, shift_frac of the rated current */
    CB_FAULT_VALVE_STUCK,      /**< spool frozen where it was at t_s */
    CB_FAULT_LEAKAGE,          /**< internal (cross-piston) leakage x leak_scale */
    /* compute */
    CB_FAULT_WBC_OVERRUN,  /**< the WBC tick finishes `ticks` ticks late, once */
    CB_FAULT_WBC_DIE,      /**< the WBC process dies (SIGKILL) at t_s; restart_after_s > 0:
                                a new WBC takes the robot back that long after (issue 21) */
    CB_FAULT_JOINT_FW_DIE, /**< the joint-board process dies (SIGKILL) at t_s */
    CB_FAULT_BOARD_DEAD,   /**< one board stops: no frames, valve current 0 */
    /* operator (the WBC's scripted command path) */
    CB_FAULT_CMD_FLOOD,      /**< commands at rate_hz */
    CB_FAULT_CMD_STALE,      /**< commands stamped age_ms in the past */
    CB_FAULT_CMD_REPLAY,     /**< the last accepted command sent again, verbatim */
    CB_FAULT_CMD_RANGE_EDGE, /**< commands with every field at its range edge */
    CB_FAULT_N_KINDS
} cb_fault_kind_t;

typedef enum {
    CB_FAULT_LAYER_CAN,
    CB_FAULT_LAYER_SENSOR,
    CB_FAULT_LAYER_HYDRAULIC,
    CB_FAULT_LAYER_COMPUTE,
    CB_FAULT_LAYER_OPERATOR,
} cb_fault_layer_t;

typedef enum {
    CB_FAULT_TARGET_NONE,
    CB_FAULT_TARGET_BUS,   /**< "bus": cb_can_bus_name() */
    CB_FAULT_TARGET_JOINT, /**< "joint": cb_joints[].name */
    CB_FAULT_TARGET_AXIS,  /**< "axis": "x" | "y" | "z" (IMU frame) */
} cb_fault_target_t;

#define CB_FAULT_MAX 32       /**< faults per scenario */
#define CB_FAULT_MAX_PARAMS 3 /**< numeric parameters per kind */

typedef struct {
    const char *name; /**< scenario "kind" */
    cb_fault_layer_t layer;
    cb_fault_target_t target;
    int n_params;
    const char *param[CB_FAULT_MAX_PARAMS]; /**< scenario keys */
    double def[CB_FAULT_MAX_PARAMS], lo[CB_FAULT_MAX_PARAMS], hi[CB_FAULT_MAX_PARAMS];
} cb_fault_kind_info_t;

typedef struct {
    cb_fault_kind_t kind;
    int64_t t0_us;                 /**< start (simulated time) */
    int64_t t1_us;                 /**< end, exclusive (INT64_MAX: until the end of the run) */
    int target;                    /**< bus, joint or axis index; -1 if the kind has none */
    double p[CB_FAULT_MAX_PARAMS]; /**< parameters in cb_fault_kind_info()->param order */
    uint32_t seed;                 /**< per fault: scenario seed mixed with the fault's index */
} cb_fault_t;

typedef struct {
    int n;
    cb_fault_t f[CB_FAULT_MAX];
} cb_fault_plan_t;

/** The table entry of a kind (NULL for CB_FAULT_NONE or out of range). */
const cb_fault_kind_info_t *cb_fault_kind_info(cb_fault_kind_t kind);
/** Kind by scenario name, CB_FAULT_NONE if unknown. */
cb_fault_kind_t cb_fault_kind_by_name(const char *name);
const char *cb_fault_layer_name(cb_fault_layer_t layer);

/** The `faults` list (and `seed`) of a parsed scenario (cb_scenario.h; no scenario or no
 *  `faults` key: an empty plan). @return CB_OK; CB_ERR_ARG / CB_ERR_RANGE with a message in
 *  err; *plan untouched on failure. */
cb_status_t cb_fault_plan_from_scenario(cb_fault_plan_t *plan, const cb_scenario_t *sc, char *err,
                                        int err_len);
/** Parse the `faults` list (and `seed`) of a whole scenario file's text. No `faults` key: an
 *  empty plan. @return CB_OK; CB_ERR_ARG / CB_ERR_RANGE with a message in err (entry index,
 *  key, value); *plan untouched on failure. */
cb_status_t cb_fault_plan_parse(cb_fault_plan_t *plan, const char *json_text, char *err,
                                int err_len);
/** The same from a file (NULL path: an empty plan). CB_ERR_IO if unreadable, CB_ERR_RANGE if
 *  too large. */
cb_status_t cb_fault_plan_load(cb_fault_plan_t *plan, const char *scenario_path, char *err,
                               int err_len);

/** The first fault of `kind` on `target` (-1: any target) active at t_us, or NULL. */
const cb_fault_t *cb_fault_active(const cb_fault_plan_t *plan, cb_fault_kind_t kind, int target,
                                  int64_t t_us);
/** True if the plan holds any fault of `layer`. */
int cb_fault_plan_has_layer(const cb_fault_plan_t *plan, cb_fault_layer_t layer);

/** Deterministic pseudo-random number in [0, 1) for the fault's `counter`-th draw (a hash of
 *  the fault's seed and the counter: the same scenario injects the same faults every run,
 *  whatever the process timing). */
double cb_fault_rand(const cb_fault_t *f, uint64_t counter);

#endif /* CB_FAULT_PLAN_H */
