/**
 * @file wbc_fw_pil.h
 * @brief cb_wbc_fw --pil DIR (wbc_fw_pil.c): the HIL bridge of the WBC board image in QEMU
 *        (docs/mcu.md "Processor in the loop", channel: firmware/apps/wbc_pil.h).
 */
#ifndef WBC_FW_PIL_H
#define WBC_FW_PIL_H

#include <stdint.h>

#include "wbc_board/wbc_board.h"

/** The board configuration (and key) the image is to run with (before the key is wiped). */
void wbc_fw_pil_keep_config(const wbc_board_config_t *cfg);
/** 0, or 2 with a message when the scenario needs a part of the port the image lacks. */
int wbc_fw_pil_check(int posbal);
/** Opens DIR/pil_to_image, DIR/pil_from_image (the image must open them within the timeout,
 *  CB_PIL_TIMEOUT_S, default 20 s), sends the configuration, times 200 empty round trips.
 *  @return 0 or the exit code (3). */
int wbc_fw_pil_open(const char *dir);
/** One WBC tick through the image (CM_PIL_TICK_* flags). *step_insn: wbc_step's instructions.
 *  @return 0, -1 when the image does not answer (the reason printed). */
int wbc_fw_pil_tick(int64_t now_us, uint64_t lockstep_tick, uint32_t seq, uint32_t flags,
                    uint32_t *step_insn);
/** STOP to the image; the figures to stderr and DIR/pil.json. */
void wbc_fw_pil_close(const char *run_dir);

#endif /* WBC_FW_PIL_H */
