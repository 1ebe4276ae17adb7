/* The WBC computer in the loop (docs/mcu.md "Processor in the loop"): cb_board.h and
 * cb_board_wbc.h on QEMU mps2-an500 for the bare-metal WBC board image, with the robot on the
 * far side of a byte channel (wbc_pil.h): the HIL bridge (cb_wbc_fw --pil) sends each tick's
 * time, IMU / supply sample, the CAN frames received on the five limb buses and the operator
 * commands; the image runs one wbc_board tick (firmware/apps/wbc_pil_main.c) and answers with
 * the frames to send, fault reports, command results and its state.
 *
 * The channel is two named pipes opened with semihosting. A semihosting call is one guest
 * instruction and blocks the vCPU until the host answers, so under -icount the image's clock
 * (SysTick) advances only with the instructions it runs: the tick waits for its SysTick edge
 * (cm_timer_wait: an overrun of the 1 ms deadline in the image's own clock shows as n > 1),
 * then for the bridge's message, which takes no image time.
 *
 * Command line (-semihosting-config arg=...): <name> TO_IMAGE_FIFO FROM_IMAGE_FIFO. */
#include <string.h>

#include "apps/wbc_pil_board.h"
#include "port/mcu/cm_board_util.h"
#include "port/mcu/cm_hostio.h"
#include "port/cb_board.h"
#include "port/cb_board_wbc.h"

static cm_pil_cfg_t s_cfg;
static cm_pil_tick_t s_tick;
static cm_pil_reply_t s_rep;
static int s_in = -1, s_out = -1;
static uint32_t s_rx_pos[CB_CAN_N_BUSES];
static uint32_t s_cmd_pos;
static uint32_t s_ticks, s_overruns, s_faults, s_tx_dropped, s_faults_lost;

int cb_board_init(uint32_t tick_period_us)
{
    static char cmd[512]; /* start-up only: not on the stack */
    if (cm_io_cmdline(cmd, sizeof cmd) != 0) {
        cb_board_log("pil: no command line (-semihosting-config arg=...)");
        return CB_ERR_ARG;
    }
    char *p = cmd;
    (void)cm_next_word(&p); /* program name */
    const char *to_image = cm_next_word(&p);
    const char *from_image = cm_next_word(&p);
    if (!*to_image || !*from_image) {
        cb_board_log("pil: usage: <name> TO_IMAGE_FIFO FROM_IMAGE_FIFO");
        return CB_ERR_ARG;
    }
    s_in = cm_io_open(to_image, "rb");
    s_out = s_in >= 0 ? cm_io_open(from_image, "wb") : -1;
    if (s_in < 0 || s_out < 0) {
        cb_board_log("pil: cannot open the channel to the bridge");
        return CB_ERR_IO;
    }
    if (cm_io_read_all(s_in, &s_cfg, sizeof s_cfg) != 0 || s_cfg.magic != CM_PIL_MAGIC_CFG ||
        s_cfg.len != sizeof s_cfg || s_cfg.tick_len != sizeof(cm_pil_tick_t) ||
        s_cfg.reply_len != sizeof(cm_pil_reply_t)) {
        cb_board_log("pil: no configuration message from the bridge, or one of another version "
                     "(rebuild both: make all mcu)");
        return CB_ERR_IO;
    }
    const int rc = cm_timer_start(tick_period_us);
    cm_cost_calibrate();
    return rc;
}

int cb_pil_board_config(wbc_board_config_t *cfg, uint8_t *key)
{
    memset(cfg, 0, sizeof *cfg);
    if (cm_wbc_unpack_in_hdr(s_cfg.wbc_cfg, &cfg->wbc) != 0) {
        cb_board_log("pil: the bridge's wbc_config_t is of another format");
        return CB_ERR_ARG;
    }
    posbal_config_default(&cfg->posbal_cfg);
    cfg->cmd_flags = s_cfg.cmd_flags;
    cfg->nonce = s_cfg.nonce;
    cfg->heartbeat_timeout_us = s_cfg.heartbeat_timeout_us;
    if (s_cfg.have_key) {
        memcpy(key, s_cfg.key, CMD_AUTH_KEY_LEN);
        cfg->key = key;
    }
    memset(s_cfg.key, 0, sizeof s_cfg.key);
    return CB_OK;
}

static void reply_header(uint32_t magic_tick)
{
    s_rep.magic = CM_PIL_MAGIC_REPLY;
    s_rep.len = sizeof s_rep;
    s_rep.tick = magic_tick;
}

