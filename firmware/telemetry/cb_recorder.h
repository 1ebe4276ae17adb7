/**
 * @file cb_recorder.h
 * @brief Flight recorder of the Linux images: the control loop pushes messages into a
 *        wait-free ring (tlm_queue, like LCM telemetry); a writer thread encodes them (LCM
 *        encoding, tlm_encode) and appends [u32 length][bytes] records to a file. The 1 kHz
 *        loop does no file I/O. A full ring drops the record and counts it (the loop never
 *        waits); records keep the loop's push order.
 *
 *     static cb_rec_t rec;
 *     cb_rec_start(&rec, "run/wbc.rec");          // opens the file, starts the writer
 *     ... every tick: cb_rec_push(&rec, TLM_WBC, &msg);
 *     cb_rec_stop(&rec, &st);                     // writes what is queued, closes
 */
#ifndef CB_RECORDER_H
#define CB_RECORDER_H

#include <pthread.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>

#include "tlm.h"

typedef struct {
    uint32_t written; /**< records in the file */
    uint32_t dropped; /**< ring full: not recorded */
    uint32_t errors;  /**< encode or write failures */
} cb_rec_stats_t;

typedef struct {
    tlm_queue_t q;
    FILE *f;
    pthread_t thread;
    _Atomic int run;
    int started;
    _Atomic uint32_t written, dropped, errors;
    uint8_t enc[TLM_MAX_ENCODED]; /**< writer-thread encode buffer */
    tlm_msg_t pop;                /**< writer-thread pop buffer */
} cb_rec_t;

/** Opens `path` for writing (truncates) and starts the writer thread.
 *  @return CB_OK, CB_ERR_ARG, CB_ERR_IO (cannot open / no thread; message on stderr). */
int cb_rec_start(cb_rec_t *r, const char *path);

/** Loop side, wait-free: queues one message of `kind`. CB_OK or CB_ERR_RANGE (dropped). */
static inline int cb_rec_push(cb_rec_t *r, tlm_kind_t kind, const void *msg)
{
    const int rc = tlm_queue_push(&r->q, kind, msg);
    if (rc != 0) {
        atomic_fetch_add(&r->dropped, 1u);
    }
    return rc;
}

/** Writes what is queued, stops the thread, closes the file; *st (may be NULL) gets the
 *  counters. @return CB_OK, or CB_ERR_IO if any record failed to be written. */
int cb_rec_stop(cb_rec_t *r, cb_rec_stats_t *st);

#endif /* CB_RECORDER_H */
