/**
 * @file cb_can_port.h
 * @brief CAN port layer: one interface, two backends (docs/can.md "Port layer").
 *
 *  - "socketcan": Linux AF_CAN raw socket (CAN FD enabled), for vcan0 on a laptop or can0 on a
 *    robot. Asking for it on a kernel without AF_CAN fails with CB_ERR_UNSUPPORTED and a
 *    message; there is no silent fallback.
 *  - "vbus": userspace virtual bus for kernels without AF_CAN: a broadcast ring of
 *    `cb_can_frame_t` records in POSIX shared memory (/dev/shm/cb_vbus_<ifname>), shared by
 *    processes on the host. Multi-producer safe, every reader sees every frame (except its own,
 *    like SocketCAN, unless CB_CAN_PORT_RECV_OWN), a reader that falls behind by more than
 *    CB_VBUS_SLOTS frames loses the oldest ones and counts them (stats.rx_overruns).
 *
 * Everything above this interface is identical for both backends. Objects are caller-owned;
 * nothing is allocated. Calls are non-blocking. A port is used by one thread.
 *
 * Timestamps: send() takes the sender's time t_us (in the HIL, simulated time from the
 * emulator). vbus stores it in the record and recv() returns it unchanged, so recorded traces
 * are reproducible. SocketCAN cannot carry it: recv() returns the kernel receive time
 * (CLOCK_REALTIME, us) instead. cb_can_port_caps() tells which.
 */
#ifndef CB_CAN_PORT_H
#define CB_CAN_PORT_H

#include <stddef.h>
#include <stdint.h>

#include "can/cb_can_frames.h"
#include "cb_status.h"

/** Environment variable naming the backend ("socketcan" | "vbus"). */
#define CB_CAN_BACKEND_ENV "CB_CAN_BACKEND"
/** vbus only: a namespace for the bus names (/dev/shm/cb_vbus_<ns>.<ifname>), one per run. */
#define CB_CAN_NS_ENV "CB_CAN_NS"
/** Backend used when neither the app nor CB_CAN_BACKEND names one. */
#define CB_CAN_BACKEND_DEFAULT "vbus"
/** Ring size of a vbus (frames, power of two): about 1 s of one bus's traffic (8 frames/ms). */
#define CB_VBUS_SLOTS 8192u
#define CB_CAN_IFNAME_MAX 16 /* IFNAMSIZ */
#define CB_CAN_PORT_TEXT_MAX 256

typedef enum {
    CB_CAN_BACKEND_NONE = 0,
    CB_CAN_BACKEND_SOCKETCAN = 1,
    CB_CAN_BACKEND_VBUS = 2,
} cb_can_backend_t;

/** open() flags */
#define CB_CAN_PORT_QUIET 0x1u    /**< do not print the "CAN backend: ..." line */
#define CB_CAN_PORT_RECV_OWN 0x2u /**< also receive the frames this port sent */

/** caps() bits */
#define CB_CAN_CAP_SENDER_TIME 0x1u /**< recv() returns the sender's t_us (vbus) */
#define CB_CAN_CAP_FD 0x2u          /**< CAN FD frames can be sent */

typedef struct {
    uint64_t tx_frames;
    uint64_t rx_frames;
    uint64_t rx_overruns; /**< frames this port missed (ring overwritten / kernel queue full) */
    uint64_t tx_errors;
    uint64_t rx_errors;
} cb_can_port_stats_t;

struct cb_can_port;
/** Send-side hook of a port (the HIL fault shim, firmware/port/can/cb_can_fault.h): when set,
 *  cb_can_port_send() hands every frame to hook->send, which puts what it decides on the bus
 *  with cb_can_port_send_raw(); cb_can_port_poll() calls hook->poll. NULL: no hook (the
 *  default; nothing changes). */
typedef struct {
    int (*send)(struct cb_can_port *p, const cb_can_frame_t *f, int64_t t_us);
    int (*poll)(struct cb_can_port *p, int64_t now_us);
} cb_can_port_hook_t;

/** A port (caller-owned; contents private to the port layer). */
typedef struct cb_can_port {
    cb_can_backend_t backend;
    unsigned flags;
    unsigned caps;
    char ifname[CB_CAN_IFNAME_MAX];
    char desc[CB_CAN_PORT_TEXT_MAX];   /**< e.g. "vbus (userspace, /dev/shm/cb_vbus_vcan0)" */
    char errmsg[CB_CAN_PORT_TEXT_MAX]; /**< last error, human readable ("" if none) */
    cb_can_port_stats_t stats;
    int fd;          /* socketcan: socket; vbus: shm fd (-1 when closed) */
    void *shm;       /* vbus mapping */
    size_t shm_size; /* vbus mapping size */
    uint64_t rd;     /* vbus: next ticket to read */
    uint32_t port_id;
    uint32_t last_drops;            /* socketcan: SO_RXQ_OVFL counter */
    const cb_can_port_hook_t *hook; /* send-side hook (fault shim) or NULL */
    void *hook_ctx;                 /* its state */
} cb_can_port_t;

/** The configured backend name: getenv(CB_CAN_BACKEND) if set and non-empty, else
 *  CB_CAN_BACKEND_DEFAULT. */
const char *cb_can_backend_configured(void);

/** Opens `ifname` (alphanumeric or '_', 1..15 chars, e.g. "vcan0") on `backend`
 *  ("socketcan" | "vbus", or NULL for cb_can_backend_configured()). Unless CB_CAN_PORT_QUIET,
 *  prints one line to stderr: "CAN backend: <desc>" (or "CAN backend: ERROR: <errmsg>").
 *  @return CB_OK; CB_ERR_ARG (unknown backend, bad name); CB_ERR_UNSUPPORTED (socketcan on a
 *  kernel without AF_CAN); CB_ERR_IO (no such interface, shm failure). p->errmsg says why. */
