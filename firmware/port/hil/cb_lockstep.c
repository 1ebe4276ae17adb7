/* Lockstep tick protocol over POSIX shared memory (see cb_lockstep.h). This is port-layer
 * code for the HIL target: it replaces the robot's hardware clock and analog wiring. */
#define _GNU_SOURCE
#include "cb_lockstep.h"

#include <errno.h>
#include <stddef.h>
#include <sched.h>
#include <fcntl.h>
#include <poll.h>
#include <sys/syscall.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

/** Polls (with sched_yield) before sleeping on the semaphore; measured with bench_lockstep.
 *  CB_LS_SPIN=<n> overrides it (0: sleep at once): one run alone is fastest polling, several
 *  runs sharing the cores (campaigns) go further when the waiting processes sleep. */
#define CB_LS_SPIN_POLLS 200
#define CB_LS_SPIN_ENV "CB_LS_SPIN"

static int spin_polls(void)
{
    static int n = -1;
    if (n < 0) {
        const char *e = getenv(CB_LS_SPIN_ENV);
        char *end = NULL;
        long v = e ? strtol(e, &end, 10) : -1;
        n = (e && *e && end && *end == '\0' && v >= 0 && v <= 1000000) ? (int)v : CB_LS_SPIN_POLLS;
    }
    return n;
}

static const char *const s_role_names[CB_LS_N_ROLES] = {"joint firmware", "wbc firmware"};

const char *cb_ls_role_name(cb_ls_role_t role)
{
    return (role >= 0 && role < CB_LS_N_ROLES) ? s_role_names[role] : "?";
}

static void set_fault(cb_ls_shm_t *s, const char *msg)
{
    if (s->fault[0] == '\0') {
        snprintf(s->fault, sizeof s->fault, "%s", msg);
    }
}

static struct timespec deadline_ms(int timeout_ms)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts); /* sem_timedwait takes CLOCK_REALTIME */
    ts.tv_sec += timeout_ms / 1000;
    ts.tv_nsec += (long)(timeout_ms % 1000) * 1000000L;
    if (ts.tv_nsec >= 1000000000L) {
        ts.tv_sec += 1;
        ts.tv_nsec -= 1000000000L;
    }
    return ts;
}

/* Wait on a semaphore; poll briefly first, yielding the CPU between polls (the peer
 * usually answers within microseconds, a futex sleep/wake costs more than that, and on a
 * 2-core machine the peer may be waiting for this very core). */
static int sem_wait_ms(sem_t *sem, volatile int32_t *stop, int timeout_ms, cb_ls_t *watch_ls,
                       int watch_role)
{
    const int polls = spin_polls();
    for (int i = 0; i < polls; ++i) {
        if (sem_trywait(sem) == 0) {
            return 0;
        }
        if (*stop) {
            return -2;
        }
        sched_yield();
    }
    struct timespec dl = deadline_ms(timeout_ms);
    for (;;) {
        struct timespec slice = dl;
        /* polled only without a pidfd (the watcher thread wakes us otherwise) */
        const int watched =
            watch_ls != NULL && watch_ls->watch[watch_role] && watch_ls->pidfd[watch_role] < 0;
        if (watched) { /* short slices: a dead peer is noticed within CB_LS_DEAD_POLL_US */
            clock_gettime(CLOCK_REALTIME, &slice);
            slice.tv_nsec += CB_LS_DEAD_POLL_US * 1000L;
            if (slice.tv_nsec >= 1000000000L) {
                slice.tv_sec += 1;
                slice.tv_nsec -= 1000000000L;
            }
            if (slice.tv_sec > dl.tv_sec ||
                (slice.tv_sec == dl.tv_sec && slice.tv_nsec > dl.tv_nsec)) {
                slice = dl;
            }
        }
        if (sem_timedwait(sem, &slice) == 0) {
            return 0;
        }
        const int err = errno;
        if (err == EINTR) {
            if (*stop) {
                return -2;
            }
            continue;
        }
        if (*stop) {
            return -2;
        }
        if (watch_ls != NULL && cb_ls_peer_exited(watch_ls, (cb_ls_role_t)watch_role)) {
            return sem_trywait(sem) == 0 ? 0 : -3; /* it may have answered, then died */
        }
        if (err == ETIMEDOUT && watched) {
            struct timespec now;
            clock_gettime(CLOCK_REALTIME, &now);
            if (now.tv_sec < dl.tv_sec || (now.tv_sec == dl.tv_sec && now.tv_nsec < dl.tv_nsec)) {
                continue; /* only the slice ended */
            }
        }
        return -1;
    }
}

