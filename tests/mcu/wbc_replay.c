/* wbc_replay: wbc_step golden runs, the same program on the host (x86-64), on the Cortex-M7
 * image (QEMU mps2-an500, semihosting) and on AArch64 Linux (qemu-aarch64), docs/mcu.md.
 *
 *   wbc_replay OUT_FILE            the synthetic run
 *   wbc_replay IN_FILE OUT_FILE    replay of a recording (cb_wbc_fw --record-golden)
 *
 * Synthetic run: a deterministic 3000-tick (3 s at 1 kHz) input sequence computed here with
 * + - * / only (a polynomial sine, integer noise), so every target feeds wbc_step
 * bit-identical inputs without an input file: idle, gravity compensation, balance with two
 * hand tasks and (35), the recommended flags (heading (40), orientation (42), load-weighted
 * friction), the inertia-corrected variant (8)-(9), single support, a locked joint, attitude
 * override, the hung mode, NaN inputs (safe damping) and a time reset -- paths a push_back
 * HIL run does not visit.
 * Replay: IN_FILE is the recorded config and, per tick, the whole wbc_input_t the HIL image
 * gave wbc_step (firmware/replay/cm_wbc_replay.h); wbc_init with that config, then one
 * wbc_step per record, in order (the record's tick counter must start at 0 and have no gap).
 * Outputs (the whole wbc_output_t, cm_wbc_pack_out) go to OUT_FILE; tests/mcu/wgolden_cmp.c
 * compares them. Cost per wbc_step in instructions (cm_timer_cycles) is printed on Cortex-M. */
#include <math.h>
#include <string.h>

#include "port/mcu/cm_hostio.h"
#include "replay/cm_wbc_replay.h"
#include "wbc/wbc.h"
#include "wgolden.h"

static wbc_t s_wbc;
static wbc_config_t s_cfg;
static wbc_input_t s_in;
static wbc_output_t s_out;
static uint8_t s_buf[CM_WBC_OUT_LEN];
static uint8_t s_rec[CM_WBC_IN_HDR_LEN > CM_WBC_IN_REC_LEN ? CM_WBC_IN_HDR_LEN : CM_WBC_IN_REC_LEN];

/* sin(x) for |x| <= pi after reduction, degree-11 odd polynomial: + and * only */
static double psin(double x)
{
    const double two_pi = 6.283185307179586;
    const double k = (double)(long)(x / two_pi);
    x -= k * two_pi;
    if (x > 3.141592653589793) {
        x -= two_pi;
    } else if (x < -3.141592653589793) {
        x += two_pi;
    }
    const double x2 = x * x;
    return x * (1.0 -
                x2 / 6.0 *
                    (1.0 -
                     x2 / 20.0 *
                         (1.0 - x2 / 42.0 *
                                    (1.0 - x2 / 72.0 * (1.0 - x2 / 110.0 * (1.0 - x2 / 156.0))))));
}

static double noise(int i, int j)
{
    return (double)((i * 7919 + j * 104729) % 1000) / 1000.0 - 0.5;
}

