/* CAN fault shim (firmware/port/can/cb_can_fault.h) on the vbus: every kind against an
 * independent reference: loss / corruption counts against their binomial expectation, bursts
 * by their run lengths, corrupted frames by their Hamming distance to what was sent, the
 * receive validator (cb_can_rx) for duplicates, reordering and junk, delays from the frames'
 * own payload, error frames against <linux/can/error.h>. Same plan -> same faults. */
#include <linux/can.h>
#include <linux/can/error.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cb_test.h"
#include "can/cb_can_frames.h"
#include "can/cb_can_rx.h"
#include "cb_model.h"
#include "port/can/cb_can_fault.h"
#include "port/cb_can_port.h"
#include "port/hil/cb_fault_plan.h"

#define BUS "r_leg"
#define MAXF 40000

static cb_can_port_t s_tx, s_rx;
static cb_fault_plan_t s_plan;
static cb_can_frame_t s_got[MAXF];
static int64_t s_got_t[MAXF];
static int s_n_got;

static void open_ports(const char *faults, int node)
{
    char ns[32], json[2048];
    snprintf(ns, sizeof ns, "tcf%d", (int)getpid());
    setenv(CB_CAN_NS_ENV, ns, 1);
    cb_can_vbus_unlink(BUS);
    assert_int_equal(cb_can_port_open(&s_tx, "vbus", BUS, CB_CAN_PORT_QUIET), CB_OK);
    assert_int_equal(cb_can_port_open(&s_rx, "vbus", BUS, CB_CAN_PORT_QUIET), CB_OK);
    snprintf(json, sizeof json, "{\"seed\": 11, \"faults\": %s}", faults);
    char err[200] = "";
    assert_int_equal(cb_fault_plan_parse(&s_plan, json, err, sizeof err), CB_OK);
    assert_int_equal(cb_can_port_set_faults(&s_tx, &s_plan, node), CB_OK);
    s_n_got = 0;
}

static void close_ports(void)
{
    cb_can_port_clear_faults(&s_tx);
    cb_can_port_close(&s_tx);
    cb_can_port_close(&s_rx);
    cb_can_vbus_unlink(BUS);
}

static void drain(void)
{
    cb_can_frame_t f;
    int64_t t;
    while (cb_can_port_recv(&s_rx, &f, &t) == 1) {
        assert_true(s_n_got < MAXF);
        s_got[s_n_got] = f;
        s_got_t[s_n_got++] = t;
    }
    assert_int_equal(s_rx.stats.rx_overruns, 0);
}

/* a state frame of `joint` carrying index i in bytes 8..11 (the rod force field) */
static void tagged(cb_can_frame_t *f, int joint, uint32_t i)
{
    memset(f, 0, sizeof *f);
    f->can_id = cb_can_state_id(joint);
    f->len = CB_CAN_STATE_LEN;
    f->flags = CB_CAN_FL_FDF | CB_CAN_FL_BRS;
    f->data[0] = (uint8_t)i;
    memcpy(&f->data[8], &i, 4);
}

static uint32_t tag_of(const cb_can_frame_t *f)
{
    uint32_t i;
    memcpy(&i, &f->data[8], 4);
    return i;
}

static int is_err(const cb_can_frame_t *f)
{
    return (f->can_id & CB_CAN_ERR_FLAG) != 0;
}

/* |k - n p| within z standard deviations of Binomial(n, p) */
static void assert_binomial(double k, double n, double p, double z)
{
    const double sd = sqrt(n * p * (1.0 - p));
    if (!(fabs(k - n * p) <= z * sd)) {
        fail_msg("count %.0f vs binomial n %.0f p %.3g: mean %.1f sd %.1f", k, n, p, n * p, sd);
    }
}

static void test_error_classes_are_linux(void **st)
{
    (void)st;
    assert_int_equal(CB_CAN_ERR_PROT, CAN_ERR_PROT);
    assert_int_equal(CB_CAN_ERR_BUSOFF, CAN_ERR_BUSOFF);
    assert_int_equal(CB_CAN_ERR_BUSERROR, CAN_ERR_BUSERROR);
    assert_int_equal(CB_CAN_ERR_RESTARTED, CAN_ERR_RESTARTED);
    assert_int_equal(CB_CAN_ERR_CNT, CAN_ERR_CNT);
    assert_int_equal(CB_CAN_ERR_PROT_LOC_CRC_SEQ, CAN_ERR_PROT_LOC_CRC_SEQ);
    assert_int_equal(CB_CAN_ERR_DLC, CAN_ERR_DLC);
}

