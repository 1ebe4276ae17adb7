/**
 * @file tlm_queue.h
 * @brief Lock-free single-producer / single-consumer ring of fixed-size LCM messages.
 *
 * The 1 ms loop (producer) copies a message into the next free slot and publishes it with
 * one release store; it never waits: when the ring is full the message is dropped and
 * counted. The consumer (the telemetry side thread) copies the slot out and frees it with one
 * release store. No locks, no system calls, no allocation; C11 atomics only, so this file is
 * usable on any target with lock-free 32-bit atomics.
 */
#ifndef TLM_QUEUE_H
#define TLM_QUEUE_H

#include <stdatomic.h>
#include <stdint.h>

#include "lcm/c/cblcm_command.h"
#include "lcm/c/cblcm_command_ack.h"
#include "lcm/c/cblcm_fault.h"
#include "lcm/c/cblcm_joint_status.h"
#include "lcm/c/cblcm_push.h"
#include "lcm/c/cblcm_robot_state.h"
#include "lcm/c/cblcm_truth.h"
#include "lcm/c/cblcm_wbc_state.h"

/** Slots per ring (power of two); one slot stays empty, so TLM_QUEUE_LEN - 1 are usable.
 *  256: about 128 ms of the WBC's 1 kHz CB_WBC + CB_STATE (+ CB_JOINTS) while the hub stalls. */
#define TLM_QUEUE_LEN 256

/** Message kinds = channels. */
typedef enum {
    TLM_STATE = 0, /**< cblcm_robot_state on CB_STATE */
    TLM_WBC,       /**< cblcm_wbc_state on CB_WBC */
    TLM_JOINTS,    /**< cblcm_joint_status on CB_JOINTS */
    TLM_TRUTH,     /**< cblcm_truth on CB_TRUTH */
    TLM_CMD_ACK,   /**< cblcm_command_ack on CB_CMD_ACK */
    TLM_CMD,       /**< cblcm_command on CB_CMD (inbound) */
    TLM_PUSH,      /**< cblcm_push on CB_PUSH (inbound for the emulator, or outbound) */
    TLM_FAULT,     /**< cblcm_fault on CB_FAULT (issue 11, docs/faults.md) */
    TLM_KIND_COUNT
} tlm_kind_t;

typedef struct {
    int32_t kind; /**< tlm_kind_t */
    union {
        cblcm_robot_state state;
        cblcm_wbc_state wbc;
        cblcm_joint_status joints;
        cblcm_truth truth;
        cblcm_command_ack ack;
        cblcm_command cmd;
        cblcm_push push;
        cblcm_fault fault;
    } u;
} tlm_msg_t;

typedef struct {
    _Alignas(64) _Atomic uint32_t head;   /**< next slot the producer writes */
    _Alignas(64) _Atomic uint32_t tail;   /**< next slot the consumer reads */
    _Alignas(64) _Atomic uint32_t pushed; /**< accepted pushes (producer) */
    _Atomic uint32_t dropped;             /**< pushes dropped because the ring was full */
    tlm_msg_t slot[TLM_QUEUE_LEN];
} tlm_queue_t;

/** Empty the ring and zero the counters (not concurrently with push/pop). */
void tlm_queue_init(tlm_queue_t *q);

/** Size in bytes of the message struct of a kind (0 for an unknown kind). */
uint32_t tlm_msg_size(tlm_kind_t kind);

/** Producer side: copy msg (a cblcm_* struct matching kind) into the ring. Wait-free.
 *  Returns CB_OK, CB_ERR_RANGE if the ring is full (message dropped, `dropped` +1) or
 *  CB_ERR_ARG for a NULL msg / unknown kind. Only one thread may push. */
int tlm_queue_push(tlm_queue_t *q, tlm_kind_t kind, const void *msg);

/** Consumer side: copy the oldest message into *out. 1 if a message was popped, 0 if empty.
 *  Only one thread may pop. */
int tlm_queue_pop(tlm_queue_t *q, tlm_msg_t *out);

/** Messages currently queued (approximate while the other side runs). */
uint32_t tlm_queue_count(const tlm_queue_t *q);

static inline uint32_t tlm_queue_dropped(const tlm_queue_t *q)
{
    return atomic_load_explicit(&q->dropped, memory_order_relaxed);
}
static inline uint32_t tlm_queue_pushed(const tlm_queue_t *q)
{
    return atomic_load_explicit(&q->pushed, memory_order_relaxed);
}

#endif /* TLM_QUEUE_H */
