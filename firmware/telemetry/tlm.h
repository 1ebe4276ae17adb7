/**
 * @file tlm.h
 * @brief LCM telemetry for the firmware/emulator processes: the control loop pushes fixed-size
 *        messages into a lock-free ring (never blocks, drops and counts when full); a side
 *        thread encodes them into a static buffer and lcm_publish()es them, and feeds incoming
 *        CB_CMD / CB_PUSH messages into a second ring that the loop polls.
 *
 *     static tlm_t tlm;                          // ~1 MB (3 rings x 256 x 1.3 kB), static
 *     tlm_start(&tlm, NULL, TLM_RX_CMD);         // NULL: $LCM_DEFAULT_URL or tcpq://127.0.0.1:7700
 *     ... every WBC tick (1 ms):
 *         tlm_push(&tlm, TLM_WBC, &wbc_msg);     // wait-free, O(message size) memcpy
 *         cb_command_t c; cmd_result_t r;
 *         while (tlm_poll_cmd(&tlm, &c)) { cmd_sm_handle(&sm, &c, &support, t_us, &r);
 *                                          tlm_push_result(&tlm, &r, t_us); }
 *     tlm_stop(&tlm);                            // flushes what is queued, joins the thread
 *
 * If the hub is not reachable the side thread retries every TLM_RECONNECT_MS and drops what
 * the loop pushes meanwhile (counted in tlm_stats_t.unsent); the loop never notices.
 * LCM itself (liblcm, tcpq/udpm/memq/file providers) only runs on the side thread; its own
 * allocations happen there, never on the loop's path.
 */
#ifndef TLM_H
#define TLM_H

#include <pthread.h>
#include <stdatomic.h>
#include <stdint.h>

#include "command/cmd_sm.h"
#include "tlm_channels.h"
#include "tlm_queue.h"

/** Largest encoded message (fingerprint included) of any CB type. */
#define TLM_MAX_ENCODED 4096
#define TLM_URL_MAX 256
#define TLM_RECONNECT_MS 1000
#define TLM_STOP_TIMEOUT_MS 2000

/** tlm_start flags: which inbound channels the side thread subscribes to. */
#define TLM_RX_CMD 1u  /**< CB_CMD -> tlm_poll_cmd (the WBC) */
#define TLM_RX_PUSH 2u /**< CB_PUSH -> tlm_poll_push (the emulator) */
#define TLM_QUIET 4u   /**< do not log command acks to stderr */

typedef struct {
    uint32_t pushed;         /**< accepted into the out ring */
    uint32_t dropped;        /**< out ring full: dropped by tlm_push */
    uint32_t published;      /**< lcm_publish returned 0 */
    uint32_t publish_errors; /**< lcm_publish failed */
    uint32_t unsent;         /**< popped while not connected (hub down) */
    uint32_t received;       /**< inbound messages decoded and queued */
    uint32_t rx_bad;         /**< inbound messages that failed to decode */
    uint32_t rx_dropped;     /**< inbound ring full */
    uint32_t connects;       /**< successful lcm_create calls */
    int connected;           /**< 1 while an lcm_t exists */
} tlm_stats_t;

typedef struct {
    tlm_queue_t out;     /**< loop -> side thread */
    tlm_queue_t in_cmd;  /**< side thread -> loop: CB_CMD */
    tlm_queue_t in_push; /**< side thread -> loop: CB_PUSH */
    char url[TLM_URL_MAX];
    unsigned flags;
    pthread_t thread;
    _Atomic int run;
    _Atomic int started;
    _Atomic int connected;
    _Atomic uint32_t published, publish_errors, unsent, received, rx_bad, rx_dropped, connects;
    uint8_t enc[TLM_MAX_ENCODED]; /**< side-thread encode buffer */
    tlm_msg_t pop;                /**< side-thread pop buffer */
    tlm_msg_t rx;                 /**< side-thread decode buffer */
    tlm_msg_t poll;               /**< loop-thread buffer of tlm_poll_* */
} tlm_t;

/** URL tlm_start(NULL) uses: $LCM_DEFAULT_URL if set and non-empty, else TLM_DEFAULT_URL. */
const char *tlm_default_url(void);

/** Channel name of a kind ("CB_WBC"), NULL for an unknown kind. */
const char *tlm_channel(tlm_kind_t kind);

/** Start the side thread. url NULL = tlm_default_url(). Returns CB_OK even if the hub is
 *  not up yet (the thread keeps retrying); CB_ERR_ARG / CB_ERR_IO (thread creation). */
int tlm_start(tlm_t *self, const char *url, unsigned flags);

/** Stop the side thread after it has published what is queued. Waits at most
 *  TLM_STOP_TIMEOUT_MS (a hub that stopped reading blocks the thread in send()): then returns
 *  CB_ERR_TIMEOUT and leaves the thread detached. CB_OK otherwise; safe to call twice. */
int tlm_stop(tlm_t *self);

/** Loop side: queue one outbound message (a cblcm_* struct of the kind). Wait-free; returns
 *  CB_OK or CB_ERR_RANGE when the ring is full (dropped, counted). */
static inline int tlm_push(tlm_t *self, tlm_kind_t kind, const void *msg)
{
    return tlm_queue_push(&self->out, kind, msg);
}

/** Loop side: queue the CB_CMD_ACK for a handled command. */
int tlm_push_result(tlm_t *self, const cmd_result_t *r, int64_t t_us);

/** Loop side: next received command (converted to cb_command_t). 1 if one was returned. */
int tlm_poll_cmd(tlm_t *self, cb_command_t *out);

/** Loop side: next received push (for the emulator). 1 if one was returned. */
int tlm_poll_push(tlm_t *self, cblcm_push *out);

/** Counters (any thread; values are a consistent-enough snapshot). */
void tlm_stats(const tlm_t *self, tlm_stats_t *out);

/** Conversions between the LCM structs and the command library. */
void tlm_cmd_from_lcm(const cblcm_command *in, cb_command_t *out);
void tlm_ack_from_result(const cmd_result_t *r, int64_t t_us, cblcm_command_ack *out);

/** Encode one message of a kind into buf (lcm-gen encoder, no allocation). Returns the
 *  encoded length or a negative value if it does not fit. */
int tlm_encode(tlm_kind_t kind, const void *msg, uint8_t *buf, int maxlen);

#endif /* TLM_H */
