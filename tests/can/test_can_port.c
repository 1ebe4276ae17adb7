/* Port-layer test suite (firmware/port/cb_can_port.h), the same for both backends.
 *
 *   CB_TEST_CAN_BACKEND=vbus|socketcan (default vbus)
 *   CB_TEST_CAN_IF0 / CB_TEST_CAN_IF1: two buses (default: vbus "t<pid>a"/"t<pid>b",
 *                                      socketcan "vcan0"/"vcan1")
 *
 * `make test` runs it on vbus (this kernel has no AF_CAN); `make test-vcan` runs it on real
 * SocketCAN vcan interfaces inside QEMU. Tests marked [vbus] are skipped on socketcan. */
#include "cb_test.h"

#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <linux/can.h>

#include "can/cb_can_rx.h"
#include "port/cb_can_port.h"

static const char *backend;
static char if0[CB_CAN_IFNAME_MAX], if1[CB_CAN_IFNAME_MAX];
static int is_vbus;

static void open_ok(cb_can_port_t *p, const char *ifname, unsigned flags)
{
    const int rc = cb_can_port_open(p, backend, ifname, flags | CB_CAN_PORT_QUIET);
    if (rc != CB_OK) {
        fail_msg("open(%s, %s) = %s: %s", backend, ifname, cb_status_str(rc), p->errmsg);
    }
}

static cb_can_frame_t mk_fd(uint32_t id, uint8_t len, uint32_t tag)
{
    cb_can_frame_t f;
    memset(&f, 0, sizeof(f));
    f.can_id = id;
    f.len = len;
    f.flags = CB_CAN_FL_FDF | CB_CAN_FL_BRS;
    for (int i = 0; i < len; ++i) {
        f.data[i] = (uint8_t)(tag * 31u + (uint32_t)i);
    }
    if (len >= 4) {
        memcpy(f.data, &tag, 4);
    }
    return f;
}

static int64_t now_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

/* Receives one frame, polling up to 2 s (the kernel path is asynchronous). */
static int recv_wait(cb_can_port_t *p, cb_can_frame_t *f, int64_t *t)
{
    for (int i = 0; i < 20000; ++i) {
        const int rc = cb_can_port_recv(p, f, t);
        if (rc != 0) {
            return rc;
        }
        if (i > 100) {
            usleep(100);
        }
    }
    return 0;
}

static void drain(cb_can_port_t *p)
{
    cb_can_frame_t f;
    int64_t t;
    usleep(20000);
    while (cb_can_port_recv(p, &f, &t) == 1) {
    }
}

static void assert_frame_eq(const cb_can_frame_t *a, const cb_can_frame_t *b)
{
    assert_int_equal(a->can_id, b->can_id);
    assert_int_equal(a->len, b->len);
    assert_int_equal(a->flags & CB_CAN_FL_FDF, b->flags & CB_CAN_FL_FDF);
    if (a->flags & CB_CAN_FL_FDF) {
        assert_int_equal(a->flags & CB_CAN_FL_BRS, b->flags & CB_CAN_FL_BRS);
    }
    assert_memory_equal(a->data, b->data, a->len);
}

/* ---- common suite ----------------------------------------------------------------------- */
static void test_open_describes_backend(void **state)
{
    (void)state;
    cb_can_port_t p;
    open_ok(&p, if0, 0);
    assert_non_null(strstr(p.desc, backend));
    assert_non_null(strstr(p.desc, if0));
    assert_true(cb_can_port_caps(&p) & CB_CAN_CAP_FD);
    cb_can_port_close(&p);
    cb_can_port_close(&p); /* idempotent */
}

static void test_fd_round_trip(void **state)
{
    (void)state;
    cb_can_port_t a, b;
    open_ok(&b, if0, 0);
    open_ok(&a, if0, 0);
    const uint8_t lens[] = {0, 1, 8, 12, 48, 64};
    for (size_t i = 0; i < sizeof(lens); ++i) {
        const cb_can_frame_t f = mk_fd(0x100u + (uint32_t)i, lens[i], (uint32_t)i);
        assert_int_equal(cb_can_port_send(&a, &f, 1000 + (int64_t)i), CB_OK);
    }
    for (size_t i = 0; i < sizeof(lens); ++i) {
        cb_can_frame_t g;
        int64_t t = -1;
        assert_int_equal(recv_wait(&b, &g, &t), 1);
        const cb_can_frame_t f = mk_fd(0x100u + (uint32_t)i, lens[i], (uint32_t)i);
        assert_frame_eq(&g, &f);
        if (cb_can_port_caps(&b) & CB_CAN_CAP_SENDER_TIME) {
            assert_int_equal(t, 1000 + (int64_t)i);
        }
    }
    assert_int_equal(a.stats.tx_frames, sizeof(lens));
    assert_int_equal(b.stats.rx_frames, sizeof(lens));
    cb_can_port_close(&a);
    cb_can_port_close(&b);
}

