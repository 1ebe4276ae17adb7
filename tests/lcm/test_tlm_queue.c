/* Telemetry ring (firmware/telemetry/tlm_queue.h) and publisher (tlm.h):
 * FIFO order and content, drop-and-count when full, wait-free push while the consumer is
 * stalled, concurrent producer/consumer integrity, and the publisher end to end through
 * LCM's memq:// and file:// providers (the log is read back with liblcm's eventlog reader
 * and decoded with the generated C decoder). */
#define _GNU_SOURCE
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <lcm/eventlog.h>

#include "cb_status.h"
#include "cb_test.h"
#include "telemetry/tlm.h"

static tlm_queue_t q;
static tlm_t tlm;

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static void fill_wbc(cblcm_wbc_state *w, int32_t seq)
{
    memset(w, 0, sizeof *w);
    w->t_us = 1000LL * seq;
    w->seq = seq;
    for (int k = 0; k < CB_N_JOINTS; k++)
        w->tau_cmd_Nm[k] = seq * 0.5 + k;
    w->f_S_des_N[7][2] = -seq;
}

static void test_fifo_and_drop_counter(void **st)
{
    (void)st;
    tlm_queue_init(&q);
    static cblcm_wbc_state w;
    static tlm_msg_t m;
    assert_int_equal(tlm_queue_pop(&q, &m), 0);
    int accepted = 0, dropped = 0;
    for (int i = 0; i < 3 * TLM_QUEUE_LEN; i++) {
        fill_wbc(&w, i);
        int rc = tlm_queue_push(&q, TLM_WBC, &w);
        if (rc == CB_OK)
            accepted++;
        else {
            assert_int_equal(rc, CB_ERR_RANGE);
            dropped++;
        }
    }
    assert_int_equal(accepted, TLM_QUEUE_LEN - 1);
    assert_int_equal(tlm_queue_dropped(&q), dropped);
    assert_int_equal(tlm_queue_pushed(&q), accepted);
    assert_int_equal(tlm_queue_count(&q), TLM_QUEUE_LEN - 1);
    /* the oldest messages survive, in order, intact */
    for (int i = 0; i < accepted; i++) {
        assert_int_equal(tlm_queue_pop(&q, &m), 1);
        assert_int_equal(m.kind, TLM_WBC);
        assert_int_equal(m.u.wbc.seq, i);
        assert_near(m.u.wbc.tau_cmd_Nm[33], i * 0.5 + 33, 0.0);
        assert_near(m.u.wbc.f_S_des_N[7][2], -i, 0.0);
    }
    assert_int_equal(tlm_queue_pop(&q, &m), 0);
    /* space again after popping */
    assert_int_equal(tlm_queue_push(&q, TLM_WBC, &w), CB_OK);
    assert_int_equal(tlm_queue_push(&q, (tlm_kind_t)99, &w), CB_ERR_ARG);
    assert_int_equal(tlm_queue_push(&q, TLM_WBC, NULL), CB_ERR_ARG);
}

static void test_kinds_keep_their_payload(void **st)
{
    (void)st;
    tlm_queue_init(&q);
    static cblcm_truth tr;
    static cblcm_command_ack ack;
    static tlm_msg_t m;
    memset(&tr, 0, sizeof tr);
    tr.contact_force_N[5][1] = 12.5;
    memset(&ack, 0, sizeof ack);
    strcpy((char *)ack.text, "hello");
    tlm_queue_push(&q, TLM_TRUTH, &tr);
    tlm_queue_push(&q, TLM_CMD_ACK, &ack);
    tlm_queue_pop(&q, &m);
    assert_int_equal(m.kind, TLM_TRUTH);
    assert_near(m.u.truth.contact_force_N[5][1], 12.5, 0.0);
    tlm_queue_pop(&q, &m);
    assert_int_equal(m.kind, TLM_CMD_ACK);
    assert_string_equal((char *)m.u.ack.text, "hello");
}

/* A consumer that is stalled (never pops) must not slow the producer: every push returns
 * at once, fills the ring and then drops with a count. A blocking push would hang here. */
static void test_push_never_blocks_on_stalled_consumer(void **st)
{
    (void)st;
    tlm_queue_init(&q);
    static cblcm_joint_status js;
    memset(&js, 0, sizeof js);
    const int n = 200000;
    /* a blocked push never returns: the watchdog ends the test (200000 pushes take ~10 ms;
     * no per-push time bound: a timed unit test flakes on the shared machine, the push cost is
     * a benchmark, bench_tlm_push) */
    alarm(120);
    int64_t worst = 0, t0 = now_ns();
    for (int i = 0; i < n; i++) {
        int64_t a = now_ns();
        assert_int_equal(tlm_queue_push(&q, TLM_JOINTS, &js),
                         i < TLM_QUEUE_LEN - 1 ? CB_OK : CB_ERR_RANGE);
        int64_t d = now_ns() - a;
        if (d > worst)
            worst = d;
    }
    alarm(0);
    int64_t total = now_ns() - t0;
    assert_int_equal(tlm_queue_pushed(&q) + tlm_queue_dropped(&q), n);
    assert_int_equal(tlm_queue_dropped(&q), n - (TLM_QUEUE_LEN - 1));
    print_message("      stalled consumer: %d pushes in %.1f ms, worst %lld ns\n", n, total * 1e-6,
                  (long long)worst);
}

