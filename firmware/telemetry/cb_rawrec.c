/* Recorder of fixed-size records: wait-free ring from the control loop, file writes on a side
 * thread (cb_rawrec.h). */
#include "cb_rawrec.h"

#include <string.h>
#include <time.h>

#include "cb_status.h"

_Static_assert((CB_RAWREC_SLOTS & (CB_RAWREC_SLOTS - 1)) == 0, "CB_RAWREC_SLOTS: power of two");

static void drain(cb_rawrec_t *r)
{
    for (;;) {
        const uint32_t tail = atomic_load_explicit(&r->tail, memory_order_relaxed);
        if (tail == atomic_load_explicit(&r->head, memory_order_acquire)) {
            return;
        }
        const uint8_t *p = r->slot[tail];
        int ok = fwrite(p, 1, r->len[0], r->f[0]) == r->len[0];
        if (r->f[1] != NULL) {
            ok &= fwrite(p + r->len[0], 1, r->len[1], r->f[1]) == r->len[1];
        }
        atomic_store_explicit(&r->tail, (tail + 1u) & (CB_RAWREC_SLOTS - 1u), memory_order_release);
        atomic_fetch_add(ok ? &r->written : &r->errors, 1u);
    }
}

static void *writer(void *arg)
{
    cb_rawrec_t *r = arg;
    const struct timespec ms = {0, 1000000};
    while (atomic_load(&r->run)) {
        drain(r);
        nanosleep(&ms, NULL);
    }
    drain(r); /* what was committed before stop */
    return NULL;
}

static FILE *open_with_header(const char *path, const void *hdr, uint32_t n)
{
    FILE *f = fopen(path, "wb");
    if (f == NULL) {
        fprintf(stderr, "recorder: cannot write %s\n", path);
        return NULL;
    }
    if (n > 0 && fwrite(hdr, 1, n, f) != n) {
        fprintf(stderr, "recorder: cannot write the header of %s\n", path);
        fclose(f);
        return NULL;
    }
    return f;
}

int cb_rawrec_start(cb_rawrec_t *r, const char *path0, const void *hdr0, uint32_t n0, uint32_t len0,
                    const char *path1, const void *hdr1, uint32_t n1, uint32_t len1)
{
    if (r == NULL || path0 == NULL || len0 == 0 || (path1 == NULL && len1 != 0) ||
        len0 + len1 > CB_RAWREC_MAX_LEN || (n0 > 0 && hdr0 == NULL) || (n1 > 0 && hdr1 == NULL)) {
        return CB_ERR_ARG;
    }
    memset(r, 0, sizeof *r);
    r->len[0] = len0;
    r->len[1] = len1;
    r->f[0] = open_with_header(path0, hdr0, n0);
    if (r->f[0] == NULL) {
        return CB_ERR_IO;
    }
    if (path1 != NULL) {
        r->f[1] = open_with_header(path1, hdr1, n1);
        if (r->f[1] == NULL) {
            fclose(r->f[0]);
            r->f[0] = NULL;
            return CB_ERR_IO;
        }
    }
    atomic_store(&r->run, 1);
    if (pthread_create(&r->thread, NULL, writer, r) != 0) {
        for (int k = 0; k < 2; ++k) {
            if (r->f[k] != NULL) {
                fclose(r->f[k]);
                r->f[k] = NULL;
            }
        }
        fprintf(stderr, "recorder: no writer thread\n");
        return CB_ERR_IO;
    }
    r->started = 1;
    return CB_OK;
}

int cb_rawrec_stop(cb_rawrec_t *r, cb_rawrec_stats_t *st)
{
    if (r == NULL || !r->started) {
        return CB_OK;
    }
    atomic_store(&r->run, 0);
    pthread_join(r->thread, NULL);
    r->started = 0;
    for (int k = 0; k < 2; ++k) {
        if (r->f[k] != NULL && fclose(r->f[k]) != 0) {
            atomic_fetch_add(&r->errors, 1u);
        }
        r->f[k] = NULL;
    }
    if (st != NULL) {
        st->written = atomic_load(&r->written);
        st->dropped = atomic_load(&r->dropped);
        st->errors = atomic_load(&r->errors);
    }
    return atomic_load(&r->errors) ? CB_ERR_IO : CB_OK;
}