static void test_classic_and_extended_frames(void **state)
{
    (void)state;
    cb_can_port_t a, b;
    open_ok(&b, if0, 0);
    open_ok(&a, if0, 0);
    cb_can_frame_t f;
    memset(&f, 0, sizeof(f));
    f.can_id = 0x123;
    f.len = 8;
    memcpy(f.data, "\x11\x22\x33\x44\x55\x66\x77\x88", 8);
    cb_can_frame_t e = f;
    e.can_id = 0x1ABCDEF0u | CB_CAN_EFF_FLAG;
    e.len = 3;
    assert_int_equal(cb_can_port_send(&a, &f, 1), CB_OK);
    assert_int_equal(cb_can_port_send(&a, &e, 2), CB_OK);
    cb_can_frame_t g;
    int64_t t;
    assert_int_equal(recv_wait(&b, &g, &t), 1);
    assert_frame_eq(&g, &f);
    assert_int_equal(g.flags & CB_CAN_FL_FDF, 0);
    assert_int_equal(recv_wait(&b, &g, &t), 1);
    assert_frame_eq(&g, &e);
    cb_can_port_close(&a);
    cb_can_port_close(&b);
}

static void test_recv_empty_and_bad_lengths(void **state)
{
    (void)state;
    cb_can_port_t a;
    open_ok(&a, if0, 0);
    drain(&a);
    cb_can_frame_t g;
    int64_t t;
    assert_int_equal(cb_can_port_recv(&a, &g, &t), 0);
    cb_can_frame_t f = mk_fd(0x10, 8, 1);
    f.len = 9; /* not a CAN FD length */
    assert_int_equal(cb_can_port_send(&a, &f, 0), CB_ERR_ARG);
    f.len = 65;
    assert_int_equal(cb_can_port_send(&a, &f, 0), CB_ERR_ARG);
    assert_int_equal(a.stats.tx_errors, 2);
    cb_can_port_close(&a);
}

static void test_own_frames_only_when_asked(void **state)
{
    (void)state;
    cb_can_port_t a, own;
    open_ok(&a, if0, 0);
    open_ok(&own, if0, CB_CAN_PORT_RECV_OWN);
    drain(&a);
    drain(&own);
    const cb_can_frame_t f = mk_fd(0x200, 12, 7);
    assert_int_equal(cb_can_port_send(&a, &f, 5), CB_OK);
    assert_int_equal(cb_can_port_send(&own, &f, 6), CB_OK);
    cb_can_frame_t g;
    int64_t t;
    /* a sees own's frame only; own sees both */
    assert_int_equal(recv_wait(&a, &g, &t), 1);
    assert_int_equal(recv_wait(&own, &g, &t), 1);
    assert_int_equal(recv_wait(&own, &g, &t), 1);
    usleep(20000);
    assert_int_equal(cb_can_port_recv(&a, &g, &t), 0);
    assert_int_equal(cb_can_port_recv(&own, &g, &t), 0);
    cb_can_port_close(&a);
    cb_can_port_close(&own);
}

/* Two writers, two readers reading as they go (a SocketCAN socket queue is finite, as is a real
 * reader's patience): each reader gets every frame once, in per-sender order. */
static void reader_take(cb_can_port_t *r, uint32_t next[2], int wait)
{
    cb_can_frame_t g;
    int64_t t;
    while ((wait ? recv_wait(r, &g, &t) : cb_can_port_recv(r, &g, &t)) == 1) {
        const int src = (int)(g.can_id - 0x300);
        assert_true(src == 0 || src == 1);
        uint32_t tag;
        memcpy(&tag, g.data, 4);
        assert_int_equal(tag, next[src]); /* per-sender order, nothing lost */
        next[src]++;
        if (wait) {
            return;
        }
    }
}