static void inputs(int i)
{
    const double t = i * 1e-3;
    wbc_command_t *c = &s_in.cmd;
    s_in.t_us = 1000 + (int64_t)i * CB_WBC_PERIOD_US;
    if (i == 2700) {
        s_in.t_us += 500000; /* a long gap: filters restart (WBC_OUT_TIME_RESET) */
    }
    if (i >= 2700) {
        s_in.t_us += 500000;
    }
    const double s = 0.05 * psin(2.0 * t);
    memset(s_in.q_rad, 0, sizeof s_in.q_rad);
    for (int b = 0; b <= 7; b += 7) {
        s_in.q_rad[b + 0] = -0.3 + s;
        s_in.q_rad[b + 3] = 0.6;
        s_in.q_rad[b + 5] = -0.3 - s;
        s_in.q_rad[b + 1] = 0.02 * psin(3.0 * t + b);
    }
    s_in.q_rad[CB_J_R_ELBOW] = s_in.q_rad[CB_J_L_ELBOW] = -0.5;
    s_in.q_rad[CB_J_R_SHOULDER_FLEX] = -0.3 + s;
    s_in.q_rad[CB_J_TORSO_FLEX] = 0.1 * s;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        s_in.q_rad[j] += 1e-4 * noise(i, j);
        s_in.dq_rad_s[j] = 0.01 * psin(1e-3 * i + j + 1.5707963267948966);
    }
    s_in.gyro_rad_s[0] = 1e-3 * psin(t);
    s_in.gyro_rad_s[1] = 2e-3 * psin(1.7 * t);
    s_in.gyro_rad_s[2] = 1e-4 * noise(i, 99);
    s_in.accel_m_s2[0] = 0.05 * psin(2.0 * t);
    s_in.accel_m_s2[1] = 0.01 * noise(i, 7);
    s_in.accel_m_s2[2] = CB_GRAVITY_M_S2 + 0.02 * noise(i, 3);
    memset(s_in.contact_active, 0, sizeof s_in.contact_active);
    for (int k = 0; k < CB_N_CONTACTS; ++k) {
        s_in.contact_active[k] = 1;
    }
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        s_in.joint_active[j] = 1;
    }
    s_in.att_override = 0;
    c->flags = WBC_CMD_TASK_GAF_COMP;
    c->com_target_w_m[0] = 0.01 + 0.02 * psin(1.3 * t);
    c->com_target_w_m[1] = 0.01 * psin(0.7 * t);
    c->com_target_w_m[2] = 0.84;
    for (int k = 0; k < 2; ++k) {
        c->task[k].active = i >= 800 && i < 2400;
        c->task[k].target_w_m[0] = 0.3 + 0.05 * psin(t);
        c->task[k].target_w_m[1] = k ? 0.25 : -0.25;
        c->task[k].target_w_m[2] = 1.0;
    }
    if (i < 200) {
        c->mode = WBC_MODE_IDLE;
    } else if (i < 600) {
        c->mode = WBC_MODE_GCOMP;
    } else if (i < 2400) {
        c->mode = WBC_MODE_BALANCE;
        if (i >= 1000) {
            c->flags |= WBC_CMD_RECOMMENDED;
        }
        if (i >= 1300 && i < 1600) {
            c->flags |= WBC_CMD_INERTIA_CORRECTION | WBC_CMD_COM_FEEDFORWARD;
        }
        if (i >= 1600 && i < 1800) {
            for (int k = CB_N_CONTACTS / 2; k < CB_N_CONTACTS; ++k) {
                s_in.contact_active[k] = 0; /* one foot's contacts off */
            }
        }
        if (i >= 1800 && i < 1900) {
            s_in.joint_active[CB_J_TORSO_ROT] = 0;
            c->flags |= WBC_CMD_POSTURE | WBC_CMD_TASK_NO_BALANCE | WBC_CMD_YAW_SWING_COMP;
        }
        if (i >= 1900 && i < 2100) {
            s_in.att_override = 1;
            s_in.att_quat_wb[0] = 1.0;
            s_in.att_quat_wb[1] = 0.01 * psin(t);
            s_in.att_quat_wb[2] = 0.0;
            s_in.att_quat_wb[3] = 0.0;
        }
        if (i == 2200) {
            s_in.q_rad[5] = NAN; /* NaN joint angle: safe damping output */
        }
        if (i == 2201) {
            s_in.accel_m_s2[2] = INFINITY; /* Inf accelerometer */
        }
    } else if (i < 2700) {
        c->mode = WBC_MODE_GCOMP_HUNG;
        for (int k = 0; k < CB_N_CONTACTS; ++k) {
            s_in.contact_active[k] = 0;
        }
    } else {
        c->mode = WBC_MODE_BALANCE;
        c->flags |= WBC_CMD_RECOMMENDED;
    }
}

/* cost per wbc_step, (11) path and inertia-corrected (8)-(9) apart */
static struct {
    uint32_t max, max_ic, n, n_ic;
    uint64_t sum, sum_ic;
} s_cost;

static void step_timed(void)
{
    const uint32_t c0 = cm_timer_cycles();
    wbc_step(&s_wbc, &s_in, &s_out);
    const uint32_t dc = cm_timer_since(c0);
    if (s_in.cmd.flags & WBC_CMD_INERTIA_CORRECTION) {
        s_cost.max_ic = dc > s_cost.max_ic ? dc : s_cost.max_ic;
        s_cost.sum_ic += dc;
        s_cost.n_ic++;
    } else {
        s_cost.max = dc > s_cost.max ? dc : s_cost.max;
        s_cost.sum += dc;
        s_cost.n++;
    }
}

/** Reads exactly len bytes. @return len, 0 at the end of the file, -1 on a short record. */
static int32_t read_full(int fd, uint8_t *p, uint32_t len)
{
    uint32_t got = 0;
    while (got < len) {
        const int32_t n = cm_io_read(fd, p + got, len - got);
        if (n < 0) {
            return -1;
        }
        if (n == 0) {
            break;
        }
        got += (uint32_t)n;
    }
    return got == len ? (int32_t)len : (got == 0 ? 0 : -1);
}

static __attribute__((noreturn)) void fail(const char *why)
{
    cm_io_puts("wbc_replay: ");
    cm_io_puts(why);
    cm_io_puts("\n");
    cm_io_exit(3);
}

/* the synthetic run; @return 0 if every record was written */
static int run_synthetic(int fd)
{
    wbc_config_default(&s_cfg);
    if (wbc_init(&s_wbc, &s_cfg) != CB_OK) {
        fail("wbc_init failed");
    }
    wbc_input_default(&s_in, &s_cfg);
    int err = 0;
    for (int i = 0; i < WG_TICKS; ++i) {
        inputs(i);
        step_timed();
        cm_wbc_pack_out(&s_out, s_buf);
        err |= cm_io_write(fd, s_buf, CM_WBC_OUT_LEN);
    }
    return err;
}