/* Producer and consumer threads: everything popped is in order and uncorrupted; pushed =
 * popped, pushed + dropped = attempts. */
#define N_CONC 300000
static atomic_int prod_done;
static void *consumer(void *arg)
{
    (void)arg;
    static tlm_msg_t m;
    int32_t last = -1;
    long popped = 0, bad = 0;
    for (;;) {
        if (tlm_queue_pop(&q, &m)) {
            if (m.u.wbc.seq <= last || m.u.wbc.tau_cmd_Nm[33] != m.u.wbc.seq * 0.5 + 33 ||
                m.u.wbc.f_S_des_N[7][2] != -m.u.wbc.seq)
                bad++;
            last = m.u.wbc.seq;
            popped++;
        } else if (atomic_load(&prod_done) && tlm_queue_count(&q) == 0) {
            break;
        }
    }
    long *res = malloc(2 * sizeof(long));
    res[0] = popped;
    res[1] = bad;
    return res;
}

static void test_concurrent_integrity(void **st)
{
    (void)st;
    tlm_queue_init(&q);
    atomic_store(&prod_done, 0);
    pthread_t th;
    pthread_create(&th, NULL, consumer, NULL);
    static cblcm_wbc_state w;
    for (int i = 0; i < N_CONC; i++) {
        fill_wbc(&w, i);
        tlm_queue_push(&q, TLM_WBC, &w);
    }
    atomic_store(&prod_done, 1);
    long *res;
    pthread_join(th, (void **)&res);
    assert_int_equal(res[1], 0);
    assert_int_equal(res[0], tlm_queue_pushed(&q));
    assert_int_equal(tlm_queue_pushed(&q) + tlm_queue_dropped(&q), N_CONC);
    assert_true(res[0] >= TLM_QUEUE_LEN - 1);
    free(res);
}

static void test_publisher_memq(void **st)
{
    (void)st;
    assert_int_equal(tlm_start(&tlm, "memq://", TLM_RX_CMD | TLM_QUIET), CB_OK);
    static cblcm_robot_state s;
    memset(&s, 0, sizeof s);
    int ok = 0;
    for (int i = 0; i < 500; i++) {
        s.seq = i;
        if (tlm_push(&tlm, TLM_STATE, &s) == CB_OK)
            ok++;
        usleep(100);
    }
    assert_int_equal(tlm_stop(&tlm), CB_OK);
    tlm_stats_t stats;
    tlm_stats(&tlm, &stats);
    assert_int_equal(stats.pushed, ok);
    assert_int_equal(stats.published + stats.publish_errors, ok);
    assert_int_equal(stats.publish_errors, 0);
    assert_int_equal(stats.connects, 1);
    assert_string_equal(tlm_channel(TLM_STATE), "CB_STATE");
    assert_null(tlm_channel(TLM_KIND_COUNT));
}

static void test_default_url_env(void **st)
{
    (void)st;
    unsetenv("LCM_DEFAULT_URL");
    assert_string_equal(tlm_default_url(), "tcpq://127.0.0.1:7700");
    setenv("LCM_DEFAULT_URL", "memq://", 1);
    assert_string_equal(tlm_default_url(), "memq://");
    setenv("LCM_DEFAULT_URL", "", 1);
    assert_string_equal(tlm_default_url(), "tcpq://127.0.0.1:7700");
    unsetenv("LCM_DEFAULT_URL");
}