static void test_every_reader_sees_every_frame(void **state)
{
    (void)state;
    enum { N = 300 };
    cb_can_port_t w1, w2, r1, r2;
    open_ok(&r1, if0, 0);
    open_ok(&r2, if0, 0);
    open_ok(&w1, if0, 0);
    open_ok(&w2, if0, 0);
    uint32_t next[2][2] = {{0, 0}, {0, 0}};
    for (uint32_t i = 0; i < N; ++i) {
        cb_can_frame_t f = mk_fd(0x300, 12, i);
        assert_int_equal(cb_can_port_send(&w1, &f, i), CB_OK);
        f = mk_fd(0x301, 48, i);
        assert_int_equal(cb_can_port_send(&w2, &f, i), CB_OK);
        if (i % 16 == 15) {
            usleep(1000);
            reader_take(&r1, next[0], 0);
            reader_take(&r2, next[1], 0);
        }
    }
    cb_can_port_t *readers[2] = {&r1, &r2};
    for (int r = 0; r < 2; ++r) {
        while (next[r][0] + next[r][1] < 2 * N) {
            const uint32_t before = next[r][0] + next[r][1];
            reader_take(readers[r], next[r], 1);
            assert_int_equal(next[r][0] + next[r][1], before + 1);
        }
        assert_int_equal(next[r][0], N);
        assert_int_equal(next[r][1], N);
        assert_int_equal(readers[r]->stats.rx_overruns, 0);
        assert_int_equal(readers[r]->stats.rx_frames, 2 * N);
    }
    cb_can_port_close(&w1);
    cb_can_port_close(&w2);
    cb_can_port_close(&r1);
    cb_can_port_close(&r2);
}

static void test_wait(void **state)
{
    (void)state;
    cb_can_port_t a, b0, b1;
    open_ok(&b0, if0, 0);
    open_ok(&b1, if1, 0);
    open_ok(&a, if1, 0);
    drain(&b0);
    drain(&b1);
    cb_can_port_t *const list[2] = {&b0, &b1};
    const int64_t t0 = now_us();
    assert_int_equal(cb_can_port_wait(list, 2, 30000), 0); /* nothing: times out */
    const int64_t dt = now_us() - t0;
    assert_true(dt >= 29000 && dt < 1000000);
    const cb_can_frame_t f = mk_fd(0x77, 12, 1);
    assert_int_equal(cb_can_port_send(&a, &f, 1), CB_OK);
    assert_int_equal(cb_can_port_wait(list, 2, 2000000), 1); /* b1 has it */
    cb_can_frame_t g;
    int64_t t;
    assert_int_equal(cb_can_port_recv(&b1, &g, &t), 1);
    assert_int_equal(cb_can_port_recv(&b0, &g, &t), 0);
    assert_int_equal(cb_can_port_wait(list, 0, 0), CB_ERR_ARG);
    cb_can_port_close(&a);
    cb_can_port_close(&b0);
    cb_can_port_close(&b1);
}

static void test_buses_are_separate(void **state)
{
    (void)state;
    cb_can_port_t a0, b1;
    open_ok(&b1, if1, 0);
    open_ok(&a0, if0, 0);
    drain(&b1);
    const cb_can_frame_t f = mk_fd(0x55, 12, 9);
    assert_int_equal(cb_can_port_send(&a0, &f, 1), CB_OK);
    usleep(20000);
    cb_can_frame_t g;
    int64_t t;
    assert_int_equal(cb_can_port_recv(&b1, &g, &t), 0);
    cb_can_port_close(&a0);
    cb_can_port_close(&b1);
}

static void test_between_processes(void **state)
{
    (void)state;
    enum { N = 500 };
    cb_can_port_t r;
    open_ok(&r, if0, 0);
    drain(&r);
    const pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
        cb_can_port_t w;
        if (cb_can_port_open(&w, backend, if0, CB_CAN_PORT_QUIET) != CB_OK) {
            _exit(2);
        }
        for (uint32_t i = 0; i < N; ++i) {
            const cb_can_frame_t f = mk_fd(0x400, 64, i);
            if (cb_can_port_send(&w, &f, 10 * (int64_t)i) != CB_OK) {
                _exit(3);
            }
            if (i % 32 == 31) {
                usleep(2000);
            }
        }
        cb_can_port_close(&w);
        _exit(0);
    }
    for (uint32_t i = 0; i < N; ++i) {
        cb_can_frame_t g;
        int64_t t;
        assert_int_equal(recv_wait(&r, &g, &t), 1);
        const cb_can_frame_t f = mk_fd(0x400, 64, i);
        assert_frame_eq(&g, &f);
        if (cb_can_port_caps(&r) & CB_CAN_CAP_SENDER_TIME) {
            assert_int_equal(t, 10 * (int64_t)i);
        }
    }
    int st = 0;
    assert_int_equal(waitpid(pid, &st, 0), pid);
    assert_true(WIFEXITED(st) && WEXITSTATUS(st) == 0);
    cb_can_port_close(&r);
}

