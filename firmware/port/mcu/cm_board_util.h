/**
 * @file cm_board_util.h
 * @brief What the QEMU boards share (board_replay.c, board_wbc_qemu.c, the PIL boards).
 *
 * Integer console lines (no printf on the target), exact reads and command-line words, the
 * cost-counter calibration and the per-section cost table behind cb_board_cost(). This file also
 * implements cb_board_cost() and cb_board_log() of firmware/port/cb_board.h for all of them.
 */
#ifndef CM_BOARD_UTIL_H
#define CM_BOARD_UTIL_H

#include <stdint.h>

/** "<key> <v0> <v1> ...\n" to the console. */
void cm_put_ints(const char *key, const int64_t *v, int n);
/** "<key> <value>\n" to the console. */
void cm_put_kv(const char *key, int64_t value);
/** Reads exactly n bytes from host file fd (cm_io_read until done).
 *  @return 0, or -1 at the end of the file / channel or on an error. */
int cm_io_read_all(int fd, void *buf, uint32_t n);
/** The next space-separated word of a command line after *p, NUL-terminated in place;
 *  *p moves past it. */
char *cm_next_word(char **p);
/** Cortex-M: prints "calib: insn_loop_100000 N", the cost of a loop of exactly 100000
 *  instructions (N = 100000 under QEMU -icount shift=0); nothing on the host. */
void cm_cost_calibrate(void);
/** "cost: <section> max N" and "... mean N" for every section given to cb_board_cost(). */
void cm_cost_report(void);

#endif /* CM_BOARD_UTIL_H */
