/**
 * @file tlm_queue.c
 * @brief SPSC ring (see tlm_queue.h). Memory order: the producer writes the slot, then
 *        stores head with release; the consumer loads head with acquire before reading the
 *        slot, and stores tail with release after copying it out, which the producer loads
 *        with acquire before reusing the slot.
 */
#include "tlm_queue.h"

#include <string.h>

#include "cb_config.h"
#include "cb_status.h"

_Static_assert((TLM_QUEUE_LEN & (TLM_QUEUE_LEN - 1)) == 0, "TLM_QUEUE_LEN: power of two");
/* LCM needs literal array sizes; they must match the model (proto/lcm/). */
_Static_assert(sizeof(((cblcm_robot_state *)0)->q_rad) == CB_N_JOINTS * sizeof(double),
               "robot_state.q_rad != CB_N_JOINTS");
_Static_assert(sizeof(((cblcm_wbc_state *)0)->tau_cmd_Nm) == CB_N_JOINTS * sizeof(double),
               "wbc_state.tau_cmd_Nm != CB_N_JOINTS");
_Static_assert(sizeof(((cblcm_wbc_state *)0)->f_S_des_N) == CB_N_CONTACTS * 3 * sizeof(double),
               "wbc_state.f_S_des_N != CB_N_CONTACTS");
_Static_assert(sizeof(((cblcm_joint_status *)0)->state) == CB_N_JOINTS,
               "joint_status.state != CB_N_JOINTS");
_Static_assert(sizeof(((cblcm_truth *)0)->contact_force_N) == CB_N_CONTACTS * 3 * sizeof(double),
               "truth.contact_force_N != CB_N_CONTACTS");
_Static_assert(sizeof(((cblcm_truth *)0)->sole_force_N) == CB_N_SOLES * 3 * sizeof(double),
               "truth.sole_force_N != CB_N_SOLES");
_Static_assert(sizeof(((cblcm_command *)0)->task_link) == CB_MAX_TASKS * sizeof(int16_t),
               "command.task_link != CB_MAX_TASKS");
_Static_assert(ATOMIC_INT_LOCK_FREE == 2, "lock-free 32-bit atomics needed");

void tlm_queue_init(tlm_queue_t *q)
{
    atomic_store(&q->head, 0u);
    atomic_store(&q->tail, 0u);
    atomic_store(&q->pushed, 0u);
    atomic_store(&q->dropped, 0u);
}

uint32_t tlm_msg_size(tlm_kind_t kind)
{
    switch (kind) {
    case TLM_STATE: return sizeof(cblcm_robot_state);
    case TLM_WBC: return sizeof(cblcm_wbc_state);
    case TLM_JOINTS: return sizeof(cblcm_joint_status);
    case TLM_TRUTH: return sizeof(cblcm_truth);
    case TLM_CMD_ACK: return sizeof(cblcm_command_ack);
    case TLM_CMD: return sizeof(cblcm_command);
    case TLM_PUSH: return sizeof(cblcm_push);
    case TLM_FAULT: return sizeof(cblcm_fault);
    default: return 0;
    }
}

int tlm_queue_push(tlm_queue_t *q, tlm_kind_t kind, const void *msg)
{
    uint32_t size = tlm_msg_size(kind);
    if (!q || !msg || size == 0)
        return CB_ERR_ARG;
    uint32_t head = atomic_load_explicit(&q->head, memory_order_relaxed);
    uint32_t next = (head + 1u) & (TLM_QUEUE_LEN - 1u);
    if (next == atomic_load_explicit(&q->tail, memory_order_acquire)) {
        atomic_fetch_add_explicit(&q->dropped, 1u, memory_order_relaxed);
        return CB_ERR_RANGE;
    }
    tlm_msg_t *s = &q->slot[head];
    s->kind = (int32_t)kind;
    memcpy(&s->u, msg, size);
    atomic_store_explicit(&q->head, next, memory_order_release);
    atomic_fetch_add_explicit(&q->pushed, 1u, memory_order_relaxed);
    return CB_OK;
}

int tlm_queue_pop(tlm_queue_t *q, tlm_msg_t *out)
{
    uint32_t tail = atomic_load_explicit(&q->tail, memory_order_relaxed);
    if (tail == atomic_load_explicit(&q->head, memory_order_acquire))
        return 0;
    const tlm_msg_t *s = &q->slot[tail];
    out->kind = s->kind;
    memcpy(&out->u, &s->u, tlm_msg_size((tlm_kind_t)s->kind));
    atomic_store_explicit(&q->tail, (tail + 1u) & (TLM_QUEUE_LEN - 1u), memory_order_release);
    return 1;
}

uint32_t tlm_queue_count(const tlm_queue_t *q)
{
    uint32_t h = atomic_load_explicit(&q->head, memory_order_acquire);
    uint32_t t = atomic_load_explicit(&q->tail, memory_order_acquire);
    return (h - t) & (TLM_QUEUE_LEN - 1u);
}