static void test_no_can_fault_no_hook(void **st)
{
    (void)st;
    /* sensor faults only, and a CAN fault on another bus: the r_leg port keeps no hook */
    open_ports("[{\"kind\": \"loadcell_offset\", \"t_s\": 0, \"joint\": \"r_knee\"},"
               " {\"kind\": \"can_loss\", \"t_s\": 0, \"bus\": \"l_leg\", \"rate\": 1}]",
               CB_CAN_FAULT_NODE_BOARDS);
    assert_false(cb_can_port_has_faults(&s_tx));
    assert_null(s_tx.hook);
    cb_can_frame_t f;
    for (uint32_t i = 0; i < 100; ++i) {
        tagged(&f, 0, i);
        assert_int_equal(cb_can_port_send(&s_tx, &f, (int64_t)i * 1000), CB_OK);
        assert_int_equal(cb_can_port_poll(&s_tx, (int64_t)i * 1000), CB_OK);
    }
    drain();
    assert_int_equal(s_n_got, 100);
    close_ports();
}

/* sends n tagged frames of joint 0 at 1 kHz; returns the lost bitmap in lost[] */
static int run_loss(const char *faults, int n, uint8_t *lost)
{
    open_ports(faults, CB_CAN_FAULT_NODE_BOARDS);
    assert_true(cb_can_port_has_faults(&s_tx));
    memset(lost, 1, (size_t)n);
    cb_can_frame_t f;
    for (int i = 0; i < n; ++i) {
        tagged(&f, 0, (uint32_t)i);
        cb_can_port_send(&s_tx, &f, (int64_t)i * 1000);
        if (i % 1000 == 999) {
            drain();
            for (int k = 0; k < s_n_got; ++k) {
                lost[tag_of(&s_got[k])] = 0;
            }
            s_n_got = 0;
        }
    }
    drain();
    for (int k = 0; k < s_n_got; ++k) {
        lost[tag_of(&s_got[k])] = 0;
    }
    cb_can_fault_counts_t c;
    cb_can_port_fault_counts(&s_tx, &c);
    int n_lost = 0;
    for (int i = 0; i < n; ++i) {
        n_lost += lost[i];
    }
    assert_int_equal(c.injected[CB_FAULT_CAN_LOSS], n_lost);
    assert_int_equal(c.frames_in, n);
    close_ports();
    return n_lost;
}

static uint8_t s_lost_a[MAXF], s_lost_b[MAXF];

static void test_loss_rate_binomial_and_repeatable(void **st)
{
    (void)st;
    const int n = 20000;
    const char *plan =
        "[{\"kind\": \"can_loss\", \"t_s\": 1.0, \"bus\": \"r_leg\", \"rate\": 0.1}]";
    const int k = run_loss(plan, n, s_lost_a);
    for (int i = 0; i < 1000; ++i) {
        assert_int_equal(s_lost_a[i], 0); /* before t_s = 1 s nothing is lost */
    }
    assert_binomial(k, n - 1000, 0.1, 4.5);
    /* the same plan again: the same frames lost */
    assert_int_equal(run_loss(plan, n, s_lost_b), k);
    assert_memory_equal(s_lost_a, s_lost_b, (size_t)n);
}

static void test_loss_bursts(void **st)
{
    (void)st;
    const int n = 30000;
    const int k = run_loss(
        "[{\"kind\": \"can_loss\", \"t_s\": 0, \"bus\": \"r_leg\", \"rate\": 0.2, \"burst\": 4}]",
        n, s_lost_a);
    /* every run of lost frames is made of whole bursts of 4 (the last may be cut by the end) */
    int runs = 0;
    for (int i = 0; i < n;) {
        if (!s_lost_a[i]) {
            ++i;
            continue;
        }
        int len = 0;
        while (i < n && s_lost_a[i]) {
            ++len, ++i;
        }
        if (i < n) {
            assert_int_equal(len % 4, 0);
        }
        runs++;
    }
    /* bursts start on non-lost frames with s = r / (B (1 - r) + r): the burst count is
     * binomial over the frames not inside a burst, the loss fraction is r */
    const double s = 0.2 / (4 * 0.8 + 0.2);
    assert_binomial(k / 4.0, n - k + k / 4.0, s, 4.5);
    assert_true(runs <= k / 4);
}