static void test_timestamps(void **state)
{
    (void)state;
    cb_can_port_t a, b;
    open_ok(&b, if0, 0);
    open_ok(&a, if0, 0);
    drain(&b);
    const int64_t t0 = now_us();
    int64_t last = 0;
    for (int i = 0; i < 10; ++i) {
        const cb_can_frame_t f = mk_fd(0x66, 12, (uint32_t)i);
        assert_int_equal(cb_can_port_send(&a, &f, 123456789 + i), CB_OK);
        cb_can_frame_t g;
        int64_t t;
        assert_int_equal(recv_wait(&b, &g, &t), 1);
        if (cb_can_port_caps(&b) & CB_CAN_CAP_SENDER_TIME) {
            assert_int_equal(t, 123456789 + i); /* simulated time passes through */
        } else {
            /* kernel receive time: wall clock, non-decreasing */
            assert_true(t >= t0 - 1000 && t <= now_us() + 1000);
            assert_true(t >= last);
            last = t;
        }
    }
    cb_can_port_close(&a);
    cb_can_port_close(&b);
}

static void test_codec_through_port(void **state)
{
    (void)state;
    cb_can_port_t wbc, board;
    open_ok(&board, if0, 0);
    open_ok(&wbc, if0, 0);
    drain(&board);
    cb_can_rx_config_t cfg;
    cb_can_rx_t rx;
    assert_int_equal(cb_can_rx_default_config(&cfg, CB_CAN_BUS_R_LEG, CB_CAN_ROLE_BOARD), CB_OK);
    cfg.max_age_us = 0; /* socketcan stamps wall time, the sender here uses 0.. */
    assert_int_equal(cb_can_rx_init(&rx, &cfg), CB_OK);
    for (int c = 0; c < 5; ++c) {
        cb_can_cmd_t cmd;
        memset(&cmd, 0, sizeof(cmd));
        cmd.seq = (uint8_t)c;
        cmd.slot[3] = (cb_can_joint_cmd_t){CB_CAN_MODE_TORQUE, 12.5f * (float)c, 1.0f, 0.0f};
        cb_can_frame_t f;
        assert_int_equal(cb_can_encode_cmd(CB_CAN_BUS_R_LEG, &cmd, &f), CB_OK);
        assert_int_equal(cb_can_port_send(&wbc, &f, 1000 * c), CB_OK);
        cb_can_frame_t g;
        int64_t t;
        assert_int_equal(recv_wait(&board, &g, &t), 1);
        cb_can_msg_t m;
        assert_int_equal(cb_can_rx_process(&rx, &g, t, t, &m, NULL), CB_CAN_RX_ACCEPTED);
        assert_near(m.cmd.slot[3].tau_des_Nm, 12.5 * c, 1e-4);
    }
    assert_int_equal(rx.stats.accepted, 5);
    cb_can_port_close(&wbc);
    cb_can_port_close(&board);
}

