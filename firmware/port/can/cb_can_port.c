/**
 * @file cb_can_port.c
 * @brief Backend selection and dispatch of the CAN port layer (cb_can_port.h): every call goes
 *        through the function table (cb_can_backend_ops_t) of the port's backend.
 */
#define _GNU_SOURCE /* ppoll */
#include "port/cb_can_port.h"

#include <poll.h>
#include <stdio.h>
#include <time.h>
#include <stdlib.h>
#include <string.h>

const char *cb_can_backend_configured(void)
{
    const char *e = getenv(CB_CAN_BACKEND_ENV);
    return (e != NULL && e[0] != '\0') ? e : CB_CAN_BACKEND_DEFAULT;
}

/* the backends this build has, by name (CB_CAN_BACKEND) and by id (p->backend) */
static const cb_can_backend_ops_t *const s_backends[] = {&cb_can_socketcan_ops, &cb_can_vbus_ops};
#define N_BACKENDS (sizeof s_backends / sizeof s_backends[0])

static const cb_can_backend_ops_t *ops_named(const char *name)
{
    for (size_t i = 0; i < N_BACKENDS; ++i) {
        if (strcmp(s_backends[i]->name, name) == 0) {
            return s_backends[i];
        }
    }
    return NULL;
}

static const cb_can_backend_ops_t *ops_of(const cb_can_port_t *p)
{
    for (size_t i = 0; i < N_BACKENDS; ++i) {
        if (s_backends[i]->id == p->backend) {
            return s_backends[i];
        }
    }
    return NULL; /* CB_CAN_BACKEND_NONE: not open */
}

static int ifname_ok(const char *s)
{
    size_t n = 0;
    for (; s[n] != '\0'; ++n) {
        const char c = s[n];
        if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
              c == '_')) {
            return 0;
        }
    }
    return n >= 1 && n < CB_CAN_IFNAME_MAX;
}

int cb_can_port_open(cb_can_port_t *p, const char *backend, const char *ifname, unsigned flags)
{
    if (p == NULL) {
        return CB_ERR_ARG;
    }
    memset(p, 0, sizeof(*p));
    p->fd = -1;
    p->flags = flags;
    if (backend == NULL) {
        backend = cb_can_backend_configured();
    }
    int rc;
    const cb_can_backend_ops_t *ops = ops_named(backend);
    if (ifname == NULL || !ifname_ok(ifname)) {
        snprintf(p->errmsg, sizeof(p->errmsg),
                 "bad CAN interface name \"%s\" (1..15 characters of [A-Za-z0-9_])",
                 ifname ? ifname : "(null)");
        rc = CB_ERR_ARG;
    } else if (ops != NULL) {
        snprintf(p->ifname, sizeof(p->ifname), "%s", ifname);
        rc = ops->open(p, ifname);
    } else {
        snprintf(p->errmsg, sizeof(p->errmsg), "unknown CAN backend \"%.64s\" (%s=socketcan|vbus)",
                 backend, CB_CAN_BACKEND_ENV);
        rc = CB_ERR_ARG;
    }
    if (!(flags & CB_CAN_PORT_QUIET)) {
        if (rc == CB_OK) {
            fprintf(stderr, "CAN backend: %s\n", p->desc);
        } else {
            fprintf(stderr, "CAN backend: ERROR: %s\n", p->errmsg);
        }
    }
    if (rc != CB_OK) {
        p->backend = CB_CAN_BACKEND_NONE;
    }
    return rc;
}

int cb_can_port_send(cb_can_port_t *p, const cb_can_frame_t *f, int64_t t_us)
{
    if (p != NULL && f != NULL && p->hook != NULL && p->hook->send != NULL) {
        return p->hook->send(p, f, t_us);
    }
    return cb_can_port_send_raw(p, f, t_us);
}

