/**
 * @file cb_can_port.c
 * @brief Backend selection and dispatch of the CAN port layer (cb_can_port.h).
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
    if (ifname == NULL || !ifname_ok(ifname)) {
        snprintf(p->errmsg, sizeof(p->errmsg),
                 "bad CAN interface name \"%s\" (1..15 characters of [A-Za-z0-9_])",
                 ifname ? ifname : "(null)");
        rc = CB_ERR_ARG;
    } else if (strcmp(backend, "socketcan") == 0) {
        snprintf(p->ifname, sizeof(p->ifname), "%s", ifname);
        rc = cb_can_socketcan_open(p, ifname);
    } else if (strcmp(backend, "vbus") == 0) {
        snprintf(p->ifname, sizeof(p->ifname), "%s", ifname);
        rc = cb_can_vbus_open(p, ifname);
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
    switch (p->backend) {
    case CB_CAN_BACKEND_SOCKETCAN: return cb_can_socketcan_send(p, f, t_us);
    case CB_CAN_BACKEND_VBUS: return cb_can_vbus_send(p, f, t_us);
    default: return CB_ERR_STATE;
    }
}

int cb_can_port_recv(cb_can_port_t *p, cb_can_frame_t *f, int64_t *t_us)
{
    if (p == NULL || f == NULL || t_us == NULL) {
        return CB_ERR_ARG;
    }
    switch (p->backend) {
    case CB_CAN_BACKEND_SOCKETCAN: return cb_can_socketcan_recv(p, f, t_us);
    case CB_CAN_BACKEND_VBUS: return cb_can_vbus_recv(p, f, t_us);
    default: return CB_ERR_STATE;
    }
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
    int nfd = 0, nvbus = 0;
    for (int i = 0; i < n; ++i) {
        if (ports[i] == NULL) {
            return CB_ERR_ARG;
        }
        if (ports[i]->backend == CB_CAN_BACKEND_SOCKETCAN) {
            pfd[nfd].fd = ports[i]->fd;
            pfd[nfd].events = POLLIN;
            pfd[nfd].revents = 0;
            nfd++;
        } else if (ports[i]->backend == CB_CAN_BACKEND_VBUS) {
            nvbus++;
        } else {
            return CB_ERR_ARG;
        }
    }
    const int64_t end = mono_us() + (timeout_us > 0 ? timeout_us : 0);
    for (;;) {
        int ready = 0;
        for (int i = 0; i < n; ++i) {
            ready += ports[i]->backend == CB_CAN_BACKEND_VBUS && cb_can_vbus_pending(ports[i]);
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
    switch (p->backend) {
    case CB_CAN_BACKEND_SOCKETCAN: cb_can_socketcan_close(p); break;
    case CB_CAN_BACKEND_VBUS: cb_can_vbus_close(p); break;
    default: break;
    }
    p->backend = CB_CAN_BACKEND_NONE;
}

unsigned cb_can_port_caps(const cb_can_port_t *p)
{
    return p != NULL ? p->caps : 0u;
}