static void test_corrupt_bit_flip_and_validator(void **st)
{
    (void)st;
    open_ports("[{\"kind\": \"can_corrupt\", \"t_s\": 0, \"bus\": \"r_leg\", \"rate\": 1, \"crc\": "
               "0}]",
               CB_CAN_FAULT_NODE_BOARDS);
    cb_can_rx_config_t cfg;
    cb_can_rx_t rx;
    cb_can_rx_default_config(&cfg, 0, CB_CAN_ROLE_WBC);
    assert_int_equal(cb_can_rx_init(&rx, &cfg), CB_OK);
    const int n = 3000;
    enum { NB = 8 * CB_CAN_STATE_LEN };
    int bits_seen[NB] = {0}, rejected = 0;
    for (int i = 0; i < n; ++i) {
        cb_can_state_t s = {.seq = (uint8_t)i,
                            .mode = CB_CAN_MODE_TORQUE,
                            .q_rad = 0.3f,
                            .dq_rad_s = -0.1f,
                            .tau_Nm = 12.0f,
                            .rod_force_N = 500.0f};
        cb_can_frame_t f;
        assert_int_equal(cb_can_encode_state(1, &s, &f), CB_OK);
        const int64_t t = (int64_t)i * 1000;
        cb_can_port_send(&s_tx, &f, t);
        s_n_got = 0;
        drain();
        assert_int_equal(s_n_got, 1);
        int flips = 0;
        for (int b = 0; b < NB; ++b) {
            if (((s_got[0].data[b >> 3] ^ f.data[b >> 3]) >> (b & 7)) & 1) {
                flips++, bits_seen[b]++;
            }
        }
        assert_int_equal(flips, 1); /* exactly one payload bit */
        cb_can_msg_t m;
        rejected += cb_can_rx_process(&rx, &s_got[0], s_got_t[0], t, &m, NULL) == CB_ERR_FRAME;
    }
    int covered = 0;
    for (int b = 0; b < NB; ++b) {
        covered += bits_seen[b] > 0;
        assert_binomial(bits_seen[b], n, 1.0 / NB, 5.0); /* uniform over the payload bits */
    }
    assert_int_equal(covered, NB);
    /* every single-bit flip is caught by the frame's E2E CRC (before this, with no checksum,
     * 88 % of them passed) */
    assert_int_equal(rejected, n);
    assert_int_equal(rx.stats.rejected[CB_CAN_REJ_CRC], n);
    printf("can_corrupt crc=0: %d of %d corrupted state frames rejected by cb_can_rx\n", rejected,
           n);
    close_ports();
}

static void test_corrupt_crc_error_frames(void **st)
{
    (void)st;
    open_ports("[{\"kind\": \"can_corrupt\", \"t_s\": 0, \"bus\": \"r_leg\", \"rate\": 0.25, "
               "\"crc\": 1}]",
               CB_CAN_FAULT_NODE_BOARDS);
    const int n = 8000;
    cb_can_frame_t f;
    int data = 0, errs = 0;
    for (int i = 0; i < n; ++i) {
        tagged(&f, 0, (uint32_t)i);
        cb_can_port_send(&s_tx, &f, (int64_t)i * 1000);
        if (i % 500 == 499 || i == n - 1) {
            drain();
            for (int k = 0; k < s_n_got; ++k) {
                if (is_err(&s_got[k])) {
                    errs++;
                    assert_int_equal(s_got[k].can_id,
                                     CAN_ERR_FLAG | CAN_ERR_PROT | CAN_ERR_BUSERROR | CAN_ERR_CNT);
                    assert_int_equal(s_got[k].len, CAN_ERR_DLC);
                    assert_int_equal(s_got[k].data[3], CAN_ERR_PROT_LOC_CRC_SEQ);
                    assert_true(s_got[k].data[6] > 0); /* the transmit error counter */
                } else {
                    data++;
                    cb_can_frame_t want;
                    tagged(&want, 0, tag_of(&s_got[k]));
                    assert_memory_equal(s_got[k].data, want.data, CB_CAN_STATE_LEN);
                }
            }
            s_n_got = 0;
        }
    }
    cb_can_fault_counts_t c;
    cb_can_port_fault_counts(&s_tx, &c);
    assert_int_equal(c.injected[CB_FAULT_CAN_CORRUPT], errs);
    assert_int_equal(c.error_frames, errs);
    assert_int_equal(data + errs, n); /* each corrupted frame: lost, one error frame instead */
    assert_binomial(errs, n, 0.25, 4.5);
    close_ports();
}

