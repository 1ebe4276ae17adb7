/**
 * @file cb_can_socketcan.c
 * @brief SocketCAN backend: AF_CAN raw socket with CAN FD frames enabled, non-blocking,
 *        kernel receive timestamps (SO_TIMESTAMP) and drop counter (SO_RXQ_OVFL).
 */
#include "port/cb_can_port.h"

#include <errno.h>
#include <fcntl.h>
#include <net/if.h>
#include <stdio.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <sys/uio.h>
#include <unistd.h>

#include <linux/can.h>
#include <linux/can/raw.h>

#ifndef CANFD_FDF
#define CANFD_FDF 0x04 /* struct canfd_frame.flags, Linux >= 6.2 */
#endif

/* The project's frame (cb_can_frame_t) and Linux's use the same ID and flag bits. */
_Static_assert(CB_CAN_EFF_FLAG == CAN_EFF_FLAG && CB_CAN_RTR_FLAG == CAN_RTR_FLAG &&
                   CB_CAN_ERR_FLAG == CAN_ERR_FLAG && CB_CAN_FL_BRS == CANFD_BRS &&
                   CB_CAN_FL_ESI == CANFD_ESI && CB_CAN_FL_FDF == CANFD_FDF,
               "cb_can_frame_t bits differ from <linux/can.h>");

static void to_linux(const cb_can_frame_t *f, struct canfd_frame *g)
{
    memset(g, 0, sizeof(*g));
    g->can_id = f->can_id;
    g->len = f->len > CANFD_MAX_DLEN ? CANFD_MAX_DLEN : f->len;
    g->flags = (uint8_t)(f->flags & (CANFD_BRS | CANFD_ESI)); /* FDF is implied by the MTU */
    memcpy(g->data, f->data, g->len);
}

int cb_can_socketcan_from_linux(const void *buf, size_t n, cb_can_frame_t *f)
{
    if (buf == NULL || f == NULL || (n != CAN_MTU && n != CANFD_MTU)) {
        return CB_ERR_IO;
    }
    memset(f, 0, sizeof(*f));
    if (n == CANFD_MTU) {
        struct canfd_frame g;
        memcpy(&g, buf, sizeof(g));
        f->can_id = g.can_id;
        f->len = g.len > CANFD_MAX_DLEN ? CANFD_MAX_DLEN : g.len;
        f->flags = (uint8_t)((g.flags & (CANFD_BRS | CANFD_ESI)) | CB_CAN_FL_FDF);
        memcpy(f->data, g.data, f->len);
    } else {
        struct can_frame c;
        memcpy(&c, buf, sizeof(c));
        f->can_id = c.can_id;
        f->len = c.len > CAN_MAX_DLEN ? CAN_MAX_DLEN : c.len;
        memcpy(f->data, c.data, f->len);
    }
    return 1;
}

#ifndef SO_RXQ_OVFL
#define SO_RXQ_OVFL 40
#endif

static int fail(cb_can_port_t *p, int fd, int rc, const char *what)
{
    snprintf(p->errmsg + strlen(p->errmsg), sizeof(p->errmsg) - strlen(p->errmsg),
             "socketcan: %s: %s", what, strerror(errno));
    if (fd >= 0) {
        close(fd);
    }
    return rc;
}

int cb_can_socketcan_open(cb_can_port_t *p, const char *ifname)
{
    const int fd = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (fd < 0) {
        if (errno == EAFNOSUPPORT || errno == EPROTONOSUPPORT) {
            snprintf(p->errmsg, sizeof(p->errmsg),
                     "socketcan requested for %s, but this kernel has no AF_CAN "
                     "(socket(PF_CAN): %s). Load can/can-raw/vcan, or use the userspace bus: "
                     "%s=vbus",
                     ifname, strerror(errno), CB_CAN_BACKEND_ENV);
            return CB_ERR_UNSUPPORTED;
        }
        return fail(p, -1, CB_ERR_IO, "socket(PF_CAN)");
    }
    struct ifreq ifr;
    memset(&ifr, 0, sizeof(ifr));
    snprintf(ifr.ifr_name, sizeof(ifr.ifr_name), "%s", ifname);
    if (ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
        snprintf(p->errmsg, sizeof(p->errmsg),
                 "no CAN interface %s (ip link add dev %s type vcan; ip link set %s mtu 72 up): ",
                 ifname, ifname, ifname);
        return fail(p, fd, CB_ERR_IO, "SIOCGIFINDEX");
    }
    const int ifindex = ifr.ifr_ifindex;
    int mtu = 0;
    if (ioctl(fd, SIOCGIFMTU, &ifr) == 0) {
        mtu = ifr.ifr_mtu;
    }
    const int on = 1;
    if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof(on)) < 0) {
        return fail(p, fd, CB_ERR_IO, "CAN_RAW_FD_FRAMES");
    }
    if ((p->flags & CB_CAN_PORT_RECV_OWN) &&
        setsockopt(fd, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &on, sizeof(on)) < 0) {
        return fail(p, fd, CB_ERR_IO, "CAN_RAW_RECV_OWN_MSGS");
    }
    /* error frames too (every class): the fault shim's reports, a real controller's */
    const can_err_mask_t err_mask = CAN_ERR_MASK;
    if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof(err_mask)) < 0) {
        return fail(p, fd, CB_ERR_IO, "CAN_RAW_ERR_FILTER");
    }
    if (setsockopt(fd, SOL_SOCKET, SO_TIMESTAMP, &on, sizeof(on)) < 0) {
        return fail(p, fd, CB_ERR_IO, "SO_TIMESTAMP");
    }
    (void)setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof(on)); /* best effort */
    /* a deeper receive queue (about 1000 CAN FD frames) for readers that drain once per tick;
     * best effort: SO_RCVBUFFORCE needs CAP_NET_ADMIN, SO_RCVBUF is capped by rmem_max */
    const int rcvbuf = 1 << 20;
    if (setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &rcvbuf, sizeof(rcvbuf)) < 0) {
        (void)setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof(rcvbuf));
    }
    const int fl = fcntl(fd, F_GETFL, 0);
    if (fl < 0 || fcntl(fd, F_SETFL, fl | O_NONBLOCK) < 0) {
        return fail(p, fd, CB_ERR_IO, "O_NONBLOCK");
    }
    struct sockaddr_can addr;
    memset(&addr, 0, sizeof(addr));
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifindex;
    if (bind(fd, (struct sockaddr *)&addr, sizeof(addr)) < 0) {
        return fail(p, fd, CB_ERR_IO, "bind");
    }
    p->backend = CB_CAN_BACKEND_SOCKETCAN;
    p->fd = fd;
    p->caps = mtu == CANFD_MTU ? CB_CAN_CAP_FD : 0u;
    snprintf(p->desc, sizeof(p->desc), "socketcan (AF_CAN raw socket on %s, ifindex %d, %s)",
             ifname, ifindex, mtu == CANFD_MTU ? "CAN FD" : "classic CAN only: mtu 16");
    return CB_OK;
}

