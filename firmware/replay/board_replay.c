/* The replay board (QEMU mps2 boards, and the same code on the host for the cross-check):
 * implements firmware/port/cb_board.h and cb_board_joint.h. The "wiring" is a recorded input
 * stream (cm_replay.h): every tick it supplies the sensor sample and pushes the CAN frames
 * received during the period into the in-memory CAN peripheral (cm_can_mailbox); the valve
 * output, the sent state frame and the validator counters go to the output trace. Files,
 * console and exit go through cm_hostio.h (semihosting on Cortex-M, stdio on the host); the
 * tick through cm_timer_* (SysTick on Cortex-M).
 *
 * Command line: <name> IN_FILE OUT_FILE  (QEMU: -semihosting-config ...,arg=...). */
#include <string.h>

#include "port/cb_board_joint.h"
#include "port/mcu/cm_board_util.h"
#include "port/mcu/cm_can_mailbox.h"
#include "port/mcu/cm_hostio.h"
#include "replay/cm_replay.h"

#define IN_BUF 2048u
#define OUT_BUF 2048u

static cm_can_mailbox_t s_mb;
static uint8_t s_in_buf[IN_BUF];
static uint32_t s_in_len, s_in_pos;
static uint8_t s_out_buf[OUT_BUF];
static uint32_t s_out_len;
static int s_in_fd = -1, s_out_fd = -1, s_joint = -1, s_io_err;
static cm_replay_in_t s_rec;
static int64_t s_now_us;
static uint32_t s_ticks_done, s_overruns;

static void fail(const char *why)
{
    cm_io_puts("replay: ERROR: ");
    cm_io_puts(why);
    cm_io_puts("\n");
    cm_io_exit(2);
}

/* next word of the command line into out (NUL-terminated); returns the rest */
static const char *word(const char *p, char *out, size_t cap)
{
    while (*p == ' ') {
        ++p;
    }
    size_t n = 0;
    while (*p != '\0' && *p != ' ' && n + 1 < cap) {
        out[n++] = *p++;
    }
    out[n] = '\0';
    return p;
}

static int refill(uint32_t need)
{
    if (s_in_len - s_in_pos >= need) {
        return 1;
    }
    memmove(s_in_buf, s_in_buf + s_in_pos, s_in_len - s_in_pos);
    s_in_len -= s_in_pos;
    s_in_pos = 0;
    while (s_in_len < need) {
        const int32_t n = cm_io_read(s_in_fd, s_in_buf + s_in_len, IN_BUF - s_in_len);
        if (n < 0) {
            fail("reading the input stream");
        }
        if (n == 0) {
            return 0;
        }
        s_in_len += (uint32_t)n;
    }
    return 1;
}

static void out_flush(void)
{
    if (s_out_len > 0 && cm_io_write(s_out_fd, s_out_buf, s_out_len) != 0) {
        s_io_err = 1;
    }
    s_out_len = 0;
}

int cb_board_init(uint32_t tick_period_us)
{
    static char cmd[512], name[160]; /* start-up only: not on the stack */
    if (cm_io_cmdline(cmd, sizeof(cmd)) != 0) {
        fail("no command line (QEMU: -semihosting-config enable=on,target=native,arg=...)");
    }
    const char *p = word(cmd, name, sizeof(name)); /* program name */
    p = word(p, name, sizeof(name));
    s_in_fd = name[0] ? cm_io_open(name, "rb") : -1;
    if (s_in_fd < 0) {
        fail("usage: <image> IN_FILE OUT_FILE (cannot open IN_FILE)");
    }
    (void)word(p, name, sizeof(name));
    s_out_fd = name[0] ? cm_io_open(name, "wb") : -1;
    if (s_out_fd < 0) {
        fail("usage: <image> IN_FILE OUT_FILE (cannot open OUT_FILE)");
    }
    if (!refill(CM_REPLAY_HDR_LEN) || memcmp(s_in_buf, CM_REPLAY_MAGIC_IN, 8) != 0) {
        fail("IN_FILE is not a joint replay stream (magic " CM_REPLAY_MAGIC_IN ")");
    }
    uint32_t joint;
    memcpy(&joint, s_in_buf + 8, 4);
    if (joint >= CB_N_JOINTS) {
        fail("IN_FILE names no joint of CB");
    }
    s_joint = (int)joint;
    s_in_pos = CM_REPLAY_HDR_LEN;
    uint8_t hdr[CM_REPLAY_HDR_LEN] = {0};
    memcpy(hdr, CM_REPLAY_MAGIC_OUT, 8);
    memcpy(hdr + 8, &joint, 4);
    memcpy(s_out_buf, hdr, sizeof(hdr));
    s_out_len = sizeof(hdr);
    cm_can_mb_init(&s_mb);
    const int rc = cm_timer_start(tick_period_us);
    cm_cost_calibrate(); /* the cost counter's calibration */
    return rc;
}

