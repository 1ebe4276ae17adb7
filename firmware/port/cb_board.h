/**
 * @file cb_board.h
 * @brief Board support interface of the bare-metal images (docs/mcu.md): what a real joint
 *        board (or WBC computer) must provide below the control cores. The QEMU port
 *        (firmware/port/mcu/board_replay.c, mps2-an386) is the worked example.
 *
 * Everything here is called from the one control loop; nothing allocates. A real board
 * writes one file implementing these functions with its timer (the tick), its CAN FD
 * peripheral (send / receive of cb_can_frame_t) and, on a joint board, its ADCs, encoder
 * interface and valve driver.
 */
#ifndef CB_BOARD_H
#define CB_BOARD_H

#include <stdint.h>

#include "can/cb_can_frames.h"
#include "cb_status.h"

/** Clocks, the periodic tick (tick_period_us), the CAN peripheral, the board's I/O.
 *  @return CB_OK or a negative cb_status_t. */
int cb_board_init(uint32_t tick_period_us);

/** Sleeps until the next tick. @return the number of ticks since the previous call (1 on
 *  time; > 1: the loop overran), or 0 when the board asks the loop to stop (QEMU: end of the
 *  replay). */
uint32_t cb_board_wait_tick(void);

/** Board clock (us), strictly increasing between ticks on a healthy board. */
int64_t cb_board_now_us(void);

/** Cost counter (cycles on a real core: DWT CYCCNT; instructions on QEMU run with
 *  -icount shift=0) and the count since a reading, valid for sections shorter than one tick. */
uint32_t cb_board_cycles(void);
uint32_t cb_board_cycles_since(uint32_t start);

/** CAN peripheral: non-blocking. recv: 1 with a frame and its receive time, 0 if none.
 *  send: CB_OK or CB_ERR_IO (transmit mailbox full: the frame is dropped and counted). */
int cb_board_can_recv(cb_can_frame_t *f, int64_t *t_us);
int cb_board_can_send(const cb_can_frame_t *f);

/** Cost sample of one named section of the loop (cycles from cb_board_cycles()); the board
 *  keeps count / sum / max per name (at most 4 names) and reports them at halt. */
void cb_board_cost(const char *section, uint32_t cycles);

/** Text line to the board's console (debug UART / semihosting). */
void cb_board_log(const char *line);

/** Stops the board (QEMU: exits with `code`). */
__attribute__((noreturn)) void cb_board_halt(int code);

#endif /* CB_BOARD_H */
