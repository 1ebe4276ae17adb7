/* In-memory CAN peripheral of the QEMU boards (cm_can_mailbox.h). */
#include "cm_can_mailbox.h"

#include <string.h>

void cm_can_mb_init(cm_can_mailbox_t *mb)
{
    memset(mb, 0, sizeof(*mb));
}

int cm_can_mb_rx_push(cm_can_mailbox_t *mb, const cb_can_frame_t *f, int64_t t_us)
{
    if (mb->rx_wr - mb->rx_rd >= CM_CAN_RX_DEPTH) {
        mb->rx_overruns++;
        return -1;
    }
    cm_can_slot_t *s = &mb->rx[mb->rx_wr & (CM_CAN_RX_DEPTH - 1u)];
    s->f = *f;
    s->t_us = t_us;
    mb->rx_wr = mb->rx_wr + 1u;
    return 0;
}

int cm_can_mb_recv(cm_can_mailbox_t *mb, cb_can_frame_t *f, int64_t *t_us)
{
    if (mb->rx_rd == mb->rx_wr) {
        return 0;
    }
    const cm_can_slot_t *s = &mb->rx[mb->rx_rd & (CM_CAN_RX_DEPTH - 1u)];
    *f = s->f;
    *t_us = s->t_us;
    mb->rx_rd = mb->rx_rd + 1u;
    return 1;
}

int cm_can_mb_send(cm_can_mailbox_t *mb, const cb_can_frame_t *f, int64_t t_us)
{
    if (mb->tx_wr - mb->tx_rd >= CM_CAN_TX_DEPTH) {
        mb->tx_overruns++;
        return -1;
    }
    cm_can_slot_t *s = &mb->tx[mb->tx_wr & (CM_CAN_TX_DEPTH - 1u)];
    s->f = *f;
    s->t_us = t_us;
    mb->tx_wr = mb->tx_wr + 1u;
    return 0;
}

int cm_can_mb_tx_pop(cm_can_mailbox_t *mb, cb_can_frame_t *f, int64_t *t_us)
{
    if (mb->tx_rd == mb->tx_wr) {
        return 0;
    }
    const cm_can_slot_t *s = &mb->tx[mb->tx_rd & (CM_CAN_TX_DEPTH - 1u)];
    *f = s->f;
    *t_us = s->t_us;
    mb->tx_rd = mb->tx_rd + 1u;
    return 1;
}