int cb_can_port_open(cb_can_port_t *p, const char *backend, const char *ifname, unsigned flags);

/** Sends one frame. FD frames are marked with CB_CAN_FL_FDF in f->flags (or have len > 8);
 *  anything else is sent as a classic frame (len <= 8). t_us: sender's time (see file doc).
 *  @return CB_OK, CB_ERR_ARG (not a CAN / CAN FD payload length), CB_ERR_IO (e.g. kernel
 *  queue full: counted in stats.tx_errors, reason in errmsg). */
int cb_can_port_send(cb_can_port_t *p, const cb_can_frame_t *f, int64_t t_us);

/** cb_can_port_send() without the send-side hook: straight to the backend (used by the hook
 *  itself). Same return codes. */
int cb_can_port_send_raw(cb_can_port_t *p, const cb_can_frame_t *f, int64_t t_us);

/** Per-tick call of a HIL app, with the current (simulated) time: lets the send-side hook
 *  release frames it holds (delayed, reordered), send what it injects (a babbling board) and
 *  report bus state changes (error frames). Without a hook it does nothing.
 *  @return CB_OK, or the first send error of what it released. */
int cb_can_port_poll(cb_can_port_t *p, int64_t now_us);

/** Non-blocking receive. FD frames come back with CB_CAN_FL_FDF set in f->flags.
 *  @return 1 (a frame in *f, its time in *t_us), 0 (nothing pending), CB_ERR_IO. */
int cb_can_port_recv(cb_can_port_t *p, cb_can_frame_t *f, int64_t *t_us);

/** Waits until at least one of `ports[0..n-1]` has a frame pending, or timeout_us passed
 *  (0: just check). SocketCAN ports are poll(2)ed, vbus rings are checked every 50 us.
 *  @return the number of ports with frames pending (> 0), 0 on timeout, CB_ERR_ARG/CB_ERR_IO. */
int cb_can_port_wait(cb_can_port_t *const ports[], int n, int64_t timeout_us);

/** Closes the port (idempotent). The vbus segment stays for the other processes. */
void cb_can_port_close(cb_can_port_t *p);

/** CB_CAN_CAP_* bits of an open port. */
unsigned cb_can_port_caps(const cb_can_port_t *p);

/** Removes the vbus segment of `ifname` (start of a run, tests). Processes that still have it
 *  open keep using the old one. @return CB_OK or CB_ERR_IO (also if it did not exist). */
int cb_can_vbus_unlink(const char *ifname);
/** The join rule of a vbus segment: a regular file owned by `my_uid` with no group/other
 *  permission bits (created 0600). @return CB_OK, or CB_ERR_STATE with the reason in err.
 *  Pure (stat fields as arguments) so tests can give it another user's segment. */
int cb_can_vbus_check_segment(unsigned uid, unsigned mode, int regular, unsigned my_uid, char *err,
                              int err_len);

/** A backend's function table: each backend file (port/socketcan, port/vbus) defines one;
 *  cb_can_port.c dispatches every call through the table of the port's `backend` (no switch),
 *  and a new backend is one more table in its own folder and one line in that list. */
typedef struct cb_can_backend_ops {
    const char *name;    /**< as in CB_CAN_BACKEND: "socketcan", "vbus" */
    cb_can_backend_t id; /**< what open() sets p->backend to */
    int (*open)(cb_can_port_t *p, const char *ifname);
    int (*send)(cb_can_port_t *p, const cb_can_frame_t *f, int64_t t_us);
    int (*recv)(cb_can_port_t *p, cb_can_frame_t *f, int64_t *t_us);
    void (*close)(cb_can_port_t *p);
    /** 1 if a frame may be pending (checked every 50 us by cb_can_port_wait); NULL: p->fd is
     *  poll(2)-able instead */
    int (*pending)(const cb_can_port_t *p);
} cb_can_backend_ops_t;

extern const cb_can_backend_ops_t cb_can_socketcan_ops; /* port/socketcan/cb_can_socketcan.c */
extern const cb_can_backend_ops_t cb_can_vbus_ops;      /* port/vbus/cb_can_vbus.c */

/* Backends (called through their ops table; exposed for the backend tests). */
int cb_can_socketcan_open(cb_can_port_t *p, const char *ifname);
int cb_can_socketcan_send(cb_can_port_t *p, const cb_can_frame_t *f, int64_t t_us);
int cb_can_socketcan_recv(cb_can_port_t *p, cb_can_frame_t *f, int64_t *t_us);
void cb_can_socketcan_close(cb_can_port_t *p);
/* What recvmsg(2) returned (n bytes: a struct can_frame or canfd_frame) -> *f. Pure (no
 * socket), fuzzed by tests/fuzz. @return 1, or CB_ERR_IO for any other read size. */
int cb_can_socketcan_from_linux(const void *buf, size_t n, cb_can_frame_t *f);
int cb_can_vbus_open(cb_can_port_t *p, const char *ifname);
int cb_can_vbus_send(cb_can_port_t *p, const cb_can_frame_t *f, int64_t t_us);
int cb_can_vbus_recv(cb_can_port_t *p, cb_can_frame_t *f, int64_t *t_us);
int cb_can_vbus_pending(const cb_can_port_t *p); /* 1 if a frame may be pending */
void cb_can_vbus_close(cb_can_port_t *p);

#endif /* CB_CAN_PORT_H */