static void test_duplicates_rejected_by_validator(void **st)
{
    (void)st;
    open_ports("[{\"kind\": \"can_duplicate\", \"t_s\": 0, \"bus\": \"r_leg\", \"rate\": 0.2}]",
               CB_CAN_FAULT_NODE_BOARDS);
    cb_can_rx_config_t cfg;
    cb_can_rx_t rx;
    cb_can_rx_default_config(&cfg, 0, CB_CAN_ROLE_WBC);
    cb_can_rx_init(&rx, &cfg);
    const int n = 5000;
    for (int i = 0; i < n; ++i) {
        cb_can_state_t s = {.seq = (uint8_t)i, .mode = CB_CAN_MODE_TORQUE};
        cb_can_frame_t f;
        cb_can_encode_state(2, &s, &f);
        const int64_t t = (int64_t)i * 1000;
        cb_can_port_send(&s_tx, &f, t);
        s_n_got = 0;
        drain();
        for (int k = 0; k < s_n_got; ++k) {
            cb_can_msg_t m;
            cb_can_rx_process(&rx, &s_got[k], s_got_t[k], t, &m, NULL);
        }
    }
    cb_can_fault_counts_t c;
    cb_can_port_fault_counts(&s_tx, &c);
    assert_int_equal(rx.stats.accepted, n);
    assert_int_equal(rx.stats.rejected[CB_CAN_REJ_DUPLICATE], c.injected[CB_FAULT_CAN_DUPLICATE]);
    assert_binomial((double)c.injected[CB_FAULT_CAN_DUPLICATE], n, 0.2, 4.5);
    close_ports();
}

static void test_reorder_seen_out_of_order(void **st)
{
    (void)st;
    open_ports("[{\"kind\": \"can_reorder\", \"t_s\": 0, \"dur_s\": 4, \"bus\": \"r_leg\", "
               "\"rate\": 0.2}]",
               CB_CAN_FAULT_NODE_WBC);
    cb_can_rx_config_t cfg;
    cb_can_rx_t rx;
    cb_can_rx_default_config(&cfg, 0, CB_CAN_ROLE_BOARD);
    cb_can_rx_init(&rx, &cfg);
    const int n = 5000;
    int prev = -1, swaps = 0;
    for (int i = 0; i < n; ++i) {
        cb_can_cmd_t c;
        memset(&c, 0, sizeof c);
        c.seq = (uint8_t)i;
        cb_can_frame_t f;
        assert_int_equal(cb_can_encode_cmd(0, &c, &f), CB_OK);
        const int64_t t = (int64_t)i * 1000;
        cb_can_port_poll(&s_tx, t);
        cb_can_port_send(&s_tx, &f, t);
        s_n_got = 0;
        drain();
        for (int k = 0; k < s_n_got; ++k) {
            const int seq = s_got[k].data[CB_CAN_E2E_SEQ_BYTE];
            swaps += prev >= 0 && (uint8_t)(seq - prev) >= 128;
            prev = seq;
            cb_can_msg_t m;
            cb_can_rx_process(&rx, &s_got[k], s_got_t[k], t, &m, NULL);
        }
    }
    cb_can_fault_counts_t c;
    cb_can_port_fault_counts(&s_tx, &c);
    const double held = (double)c.injected[CB_FAULT_CAN_REORDER];
    /* each held frame arrives right behind its successor: one backward step each, and the
     * board's validator rejects it as out of order; nothing is lost */
    assert_int_equal(swaps, held);
    assert_int_equal(rx.stats.rejected[CB_CAN_REJ_OUT_OF_ORDER], held);
    assert_int_equal(rx.stats.accepted + rx.stats.rejected_total, n);
    /* a frame of the 4 s window is a candidate only when none is held (the one after a held
     * frame is not) */
    assert_binomial(held, 4000 - held, 0.2, 4.5);
    close_ports();
}