uint32_t cb_board_wait_tick(void)
{
    const uint32_t n = cm_timer_wait(); /* the tick's SysTick edge (image clock) */
    for (;;) {
        if (cm_io_read_all(s_in, &s_tick, 8) != 0) {
            cb_board_log("pil: the bridge closed the channel");
            return 0;
        }
        if (s_tick.magic == CM_PIL_MAGIC_STOP) {
            return 0;
        }
        if (s_tick.magic == CM_PIL_MAGIC_ECHO && s_tick.len == 8) { /* channel round trip */
            static uint32_t echo[2];
            echo[0] = CM_PIL_MAGIC_REPLY;
            echo[1] = sizeof echo;
            if (cm_io_write(s_out, echo, sizeof echo) != 0) {
                return 0;
            }
            continue;
        }
        if (s_tick.magic != CM_PIL_MAGIC_TICK || s_tick.len != sizeof s_tick ||
            cm_io_read_all(s_in, (uint8_t *)&s_tick + 8, sizeof s_tick - 8) != 0 ||
            s_tick.n_frames > CM_PIL_MAX_FRAMES || s_tick.n_cmds > CM_PIL_MAX_CMDS) {
            cb_board_log("pil: malformed tick message");
            return 0;
        }
        break;
    }
    if (s_ticks > 0 && n > 1) {
        s_overruns += n - 1;
    }
    s_ticks++;
    memset(s_rx_pos, 0, sizeof s_rx_pos);
    s_cmd_pos = 0;
    s_rep.overruns = n > 1 && s_ticks > 1 ? n - 1 : 0;
    s_rep.n_tx = s_rep.n_results = s_rep.n_faults = 0;
    s_rep.faults_lost = 0;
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

uint32_t cb_pil_tick_flags(void)
{
    return s_tick.flags;
}

int cb_pil_next_cmd(cb_command_t *c, int *source)
{
    if (s_cmd_pos >= s_tick.n_cmds) {
        return 0;
    }
    *c = s_tick.cmd[s_cmd_pos].c;
    *source = (int)s_tick.cmd[s_cmd_pos].source;
    s_cmd_pos++;
    return 1;
}

void cb_pil_result(int kind, int verdict, const cb_command_t *c, const cmd_result_t *r)
{
    if (s_rep.n_results >= CM_PIL_MAX_CMDS) {
        return; /* at most one per command received: not reached */
    }
    cm_pil_result_t *o = &s_rep.result[s_rep.n_results++];
    memset(o, 0, sizeof *o);
    o->kind = kind;
    o->verdict = verdict;
    o->cmd_seq = c->seq;
    o->r = *r;
}

int cb_board_wbc_can_recv(int bus, cb_can_frame_t *f, int64_t *t_us)
{
    for (uint32_t k = s_rx_pos[bus]; k < s_tick.n_frames; ++k) {
        if (s_tick.frame[k].bus == (uint32_t)bus) {
            *f = s_tick.frame[k].f;
            *t_us = s_tick.frame[k].t_us;
            s_rx_pos[bus] = k + 1;
            return 1;
        }
    }
    s_rx_pos[bus] = s_tick.n_frames;
    return 0;
}

void cb_board_wbc_can_send(int bus, const cb_can_frame_t *f, int64_t now_us)
{
    if (s_rep.n_tx >= CM_PIL_MAX_TX) {
        s_tx_dropped++; /* a full transmit mailbox drops the frame */
        return;
    }
    cm_pil_frame_t *o = &s_rep.tx[s_rep.n_tx++];
    o->t_us = now_us;
    o->bus = (uint32_t)bus;
    o->pad = 0;
    o->f = *f;
}

void cb_board_wbc_sample(cb_board_wbc_sensors_t *s)
{
    *s = s_tick.sens;
}

static void copy_str(char *dst, const char *src, size_t n)
{
    size_t i = 0;
    for (; src != NULL && i + 1 < n && src[i] != '\0'; ++i) {
        dst[i] = src[i];
    }
    dst[i] = '\0';
}

void cb_board_wbc_fault(const cb_board_wbc_fault_t *f)
{
    s_faults++;
    if (s_rep.n_faults >= CM_PIL_MAX_FAULTS) {
        s_rep.faults_lost++;
        s_faults_lost++;
        return;
    }
    cm_pil_fault_t *o = &s_rep.fault[s_rep.n_faults++];
    memset(o, 0, sizeof *o);
    o->t_us = f->t_us;
    o->i[0] = f->i[0];
    o->i[1] = f->i[1];
    for (int k = 0; k < 3; ++k) {
        o->d[k] = f->d[k];
    }
    o->seq = f->seq;
    o->kind = f->kind;
    o->target = f->target;
    o->reaction = f->reaction;
    o->mode = f->mode;
    o->latency_us = f->latency_us;
    o->detail = f->detail;
    o->msg = (int32_t)f->msg;
    copy_str(o->target_name, f->target_name, sizeof o->target_name);
    copy_str(o->s0, f->s[0], sizeof o->s0);
    copy_str(o->s1, f->s[1], sizeof o->s1);
    copy_str(o->text, f->text, sizeof o->text);
}

void cb_pil_reply(const wbc_board_t *b, uint32_t tick, uint32_t cost_insn, uint32_t cost_step)
{
    reply_header(tick);
    s_rep.cost_insn = cost_insn;
    s_rep.cost_step = cost_step;
    s_rep.mode = (int32_t)cmd_sm_mode(&b->sm);
    s_rep.n_accepted = b->sm.n_accepted;
    s_rep.n_rejected = b->sm.n_rejected;
    s_rep.have_seq = b->auth.have_seq;
    s_rep.last_seq = b->auth.last_seq;
    s_rep.nan_can = b->nan_can;
    for (int k = 0; k < CB_CAN_N_BUSES; ++k) {
        s_rep.rx_rejected[k] = b->rx[k].stats.rejected_total;
    }
    s_rep.auth_st = b->auth.st;
    s_rep.in = b->in;
    s_rep.out = b->out;
    memcpy(s_rep.joint, b->joint, sizeof s_rep.joint);
    if (cm_io_write(s_out, &s_rep, sizeof s_rep) != 0) {
        cb_board_log("pil: cannot write to the bridge");
        cb_board_halt(4);
    }
}

void cb_board_halt(int code)
{
    const int64_t t[2] = {s_ticks, s_faults};
    cm_put_ints("board: ticks faults", t, 2);
    const int64_t o[3] = {s_overruns, s_tx_dropped, s_faults_lost};
    cm_put_ints("board: overruns tx_dropped faults_lost", o, 3);
    cm_cost_report();
    cm_io_exit(code);
}