static void test_open_errors(void **state)
{
    (void)state;
    cb_can_port_t p;
    assert_int_equal(cb_can_port_open(&p, "carrier_pigeon", if0, CB_CAN_PORT_QUIET), CB_ERR_ARG);
    assert_non_null(strstr(p.errmsg, "unknown CAN backend"));
    assert_int_equal(cb_can_port_open(&p, backend, "bad/name", CB_CAN_PORT_QUIET), CB_ERR_ARG);
    assert_int_equal(cb_can_port_open(&p, backend, "", CB_CAN_PORT_QUIET), CB_ERR_ARG);
    assert_int_equal(cb_can_port_open(&p, backend, "abcdefghijklmnop", CB_CAN_PORT_QUIET),
                     CB_ERR_ARG);
    cb_can_frame_t f = mk_fd(1, 8, 1);
    int64_t t;
    assert_int_equal(cb_can_port_send(&p, &f, 0), CB_ERR_STATE); /* not open: no ops table */
    assert_int_equal(cb_can_port_recv(&p, &f, &t), CB_ERR_STATE);
    cb_can_port_t *const ps[1] = {&p};
    assert_int_equal(cb_can_port_wait(ps, 1, 0), CB_ERR_ARG);
    /* the backends' function tables: named as CB_CAN_BACKEND names them; vbus rings are
     * checked by pending(), sockets poll(2)ed (pending NULL) */
    assert_string_equal(cb_can_vbus_ops.name, "vbus");
    assert_int_equal(cb_can_vbus_ops.id, CB_CAN_BACKEND_VBUS);
    assert_non_null(cb_can_vbus_ops.pending);
    assert_string_equal(cb_can_socketcan_ops.name, "socketcan");
    assert_int_equal(cb_can_socketcan_ops.id, CB_CAN_BACKEND_SOCKETCAN);
    assert_null(cb_can_socketcan_ops.pending);
}

/* SocketCAN where the kernel has no AF_CAN is a clear error, never a silent fallback. */
static void test_socketcan_availability_is_explicit(void **state)
{
    (void)state;
    const int s = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    const int have_af_can = s >= 0;
    const int err = errno;
    if (s >= 0) {
        close(s);
    }
    cb_can_port_t p;
    if (!have_af_can) {
        assert_int_equal(err, EAFNOSUPPORT);
        assert_int_equal(cb_can_port_open(&p, "socketcan", "vcan0", CB_CAN_PORT_QUIET),
                         CB_ERR_UNSUPPORTED);
        assert_non_null(strstr(p.errmsg, "no AF_CAN"));
        assert_non_null(strstr(p.errmsg, "CB_CAN_BACKEND=vbus"));
        assert_int_equal(p.backend, CB_CAN_BACKEND_NONE);
    } else {
        assert_int_equal(cb_can_port_open(&p, "socketcan", "nosuchcan9", CB_CAN_PORT_QUIET),
                         CB_ERR_IO);
        assert_non_null(strstr(p.errmsg, "no CAN interface nosuchcan9"));
    }
}

static void test_backend_from_environment_is_printed(void **state)
{
    (void)state;
    char *saved = getenv(CB_CAN_BACKEND_ENV) ? strdup(getenv(CB_CAN_BACKEND_ENV)) : NULL;
    unsetenv(CB_CAN_BACKEND_ENV);
    assert_string_equal(cb_can_backend_configured(), CB_CAN_BACKEND_DEFAULT);
    setenv(CB_CAN_BACKEND_ENV, backend, 1);
    assert_string_equal(cb_can_backend_configured(), backend);
    /* capture stderr around a non-quiet open with backend NULL (= from the environment) */
    fflush(stderr);
    FILE *tmp = tmpfile();
    assert_non_null(tmp);
    const int saved_fd = dup(2);
    dup2(fileno(tmp), 2);
    cb_can_port_t p;
    const int rc = cb_can_port_open(&p, NULL, if0, 0);
    fflush(stderr);
    dup2(saved_fd, 2);
    close(saved_fd);
    char line[512] = {0};
    rewind(tmp);
    assert_non_null(fgets(line, sizeof(line), tmp));
    fclose(tmp);
    assert_int_equal(rc, CB_OK);
    char expect[64];
    snprintf(expect, sizeof(expect), "CAN backend: %s (", backend);
    assert_non_null(strstr(line, expect));
    cb_can_port_close(&p);
    if (saved) {
        setenv(CB_CAN_BACKEND_ENV, saved, 1);
        free(saved);
    } else {
        unsetenv(CB_CAN_BACKEND_ENV);
    }
}

