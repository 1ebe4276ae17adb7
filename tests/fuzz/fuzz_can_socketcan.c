/**
 * @file fuzz_can_socketcan.c
 * @brief libFuzzer: the SocketCAN backend's conversion of what recvmsg(2) returned (a struct
 *        can_frame or canfd_frame) into cb_can_frame_t (cb_can_socketcan_from_linux), then
 *        the CAN decoders and the receive validators of every bus and role (fuzz_common.h).
 *
 * Input: [bus u8: bits 0-6 bus (% 5), bit 7 re-seal every frame's E2E CRC][now_ms u32] then reads,
 * each [sel u8][72 bytes]: sel % 4 = 0 a CAN FD read (CANFD_MTU), 1 a classic read (CAN_MTU), 2/3 a
 * read of (sel >> 2) bytes (odd sizes, which must be refused). The kernel receive time is now minus
 * (sel >> 2) ms.
 */
#include <linux/can.h>

#include "fuzz_common.h"
#include "port/cb_can_port.h"

static fz_can_rx_set_t g_rx;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fz_t z = {data, size, 0};
    const uint8_t b0 = fz_u8(&z);
    const int bus = (b0 & 0x7Fu) % CB_CAN_N_BUSES;
    uint32_t now_ms = 0;
    fz_bytes(&z, &now_ms, sizeof now_ms);
    const int64_t now_us = (int64_t)now_ms * 1000;
    fz_can_rx_init(&g_rx, bus, (b0 & 0x80u) != 0);
    for (int k = 0; k < 16 && fz_left(&z); ++k) {
        const uint8_t sel = fz_u8(&z);
        uint8_t buf[CANFD_MTU];
        fz_bytes(&z, buf, sizeof buf);
        size_t n = (sel & 3u) == 0 ? CANFD_MTU : (sel & 3u) == 1 ? CAN_MTU : (size_t)(sel >> 2);
        cb_can_frame_t f;
        memset(&f, 0x5A, sizeof f);
        const int rc = cb_can_socketcan_from_linux(buf, n, &f);
        if (n != CAN_MTU && n != CANFD_MTU) {
            FUZZ_CHECK(rc == CB_ERR_IO, "odd read of %zu bytes accepted", n);
            continue;
        }
        FUZZ_CHECK(rc == 1, "read of %zu bytes refused: %d", n, rc);
        /* the conversion itself: id kept, payload copied, bytes past len zero, FD flagged */
        uint32_t id;
        memcpy(&id, buf, sizeof id);
        FUZZ_CHECK(f.can_id == id, "can_id");
        const size_t maxlen = n == CANFD_MTU ? CANFD_MAX_DLEN : CAN_MAX_DLEN;
        FUZZ_CHECK(f.len == (buf[4] > maxlen ? maxlen : buf[4]), "len %u from %u", f.len, buf[4]);
        FUZZ_CHECK(memcmp(f.data, buf + 8, f.len) == 0, "payload");
        for (int i = f.len; i < CB_CAN_FD_MAX_DLEN; ++i) {
            FUZZ_CHECK(f.data[i] == 0, "byte %d past len not zero", i);
        }
        FUZZ_CHECK(n == CANFD_MTU ? (f.flags & CB_CAN_FL_FDF) != 0 : f.flags == 0, "flags 0x%x",
                   f.flags);
        fz_can_receive(&g_rx, &f, now_us - (int64_t)(sel >> 2) * 1000, now_us);
    }
    return 0;
}
