/**
 * @file cm_can_mailbox.h
 * @brief The CAN peripheral of the QEMU boards: receive and transmit FIFOs in memory, the
 *        shape of a CAN FD controller's message RAM (an STM32 FDCAN has 3 RX FIFO elements,
 *        a TX FIFO of 3; these hold more so a replayed tick never overflows). The "bus side"
 *        (the replay, or an ISR on a real board) pushes received frames and pops sent ones.
 *        Single producer / single consumer per FIFO; no heap.
 */
#ifndef CM_CAN_MAILBOX_H
#define CM_CAN_MAILBOX_H

#include <stdint.h>

#include "can/cb_can_frames.h"

#define CM_CAN_RX_DEPTH 8u /* power of two */
#define CM_CAN_TX_DEPTH 4u /* power of two */

typedef struct {
    cb_can_frame_t f;
    int64_t t_us;
} cm_can_slot_t;

typedef struct {
    cm_can_slot_t rx[CM_CAN_RX_DEPTH];
    cm_can_slot_t tx[CM_CAN_TX_DEPTH];
    volatile uint32_t rx_wr, rx_rd, tx_wr, tx_rd;
    uint32_t rx_overruns, tx_overruns;
} cm_can_mailbox_t;

void cm_can_mb_init(cm_can_mailbox_t *mb);
/** Bus side: a frame arrived at t_us. @return 0, or -1 (FIFO full: dropped, counted). */
int cm_can_mb_rx_push(cm_can_mailbox_t *mb, const cb_can_frame_t *f, int64_t t_us);
/** Driver side: 1 with the oldest received frame, 0 if none. */
int cm_can_mb_recv(cm_can_mailbox_t *mb, cb_can_frame_t *f, int64_t *t_us);
/** Driver side: queue a frame for transmission. @return 0, or -1 (full: dropped, counted). */
int cm_can_mb_send(cm_can_mailbox_t *mb, const cb_can_frame_t *f, int64_t t_us);
/** Bus side: 1 with the oldest queued frame (it is now on the wire), 0 if none. */
int cm_can_mb_tx_pop(cm_can_mailbox_t *mb, cb_can_frame_t *f, int64_t *t_us);

#endif /* CM_CAN_MAILBOX_H */