uint32_t cb_board_wait_tick(void)
{
    const uint32_t n = cm_timer_wait();
    if (s_ticks_done > 0 && n > 1) {
        s_overruns += n - 1;
    }
    /* the next recorded tick: frames "received during the last period", then the sample */
    if (!refill(CM_REPLAY_IN_FIXED)) {
        return 0;
    }
    const unsigned len = cm_replay_in_len(s_in_buf + s_in_pos);
    if (len == 0 || !refill(len)) {
        fail("truncated or malformed input record");
    }
    (void)cm_replay_unpack_in(s_in_buf + s_in_pos, &s_rec);
    s_in_pos += len;
    for (unsigned k = 0; k < s_rec.n_frames; ++k) {
        (void)cm_can_mb_rx_push(&s_mb, &s_rec.frame[k], s_rec.frame_t_us[k]);
    }
    s_now_us = s_rec.t_us;
    return n;
}

int64_t cb_board_now_us(void)
{
    return s_now_us;
}
uint32_t cb_board_cycles(void)
{
    return cm_timer_cycles();
}
uint32_t cb_board_cycles_since(uint32_t start)
{
    return cm_timer_since(start);
}

int cb_board_can_recv(cb_can_frame_t *f, int64_t *t_us)
{
    return cm_can_mb_recv(&s_mb, f, t_us);
}

int cb_board_can_send(const cb_can_frame_t *f)
{
    return cm_can_mb_send(&s_mb, f, s_now_us) == 0 ? CB_OK : CB_ERR_IO;
}

int cb_board_joint_id(void)
{
    return s_joint;
}

int cb_board_joint_sample(cb_board_joint_sample_t *s, int64_t *t_us)
{
    s->encoder_counts = s_rec.encoder_counts;
    s->rod_force_N = s_rec.rod_force_N;
    s->p_a_Pa = s_rec.p_a_Pa;
    s->p_b_Pa = s_rec.p_b_Pa;
    s->has_pressure = s_rec.has_pressure;
    *t_us = s_rec.t_us;
    return CB_OK;
}

void cb_board_joint_output(const cb_board_joint_out_t *b)
{
    cm_replay_out_t o;
    cb_can_frame_t f, sent;
    int64_t t;
    int n_sent = 0;
    while (cm_can_mb_tx_pop(&s_mb, &f, &t) == 1) { /* on the wire */
        sent = f;
        n_sent++;
    }
    cm_replay_out_from_board(&o, b, n_sent ? &sent : NULL);
    if (s_out_len + CM_REPLAY_OUT_LEN > OUT_BUF) {
        out_flush();
    }
    cm_replay_pack_out(&o, s_out_buf + s_out_len);
    s_out_len += CM_REPLAY_OUT_LEN;
    s_ticks_done++;
}

void cb_board_halt(int code)
{
    out_flush();
    cm_io_close(s_out_fd);
    cm_io_close(s_in_fd);
    cm_put_kv("replay: ticks", s_ticks_done);
    cm_put_kv("replay: overruns", s_overruns);
    cm_put_kv("replay: can_rx_overruns", s_mb.rx_overruns);
    cm_cost_report();
    if (s_io_err) {
        fail("writing the output trace");
    }
    cm_io_exit(code);
}
