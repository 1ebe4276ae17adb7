/**
 * @file fuzz_lockstep_hdr.c
 * @brief libFuzzer: what a firmware process checks when it attaches to the emulator's
 *        lockstep segment (cb_ls_validate_header, firmware/port/hil/cb_lockstep.c), over
 *        segments of any size and content. The segment is a heap block of exactly the input's
 *        size, so reading past a short segment is caught.
 * Property: the verdict is the documented one: accepted iff the segment is at least a
 * cb_ls_shm_t, carries the magic, this version, model (joint count) and configuration (WBC
 * divisor), and its fault text is terminated; a segment without the magic (or too short) is
 * "not yet published", one with the magic but anything else wrong is refused.
 */
#include "fuzz_common.h"
#include "port/hil/cb_lockstep.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    uint8_t *seg = malloc(size ? size : 1);
    memcpy(seg, data, size);
    const cb_status_t st = cb_ls_validate_header(seg, size);
    cb_status_t want = CB_ERR_TIMEOUT;
    if (size >= sizeof(cb_ls_shm_t)) {
        cb_ls_shm_t h;
        memcpy(&h, seg, sizeof h);
        if (h.magic == CB_LS_MAGIC) {
            want = h.version == CB_LS_VERSION && h.n_joints == CB_N_JOINTS &&
                           h.wbc_divisor == CB_WBC_DIVISOR &&
                           memchr(h.fault, '\0', sizeof h.fault) != NULL
                       ? CB_OK
                       : CB_ERR_STATE;
        }
    }
    FUZZ_CHECK(st == want, "verdict %d, expected %d (size %zu)", st, want, size);
    FUZZ_CHECK(memcmp(seg, data, size) == 0, "the check wrote the segment");
    FUZZ_CHECK(cb_ls_validate_header(NULL, size) == CB_ERR_TIMEOUT, "NULL segment");
    free(seg);
    return 0;
}
