/**
 * @file cb_can_guard.h
 * @brief The last guards before a value leaves an image (issue 11, docs/faults.md): no NaN or
 *        Inf ever reaches a CAN frame or a valve. Each guard replaces a non-finite value by
 *        its safe value and says how many it replaced; the caller counts them and reports
 *        (CB_FAULT KIND_NAN_CAN / KIND_NAN_VALVE, summary.json `nan_blocked`).
 *
 * Safe values:
 *  - command slot (WBC -> board): a non-finite tau_des, q_des or dq_des turns the whole slot
 *    into joint-space damping (VELOCITY mode, dq_des = 0, tau_des = 0, q_des = 0), the
 *    board-side damping of DESCENT, whatever mode it asked for;
 *  - state frame (board -> WBC): a non-finite q, dq, tau or rod force is sent as 0 with
 *    CB_CAN_FAULT_LATCHED set, so the receiver drops the joint instead of using the value;
 *  - valve current: 0 A (spool centred, the cylinder hydraulically locked).
 * Pure C, float, no heap, no I/O (builds into every image).
 */
#ifndef CB_CAN_GUARD_H
#define CB_CAN_GUARD_H

#include "can/cb_can_frames.h"

/** Guard the first n_slots slots of a command. @return slots replaced (0: untouched). */
int cb_can_guard_cmd(cb_can_cmd_t *cmd, int n_slots);
/** Guard a state. @return fields replaced (0: untouched). */
int cb_can_guard_state(cb_can_state_t *st);
/** Guard a valve current: *i_A non-finite -> 0. @return 1 if replaced, else 0. */
int cb_guard_valve_current(float *i_A);

#endif /* CB_CAN_GUARD_H */