cb_status_t cb_ls_create(cb_ls_t *ls, const char *name)
{
    if (ls == NULL || name == NULL || name[0] != '/' || strlen(name) >= sizeof ls->name) {
        return CB_ERR_ARG;
    }
    memset(ls, 0, sizeof *ls);
    for (int r = 0; r < CB_LS_N_ROLES; ++r) {
        ls->pidfd[r] = -1;
    }
    ls->wake_fd[0] = ls->wake_fd[1] = -1;
    shm_unlink(name);
    int fd = shm_open(name, O_CREAT | O_EXCL | O_RDWR, 0600);
    if (fd < 0) {
        return CB_ERR_IO;
    }
    if (ftruncate(fd, (off_t)sizeof(cb_ls_shm_t)) != 0) {
        close(fd);
        shm_unlink(name);
        return CB_ERR_IO;
    }
    void *p = mmap(NULL, sizeof(cb_ls_shm_t), PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    close(fd);
    if (p == MAP_FAILED) {
        shm_unlink(name);
        return CB_ERR_IO;
    }
    cb_ls_shm_t *s = p;
    memset(s, 0, sizeof *s);
    for (int r = 0; r < CB_LS_N_ROLES; ++r) {
        if (sem_init(&s->go[r], 1, 0) != 0 || sem_init(&s->done[r], 1, 0) != 0) {
            munmap(p, sizeof *s);
            shm_unlink(name);
            return CB_ERR_IO;
        }
    }
    for (int r = 0; r < CB_LS_N_ROLES; ++r) {
        s->dead_t_us[r] = -1;
    }
    s->n_joints = CB_N_JOINTS;
    s->wbc_divisor = CB_WBC_DIVISOR;
    s->version = CB_LS_VERSION;
    __atomic_store_n(&s->magic, CB_LS_MAGIC, __ATOMIC_RELEASE); /* published last */
    ls->shm = s;
    ls->owner = 1;
    snprintf(ls->name, sizeof ls->name, "%s", name);
    return CB_OK;
}

cb_status_t cb_ls_validate_header(const void *seg, size_t size)
{
    if (seg == NULL || size < sizeof(cb_ls_shm_t)) {
        return CB_ERR_TIMEOUT; /* not (yet) sized by the emulator */
    }
    uint32_t h[4]; /* magic, version, n_joints, wbc_divisor */
    memcpy(h, seg, sizeof h);
    if (h[0] != CB_LS_MAGIC) {
        return CB_ERR_TIMEOUT; /* not (yet) published */
    }
    char fault[sizeof((const cb_ls_shm_t *)0)->fault];
    memcpy(fault, (const char *)seg + offsetof(cb_ls_shm_t, fault), sizeof fault);
    if (h[1] != CB_LS_VERSION || h[2] != CB_N_JOINTS || h[3] != CB_WBC_DIVISOR ||
        memchr(fault, '\0', sizeof fault) == NULL) {
        return CB_ERR_STATE;
    }
    return CB_OK;
}

cb_status_t cb_ls_attach(cb_ls_t *ls, const char *name, cb_ls_role_t role, int timeout_ms)
{
    if (ls == NULL || name == NULL || role < 0 || role >= CB_LS_N_ROLES ||
        strlen(name) >= sizeof ls->name) {
        return CB_ERR_ARG;
    }
    memset(ls, 0, sizeof *ls);
    for (int r = 0; r < CB_LS_N_ROLES; ++r) {
        ls->pidfd[r] = -1;
    }
    ls->wake_fd[0] = ls->wake_fd[1] = -1;
    for (int waited = 0;; waited += 10) {
        int fd = shm_open(name, O_RDWR, 0600);
        struct stat st;
        if (fd >= 0 && fstat(fd, &st) == 0 && (size_t)st.st_size >= sizeof(cb_ls_shm_t)) {
            void *p = mmap(NULL, sizeof(cb_ls_shm_t), PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
            close(fd);
            if (p == MAP_FAILED) {
                return CB_ERR_IO;
            }
            cb_ls_shm_t *s = p;
            if (__atomic_load_n(&s->magic, __ATOMIC_ACQUIRE) == CB_LS_MAGIC) {
                if (cb_ls_validate_header(s, sizeof *s) != CB_OK) {
                    munmap(p, sizeof *s);
                    return CB_ERR_STATE; /* built from a different model/config */
                }
                ls->shm = s;
                snprintf(ls->name, sizeof ls->name, "%s", name);
                s->pid[role] = (int32_t)getpid(); /* before the attached bit: the emulator
                                                     watches this pid */
                const int32_t was = __atomic_fetch_or(&s->attached, 1 << role, __ATOMIC_ACQ_REL);
                if (was & (1 << role)) { /* a new peer in that role (issue 21: a restarted
                                            WBC): the emulator takes it in between ticks */
                    __atomic_or_fetch(&s->rejoin, 1 << role, __ATOMIC_ACQ_REL);
                }
                return CB_OK;
            }
            munmap(p, sizeof *s);
        } else if (fd >= 0) {
            close(fd);
        }
        if (waited >= timeout_ms) {
            return CB_ERR_TIMEOUT;
        }
        usleep(10000);
    }
}

void cb_ls_close(cb_ls_t *ls)
{
    if (ls == NULL || ls->shm == NULL) {
        return;
    }
    if (ls->watcher_on) {
        const char c = 'q';
        if (write(ls->wake_fd[1], &c, 1) == 1) {
            pthread_join(ls->watcher, NULL);
        } else {
            pthread_detach(ls->watcher);
        }
        ls->watcher_on = 0;
    }
    for (int k = 0; k < 2; ++k) {
        if (ls->wake_fd[k] >= 0) {
            close(ls->wake_fd[k]);
            ls->wake_fd[k] = -1;
        }
    }
    for (int r = 0; r < CB_LS_N_ROLES; ++r) {
        if (ls->pidfd[r] >= 0) {
            close(ls->pidfd[r]);
            ls->pidfd[r] = -1;
        }
    }
    if (ls->owner) {
        cb_ls_stop(ls, "emulator closed the run");
        munmap(ls->shm, sizeof *ls->shm);
        shm_unlink(ls->name);
    } else {
        munmap(ls->shm, sizeof *ls->shm);
    }
    ls->shm = NULL;
}

cb_status_t cb_ls_wait_attached(cb_ls_t *ls, int role_mask, int timeout_ms)
{
    for (int waited = 0;; waited += 5) {
        int a = __atomic_load_n(&ls->shm->attached, __ATOMIC_ACQUIRE);
        if ((a & role_mask) == role_mask) {
            return CB_OK;
        }
        if (ls->shm->stop) {
            return CB_ERR_STATE;
        }
        if (waited >= timeout_ms) {
            char msg[128];
            for (int r = 0; r < CB_LS_N_ROLES; ++r) {
                if ((role_mask & (1 << r)) && !(a & (1 << r))) {
                    snprintf(msg, sizeof msg, "%s did not attach within %d ms",
                             cb_ls_role_name((cb_ls_role_t)r), timeout_ms);
                    set_fault(ls->shm, msg);
                    break;
                }
            }
            return CB_ERR_TIMEOUT;
        }
        usleep(5000);
    }
}

/* The watcher thread: blocks in poll() on the peers' pidfds; a peer that exits is flagged and
 * its `done` semaphore posted, which wakes the emulator's wait for it at once. */
static void *watcher_main(void *arg)
{
    cb_ls_t *ls = arg;
    for (;;) {
        struct pollfd pfd[1 + CB_LS_N_ROLES];
        int role_of[1 + CB_LS_N_ROLES], n = 0;
        pfd[n].fd = ls->wake_fd[0];
        pfd[n].events = POLLIN;
        role_of[n++] = -1;
        for (int r = 0; r < CB_LS_N_ROLES; ++r) {
            if (ls->pidfd[r] >= 0 && !__atomic_load_n(&ls->exited[r], __ATOMIC_ACQUIRE)) {
                pfd[n].fd = ls->pidfd[r];
                pfd[n].events = POLLIN;
                role_of[n++] = r;
            }
        }
        if (n == 1 && ls->shm->stop) {
            return NULL;
        }
        const int k = poll(pfd, (nfds_t)n, -1);
        if (k < 0) {
            if (errno == EINTR) {
                continue;
            }
            return NULL;
        }
        if (pfd[0].revents) { /* 'q': cb_ls_close; 'r': a rejoined peer, poll its pidfd */
            char c = 'q';
            if (read(ls->wake_fd[0], &c, 1) != 1 || c != 'r') {
                return NULL;
            }
            continue;
        }
        for (int i = 1; i < n; ++i) {
            if (pfd[i].revents & (POLLIN | POLLHUP | POLLERR)) {
                __atomic_store_n(&ls->exited[role_of[i]], 1, __ATOMIC_RELEASE);
                sem_post(&ls->shm->done[role_of[i]]); /* wake the wait for it */
            }
        }
    }
}

cb_status_t cb_ls_watch_peers(cb_ls_t *ls, int role_mask)
{
    if (ls == NULL || ls->shm == NULL) {
        return CB_ERR_ARG;
    }
    for (int r = 0; r < CB_LS_N_ROLES; ++r) {
        if (!(role_mask & (1 << r)) || ls->shm->pid[r] <= 0) {
            continue;
        }
#ifdef SYS_pidfd_open
        if (ls->pidfd[r] < 0) {
            ls->pidfd[r] = (int)syscall(SYS_pidfd_open, (pid_t)ls->shm->pid[r], 0);
        }
#endif
        ls->watch[r] = 1;
    }
    int any_fd = 0;
    for (int r = 0; r < CB_LS_N_ROLES; ++r) {
        any_fd |= ls->watch[r] && ls->pidfd[r] >= 0;
    }
    if (any_fd && !ls->watcher_on && pipe(ls->wake_fd) == 0) {
        if (pthread_create(&ls->watcher, NULL, watcher_main, ls) == 0) {
            ls->watcher_on = 1;
        } else { /* no thread: fall back to polling in the waits */
            for (int r = 0; r < CB_LS_N_ROLES; ++r) {
                if (ls->pidfd[r] >= 0) {
                    close(ls->pidfd[r]);
                    ls->pidfd[r] = -1;
                }
            }
        }
    }
    return CB_OK;
}

/* /proc fallback: the peer is gone or a zombie (it is not our child: its parent reaps it) */
static int proc_exited(int32_t pid)
{
    char path[64], buf[256];
    snprintf(path, sizeof path, "/proc/%d/stat", (int)pid);
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        return 1;
    }
    const size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = '\0';
    const char *p = strrchr(buf, ')');
    return p != NULL && (p[2] == 'Z' || p[2] == 'X');
}

int cb_ls_peer_exited(cb_ls_t *ls, cb_ls_role_t role)
{
    if (ls == NULL || ls->shm == NULL || role < 0 || role >= CB_LS_N_ROLES) {
        return 0;
    }
    if (ls->shm->dead & (1 << role)) {
        return 1;
    }
    if (!ls->watch[role]) {
        return 0;
    }
    if (ls->pidfd[role] >= 0) {
        return __atomic_load_n(&ls->exited[role], __ATOMIC_ACQUIRE);
    }
    return proc_exited(ls->shm->pid[role]);
}

int cb_ls_is_dead(const cb_ls_t *ls, cb_ls_role_t role)
{
    return ls != NULL && ls->shm != NULL && role >= 0 && role < CB_LS_N_ROLES &&
           (ls->shm->dead & (1 << role)) != 0;
}

int cb_ls_rejoin_pending(const cb_ls_t *ls, cb_ls_role_t role)
{
    return ls != NULL && ls->shm != NULL && role >= 0 && role < CB_LS_N_ROLES &&
           (__atomic_load_n(&ls->shm->rejoin, __ATOMIC_ACQUIRE) & (1 << role)) != 0;
}

cb_status_t cb_ls_accept_rejoin(cb_ls_t *ls, cb_ls_role_t role, int timeout_ms)
{
    if (ls == NULL || ls->shm == NULL || role < 0 || role >= CB_LS_N_ROLES ||
        !(ls->shm->dead & (1 << role))) {
        return CB_ERR_ARG;
    }
    cb_ls_shm_t *s = ls->shm;
    for (int waited = 0; !(__atomic_load_n(&s->rejoin, __ATOMIC_ACQUIRE) & (1 << role)); ++waited) {
        if (s->stop) {
            return CB_ERR_STATE;
        }
        if (waited >= timeout_ms) {
            char msg[128];
            snprintf(msg, sizeof msg, "no new %s attached within %d ms (rejoin)",
                     cb_ls_role_name(role), timeout_ms);
            set_fault(s, msg);
            return CB_ERR_TIMEOUT;
        }
        usleep(1000);
    }
    /* the dead peer's leftovers: the watcher's wake-up post, an ack it gave before dying */
    while (sem_trywait(&s->go[role]) == 0) {
    }
    while (sem_trywait(&s->done[role]) == 0) {
    }
    /* the old pidfd left the watcher's poll set when it fired (exited = 1) */
    if (ls->pidfd[role] >= 0) {
        close(ls->pidfd[role]);
        ls->pidfd[role] = -1;
    }
    __atomic_store_n(&ls->exited[role], 0, __ATOMIC_RELEASE);
    s->dead_t_us[role] = -1;
    __atomic_and_fetch(&s->rejoin, ~(1 << role), __ATOMIC_ACQ_REL);
    __atomic_and_fetch(&s->dead, ~(1 << role), __ATOMIC_ACQ_REL);
    s->n_rejoined[role]++;
    const int was_on = ls->watcher_on;
    cb_ls_watch_peers(ls, 1 << role); /* a pidfd on the new pid (s->pid, written at attach) */
    if (was_on && ls->pidfd[role] >= 0) {
        const char c = 'r';
        if (write(ls->wake_fd[1], &c, 1) != 1) { /* cannot wake it: poll /proc instead */
            close(ls->pidfd[role]);
            ls->pidfd[role] = -1;
        }
    }
    return CB_OK;
}

cb_status_t cb_ls_go(cb_ls_t *ls, cb_ls_role_t role, uint64_t tick)
{
    if (ls->shm->stop) {
        return CB_ERR_STATE;
    }
    ls->shm->tick = tick;
    ls->shm->t_us = (int64_t)tick * CB_JOINT_PERIOD_US;
    __atomic_thread_fence(__ATOMIC_RELEASE);
    return sem_post(&ls->shm->go[role]) == 0 ? CB_OK : CB_ERR_IO;
}

cb_status_t cb_ls_wait_done(cb_ls_t *ls, cb_ls_role_t role, uint64_t tick, int timeout_ms)
{
    int r = sem_wait_ms(&ls->shm->done[role], &ls->shm->stop, timeout_ms, ls, role);
    char msg[160];
    if (r == -2 || (r == 0 && ls->shm->stop)) {
        return CB_ERR_STATE;
    }
    if (r == -3) {
        if (!(ls->shm->dead & (1 << role))) {
            ls->shm->dead_t_us[role] = (int64_t)tick * CB_JOINT_PERIOD_US;
            __atomic_or_fetch(&ls->shm->dead, 1 << role, __ATOMIC_ACQ_REL);
        }
        return CB_ERR_FAULT;
    }
    if (r != 0) {
        snprintf(msg, sizeof msg, "%s did not answer tick %llu within %d ms (dead or hung)",
                 cb_ls_role_name(role), (unsigned long long)tick, timeout_ms);
        set_fault(ls->shm, msg);
        return CB_ERR_TIMEOUT;
    }
    __atomic_thread_fence(__ATOMIC_ACQUIRE);
    if (ls->shm->ack[role] != tick && cb_ls_peer_exited(ls, role)) {
        r = -3; /* woken by the watcher: the peer died before answering this tick */
    }
    if (r == -3) {
        if (!(ls->shm->dead & (1 << role))) {
            ls->shm->dead_t_us[role] = (int64_t)tick * CB_JOINT_PERIOD_US;
            __atomic_or_fetch(&ls->shm->dead, 1 << role, __ATOMIC_ACQ_REL);
        }
        return CB_ERR_FAULT;
    }
    if (ls->shm->ack[role] != tick) {
        snprintf(msg, sizeof msg, "%s acknowledged tick %llu, expected %llu", cb_ls_role_name(role),
                 (unsigned long long)ls->shm->ack[role], (unsigned long long)tick);
        set_fault(ls->shm, msg);
        return CB_ERR_FRAME;
    }
    return CB_OK;
}

cb_status_t cb_ls_wait_go(cb_ls_t *ls, cb_ls_role_t role, uint64_t *tick, int timeout_ms)
{
    int r = sem_wait_ms(&ls->shm->go[role], &ls->shm->stop, timeout_ms, NULL, 0);
    if (r == -2 || (r == 0 && ls->shm->stop)) {
        return CB_ERR_STATE;
    }
    if (r != 0) {
        return CB_ERR_TIMEOUT;
    }
    __atomic_thread_fence(__ATOMIC_ACQUIRE);
    *tick = ls->shm->tick;
    return CB_OK;
}

cb_status_t cb_ls_done(cb_ls_t *ls, cb_ls_role_t role, uint64_t tick)
{
    ls->shm->ack[role] = tick;
    __atomic_thread_fence(__ATOMIC_RELEASE);
    return sem_post(&ls->shm->done[role]) == 0 ? CB_OK : CB_ERR_IO;
}

void cb_ls_stop(cb_ls_t *ls, const char *why)
{
    if (ls == NULL || ls->shm == NULL) {
        return;
    }
    if (why != NULL) {
        set_fault(ls->shm, why);
    }
    ls->shm->stop = 1;
    __atomic_thread_fence(__ATOMIC_SEQ_CST);
    for (int r = 0; r < CB_LS_N_ROLES; ++r) {
        sem_post(&ls->shm->go[r]);
        sem_post(&ls->shm->done[r]);
    }
}

double cb_ls_cpu_s(void)
{
    struct rusage u;
    if (getrusage(RUSAGE_SELF, &u) != 0) {
        return -1.0;
    }
    return (double)u.ru_utime.tv_sec + 1e-6 * (double)u.ru_utime.tv_usec +
           (double)u.ru_stime.tv_sec + 1e-6 * (double)u.ru_stime.tv_usec;
}
