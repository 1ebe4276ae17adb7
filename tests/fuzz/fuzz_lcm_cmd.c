/**
 * @file fuzz_lcm_cmd.c
 * @brief libFuzzer: CB_CMD as the WBC receives it. lcm-gen's cblcm_command_decode (what
 *        tlm.c's on_cmd runs on every message), tlm_cmd_from_lcm (LCM -> cb_command_t) and
 *        cmd_sm_handle on one mode machine, message after message, with the properties of
 *        fuzz_cmd_check.h after each; the CB_CMD_ACK built from the result must encode and
 *        decode back.
 *
 * Input: a sequence of [ctl u8][an encoded cblcm_command (fingerprint + fields)]. ctl bits
 * 0-1: support (none, feet, degenerate, NaN); bit 2: "now" is the harness clock (+1 ms per
 * message) instead of the command's own t_us; bits 3-7: (ctl >> 3) * 100 ms added to now.
 * A message that does not decode ends the sequence (as tlm.c counts it in rx_bad).
 */
#include "fuzz_cmd_check.h"
#include "lcm/c/cblcm_command.h"
#include "lcm/c/cblcm_command_ack.h"
#include "telemetry/tlm.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static cmd_sm_t sm;
    static uint8_t enc[TLM_MAX_ENCODED];
    int64_t clock_us = 1000000;
    FUZZ_CHECK(cmd_sm_init(&sm, NULL, clock_us) == CB_OK, "init");
    size_t off = 0;
    for (int k = 0; k < 16 && off < size && size - off <= (size_t)INT32_MAX; ++k) {
        const uint8_t ctl = data[off++];
        cblcm_command m;
        memset(&m, 0, sizeof m);
        const int used = cblcm_command_decode(data, (int)off, (int)(size - off), &m);
        if (used < 0) {
            break;
        }
        FUZZ_CHECK((size_t)used <= size - off && used == cblcm_command_encoded_size(&m),
                   "decode used %d bytes", used);
        /* lcm-gen's codec is a bijection on what it accepts */
        const int n = cblcm_command_encode(enc, 0, (int)sizeof enc, &m);
        FUZZ_CHECK(n == used && memcmp(enc, data + off, (size_t)n) == 0,
                   "re-encoded command differs (%d vs %d bytes)", n, used);
        off += (size_t)used;

        cb_command_t c;
        memset(&c, 0, sizeof c);
        tlm_cmd_from_lcm(&m, &c);
        FUZZ_CHECK(c.t_us == m.t_us && c.seq == m.seq && c.mode == m.mode &&
                       c.set_mask == m.set_mask && c.arm_key == m.arm_key &&
                       memcmp(c.damping_Nm_s_rad, m.damping_Nm_s_rad, sizeof c.damping_Nm_s_rad) ==
                           0 &&
                       memcmp(c.task_force_N, m.task_force_N, sizeof c.task_force_N) == 0,
                   "tlm_cmd_from_lcm lost a field");
        clock_us += 1000;
        int64_t now = clock_us;
        if (!(ctl & 4u) && m.t_us > 0 && m.t_us < ((int64_t)1 << 50)) {
            now = m.t_us; /* the sender's estimate of simulated time, as a live operator */
        }
        now += (int64_t)(ctl >> 3) * 100000;
        cmd_result_t r;
        fz_cmd_apply(&sm, &c, fz_support(ctl), now, &r);

        /* CB_CMD_ACK as tlm.c publishes it */
        cblcm_command_ack ack, back;
        tlm_ack_from_result(&r, now, &ack);
        const int an = cblcm_command_ack_encode(enc, 0, (int)sizeof enc, &ack);
        FUZZ_CHECK(an > 0, "ack encode %d", an);
        memset(&back, 0, sizeof back);
        FUZZ_CHECK(cblcm_command_ack_decode(enc, 0, an, &back) == an && back.seq == r.seq &&
                       back.accepted == r.accepted && back.reason == (int32_t)r.reason &&
                       strcmp((const char *)back.text, r.text) == 0,
                   "ack round trip");
    }
    /* the firmware-side stop is always possible afterwards */
    FUZZ_CHECK(cmd_sm_fault(&sm, clock_us + 1) == CB_OK && cmd_sm_mode(&sm) == CMD_MODE_FAULT,
               "cmd_sm_fault");
    return 0;
}
