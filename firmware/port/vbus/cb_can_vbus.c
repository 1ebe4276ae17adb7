/**
 * @file cb_can_vbus.c
 * @brief Userspace virtual CAN bus: a broadcast ring of frame records in POSIX shared memory.
 *
 * Layout of /dev/shm/cb_vbus_<ifname>: a header (magic, version, geometry, the ticket counter
 * `head`, the port-id counter) followed by CB_VBUS_SLOTS slots. A record is 11 64-bit words:
 * the sender's t_us, the sender's port id, and the 72-byte `cb_can_frame_t`.
 *
 * Writers (any number of processes): take a ticket t = head++ (atomic), then write slot
 * t % N as a seqlock: seq = 2t+1 (busy), words, seq = 2t+2 (done, release).
 * Readers keep their own next ticket r: the slot is theirs when seq == 2r+2; they copy the words
 * and re-check seq (a change means it was overwritten while copying: counted as an overrun).
 * A reader more than N tickets behind head skips to head - N and counts what it skipped.
 * A ticket whose writer has not finished is waited for (recv returns 0) unless the reader is
 * already N/2 behind, in which case it is given up (writer died) and counted.
 *
 * All shared words are C11 atomics (relaxed data words + fences), so there is no data race.
 */
#include "port/cb_can_port.h"

#include <errno.h>
#include <fcntl.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#define VBUS_MAGIC 0x3153554256424331ull /* "1CBVBUS1" little endian-ish tag */
#define VBUS_VERSION 1u
#define VBUS_WORDS 11u
#define VBUS_SHM_PREFIX "/cb_vbus_"

_Static_assert((CB_VBUS_SLOTS & (CB_VBUS_SLOTS - 1u)) == 0, "CB_VBUS_SLOTS: power of two");
_Static_assert(sizeof(cb_can_frame_t) == 72, "cb_can_frame_t is 72 bytes");

typedef struct {
    _Atomic uint64_t seq;
    _Atomic uint64_t w[VBUS_WORDS];
} vbus_slot_t;

typedef struct {
    _Atomic uint64_t magic;
    uint32_t version;
    uint32_t nslots;
    uint32_t slot_size;
    uint32_t words;
    _Atomic uint32_t next_port_id;
    uint32_t reserved;
    char pad0[64 - 32];
    _Atomic uint64_t head; /* next ticket; own cache line */
    char pad1[64 - 8];
    vbus_slot_t slots[];
} vbus_shm_t;

_Static_assert(sizeof(vbus_shm_t) == 128, "vbus header layout");

static size_t vbus_size(void)
{
    return sizeof(vbus_shm_t) + (size_t)CB_VBUS_SLOTS * sizeof(vbus_slot_t);
}

/* /cb_vbus_<ifname>, or /cb_vbus_<ns>.<ifname> with CB_CAN_NS=<ns>: a run's private set of
 * buses, so that any number of HIL runs can share one machine (like network namespaces with
 * their own vcan0). Returns 0, or -1 if the namespace is not [A-Za-z0-9_-]{1,24}. */