int cb_can_port_poll(cb_can_port_t *p, int64_t now_us)
{
    if (p == NULL) {
        return CB_ERR_ARG;
    }
    return p->hook != NULL && p->hook->poll != NULL ? p->hook->poll(p, now_us) : CB_OK;
}

int cb_can_port_send_raw(cb_can_port_t *p, const cb_can_frame_t *f, int64_t t_us)
{
    if (p == NULL || f == NULL) {
        return CB_ERR_ARG;
    }
    /* valid payload lengths: 0..8 (classic or FD), 12, 16, 20, 24, 32, 48, 64 (FD) */
    const int fd_len = f->len == 12 || f->len == 16 || f->len == 20 || f->len == 24 ||
                       f->len == 32 || f->len == 48 || f->len == 64;
    if (f->len > CB_CAN_MAX_DLEN && !fd_len) {
        p->stats.tx_errors++;
        return CB_ERR_ARG;
    }
    const cb_can_backend_ops_t *ops = ops_of(p);
    return ops != NULL ? ops->send(p, f, t_us) : CB_ERR_STATE;
}

int cb_can_port_recv(cb_can_port_t *p, cb_can_frame_t *f, int64_t *t_us)
{
    if (p == NULL || f == NULL || t_us == NULL) {
        return CB_ERR_ARG;
    }
    const cb_can_backend_ops_t *ops = ops_of(p);
    return ops != NULL ? ops->recv(p, f, t_us) : CB_ERR_STATE;
}

static int64_t mono_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

#define WAIT_MAX_PORTS 64
#define WAIT_VBUS_STEP_US 50

int cb_can_port_wait(cb_can_port_t *const ports[], int n, int64_t timeout_us)
{
    if (ports == NULL || n <= 0 || n > WAIT_MAX_PORTS) {
        return CB_ERR_ARG;
    }
    struct pollfd pfd[WAIT_MAX_PORTS];
    const cb_can_backend_ops_t *ops[WAIT_MAX_PORTS];
    int nfd = 0, nvbus = 0; /* nvbus: ports checked by ops->pending (vbus rings) */
    for (int i = 0; i < n; ++i) {
        ops[i] = ports[i] != NULL ? ops_of(ports[i]) : NULL;
        if (ops[i] == NULL) {
            return CB_ERR_ARG;
        }
        if (ops[i]->pending == NULL) {
            pfd[nfd].fd = ports[i]->fd;
            pfd[nfd].events = POLLIN;
            pfd[nfd].revents = 0;
            nfd++;
        } else {
            nvbus++;
        }
    }
    const int64_t end = mono_us() + (timeout_us > 0 ? timeout_us : 0);
    for (;;) {
        int ready = 0;
        for (int i = 0; i < n; ++i) {
            ready += ops[i]->pending != NULL && ops[i]->pending(ports[i]);
        }
        const int64_t left = end - mono_us();
        struct timespec step = {0, 0};
        if (ready == 0 && left > 0 && nvbus == 0) { /* only sockets: block in ppoll */
            step.tv_sec = (time_t)(left / 1000000);
            step.tv_nsec = (long)(left % 1000000) * 1000L;
        }
        if (nfd > 0) {
            const int rc = ppoll(pfd, (nfds_t)nfd, &step, NULL);
            if (rc < 0) {
                return CB_ERR_IO;
            }
            ready += rc;
        }
        if (ready > 0 || mono_us() >= end) {
            return ready;
        }
        if (nvbus > 0) {
            const struct timespec ts = {0, WAIT_VBUS_STEP_US * 1000L};
            nanosleep(&ts, NULL);
        }
    }
}

void cb_can_port_close(cb_can_port_t *p)
{
    if (p == NULL) {
        return;
    }
    const cb_can_backend_ops_t *ops = ops_of(p);
    if (ops != NULL) {
        ops->close(p);
    }
    p->backend = CB_CAN_BACKEND_NONE;
}

unsigned cb_can_port_caps(const cb_can_port_t *p)
{
    return p != NULL ? p->caps : 0u;
}
