/**
 * @file cb_assert.h
 * @brief Where a failed CB_ASSERT goes (issue 11, docs/faults.md): the first failure is
 *        recorded (file, line, expression), every failure is counted, and the image's handler
 *        (if one is installed) is called at once. The handler of each firmware image puts the
 *        image into its safe state and reports it: the WBC image goes to DESCENT (joint-space
 *        damping on every board) and publishes CB_FAULT KIND_ASSERT; the joint-board image
 *        stops applying commands (each board's 3 ms watchdog -> safe damping) and reports.
 *        Pure C, no I/O, no heap: usable in every image (bare metal included).
 *
 * The handler is called from the failing code's context: it must only set flags (no I/O,
 * no blocking); the image's main loop acts on them at the next tick.
 */
#ifndef CB_ASSERT_H
#define CB_ASSERT_H

#include "cb_status.h"

typedef void (*cb_assert_handler_t)(const char *file, int line, const char *expr);

/** Install the image's handler (NULL: record and count only). */
void cb_assert_set_handler(cb_assert_handler_t handler);
/** Failed assertions so far (saturates at UINT32_MAX). */
unsigned cb_assert_count(void);
/** Expression text of the first recorded failure, or NULL. */
const char *cb_assert_last_expr(void);
/** Forget the record and the count (tests). The handler stays. */
void cb_assert_reset(void);

#endif /* CB_ASSERT_H */
