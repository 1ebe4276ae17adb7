/* The WBC board image in the loop (docs/mcu.md "Processor in the loop"): the bare-metal
 * Cortex-M7 WBC board -- the same firmware/wbc_board calls as cb_wbc_fw and
 * wbc_board_main.c -- closing the loop with the HIL through the PIL board
 * (firmware/apps/wbc_pil_board.c: the bridge sends the robot's CAN frames, IMU and
 * supply sample and the operator commands; the image answers with its CAN frames).
 *
 * Per 1 kHz tick, the order of cb_wbc_fw's loop: sample, wbc_board_sense; the operator
 * commands (wbc_board_command: authentication, stop policy, mode machine; the scenario's
 * timeline all handled, live commands under the per-tick budget of cmd_auth.h, as
 * firmware/apps/wbc_fw_port.c does); wbc_board_prepare; wbc_board_control (wbc_step);
 * wbc_board_actuate (one command frame per bus); the reply. The tick's cost in instructions
 * (QEMU -icount shift=0) goes with the reply. */
#include <stddef.h>
#include <string.h>

#include "port/cb_board.h"
#include "apps/wbc_pil_board.h"
#include "wbc_board/wbc_board.h"

static wbc_board_t s_board; /* static allocation: the whole board state */
static wbc_board_config_t s_cfg;
static uint8_t s_key[CMD_AUTH_KEY_LEN];

/* Decimal of v at p (no stdio on the target). @return the characters written. */
static int put_dec(char *p, int64_t v)
{
    char tmp[24];
    int n = 0, k = 0;
    const int neg = v < 0;
    uint64_t u = neg ? (uint64_t)(-(v + 1)) + 1u : (uint64_t)v;
    do {
        tmp[n++] = (char)('0' + (int)(u % 10u));
        u /= 10u;
    } while (u != 0 && n < (int)sizeof tmp);
    if (neg) {
        p[k++] = '-';
    }
    while (n > 0) {
        p[k++] = tmp[--n];
    }
    return k;
}

static int put_str(char *p, const char *s, int room)
{
    int k = 0;
    for (; k < room && s[k] != '\0'; ++k) {
        p[k] = s[k];
    }
    return k;
}

/* One command through the board; a rejection is reported as cb_wbc_fw does (the first 20,
 * then one per 1000). @return the cmd_auth verdict. */
static int handle(const cb_command_t *c, int64_t now_us)
{
    cmd_result_t r;
    const int verdict = wbc_board_command(&s_board, c, now_us, &r);
    cb_pil_result(CM_PIL_RES_HANDLED, verdict, c, &r);
    if (!cmd_auth_passes(verdict)) {
        const uint32_t n = s_board.auth.st.rejected;
        if (n <= 20 || n % 1000 == 0) {
            char text[96];
            int k = put_str(text, "command seq ", 20);
            k += put_dec(text + k, c->seq);
            text[k++] = ' ';
            k += put_str(text + k, cmd_auth_verdict_name(verdict), 30);
            k += put_str(text + k, " (", 2);
            k += put_dec(text + k, n);
            k += put_str(text + k, " rejected so far)", 20);
            text[k] = '\0';
            wbc_board_fault(&s_board, now_us, CB_WBC_FAULT_CMD_REJECTED, -1, "operator",
                            CB_WBC_REACTION_REJECTED, -1, verdict, text);
        }
    }
    return verdict;
}

/* The tick's commands: the timeline first, then live ones under the budget (wbc_fw_port.c). */
static void commands(int64_t now_us)
{
    int budget = CMD_AUTH_MAX_PER_TICK, verify = CMD_AUTH_MAX_VERIFY_PER_TICK, stops = 0, src = 0;
    cb_command_t c;
    while (cb_pil_next_cmd(&c, &src)) {
        const int stop = cmd_auth_is_plain_stop(&c);
        if (src == CM_PIL_SRC_SCRIPT) {
            handle(&c, now_us);
        } else if (stop && stops == 0) {
            stops++;
            verify--;
            handle(&c, now_us);
        } else if (budget > 0 && verify > 0) {
            verify--;
            budget -= cmd_auth_passes(handle(&c, now_us));
        } else if (verify > 0 && !stop) {
            verify--;
            s_board.auth.st.shed++;
            if (cmd_auth_peek(&s_board.auth, &c, now_us) == CMD_AUTH_OK) {
                cmd_result_t r;
                memset(&r, 0, sizeof r);
                r.seq = c.seq;
                cb_pil_result(CM_PIL_RES_SHED, CMD_AUTH_OK, &c, &r); /* the host acks "shed" */
            }
        } else {
            s_board.auth.st.shed++;
        }
    }
}

int main(void)
{
    if (cb_board_init(CB_WBC_PERIOD_US) != CB_OK || cb_pil_board_config(&s_cfg, s_key) != CB_OK ||
        wbc_board_init(&s_board, &s_cfg) != CB_OK) {
        cb_board_log("wbc pil: init failed");
        cb_board_halt(3);
    }
    uint32_t tick = 0;
    while (cb_board_wait_tick() != 0) {
        const int64_t now_us = cb_board_now_us();
        const uint32_t flags = cb_pil_tick_flags();
        uint32_t c0 = cb_board_cycles();
        cb_board_wbc_sensors_t sens;
        cb_board_wbc_sample(&sens);
        wbc_board_sense(&s_board, now_us, (flags & CM_PIL_TICK_STARTUP_DONE) != 0, &sens);
        if (flags & CM_PIL_TICK_COMMANDS) {
            commands(now_us);
        }
        wbc_board_prepare(&s_board, now_us);
        const uint32_t d_sense = cb_board_cycles_since(c0);
        c0 = cb_board_cycles();
        wbc_board_control(&s_board, now_us);
        const uint32_t d_step = cb_board_cycles_since(c0);
        c0 = cb_board_cycles();
        wbc_board_actuate(&s_board, now_us);
        const uint32_t d_tx = cb_board_cycles_since(c0);
        cb_board_cost("sense", d_sense);
        cb_board_cost("wbc_step", d_step);
        cb_board_cost("can_tx", d_tx);
        cb_board_cost("tick", d_sense + d_step + d_tx);
        cb_pil_reply(&s_board, tick, d_sense + d_step + d_tx, d_step);
        ++tick;
    }
    cb_board_halt(0);
}
