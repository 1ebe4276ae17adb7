/**
 * @file cb_rawrec.h
 * @brief Recorder of fixed-size binary records for the Linux images (the WBC golden vectors,
 *        docs/mcu.md): the control loop packs each record straight into a slot of a wait-free
 *        single-producer / single-consumer ring (reserve, fill, commit: no copy, no lock, no
 *        system call); a writer thread appends the slots to one or two files (the first
 *        `len0` bytes of each record to file 0, the remaining `len1` to file 1). The 1 kHz
 *        loop does no file I/O. A full ring: the caller decides (wait, then cb_rawrec_drop,
 *        which counts the loss); records keep the loop's order. Same memory order as
 *        tlm_queue.h.
 *
 *     static cb_rawrec_t rec;
 *     cb_rawrec_start(&rec, "a.bin", hdr_a, na, len_a, "b.bin", hdr_b, nb, len_b);
 *     ... every tick: uint8_t *p = cb_rawrec_reserve(&rec);
 *                     if (p) { pack(p); cb_rawrec_commit(&rec); } else cb_rawrec_drop(&rec);
 *     cb_rawrec_stop(&rec, &st);              // writes what is queued, closes the files
 */
#ifndef CB_RAWREC_H
#define CB_RAWREC_H

#include <pthread.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>

/** Slots in the ring (power of two; one stays empty): 255 ms of a 1 kHz loop. */
#define CB_RAWREC_SLOTS 256
/** Largest record (len0 + len1), bytes. */
#define CB_RAWREC_MAX_LEN 4096

typedef struct {
    uint32_t written; /**< records in the files */
    uint32_t dropped; /**< not recorded (ring full) */
    uint32_t errors;  /**< write / close failures */
} cb_rawrec_stats_t;

typedef struct {
    _Alignas(64) _Atomic uint32_t head; /**< next slot the loop fills */
    _Alignas(64) _Atomic uint32_t tail; /**< next slot the writer empties */
    _Alignas(64) _Atomic uint32_t written;
    _Atomic uint32_t dropped, errors;
    _Atomic int run;
    int started;
    uint32_t len[2];
    FILE *f[2];
    pthread_t thread;
    uint8_t slot[CB_RAWREC_SLOTS][CB_RAWREC_MAX_LEN];
} cb_rawrec_t;

/** Opens path0 (and path1 unless NULL) for writing, writes their headers (hdr, n bytes; may
 *  be NULL/0) and starts the writer thread. Records are len0 + len1 bytes.
 *  @return CB_OK, CB_ERR_ARG (sizes), CB_ERR_IO (cannot open / no thread; message on
 *  stderr). Call before the control loop starts. */
int cb_rawrec_start(cb_rawrec_t *r, const char *path0, const void *hdr0, uint32_t n0, uint32_t len0,
                    const char *path1, const void *hdr1, uint32_t n1, uint32_t len1);

/** Loop side, wait-free: the next free slot (len0 + len1 bytes to fill), or NULL if the
 *  ring is full. Only one thread may reserve/commit. */
static inline uint8_t *cb_rawrec_reserve(cb_rawrec_t *r)
{
    const uint32_t head = atomic_load_explicit(&r->head, memory_order_relaxed);
    const uint32_t next = (head + 1u) & (CB_RAWREC_SLOTS - 1u);
    if (!r->started || next == atomic_load_explicit(&r->tail, memory_order_acquire)) {
        return NULL;
    }
    return r->slot[head];
}

/** Loop side: publishes the slot cb_rawrec_reserve returned. */
static inline void cb_rawrec_commit(cb_rawrec_t *r)
{
    const uint32_t head = atomic_load_explicit(&r->head, memory_order_relaxed);
    atomic_store_explicit(&r->head, (head + 1u) & (CB_RAWREC_SLOTS - 1u), memory_order_release);
}

/** Loop side: counts a record that could not be queued. */
static inline void cb_rawrec_drop(cb_rawrec_t *r)
{
    atomic_fetch_add_explicit(&r->dropped, 1u, memory_order_relaxed);
}

/** Writes what is queued, stops the thread, closes the files; *st (may be NULL) gets the
 *  counters. @return CB_OK, or CB_ERR_IO if any record failed to be written. */
int cb_rawrec_stop(cb_rawrec_t *r, cb_rawrec_stats_t *st);

#endif /* CB_RAWREC_H */
