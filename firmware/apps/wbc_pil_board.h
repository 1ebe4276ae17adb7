/**
 * @file wbc_pil_board.h
 * @brief What the processor-in-the-loop WBC board (wbc_pil_board.c) adds to cb_board.h and
 *        cb_board_wbc.h for its loop (firmware/apps/wbc_pil_main.c): the configuration and the
 *        operator commands come over the channel from the HIL bridge, and each tick ends with
 *        a reply (wbc_pil.h). A real WBC computer gets the same from its operator link.
 */
#ifndef WBC_PIL_BOARD_H
#define WBC_PIL_BOARD_H

#include <stdint.h>

#include "apps/wbc_pil.h"
#include "wbc_board/wbc_board.h"

/** The board configuration the bridge sent (defaults, then the scenario's: the whole
 *  wbc_config_t, WBC_CMD_* flags, robot key, boot nonce, heartbeat). key: CMD_AUTH_KEY_LEN
 *  bytes of storage cfg->key points at when the bridge sent a key. CB_OK or CB_ERR_ARG. */
int cb_pil_board_config(wbc_board_config_t *cfg, uint8_t *key);
/** This tick's flags (CM_PIL_TICK_*). */
uint32_t cb_pil_tick_flags(void);
/** Next operator command of this tick: 1 and *c, *source (CM_PIL_SRC_*), 0 when none left. */
int cb_pil_next_cmd(cb_command_t *c, int *source);
/** One command's outcome (CM_PIL_RES_*) for the bridge (acks, log). */
void cb_pil_result(int kind, int verdict, const cb_command_t *c, const cmd_result_t *r);
/** Ends the tick: the frames queued, the reports, the results and the board state. */
void cb_pil_reply(const wbc_board_t *b, uint32_t tick, uint32_t cost_insn, uint32_t cost_step);

#endif /* WBC_PIL_BOARD_H */
