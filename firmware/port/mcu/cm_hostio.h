/**
 * @file cm_hostio.h
 * @brief Host I/O of the replay board (board_replay.c): console text, host files, the command
 *        line and the exit code. On Cortex-M: ARM semihosting (cm_semihost.c, bkpt 0xAB, QEMU
 *        -semihosting-config enable=on,target=native or a debug probe); on the host build:
 *        stdio (tests/mcu/cm_hostio_posix.c). The control cores never call it.
 */
#ifndef CM_HOSTIO_H
#define CM_HOSTIO_H

#include <stddef.h>
#include <stdint.h>

/** Writes a NUL-terminated string to the host console. */
void cm_io_puts(const char *s);
/** Opens a host file; mode "rb" or "wb". @return a handle >= 0, or -1. */
int cm_io_open(const char *path, const char *mode);
/** @return bytes read (0 at end of file), -1 on error. */
int32_t cm_io_read(int fd, void *buf, uint32_t len);
/** @return 0 when everything was written, -1 otherwise. */
int cm_io_write(int fd, const void *buf, uint32_t len);
void cm_io_close(int fd);
/** The command line (-semihosting-config arg=...; host: argv), words separated by spaces,
 *  NUL-terminated. @return 0 or -1. */
int cm_io_cmdline(char *buf, uint32_t len);
/** Ends the program with exit status `code` (QEMU exits with it). */
__attribute__((noreturn)) void cm_io_exit(int code);

/* ---- the tick timer (ARM: SysTick, cm_systick.c) ---- */
/** Starts the periodic tick. @return 0. */
int cm_timer_start(uint32_t period_us);
/** Sleeps until the next tick; @return ticks since the previous call (>= 1). */
uint32_t cm_timer_wait(void);
/** Cost counter: instructions under QEMU -icount shift=0 (ARM), 0 on the host build; it
 *  restarts every tick period. */
uint32_t cm_timer_cycles(void);
/** Instructions since cm_timer_cycles() returned `start`, for sections shorter than one
 *  tick period. */
uint32_t cm_timer_since(uint32_t start);

#endif /* CM_HOSTIO_H */
