/* One joint board in the loop (docs/mcu.md "Processor in the loop"): cb_board.h and
 * cb_board_joint.h on QEMU mps2-an386 for the unchanged joint board image
 * (firmware/apps/joint_board_main.c: jboard's 5 kHz loop), with the robot on the far side of
 * the channel of joint_pil.h: each tick the bridge (cb_joint_fw --pil) sends the board clock,
 * the wiring's sensor sample and the command frames its bus delivered; the image answers with
 * its valve current (and the board's diagnostics) and, every 5th tick, its state frame.
 *
 * As on the WBC's PIL board (wbc_pil_board.c): semihosting on two named pipes, so under
 * -icount the image's clock advances only by the instructions it runs; each tick waits for its
 * SysTick edge (an overrun of the 200 us period in the image's own clock shows as n > 1), then
 * for the message. The reply of a tick goes out when the loop comes back for the next one.
 *
 * Command line (-semihosting-config arg=...): <name> TO_IMAGE_FIFO FROM_IMAGE_FIFO. */
#include <string.h>

#include "apps/joint_pil.h"
#include "port/cb_board.h"
#include "port/cb_board_joint.h"
#include "port/mcu/cm_board_util.h"
#include "port/mcu/cm_hostio.h"

static joint_pil_cfg_t s_cfg;
static joint_pil_tick_t s_tick;
static joint_pil_reply_t s_rep;
static int s_in = -1, s_out = -1, s_pending;
static uint32_t s_rx_pos, s_t0, s_ticks, s_overruns;

int cb_board_init(uint32_t tick_period_us)
{
    static char cmd[512];
    if (cm_io_cmdline(cmd, sizeof cmd) != 0) {
        cb_board_log("pil: no command line (-semihosting-config arg=...)");
        return CB_ERR_ARG;
    }
    char *p = cmd;
    (void)cm_next_word(&p);
    const char *to_image = cm_next_word(&p);
    const char *from_image = cm_next_word(&p);
    s_in = *to_image ? cm_io_open(to_image, "rb") : -1;
    s_out = s_in >= 0 && *from_image ? cm_io_open(from_image, "wb") : -1;
    if (s_in < 0 || s_out < 0) {
        cb_board_log("pil: cannot open the channel to the bridge");
        return CB_ERR_IO;
    }
    if (cm_io_read_all(s_in, &s_cfg, sizeof s_cfg) != 0 || s_cfg.magic != JOINT_PIL_MAGIC_CFG ||
        s_cfg.len != sizeof s_cfg || s_cfg.tick_len != sizeof(joint_pil_tick_t) ||
        s_cfg.reply_len != sizeof(joint_pil_reply_t) || s_cfg.joint < 0 ||
        s_cfg.joint >= CB_N_JOINTS) {
        cb_board_log("pil: no configuration from the bridge, or one of another version "
                     "(rebuild both: make all mcu)");
        return CB_ERR_IO;
    }
    const int rc = cm_timer_start(tick_period_us);
    cm_cost_calibrate();
    return rc;
}

int cb_board_joint_id(void)
{
    return s_cfg.joint;
}

uint32_t cb_board_wait_tick(void)
{
    if (s_pending) { /* the last tick's answer */
        s_rep.cost_insn = cm_timer_since(s_t0);
        s_rep.magic = JOINT_PIL_MAGIC_REPLY;
        s_rep.len = sizeof s_rep;
        if (cm_io_write(s_out, &s_rep, sizeof s_rep) != 0) {
            cb_board_log("pil: cannot write to the bridge");
            return 0;
        }
        s_pending = 0;
    }
    const uint32_t n = cm_timer_wait();
    if (cm_io_read_all(s_in, &s_tick, 8) != 0 || s_tick.magic == JOINT_PIL_MAGIC_STOP) {
        return 0;
    }
    if (s_tick.magic != JOINT_PIL_MAGIC_TICK || s_tick.len != sizeof s_tick ||
        cm_io_read_all(s_in, (uint8_t *)&s_tick + 8, sizeof s_tick - 8) != 0 ||
        s_tick.n_frames > JOINT_PIL_MAX_FRAMES) {
        cb_board_log("pil: malformed tick message");
        return 0;
    }
    s_rep.overruns = s_ticks > 0 && n > 1 ? n - 1 : 0;
    s_overruns += s_rep.overruns;
    s_rep.n_tx = 0;
    s_rx_pos = 0;
    s_ticks++;
    s_pending = 1;
    s_t0 = cm_timer_cycles();
    return n;
}

int64_t cb_board_now_us(void)
{
    return s_tick.now_us;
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
    if (s_rx_pos >= s_tick.n_frames) {
        return 0;
    }
    *f = s_tick.frame[s_rx_pos].f;
    *t_us = s_tick.frame[s_rx_pos].t_us;
    s_rx_pos++;
    return 1;
}

int cb_board_can_send(const cb_can_frame_t *f)
{
    if (s_rep.n_tx >= 1) {
        return CB_ERR_IO; /* one state frame per tick */
    }
    s_rep.tx = *f;
    s_rep.n_tx = 1;
    return CB_OK;
}

int cb_board_joint_sample(cb_board_joint_sample_t *s, int64_t *t_us)
{
    *s = s_tick.s;
    *t_us = s_tick.now_us;
    return CB_OK;
}

void cb_board_joint_output(const cb_board_joint_out_t *o)
{
    s_rep.out = *o;
}

void cb_board_halt(int code)
{
    const int64_t t[2] = {s_ticks, s_overruns};
    cm_put_ints("board: ticks overruns", t, 2);
    cm_cost_report();
    cm_io_exit(code);
}
