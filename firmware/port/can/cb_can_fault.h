/**
 * @file cb_can_fault.h
 * @brief HIL fault shim of the CAN port layer (issue 11, docs/faults.md "Injection"): injects
 *        the CAN faults of a scenario's fault plan (firmware/port/hil/cb_fault_plan.h) into the
 *        frames a process SENDS, above both backends (vbus and SocketCAN).
 *
 * A HIL app loads the plan, opens its ports as usual and hands the plan to each of them:
 *
 *     cb_fault_plan_load(&plan, scenario_path, err, sizeof err);
 *     cb_can_port_open(&port[b], NULL, cb_can_bus_name(b), 0);
 *     cb_can_port_set_faults(&port[b], &plan, CB_CAN_FAULT_NODE_BOARDS);
 *     ... every tick: cb_can_port_poll(&port[b], now_us);   (before draining the port)
 *
 * A port whose bus has no CAN fault in the plan gets no hook: everything stays as it was,
 * bit for bit. Otherwise cb_can_port_send() goes through the shim, which, for the faults active
 * at the frame's t_us on the port's bus (the bus is the port's ifname, cb_can_bus_name()):
 *
 *  - bus_off:      drops every frame from t_s to t_s + dur_s + recovery_ms; an error frame
 *                  CAN_ERR_BUSOFF when it starts and CAN_ERR_RESTARTED when it recovers (one
 *                  per node: each process's controller reports its own);
 *  - board_silent: (boards node) drops the state frames of the target joint;
 *  - can_loss:     drops frames at `rate`, in bursts of `burst` consecutive frames of this
 *                  port (a burst starts with probability rate / (burst (1 - rate) + rate), so
 *                  the long-run loss fraction is `rate`);
 *  - can_corrupt:  at `rate`: crc = 0, one payload bit flipped with a CAN CRC that matches
 *                  (corruption before the controller: delivered, only the receiver's validator
 *                  can catch it); crc = 1, the wire CRC fails: every receiving controller
 *                  discards the frame (no retransmission: one-shot mode, a late command is
 *                  worthless) and reports CAN_ERR_PROT | CAN_ERR_BUSERROR, location CRC
 *                  sequence, with this node's transmit error counter (+8 per error, -1 per
 *                  frame sent, ISO 11898-1 fault confinement);
 *  - can_delay:    holds each frame delay_ms + U(0, jitter_ms), FIFO (a controller's transmit
 *                  queue does not reorder), released by cb_can_port_poll() at the first tick
 *                  at or after its release time, stamped with that time;
 *  - can_reorder:  at `rate`, holds a frame and sends it right after the next one;
 *  - can_duplicate: at `rate`, sends the frame twice;
 *  - board_babble: (boards node) cb_can_port_poll() sends junk frames at rate_hz for the
 *                  target joint's board: unknown IDs, its state ID as a classic frame, or its
 *                  state ID with a wrong FD length (every validator rejects or ignores each).
 *
 * Every decision is a pure function of the fault's seed, the frame's t_us and ID (and the
 * port's frame count for bursts), so the same scenario injects the same faults every run,
 * whatever the process timing. The shim's state is static (a pool of CB_CAN_FAULT_MAX_PORTS
 * port states with a CB_CAN_FAULT_QUEUE-frame delay queue each): no heap.
 */
#ifndef CB_CAN_FAULT_H
#define CB_CAN_FAULT_H

#include <stdint.h>
#include <stdio.h>

#include "port/cb_can_port.h"
#include "port/hil/cb_fault_plan.h"

/** Which process's frames a port carries (board_silent and board_babble act on the boards'). */
#define CB_CAN_FAULT_NODE_WBC 0
#define CB_CAN_FAULT_NODE_BOARDS 1

#define CB_CAN_FAULT_MAX_PORTS 16 /**< ports with faults per process */
#define CB_CAN_FAULT_QUEUE 1024   /**< frames held per port (delay): 100 ms of a bus */

/* Error frame classes and details (the values of <linux/can/error.h>, checked by the test;
 * the port layer owns its types, the OS header stays in the SocketCAN backend). */
#define CB_CAN_ERR_DLC 8
#define CB_CAN_ERR_PROT 0x00000008u       /**< protocol violations, data[2..3] */
#define CB_CAN_ERR_BUSOFF 0x00000040u     /**< bus off */
#define CB_CAN_ERR_BUSERROR 0x00000080u   /**< bus error */
#define CB_CAN_ERR_RESTARTED 0x00000100u  /**< controller restarted */
#define CB_CAN_ERR_CNT 0x00000200u        /**< TX error counter data[6], RX data[7] */
#define CB_CAN_ERR_PROT_LOC_CRC_SEQ 0x08u /**< data[3]: CRC sequence */

/** Injected events of one port, per fault kind (index cb_fault_kind_t): frames dropped
 *  (can_loss, board_silent, bus_off), corrupted, duplicated (extra copies), reordered,
 *  delayed, junk frames sent (board_babble). */
typedef struct {
    uint64_t frames_in;    /**< frames the app asked to send */
    uint64_t frames_out;   /**< frames put on the bus (junk, copies and error frames included) */
    uint64_t error_frames; /**< error frames written */
    uint64_t queue_full;   /**< delayed frames dropped because the queue was full */
    uint64_t injected[CB_FAULT_N_KINDS];
} cb_can_fault_counts_t;

/** Installs the shim on an open port for the CAN faults of `plan` on the port's bus (its
 *  ifname is a cb_can_bus_name()); `node` is CB_CAN_FAULT_NODE_*. The plan is copied. A bus
 *  with no CAN fault: no hook, CB_OK. @return CB_OK; CB_ERR_ARG (NULL, the ifname is not a
 *  bus name while the plan has CAN faults, bad node); CB_ERR_RANGE (pool exhausted). */
int cb_can_port_set_faults(cb_can_port_t *p, const cb_fault_plan_t *plan, int node);
/** Removes the shim (frames still held are dropped) and frees its pool slot. */
void cb_can_port_clear_faults(cb_can_port_t *p);
/** 1 if the port has the shim installed. */
int cb_can_port_has_faults(const cb_can_port_t *p);
/** The port's injected-event counts (all zero without the shim). */
void cb_can_port_fault_counts(const cb_can_port_t *p, cb_can_fault_counts_t *out);
/** Sums the counts of n ports and prints one line
 *  `<who>: can_faults {"can_loss": 12, ..., "error_frames": 3}` (kinds with a non-zero count,
 *  CAN layer only; `{}` if none) to f. The run's summary picks it up from the app's log. */
void cb_can_fault_print(FILE *f, const char *who, const cb_can_port_t *ports, int n);

#endif /* CB_CAN_FAULT_H */