/* ---- [vbus] ------------------------------------------------------------------------------ */
static void test_vbus_overrun_is_counted(void **state)
{
    (void)state; /* vbus only: registered in vbus_tests[] */
    cb_can_port_t w, r;
    open_ok(&r, if1, 0);
    open_ok(&w, if1, 0);
    const uint32_t extra = 100;
    for (uint32_t i = 0; i < CB_VBUS_SLOTS + extra; ++i) {
        const cb_can_frame_t f = mk_fd(0x7, 8, i);
        assert_int_equal(cb_can_port_send(&w, &f, i), CB_OK);
    }
    cb_can_frame_t g;
    int64_t t;
    uint32_t n = 0;
    uint32_t first = 0;
    while (cb_can_port_recv(&r, &g, &t) == 1) {
        uint32_t tag;
        memcpy(&tag, g.data, 4);
        if (n == 0) {
            first = tag;
        }
        assert_int_equal(tag, first + n); /* contiguous after the gap */
        n++;
    }
    assert_int_equal(r.stats.rx_overruns, extra);
    assert_int_equal(first, extra); /* the oldest `extra` frames were lost */
    assert_int_equal(n, CB_VBUS_SLOTS);
    cb_can_port_close(&w);
    cb_can_port_close(&r);
}

/* Concurrent writers in 3 processes, readers in 2 processes: each reader gets every frame
 * exactly once in per-writer order, or counts what it missed; nothing is torn or duplicated. */
static void test_vbus_concurrent_multi_producer(void **state)
{
    (void)state; /* vbus only: registered in vbus_tests[] */
    enum { WRITERS = 3, N = 20000, READERS = 2 };
    int pipes[READERS][2];
    pid_t readers[READERS];
    for (int r = 0; r < READERS; ++r) {
        assert_int_equal(pipe(pipes[r]), 0);
        readers[r] = fork();
        assert_true(readers[r] >= 0);
        if (readers[r] == 0) {
            cb_can_port_t p;
            if (cb_can_port_open(&p, backend, if1, CB_CAN_PORT_QUIET) != CB_OK) {
                _exit(2);
            }
            (void)!write(pipes[r][1], "r", 1); /* ready */
            uint32_t next[WRITERS] = {0};
            uint64_t got = 0, bad = 0;
            const int64_t deadline = now_us() + 20000000;
            while (got + p.stats.rx_overruns < (uint64_t)WRITERS * N && now_us() < deadline) {
                cb_can_frame_t g;
                int64_t t;
                if (cb_can_port_recv(&p, &g, &t) != 1) {
                    continue;
                }
                const uint32_t wi = g.can_id - 0x500;
                uint32_t tag;
                memcpy(&tag, g.data, 4);
                const cb_can_frame_t ref = mk_fd(g.can_id, 64, tag);
                if (wi >= WRITERS || tag < next[wi] || t != (int64_t)tag ||
                    memcmp(ref.data, g.data, 64) != 0) {
                    bad++;
                } else {
                    next[wi] = tag + 1;
                }
                got++;
            }
            const uint64_t res[3] = {got, p.stats.rx_overruns, bad};
            (void)!write(pipes[r][1], res, sizeof(res));
            _exit(0);
        }
        char c;
        assert_int_equal(read(pipes[r][0], &c, 1), 1);
    }
    pid_t writers[WRITERS];
    for (int wi = 0; wi < WRITERS; ++wi) {
        writers[wi] = fork();
        assert_true(writers[wi] >= 0);
        if (writers[wi] == 0) {
            cb_can_port_t p;
            if (cb_can_port_open(&p, backend, if1, CB_CAN_PORT_QUIET) != CB_OK) {
                _exit(2);
            }
            for (uint32_t i = 0; i < N; ++i) {
                const cb_can_frame_t f = mk_fd(0x500u + (uint32_t)wi, 64, i);
                cb_can_port_send(&p, &f, i);
                if (i % 256 == 255) {
                    usleep(200); /* bursts, so the readers mostly keep up */
                }
            }
            _exit(0);
        }
    }
    for (int wi = 0; wi < WRITERS; ++wi) {
        int st;
        assert_int_equal(waitpid(writers[wi], &st, 0), writers[wi]);
        assert_true(WIFEXITED(st) && WEXITSTATUS(st) == 0);
    }
    for (int r = 0; r < READERS; ++r) {
        uint64_t res[3];
        assert_int_equal(read(pipes[r][0], res, sizeof(res)), (ssize_t)sizeof(res));
        int st;
        waitpid(readers[r], &st, 0);
        print_message("reader %d: %llu frames, %llu overruns, %llu bad\n", r,
                      (unsigned long long)res[0], (unsigned long long)res[1],
                      (unsigned long long)res[2]);
        assert_int_equal(res[2], 0);                              /* no torn / reordered frame */
        assert_int_equal(res[0] + res[1], (uint64_t)WRITERS * N); /* all accounted for */
        assert_true(res[0] > 0);
        close(pipes[r][0]);
        close(pipes[r][1]);
    }
}

