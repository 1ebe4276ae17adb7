/* Flight recorder: wait-free ring from the control loop, file writes on a side thread. */
#include "cb_recorder.h"

#include <string.h>
#include <time.h>

#include "cb_status.h"

static void drain(cb_rec_t *r)
{
    while (tlm_queue_pop(&r->q, &r->pop)) {
        const int n = tlm_encode(r->pop.kind, &r->pop.u, r->enc, (int)sizeof r->enc);
        const uint32_t len = (uint32_t)n;
        if (n <= 0 || fwrite(&len, sizeof len, 1, r->f) != 1 ||
            fwrite(r->enc, 1, (size_t)n, r->f) != (size_t)n) {
            atomic_fetch_add(&r->errors, 1u);
            continue;
        }
        atomic_fetch_add(&r->written, 1u);
    }
}

static void *writer(void *arg)
{
    cb_rec_t *r = arg;
    const struct timespec ms = {0, 1000000};
    while (atomic_load(&r->run)) {
        drain(r);
        nanosleep(&ms, NULL);
    }
    drain(r); /* what was pushed before stop */
    return NULL;
}

int cb_rec_start(cb_rec_t *r, const char *path)
{
    if (r == NULL || path == NULL) {
        return CB_ERR_ARG;
    }
    memset(r, 0, sizeof *r);
    tlm_queue_init(&r->q);
    r->f = fopen(path, "wb");
    if (r->f == NULL) {
        fprintf(stderr, "flight recorder: cannot write %s\n", path);
        return CB_ERR_IO;
    }
    atomic_store(&r->run, 1);
    if (pthread_create(&r->thread, NULL, writer, r) != 0) {
        fclose(r->f);
        r->f = NULL;
        fprintf(stderr, "flight recorder: no writer thread\n");
        return CB_ERR_IO;
    }
    r->started = 1;
    return CB_OK;
}

int cb_rec_stop(cb_rec_t *r, cb_rec_stats_t *st)
{
    if (r == NULL || !r->started) {
        return CB_OK;
    }
    atomic_store(&r->run, 0);
    pthread_join(r->thread, NULL);
    r->started = 0;
    if (fclose(r->f) != 0) {
        atomic_fetch_add(&r->errors, 1u);
    }
    r->f = NULL;
    if (st != NULL) {
        st->written = atomic_load(&r->written);
        st->dropped = atomic_load(&r->dropped);
        st->errors = atomic_load(&r->errors);
    }
    return atomic_load(&r->errors) ? CB_ERR_IO : CB_OK;
}