int cb_can_socketcan_send(cb_can_port_t *p, const cb_can_frame_t *f, int64_t t_us)
{
    (void)t_us; /* SocketCAN cannot carry the sender's time */
    const int fd_frame = (f->flags & CB_CAN_FL_FDF) || f->len > CAN_MAX_DLEN;
    ssize_t n;
    if (fd_frame) {
        struct canfd_frame g;
        to_linux(f, &g);
        n = write(p->fd, &g, CANFD_MTU);
        if (n == CANFD_MTU) {
            p->stats.tx_frames++;
            return CB_OK;
        }
    } else {
        struct can_frame c;
        memset(&c, 0, sizeof(c));
        c.can_id = f->can_id;
        c.len = f->len;
        memcpy(c.data, f->data, f->len);
        n = write(p->fd, &c, CAN_MTU);
        if (n == CAN_MTU) {
            p->stats.tx_frames++;
            return CB_OK;
        }
    }
    p->stats.tx_errors++;
    if (n < 0 && errno == EINVAL && fd_frame) {
        snprintf(p->errmsg, sizeof(p->errmsg),
                 "socketcan: %s does not take CAN FD frames (ip link set %s mtu 72)", p->ifname,
                 p->ifname);
    } else {
        snprintf(p->errmsg, sizeof(p->errmsg), "socketcan: write(%s): %s", p->ifname,
                 n < 0 ? strerror(errno) : "short write");
    }
    return CB_ERR_IO;
}

int cb_can_socketcan_recv(cb_can_port_t *p, cb_can_frame_t *f, int64_t *t_us)
{
    struct canfd_frame g;
    struct iovec iov = {.iov_base = &g, .iov_len = sizeof(g)};
    union {
        char buf[CMSG_SPACE(sizeof(struct timeval)) + CMSG_SPACE(sizeof(uint32_t))];
        struct cmsghdr align;
    } ctrl;
    struct msghdr msg;
    memset(&msg, 0, sizeof(msg));
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = ctrl.buf;
    msg.msg_controllen = sizeof(ctrl.buf);
    const ssize_t n = recvmsg(p->fd, &msg, MSG_DONTWAIT);
    if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) {
            return 0;
        }
        p->stats.rx_errors++;
        snprintf(p->errmsg, sizeof(p->errmsg), "socketcan: recvmsg(%s): %s", p->ifname,
                 strerror(errno));
        return CB_ERR_IO;
    }
    if (cb_can_socketcan_from_linux(&g, (size_t)n, f) != 1) {
        p->stats.rx_errors++;
        snprintf(p->errmsg, sizeof(p->errmsg), "socketcan: %s: odd read of %zd bytes", p->ifname,
                 n);
        return CB_ERR_IO;
    }
    int64_t ts = 0;
    for (struct cmsghdr *c = CMSG_FIRSTHDR(&msg); c != NULL; c = CMSG_NXTHDR(&msg, c)) {
        if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_TIMESTAMP) {
            struct timeval tv;
            memcpy(&tv, CMSG_DATA(c), sizeof(tv));
            ts = (int64_t)tv.tv_sec * 1000000 + tv.tv_usec;
        } else if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL) {
            uint32_t drops;
            memcpy(&drops, CMSG_DATA(c), sizeof(drops));
            p->stats.rx_overruns += (uint32_t)(drops - p->last_drops);
            p->last_drops = drops;
        }
    }
    *t_us = ts;
    p->stats.rx_frames++;
    return 1;
}

void cb_can_socketcan_close(cb_can_port_t *p)
{
    if (p->fd >= 0) {
        close(p->fd);
        p->fd = -1;
    }
}

const cb_can_backend_ops_t cb_can_socketcan_ops = {
    .name = "socketcan",
    .id = CB_CAN_BACKEND_SOCKETCAN,
    .open = cb_can_socketcan_open,
    .send = cb_can_socketcan_send,
    .recv = cb_can_socketcan_recv,
    .close = cb_can_socketcan_close,
    .pending = NULL, /* the socket is poll(2)ed */
};