static void test_vbus_simultaneous_creation(void **state)
{
    (void)state; /* vbus only: registered in vbus_tests[] */
    char name[CB_CAN_IFNAME_MAX];
    snprintf(name, sizeof(name), "t%dc", (int)getpid() % 1000000);
    cb_can_vbus_unlink(name);
    enum { K = 6 };
    pid_t kids[K];
    for (int k = 0; k < K; ++k) {
        kids[k] = fork();
        if (kids[k] == 0) {
            cb_can_port_t p;
            _exit(cb_can_port_open(&p, "vbus", name, CB_CAN_PORT_QUIET) == CB_OK ? 0 : 1);
        }
    }
    for (int k = 0; k < K; ++k) {
        int st;
        waitpid(kids[k], &st, 0);
        assert_true(WIFEXITED(st) && WEXITSTATUS(st) == 0);
    }
    cb_can_port_t p;
    open_ok(&p, name, 0);
    assert_int_equal(p.port_id, K + 1); /* every opener got its own id */
    cb_can_port_close(&p);
    assert_int_equal(cb_can_vbus_unlink(name), CB_OK);
}

static void test_vbus_rejects_foreign_segment(void **state)
{
    (void)state; /* vbus only: registered in vbus_tests[] */
    char name[CB_CAN_IFNAME_MAX], path[64];
    snprintf(name, sizeof(name), "t%df", (int)getpid() % 1000000);
    snprintf(path, sizeof(path), "/dev/shm/cb_vbus_%s", name);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs("not a vbus", f);
    fclose(f);
    assert_int_equal(chmod(path, 0600), 0); /* past the owner / mode check */
    cb_can_port_t p;
    assert_int_equal(cb_can_port_open(&p, "vbus", name, CB_CAN_PORT_QUIET), CB_ERR_IO);
    assert_non_null(strstr(p.errmsg, "remove it"));
    assert_int_equal(cb_can_vbus_unlink(name), CB_OK);
}

/* issue 21 section 4: a segment is created 0600 and joined only when it is this user's and
 * nobody else may read or write it (the frames bypass the command signing). */
static void test_vbus_segment_mode_and_owner(void **state)
{
    (void)state; /* vbus only */
    char name[CB_CAN_IFNAME_MAX], path[64];
    snprintf(name, sizeof(name), "t%dm", (int)getpid() % 1000000);
    snprintf(path, sizeof(path), "/dev/shm/cb_vbus_%s", name);
    cb_can_vbus_unlink(name);
    const mode_t old_umask = umask(0); /* the mode must not depend on the umask */
    cb_can_port_t p, q;
    open_ok(&p, name, 0);
    umask(old_umask);
    struct stat st;
    assert_int_equal(stat(path, &st), 0);
    assert_int_equal(st.st_mode & 0777, 0600);
    assert_int_equal(st.st_uid, geteuid());
    open_ok(&q, name, 0); /* a second process of the same user joins */
    cb_can_port_close(&q);
    /* a wider mode is refused */
    assert_int_equal(chmod(path, 0660), 0);
    assert_int_equal(cb_can_port_open(&q, "vbus", name, CB_CAN_PORT_QUIET), CB_ERR_IO);
    assert_non_null(strstr(q.errmsg, "mode 660"));
    assert_int_equal(chmod(path, 0606), 0);
    assert_int_equal(cb_can_port_open(&q, "vbus", name, CB_CAN_PORT_QUIET), CB_ERR_IO);
    assert_int_equal(chmod(path, 0600), 0);
    /* another user's segment is refused: live when we may chown (root), else the rule */
    if (geteuid() == 0) {
        assert_int_equal(chown(path, 65534, 65534), 0);
        assert_int_equal(cb_can_port_open(&q, "vbus", name, CB_CAN_PORT_QUIET), CB_ERR_IO);
        assert_non_null(strstr(q.errmsg, "owned by uid 65534"));
        assert_int_equal(chown(path, 0, 0), 0);
    }
    char err[128];
    assert_int_equal(cb_can_vbus_check_segment(1000, 0100600, 1, 1001, err, sizeof err),
                     CB_ERR_STATE);
    assert_non_null(strstr(err, "owned by uid 1000"));
    assert_int_equal(cb_can_vbus_check_segment(1000, 0100640, 1, 1000, err, sizeof err),
                     CB_ERR_STATE);
    assert_int_equal(cb_can_vbus_check_segment(1000, 0100600, 0, 1000, err, sizeof err),
                     CB_ERR_STATE);
    assert_int_equal(cb_can_vbus_check_segment(1000, 0100600, 1, 1000, err, sizeof err), CB_OK);
    open_ok(&q, name, 0); /* back to 0600, ours: joins again */
    cb_can_port_close(&q);
    cb_can_port_close(&p);
    /* a symbolic link in place of the segment is not followed */
    assert_int_equal(cb_can_vbus_unlink(name), CB_OK);
    char target[64];
    snprintf(target, sizeof(target), "/dev/shm/cb_vbus_%sx", name);
    FILE *f = fopen(target, "w");
    assert_non_null(f);
    fclose(f);
    assert_int_equal(symlink(target, path), 0);
    assert_int_equal(cb_can_port_open(&q, "vbus", name, CB_CAN_PORT_QUIET), CB_ERR_IO);
    assert_int_equal(unlink(path), 0);
    assert_int_equal(unlink(target), 0);
}

