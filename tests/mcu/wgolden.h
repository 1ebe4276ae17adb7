/* The wbc_step golden runs (tests/mcu/wbc_replay.c, wgolden_cmp.c): the record formats are
 * firmware/replay/cm_wbc_replay.h; this is the synthetic run's length and the console
 * helper of the images. */
#ifndef WGOLDEN_H
#define WGOLDEN_H

#include <stdint.h>
#include <string.h>

#include "port/mcu/cm_hostio.h"
#include "replay/cm_wbc_replay.h"

#define WG_TICKS 3000 /* the synthetic run */

static inline void wg_put_kv(const char *key, int64_t v)
{
    char buf[96];
    size_t n = strlen(key);
    memcpy(buf, key, n);
    buf[n++] = ' ';
    char dig[21];
    int k = 0;
    uint64_t u = v < 0 ? 0u : (uint64_t)v;
    do {
        dig[k++] = (char)('0' + (int)(u % 10u));
        u /= 10u;
    } while (u);
    while (k) {
        buf[n++] = dig[--k];
    }
    buf[n++] = '\n';
    buf[n] = 0;
    cm_io_puts(buf);
}

#endif /* WGOLDEN_H */