/* Publisher -> file:// log -> liblcm eventlog reader -> generated C decoder. */
static void test_publisher_file_log_round_trip(void **st)
{
    (void)st;
    char path[] = "/tmp/test_tlm_XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    close(fd);
    char url[128];
    snprintf(url, sizeof url, "file://%s?mode=w", path);
    assert_int_equal(tlm_start(&tlm, url, TLM_QUIET), CB_OK);
    static cblcm_wbc_state w;
    cmd_result_t r;
    memset(&r, 0, sizeof r);
    r.seq = 77;
    r.reason = CMD_REJ_HULL;
    r.status = CB_ERR_RANGE;
    strcpy(r.text, "rejected: CoM target outside support hull: com_target_w");
    int sent = 0;
    for (int i = 0; i < 200; i++) {
        fill_wbc(&w, i);
        if (tlm_push(&tlm, TLM_WBC, &w) == CB_OK)
            sent++;
        if (i == 100)
            tlm_push_result(&tlm, &r, 4242);
        usleep(200);
    }
    assert_int_equal(tlm_stop(&tlm), CB_OK);
    lcm_eventlog_t *log = lcm_eventlog_create(path, "r");
    assert_non_null(log);
    int n_wbc = 0, n_ack = 0;
    int32_t last = -1;
    lcm_eventlog_event_t *ev;
    while ((ev = lcm_eventlog_read_next_event(log)) != NULL) {
        if (!strcmp(ev->channel, "CB_WBC")) {
            cblcm_wbc_state d;
            assert_int_equal(cblcm_wbc_state_decode(ev->data, 0, ev->datalen, &d), ev->datalen);
            assert_true(d.seq > last);
            last = d.seq;
            assert_near(d.tau_cmd_Nm[10], d.seq * 0.5 + 10, 0.0);
            n_wbc++;
        } else if (!strcmp(ev->channel, "CB_CMD_ACK")) {
            cblcm_command_ack a;
            assert_true(cblcm_command_ack_decode(ev->data, 0, ev->datalen, &a) > 0);
            assert_int_equal(a.seq, 77);
            assert_int_equal(a.t_us, 4242);
            assert_false(a.accepted);
            assert_int_equal(a.reason, CMD_REJ_HULL);
            assert_string_equal((char *)a.text, r.text);
            n_ack++;
        }
        lcm_eventlog_free_event(ev);
    }
    lcm_eventlog_destroy(log);
    unlink(path);
    assert_int_equal(n_wbc, sent);
    assert_int_equal(n_ack, 1);
}

/* Inbound: a file:// log with CB_CMD messages played into the side thread reaches
 * tlm_poll_cmd converted field by field; a corrupt message is counted, not queued. */
static void test_inbound_commands_from_log(void **st)
{
    (void)st;
    char path[] = "/tmp/test_tlm_in_XXXXXX";
    int fd = mkstemp(path);
    close(fd);
    lcm_eventlog_t *log = lcm_eventlog_create(path, "w");
    assert_non_null(log);
    static uint8_t buf[TLM_MAX_ENCODED];
    for (int i = 0; i < 5; i++) {
        cblcm_command c;
        memset(&c, 0, sizeof c);
        c.seq = 10 + i;
        c.mode = CMD_MODE_GCOMP;
        c.arm_key = CMD_ARM_KEY;
        c.damping_Nm_s_rad[33] = 1.5 * i;
        c.task_link[3] = (int16_t)i;
        int len = tlm_encode(TLM_CMD, &c, buf, sizeof buf);
        assert_true(len > 0);
        if (i == 2)
            buf[20] ^= 0xff, len -= 7; /* truncated: must not decode */
        lcm_eventlog_event_t ev = {
            0, (int64_t)i * 1000, (int32_t)strlen("CB_CMD"), (int32_t)len, (char *)"CB_CMD", buf};
        assert_int_equal(lcm_eventlog_write_event(log, &ev), 0);
    }
    lcm_eventlog_destroy(log);
    char url[160];
    snprintf(url, sizeof url, "file://%s?mode=r&speed=0", path);
    assert_int_equal(tlm_start(&tlm, url, TLM_RX_CMD | TLM_QUIET), CB_OK);
    cb_command_t got[8];
    int n = 0;
    for (int t = 0; t < 2000 && n < 4; t++) {
        while (n < 8 && tlm_poll_cmd(&tlm, &got[n]))
            n++;
        usleep(1000);
    }
    tlm_stop(&tlm);
    tlm_stats_t s;
    tlm_stats(&tlm, &s);
    unlink(path);
    assert_int_equal(n, 4);
    assert_int_equal(s.rx_bad, 1);
    const int seqs[4] = {10, 11, 13, 14};
    for (int k = 0; k < 4; k++) {
        assert_int_equal(got[k].seq, seqs[k]);
        assert_int_equal(got[k].mode, CMD_MODE_GCOMP);
        assert_int_equal(got[k].arm_key, CMD_ARM_KEY);
        assert_near(got[k].damping_Nm_s_rad[33], 1.5 * (seqs[k] - 10), 0.0);
        assert_int_equal(got[k].task_link[3], seqs[k] - 10);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fifo_and_drop_counter),
        cmocka_unit_test(test_kinds_keep_their_payload),
        cmocka_unit_test(test_push_never_blocks_on_stalled_consumer),
        cmocka_unit_test(test_concurrent_integrity),
        cmocka_unit_test(test_publisher_memq),
        cmocka_unit_test(test_default_url_env),
        cmocka_unit_test(test_publisher_file_log_round_trip),
        cmocka_unit_test(test_inbound_commands_from_log),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