static int teardown_all(void **state)
{
    (void)state;
    if (is_vbus) {
        cb_can_vbus_unlink(if0);
        cb_can_vbus_unlink(if1);
    }
    return 0;
}

int main(void)
{
    backend = getenv("CB_TEST_CAN_BACKEND") ? getenv("CB_TEST_CAN_BACKEND") : "vbus";
    is_vbus = strcmp(backend, "vbus") == 0;
    const char *e0 = getenv("CB_TEST_CAN_IF0"), *e1 = getenv("CB_TEST_CAN_IF1");
    if (is_vbus) {
        snprintf(if0, sizeof(if0), "%s", e0 ? e0 : "");
        snprintf(if1, sizeof(if1), "%s", e1 ? e1 : "");
        if (!e0) {
            snprintf(if0, sizeof(if0), "t%da", (int)getpid() % 1000000);
        }
        if (!e1) {
            snprintf(if1, sizeof(if1), "t%db", (int)getpid() % 1000000);
        }
    } else {
        snprintf(if0, sizeof(if0), "%s", e0 ? e0 : "vcan0");
        snprintf(if1, sizeof(if1), "%s", e1 ? e1 : "vcan1");
    }
    printf("port suite: backend %s, buses %s %s\n", backend, if0, if1);
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_open_describes_backend),
        cmocka_unit_test(test_fd_round_trip),
        cmocka_unit_test(test_classic_and_extended_frames),
        cmocka_unit_test(test_recv_empty_and_bad_lengths),
        cmocka_unit_test(test_own_frames_only_when_asked),
        cmocka_unit_test(test_every_reader_sees_every_frame),
        cmocka_unit_test(test_buses_are_separate),
        cmocka_unit_test(test_wait),
        cmocka_unit_test(test_between_processes),
        cmocka_unit_test(test_timestamps),
        cmocka_unit_test(test_codec_through_port),
        cmocka_unit_test(test_open_errors),
        cmocka_unit_test(test_socketcan_availability_is_explicit),
        cmocka_unit_test(test_backend_from_environment_is_printed),
    };
    /* vbus internals (overrun counting, shm segments): a separate group, run only on the vbus
     * backend; on SocketCAN they do not apply, so they are not registered rather than skipped */
    const struct CMUnitTest vbus_tests[] = {
        cmocka_unit_test(test_vbus_overrun_is_counted),
        cmocka_unit_test(test_vbus_concurrent_multi_producer),
        cmocka_unit_test(test_vbus_simultaneous_creation),
        cmocka_unit_test(test_vbus_rejects_foreign_segment),
        cmocka_unit_test(test_vbus_segment_mode_and_owner),
    };
    int rc = cmocka_run_group_tests(tests, NULL, is_vbus ? NULL : teardown_all);
    if (is_vbus) {
        rc += cmocka_run_group_tests(vbus_tests, NULL, teardown_all);
    } else {
        printf("port suite: %zu vbus-only tests not applicable to backend %s\n",
               sizeof vbus_tests / sizeof vbus_tests[0], backend);
    }
    return rc;
}