/* replay of a recording; @return 0 if every record was written */
static int run_recorded(int fd_in, int fd)
{
    wbc_config_default(&s_cfg);
    if (read_full(fd_in, s_rec, CM_WBC_IN_HDR_LEN) != CM_WBC_IN_HDR_LEN ||
        cm_wbc_unpack_in_hdr(s_rec, &s_cfg) != 0) {
        fail("IN_FILE is not a WBC input recording of this format (cm_wbc_replay.h)");
    }
    if (wbc_init(&s_wbc, &s_cfg) != CB_OK) {
        fail("wbc_init rejects the recorded config");
    }
    wbc_input_default(&s_in, &s_cfg);
    uint32_t n = 0, by_mode[4] = {0, 0, 0, 0}, not_ok = 0, cmd_ticks = 0, late = 0;
    int err = 0;
    for (;;) {
        const int32_t r = read_full(fd_in, s_rec, CM_WBC_IN_REC_LEN);
        if (r == 0) {
            break;
        }
        cm_wbc_tick_t t;
        if (r < 0 || cm_wbc_unpack_tick(s_rec, &t, &s_in) != CM_WBC_IN_REC_LEN) {
            fail("IN_FILE ends inside a record");
        }
        if (t.seq != n) {
            fail("IN_FILE: a gap in the tick counter (records lost, or not from tick 0)");
        }
        step_timed();
        cm_wbc_pack_out(&s_out, s_buf);
        err |= cm_io_write(fd, s_buf, CM_WBC_OUT_LEN);
        by_mode[(unsigned)s_in.cmd.mode & 3u]++;
        not_ok += s_out.status != CB_OK;
        cmd_ticks += t.cmds_accepted > 0;
        late += (t.flags & CM_WBC_TICK_LATE) != 0;
        n++;
    }
    wg_put_kv("replay: ticks", n);
    wg_put_kv("replay: ticks IDLE", by_mode[WBC_MODE_IDLE]);
    wg_put_kv("replay: ticks GCOMP_HUNG", by_mode[WBC_MODE_GCOMP_HUNG]);
    wg_put_kv("replay: ticks GCOMP", by_mode[WBC_MODE_GCOMP]);
    wg_put_kv("replay: ticks BALANCE", by_mode[WBC_MODE_BALANCE]);
    wg_put_kv("replay: ticks with a command accepted", cmd_ticks);
    wg_put_kv("replay: ticks after an overrun", late);
    wg_put_kv("replay: ticks status not OK", not_ok);
    return err;
}

int main(void)
{
    static char cmd[512]; /* not on the stack */
    if (cm_io_cmdline(cmd, sizeof cmd) != 0) {
        cm_io_puts("wbc_replay: no command line\n");
        cm_io_exit(2);
    }
    /* words: program, then one or two paths */
    char *w[3] = {NULL, NULL, NULL};
    int nw = 0;
    for (char *c = cmd; *c && nw < 3;) {
        while (*c == ' ') {
            *c++ = '\0';
        }
        if (*c) {
            w[nw++] = c;
        }
        while (*c && *c != ' ') {
            ++c;
        }
    }
    if (nw < 2) {
        cm_io_puts("usage: wbc_replay [IN_FILE] OUT_FILE\n");
        cm_io_exit(2);
    }
    const char *in_path = nw == 3 ? w[1] : NULL, *out_path = w[nw - 1];
    const int fd_in = in_path ? cm_io_open(in_path, "rb") : -1;
    const int fd = cm_io_open(out_path, "wb");
    if (fd < 0 || (in_path && fd_in < 0)) {
        cm_io_puts("wbc_replay: cannot open the files\n");
        cm_io_exit(2);
    }
    cm_timer_start(10000); /* cost counter only: a 10 ms period (1e7 instructions) */
#if defined(__arm__)
    { /* calibration of the cost counter: a loop of exactly 2 x 50000 instructions */
        const uint32_t c0 = cm_timer_cycles();
        uint32_t n = 50000u;
        __asm__ volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(n) : : "cc");
        wg_put_kv("calib: insn_loop_100000", cm_timer_since(c0));
    }
#endif
    static const uint8_t hdr[CM_WBC_OUT_HDR_LEN] = CM_WBC_MAGIC_OUT;
    int err = cm_io_write(fd, hdr, sizeof hdr);
    err |= in_path ? run_recorded(fd_in, fd) : run_synthetic(fd);
    cm_io_close(fd);
    if (fd_in >= 0) {
        cm_io_close(fd_in);
    }
    if (err) {
        cm_io_puts("wbc_replay: writing OUT_FILE failed\n");
        cm_io_exit(2);
    }
    wg_put_kv("cost: wbc_step max", s_cost.max);
    wg_put_kv("cost: wbc_step inertia-corrected max", s_cost.max_ic);
    wg_put_kv("cost: wbc_step mean", (int64_t)(s_cost.sum / (s_cost.n ? s_cost.n : 1u)));
    wg_put_kv("cost: wbc_step inertia-corrected mean",
              (int64_t)(s_cost.sum_ic / (s_cost.n_ic ? s_cost.n_ic : 1u)));
    cm_io_exit(0);
}