static int shm_name(char *buf, size_t n, const char *ifname)
{
    const char *ns = getenv(CB_CAN_NS_ENV);
    if (ns == NULL || ns[0] == '\0') {
        snprintf(buf, n, "%s%s", VBUS_SHM_PREFIX, ifname);
        return 0;
    }
    size_t len = strlen(ns);
    if (len > 24) {
        return -1;
    }
    for (size_t i = 0; i < len; ++i) {
        char ch = ns[i];
        if (!((ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') ||
              ch == '_' || ch == '-')) {
            return -1;
        }
    }
    snprintf(buf, n, "%s%s.%s", VBUS_SHM_PREFIX, ns, ifname);
    return 0;
}

int cb_can_vbus_unlink(const char *ifname)
{
    char name[64];
    if (ifname == NULL) {
        return CB_ERR_ARG;
    }
    if (shm_name(name, sizeof(name), ifname) != 0) {
        return CB_ERR_ARG;
    }
    return shm_unlink(name) == 0 ? CB_OK : CB_ERR_IO;
}

int cb_can_vbus_check_segment(unsigned uid, unsigned mode, int regular, unsigned my_uid, char *err,
                              int err_len)
{
    if (!regular) {
        snprintf(err, (size_t)err_len, "not a shared memory segment (a regular file)");
        return CB_ERR_STATE;
    }
    if (uid != my_uid) {
        snprintf(err, (size_t)err_len, "owned by uid %u, not by this user (uid %u): refused", uid,
                 my_uid);
        return CB_ERR_STATE;
    }
    if (mode & 077u) {
        snprintf(err, (size_t)err_len,
                 "mode %03o lets other users read or write the bus: refused (expected 600)",
                 mode & 0777u);
        return CB_ERR_STATE;
    }
    return CB_OK;
}

static void sleep_ms(long ms)
{
    const struct timespec ts = {0, ms * 1000000L};
    nanosleep(&ts, NULL);
}

int cb_can_vbus_open(cb_can_port_t *p, const char *ifname)
{
    char name[64];
    if (shm_name(name, sizeof(name), ifname) != 0) {
        snprintf(p->errmsg, sizeof(p->errmsg), "vbus: %s must be 1-24 characters of [A-Za-z0-9_-]",
                 CB_CAN_NS_ENV);
        return CB_ERR_ARG;
    }
    const size_t size = vbus_size();
    int created = 1;
    /* 0600: only this user's processes may join (the frames bypass the command signing) */
    int fd = shm_open(name, O_RDWR | O_CREAT | O_EXCL | O_NOFOLLOW, 0600);
    if (fd < 0 && errno == EEXIST) {
        created = 0;
        fd = shm_open(name, O_RDWR | O_NOFOLLOW, 0);
    }
    if (fd < 0) {
        snprintf(p->errmsg, sizeof(p->errmsg), "vbus: shm_open(%s): %s", name, strerror(errno));
        return CB_ERR_IO;
    }
    {
        struct stat st0;
        char why[96] = "";
        if (fstat(fd, &st0) != 0) {
            snprintf(why, sizeof why, "fstat: %s", strerror(errno));
        } else {
            (void)cb_can_vbus_check_segment((unsigned)st0.st_uid, (unsigned)st0.st_mode,
                                            S_ISREG(st0.st_mode), (unsigned)geteuid(), why,
                                            (int)sizeof why);
        }
        if (why[0] != '\0') {
            snprintf(p->errmsg, sizeof(p->errmsg), "vbus: /dev/shm%s: %s", name, why);
            close(fd);
            return CB_ERR_IO;
        }
    }
    if (created && ftruncate(fd, (off_t)size) != 0) {
        snprintf(p->errmsg, sizeof(p->errmsg), "vbus: ftruncate(%s): %s", name, strerror(errno));
        close(fd);
        shm_unlink(name);
        return CB_ERR_IO;
    }
    if (!created) {
        /* the creator may still be sizing it (size 0): wait up to 2 s */
        struct stat st;
        int tries = 0;
        while (fstat(fd, &st) == 0 && st.st_size == 0 && tries++ < 200) {
            sleep_ms(10);
        }
        if ((size_t)st.st_size != size) {
            snprintf(p->errmsg, sizeof(p->errmsg),
                     "vbus: /dev/shm%s has size %lld, expected %zu (another version?): remove it",
                     name, (long long)st.st_size, size);
            close(fd);
            return CB_ERR_IO;
        }
    }
    void *m = mmap(NULL, size, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    if (m == MAP_FAILED) {
        snprintf(p->errmsg, sizeof(p->errmsg), "vbus: mmap(%s): %s", name, strerror(errno));
        close(fd);
        return CB_ERR_IO;
    }
    vbus_shm_t *h = m;
    if (created) {
        h->version = VBUS_VERSION;
        h->nslots = CB_VBUS_SLOTS;
        h->slot_size = (uint32_t)sizeof(vbus_slot_t);
        h->words = VBUS_WORDS;
        atomic_store_explicit(&h->next_port_id, 1u, memory_order_relaxed);
        atomic_store_explicit(&h->head, 0u, memory_order_relaxed);
        atomic_store_explicit(&h->magic, VBUS_MAGIC, memory_order_release);
    } else {
        int tries = 0;
        while (atomic_load_explicit(&h->magic, memory_order_acquire) != VBUS_MAGIC &&
               tries++ < 200) {
            sleep_ms(10);
        }
        if (atomic_load_explicit(&h->magic, memory_order_acquire) != VBUS_MAGIC ||
            h->version != VBUS_VERSION || h->nslots != CB_VBUS_SLOTS ||
            h->slot_size != sizeof(vbus_slot_t) || h->words != VBUS_WORDS) {
            snprintf(p->errmsg, sizeof(p->errmsg),
                     "vbus: /dev/shm%s is not a version-%u vbus of %u slots: remove it", name,
                     VBUS_VERSION, CB_VBUS_SLOTS);
            munmap(m, size);
            close(fd);
            return CB_ERR_IO;
        }
    }
    p->backend = CB_CAN_BACKEND_VBUS;
    p->caps = CB_CAN_CAP_SENDER_TIME | CB_CAN_CAP_FD;
    p->fd = fd;
    p->shm = m;
    p->shm_size = size;
    p->port_id = atomic_fetch_add_explicit(&h->next_port_id, 1u, memory_order_relaxed);
    p->rd = atomic_load_explicit(&h->head, memory_order_acquire); /* frames from now on */
    snprintf(p->desc, sizeof(p->desc), "vbus (userspace, /dev/shm%s, %s, port %u)", name,
             created ? "created" : "joined", p->port_id);
    return CB_OK;
}

int cb_can_vbus_send(cb_can_port_t *p, const cb_can_frame_t *f, int64_t t_us)
{
    vbus_shm_t *h = p->shm;
    uint64_t w[VBUS_WORDS];
    cb_can_frame_t g;
    memset(&g, 0, sizeof(g));
    g.can_id = f->can_id;
    g.len = f->len;
    g.flags = f->flags;
    if ((f->flags & CB_CAN_FL_FDF) || f->len > CB_CAN_MAX_DLEN) {
        g.flags |= CB_CAN_FL_FDF;
    } else {
        g.flags = 0; /* classic frame: no FD flags */
    }
    memcpy(g.data, f->data, f->len);
    w[0] = (uint64_t)t_us;
    w[1] = p->port_id;
    memcpy(&w[2], &g, sizeof(g));
    const uint64_t t = atomic_fetch_add_explicit(&h->head, 1u, memory_order_relaxed);
    vbus_slot_t *s = &h->slots[t & (CB_VBUS_SLOTS - 1u)];
    atomic_store_explicit(&s->seq, 2u * t + 1u, memory_order_relaxed);
    atomic_thread_fence(memory_order_release);
    for (unsigned i = 0; i < VBUS_WORDS; ++i) {
        atomic_store_explicit(&s->w[i], w[i], memory_order_relaxed);
    }
    atomic_store_explicit(&s->seq, 2u * t + 2u, memory_order_release);
    p->stats.tx_frames++;
    return CB_OK;
}

int cb_can_vbus_recv(cb_can_port_t *p, cb_can_frame_t *f, int64_t *t_us)
{
    vbus_shm_t *h = p->shm;
    for (;;) {
        const uint64_t head = atomic_load_explicit(&h->head, memory_order_acquire);
        if (p->rd >= head) {
            return 0;
        }
        if (head - p->rd > CB_VBUS_SLOTS) {
            p->stats.rx_overruns += head - p->rd - CB_VBUS_SLOTS;
            p->rd = head - CB_VBUS_SLOTS;
        }
        vbus_slot_t *s = &h->slots[p->rd & (CB_VBUS_SLOTS - 1u)];
        const uint64_t want = 2u * p->rd + 2u;
        const uint64_t s1 = atomic_load_explicit(&s->seq, memory_order_acquire);
        if (s1 != want) {
            if (s1 > want || head - p->rd > CB_VBUS_SLOTS / 2u) {
                /* overwritten by a newer ticket, or its writer never finished */
                p->stats.rx_overruns++;
                p->rd++;
                continue;
            }
            return 0; /* being written right now: try again later */
        }
        uint64_t w[VBUS_WORDS];
        for (unsigned i = 0; i < VBUS_WORDS; ++i) {
            w[i] = atomic_load_explicit(&s->w[i], memory_order_relaxed);
        }
        atomic_thread_fence(memory_order_acquire);
        const uint64_t s2 = atomic_load_explicit(&s->seq, memory_order_relaxed);
        p->rd++;
        if (s2 != s1) {
            p->stats.rx_overruns++;
            continue;
        }
        if ((uint32_t)w[1] == p->port_id && !(p->flags & CB_CAN_PORT_RECV_OWN)) {
            continue;
        }
        cb_can_frame_t g;
        memcpy(&g, &w[2], sizeof(g));
        if (g.len > ((g.flags & CB_CAN_FL_FDF) ? CB_CAN_FD_MAX_DLEN : CB_CAN_MAX_DLEN)) {
            p->stats.rx_errors++; /* not a frame any sender writes: a corrupt record */
            continue;
        }
        memset(g.data + g.len, 0, sizeof(g.data) - g.len);
        *f = g;
        *t_us = (int64_t)w[0];
        p->stats.rx_frames++;
        return 1;
    }
}

int cb_can_vbus_pending(const cb_can_port_t *p)
{
    const vbus_shm_t *h = p->shm;
    return atomic_load_explicit(&((vbus_shm_t *)h)->head, memory_order_acquire) > p->rd;
}

void cb_can_vbus_close(cb_can_port_t *p)
{
    if (p->shm != NULL) {
        munmap(p->shm, p->shm_size);
        p->shm = NULL;
    }
    if (p->fd >= 0) {
        close(p->fd);
        p->fd = -1;
    }
}

const cb_can_backend_ops_t cb_can_vbus_ops = {
    .name = "vbus",
    .id = CB_CAN_BACKEND_VBUS,
    .open = cb_can_vbus_open,
    .send = cb_can_vbus_send,
    .recv = cb_can_vbus_recv,
    .close = cb_can_vbus_close,
    .pending = cb_can_vbus_pending,
};
