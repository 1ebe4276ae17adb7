/**
 * @file fuzz_can_vbus.c
 * @brief libFuzzer: the vbus backend's receive path (cb_can_port_recv -> cb_can_vbus_recv)
 *        over ring records that any process mapping /dev/shm/cb_vbus_* can write, then the
 *        CAN decoders and the receive validators of every bus and role (fuzz_common.h).
 *
 * The backend's translation unit is included, so the harness builds the segment with the
 * backend's own (private) layout instead of a copy of it; no shared memory is opened.
 *
 * Input: [flags u8: bit 0 RECV_OWN, bits 1-6 bus % 5, bit 7 re-seal every frame's E2E CRC][now u32
 * ms][ticket base u32][lag u8] then records, each [kind u8][t_us u64][port id u64][cb_can_frame_t,
 * 72 bytes] kind & 3 selects the record's seqlock word: 0 complete (2t+2), 1 being written (2t+1),
 * 2 from the previous lap, 3 from the next lap; kind & 4: the reader's own port id.
 */
#include "port/vbus/cb_can_vbus.c"

#include "fuzz_common.h"

#define MAX_RECORDS 16
#define OWN_PORT 7u

static vbus_shm_t *g_seg;
static fz_can_rx_set_t g_rx;

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    g_seg = aligned_alloc(64, vbus_size());
    memset(g_seg, 0, vbus_size());
    g_seg->version = VBUS_VERSION;
    g_seg->nslots = CB_VBUS_SLOTS;
    g_seg->slot_size = (uint32_t)sizeof(vbus_slot_t);
    g_seg->words = VBUS_WORDS;
    atomic_store(&g_seg->magic, VBUS_MAGIC);
    return 0;
}

static vbus_slot_t *slot_of(uint64_t t)
{
    return &g_seg->slots[t & (CB_VBUS_SLOTS - 1u)];
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fz_t z = {data, size, 0};
    const uint8_t flags = fz_u8(&z);
    uint32_t now_ms = 0, base32 = 0;
    fz_bytes(&z, &now_ms, sizeof now_ms);
    fz_bytes(&z, &base32, sizeof base32);
    const uint64_t base = (uint64_t)base32 + CB_VBUS_SLOTS; /* a lap back exists */
    const unsigned lag = fz_u8(&z) % 16u;                   /* reader behind the records */

    /* the records, written as cb_can_vbus_send would, but with any content */
    unsigned n = 0;
    while (fz_left(&z) && n < MAX_RECORDS) {
        const uint8_t kind = fz_u8(&z);
        const uint64_t t = base + n;
        uint64_t w[VBUS_WORDS];
        fz_bytes(&z, w, sizeof w);
        if (kind & 4u) {
            w[1] = OWN_PORT;
        }
        uint64_t seq = 2u * t + 2u;
        switch (kind & 3u) {
        case 1: seq = 2u * t + 1u; break;
        case 2: seq = 2u * (t - CB_VBUS_SLOTS) + 2u; break;
        case 3: seq = 2u * (t + CB_VBUS_SLOTS) + 2u; break;
        default: break;
        }
        vbus_slot_t *s = slot_of(t);
        for (unsigned i = 0; i < VBUS_WORDS; ++i) {
            atomic_store_explicit(&s->w[i], w[i], memory_order_relaxed);
        }
        atomic_store_explicit(&s->seq, seq, memory_order_release);
        ++n;
    }
    atomic_store(&g_seg->head, base + n);

    cb_can_port_t p;
    memset(&p, 0, sizeof p);
    p.backend = CB_CAN_BACKEND_VBUS;
    p.flags = (flags & 1u) ? CB_CAN_PORT_RECV_OWN : 0u;
    p.fd = -1;
    p.shm = g_seg;
    p.shm_size = vbus_size();
    p.port_id = OWN_PORT;
    p.rd = base - lag;

    fz_can_rx_init(&g_rx, ((flags >> 1) & 0x3Fu) % CB_CAN_N_BUSES, (flags & 0x80u) != 0);
    const int64_t now_us = (int64_t)now_ms * 1000;
    int got = 0;
    for (unsigned k = 0; k < n + lag + 2u; ++k) {
        cb_can_frame_t f;
        int64_t t_us = 0;
        const int rc = cb_can_port_recv(&p, &f, &t_us);
        FUZZ_CHECK(rc == 0 || rc == 1 || rc == CB_ERR_IO, "recv returned %d", rc);
        if (rc != 1) {
            break;
        }
        ++got;
        fz_can_receive(&g_rx, &f, t_us, now_us);
    }
    FUZZ_CHECK(p.rd <= base + n, "reader ahead of head");
    FUZZ_CHECK((uint64_t)got <= n, "more frames than records");

    /* clean up: the slots of this input (and the lag before them) read as never written */
    for (uint64_t t = base - 16u; t < base + n; ++t) {
        vbus_slot_t *s = slot_of(t);
        atomic_store(&s->seq, 0u);
        for (unsigned i = 0; i < VBUS_WORDS; ++i) {
            atomic_store(&s->w[i], 0u);
        }
    }
    return 0;
}
