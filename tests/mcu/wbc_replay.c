/* wbc_replay: wbc_step golden run, the same program on the host (x86-64), on the Cortex-M7
 * image (QEMU mps2-an500, semihosting) and on AArch64 Linux (qemu-aarch64), docs/mcu.md.
 *
 *   wbc_replay OUT_FILE
 *
 * Inputs: a deterministic 3000-tick (3 s at 1 kHz) sequence computed here with + - * / only
 * (a polynomial sine, integer noise), so every target feeds wbc_step bit-identical inputs
 * without an input file: idle, gravity compensation, balance with two hand tasks and (35),
 * the recommended flags (heading (40), orientation (42), load-weighted friction), the
 * inertia-corrected variant (8)-(9), single support, a locked joint, attitude override,
 * the hung mode, NaN inputs (safe damping) and a time reset. Outputs (torques, forces, CoP,
 * CoM, estimator state, status, flags) go to OUT_FILE, packed as little-endian doubles and
 * int32s (WG_REC_DOUBLES + WG_REC_INTS per tick); tests/mcu/wgolden_cmp.c compares them.
 * Cost per wbc_step in instructions (cm_timer_cycles) is printed on Cortex-M. */
#include <math.h>
#include <string.h>

#include "port/mcu/cm_hostio.h"
#include "wbc/wbc.h"
#include "wgolden.h"

static wbc_t s_wbc;
static wbc_config_t s_cfg;
static wbc_input_t s_in;
static wbc_output_t s_out;
static uint8_t s_buf[WG_REC_LEN * 8];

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

int main(void)
{
    static char cmd[256]; /* not on the stack */
    if (cm_io_cmdline(cmd, sizeof cmd) != 0) {
        cm_io_puts("wbc_replay: no command line\n");
        cm_io_exit(2);
    }
    const char *path = cmd;
    while (*path && *path != ' ') {
        ++path;
    }
    while (*path == ' ') {
        ++path;
    }
    const int fd = *path ? cm_io_open(path, "wb") : -1;
    if (fd < 0) {
        cm_io_puts("usage: wbc_replay OUT_FILE\n");
        cm_io_exit(2);
    }
    wbc_config_default(&s_cfg);
    if (wbc_init(&s_wbc, &s_cfg) != CB_OK) {
        cm_io_puts("wbc_replay: wbc_init failed\n");
        cm_io_exit(3);
    }
    wbc_input_default(&s_in, &s_cfg);
    cm_timer_start(10000); /* cost counter only: a 10 ms period (1e7 instructions) */
#if defined(__arm__)
    { /* calibration of the cost counter: a loop of exactly 2 x 50000 instructions */
        const uint32_t c0 = cm_timer_cycles();
        uint32_t n = 50000u;
        __asm__ volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(n) : : "cc");
        wg_put_kv("calib: insn_loop_100000", cm_timer_since(c0));
    }
#endif
    uint32_t cmax = 0, cmax_ic = 0, n_ic = 0;
    uint64_t csum = 0, csum_ic = 0;
    uint8_t hdr[16] = WG_MAGIC;
    int err = cm_io_write(fd, hdr, sizeof hdr);
    for (int i = 0; i < WG_TICKS; ++i) {
        inputs(i);
        const uint32_t c0 = cm_timer_cycles();
        wbc_step(&s_wbc, &s_in, &s_out);
        const uint32_t dc = cm_timer_since(c0);
        if (s_in.cmd.flags & WBC_CMD_INERTIA_CORRECTION) {
            cmax_ic = dc > cmax_ic ? dc : cmax_ic;
            csum_ic += dc;
            n_ic++;
        } else {
            cmax = dc > cmax ? dc : cmax;
            csum += dc;
        }
        wg_pack(&s_out, s_buf);
        err |= cm_io_write(fd, s_buf, WG_REC_LEN);
    }
    cm_io_close(fd);
    if (err) {
        cm_io_puts("wbc_replay: writing OUT_FILE failed\n");
        cm_io_exit(2);
    }
    wg_put_kv("cost: wbc_step max", cmax);
    wg_put_kv("cost: wbc_step inertia-corrected max", cmax_ic);
    wg_put_kv("cost: wbc_step mean", (int64_t)(csum / (WG_TICKS - n_ic)));
    wg_put_kv("cost: wbc_step inertia-corrected mean", (int64_t)(csum_ic / (n_ic ? n_ic : 1u)));
    cm_io_exit(0);
}