static void test_delay_and_jitter(void **st)
{
    (void)st;
    open_ports("[{\"kind\": \"can_delay\", \"t_s\": 0, \"bus\": \"r_leg\", \"delay_ms\": 2, "
               "\"jitter_ms\": 1}]",
               CB_CAN_FAULT_NODE_BOARDS);
    const int n = 3000;
    cb_can_frame_t f;
    for (int64_t t = 0; t <= (int64_t)n * 1000 + 5000; t += 200) {
        cb_can_port_poll(&s_tx, t);
        if (t % 1000 == 0 && t / 1000 < n) {
            tagged(&f, 0, (uint32_t)(t / 1000));
            cb_can_port_send(&s_tx, &f, t);
        }
        if (t % 100000 == 0) {
            drain();
        }
    }
    drain();
    assert_int_equal(s_n_got, n);
    double sum = 0, lo = 1e9, hi = -1e9;
    for (int k = 0; k < n; ++k) {
        assert_int_equal(tag_of(&s_got[k]), k); /* FIFO */
        const double d = (double)(s_got_t[k] - (int64_t)k * 1000);
        sum += d, lo = fmin(lo, d), hi = fmax(hi, d);
    }
    /* 2 ms + U(0, 1 ms), released at the first 0.2 ms poll at or after it: [2.0, 3.2) ms,
     * mean 2.5 ms + about 0.1 ms of polling (uniform: sd 0.29 ms / sqrt(3000) = 5 us) */
    assert_true(lo >= 2000 && hi < 3200);
    assert_near(sum / n, 2600, 40);
    cb_can_fault_counts_t c;
    cb_can_port_fault_counts(&s_tx, &c);
    assert_int_equal(c.injected[CB_FAULT_CAN_DELAY], n);
    close_ports();
}

static void test_board_silent(void **st)
{
    (void)st;
    const char *plan =
        "[{\"kind\": \"board_silent\", \"t_s\": 0.01, \"dur_s\": 0.01, \"joint\": \"%s\"}]";
    char buf[256];
    snprintf(buf, sizeof buf, plan, cb_joints[2].name);
    for (int node = 0; node < 2; ++node) {
        open_ports(buf, node);
        cb_can_frame_t f;
        for (int i = 0; i < 40; ++i) {
            for (int j = 0; j < 7; ++j) {
                tagged(&f, j, (uint32_t)i);
                cb_can_port_send(&s_tx, &f, (int64_t)i * 1000);
            }
        }
        drain();
        int n_j2 = 0;
        for (int k = 0; k < s_n_got; ++k) {
            const int j = (int)(s_got[k].can_id - CB_CAN_STATE_ID_BASE);
            const uint32_t i = tag_of(&s_got[k]);
            if (j == 2) {
                n_j2++;
                assert_true(node == CB_CAN_FAULT_NODE_WBC || i < 10 || i >= 20);
            }
        }
        /* only the boards' node silences a board; the others' frames all pass */
        assert_int_equal(n_j2, node == CB_CAN_FAULT_NODE_BOARDS ? 30 : 40);
        assert_int_equal(s_n_got, 6 * 40 + n_j2);
        close_ports();
    }
}

static void test_babble_rejected_and_counted(void **st)
{
    (void)st;
    char buf[256];
    snprintf(buf, sizeof buf,
             "[{\"kind\": \"board_babble\", \"t_s\": 0.002, \"dur_s\": 0.1, \"joint\": \"%s\", "
             "\"rate_hz\": 5000}]",
             cb_joints[3].name);
    open_ports(buf, CB_CAN_FAULT_NODE_BOARDS);
    cb_can_rx_config_t cw, cbd;
    cb_can_rx_t rxw, rxb;
    cb_can_rx_default_config(&cw, 0, CB_CAN_ROLE_WBC);
    cb_can_rx_default_config(&cbd, 0, CB_CAN_ROLE_BOARD);
    cb_can_rx_init(&rxw, &cw);
    cb_can_rx_init(&rxb, &cbd);
    for (int64_t t = 0; t <= 200000; t += 200) {
        cb_can_port_poll(&s_tx, t);
        s_n_got = 0;
        drain();
        for (int k = 0; k < s_n_got; ++k) {
            cb_can_msg_t m;
            assert_true(s_got_t[k] >= 2000 && s_got_t[k] < 102000 && s_got_t[k] <= t);
            cb_can_rx_process(&rxw, &s_got[k], s_got_t[k], t, &m, NULL);
            cb_can_rx_process(&rxb, &s_got[k], s_got_t[k], t, &m, NULL);
        }
    }
    cb_can_fault_counts_t c;
    cb_can_port_fault_counts(&s_tx, &c);
    const uint64_t junk = c.injected[CB_FAULT_BOARD_BABBLE];
    assert_int_equal(junk, 500); /* 5000 Hz for 0.1 s */
    /* the WBC consumes the board's ID: it rejects every junk frame; a board rejects the
     * unknown IDs and ignores other boards' states; nobody accepts one */
    assert_int_equal(rxw.stats.accepted, 0);
    assert_int_equal(rxw.stats.rejected_total, junk);
    assert_int_equal(rxb.stats.accepted, 0);
    assert_int_equal(rxb.stats.rejected_total + rxb.stats.ignored, junk);
    assert_true(rxw.stats.rejected[CB_CAN_REJ_UNKNOWN_ID] > 100 &&
                rxw.stats.rejected[CB_CAN_REJ_FORMAT] > 100 &&
                rxw.stats.rejected[CB_CAN_REJ_LENGTH] > 100);
    close_ports();
}

static void test_bus_off_and_recovery(void **st)
{
    (void)st;
    open_ports("[{\"kind\": \"bus_off\", \"t_s\": 0.01, \"dur_s\": 0.01, \"bus\": \"r_leg\", "
               "\"recovery_ms\": 5}]",
               CB_CAN_FAULT_NODE_WBC);
    cb_can_frame_t f;
    for (int64_t t = 0; t < 40000; t += 200) {
        cb_can_port_poll(&s_tx, t);
        if (t % 1000 == 0) {
            tagged(&f, 0, (uint32_t)(t / 1000));
            cb_can_port_send(&s_tx, &f, t);
        }
    }
    drain();
    int n_data = 0, n_err = 0;
    for (int k = 0; k < s_n_got; ++k) {
        if (is_err(&s_got[k])) {
            const uint32_t want =
                n_err == 0 ? CAN_ERR_FLAG | CAN_ERR_BUSOFF : CAN_ERR_FLAG | CAN_ERR_RESTARTED;
            assert_int_equal(s_got[k].can_id, want);
            assert_int_equal(s_got_t[k], n_err == 0 ? 10000 : 25000);
            n_err++;
        } else {
            n_data++;
            assert_true(s_got_t[k] < 10000 || s_got_t[k] >= 25000);
        }
    }
    assert_int_equal(n_err, 2);
    assert_int_equal(n_data, 40 - 15);
    cb_can_fault_counts_t c;
    cb_can_port_fault_counts(&s_tx, &c);
    assert_int_equal(c.injected[CB_FAULT_BUS_OFF], 15);
    close_ports();
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_error_classes_are_linux),
        cmocka_unit_test(test_no_can_fault_no_hook),
        cmocka_unit_test(test_loss_rate_binomial_and_repeatable),
        cmocka_unit_test(test_loss_bursts),
        cmocka_unit_test(test_corrupt_bit_flip_and_validator),
        cmocka_unit_test(test_corrupt_crc_error_frames),
        cmocka_unit_test(test_duplicates_rejected_by_validator),
        cmocka_unit_test(test_reorder_seen_out_of_order),
        cmocka_unit_test(test_delay_and_jitter),
        cmocka_unit_test(test_board_silent),
        cmocka_unit_test(test_babble_rejected_and_counted),
        cmocka_unit_test(test_bus_off_and_recovery),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
