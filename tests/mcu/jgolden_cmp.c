/* jgolden_cmp: compares a joint board output trace with the golden one, field by field.
 *
 *   jgolden_cmp EXPECT_FILE ACTUAL_FILE [--ulp N] [--label NAME]
 *
 * Bitwise by default (--ulp 0): the joint image is single precision on both the x86-64 host
 * (SSE) and the Cortex-M4F (FPv4-SP), both IEEE 754 binary32 with round-to-nearest, no fused
 * multiply-add (-std=c11 implies -ffp-contract=off), no flush-to-zero (FPSCR reset value), and
 * the only library function in the arithmetic is sqrtf (correctly rounded on both). So every
 * float must match bit for bit; --ulp N widens the float fields to N units in the last place.
 * Integer fields (faults, flags, mode, status, validator counters, state frame bytes) must
 * always match. Prints the per-field count of differing ticks, the largest ULP distance, and
 * the first few differences. Exit 0 if within bounds, 1 otherwise, 2 on bad input. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "replay/cm_replay.h"

enum { F_VALVE, F_Q, F_DQ, F_TAU, F_FDES, F_FMEAS, N_FLOAT };
static const char *const kFloatName[N_FLOAT] = {"valve_current_A", "q_rad",       "dq_rad_s",
                                                "tau_meas_Nm",     "force_des_N", "force_meas_N"};
enum { I_FAULTS, I_FLAGS, I_ACTIVE, I_STATUS, I_SENT, I_ACC, I_REJ, I_IGN, I_SID, I_SDATA, N_INT };
static const char *const kIntName[N_INT] = {
    "faults",      "flags",       "active",     "status",   "state_sent",
    "rx_accepted", "rx_rejected", "rx_ignored", "state_id", "state_data"};

static int64_t ulp_dist(float a, float b)
{
    if (isnan(a) || isnan(b)) {
        return (isnan(a) && isnan(b)) ? 0 : INT32_MAX;
    }
    int32_t ia, ib;
    memcpy(&ia, &a, 4);
    memcpy(&ib, &b, 4);
    /* map to a monotonic integer line */
    const int64_t la = ia < 0 ? (int64_t)INT32_MIN - ia : ia;
    const int64_t lb = ib < 0 ? (int64_t)INT32_MIN - ib : ib;
    return la > lb ? la - lb : lb - la;
}

static uint8_t *slurp(const char *path, long *len)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        perror(path);
        exit(2);
    }
    fseek(f, 0, SEEK_END);
    *len = ftell(f);
    fseek(f, 0, SEEK_SET);
    uint8_t *p = malloc((size_t)*len + 1);
    if (p == NULL || fread(p, 1, (size_t)*len, f) != (size_t)*len) {
        fprintf(stderr, "jgolden_cmp: cannot read %s\n", path);
        exit(2);
    }
    fclose(f);
    if (*len < CM_REPLAY_HDR_LEN || memcmp(p, CM_REPLAY_MAGIC_OUT, 8) != 0 ||
        (*len - CM_REPLAY_HDR_LEN) % CM_REPLAY_OUT_LEN != 0) {
        fprintf(stderr, "jgolden_cmp: %s is not a joint output trace (%ld bytes)\n", path, *len);
        exit(2);
    }
    return p;
}

int main(int argc, char **argv)
{
    if (argc < 3) {
        fprintf(stderr, "usage: jgolden_cmp EXPECT_FILE ACTUAL_FILE [--ulp N] [--label NAME]\n");
        return 2;
    }
    long ulp_max = 0;
    const char *label = argv[2];
    for (int i = 3; i < argc; ++i) {
        if (!strcmp(argv[i], "--ulp") && i + 1 < argc) {
            ulp_max = strtol(argv[++i], NULL, 10);
        } else if (!strcmp(argv[i], "--label") && i + 1 < argc) {
            label = argv[++i];
        } else {
            fprintf(stderr, "jgolden_cmp: unknown argument %s\n", argv[i]);
            return 2;
        }
    }
    long la, lb;
    uint8_t *a = slurp(argv[1], &la), *b = slurp(argv[2], &lb);
    if (memcmp(a + 8, b + 8, 4) != 0) {
        fprintf(stderr, "jgolden_cmp: %s: traces of different joints\n", label);
        return 1;
    }
    const long na = (la - CM_REPLAY_HDR_LEN) / CM_REPLAY_OUT_LEN;
    const long nb = (lb - CM_REPLAY_HDR_LEN) / CM_REPLAY_OUT_LEN;
    long nf_diff[N_FLOAT] = {0}, ni_diff[N_INT] = {0}, bitwise_ticks = 0, shown = 0;
    int64_t max_ulp[N_FLOAT] = {0};
    int fail = na != nb;
    const long n = na < nb ? na : nb;
    for (long k = 0; k < n; ++k) {
        cm_replay_out_t e, o;
        cm_replay_unpack_out(a + CM_REPLAY_HDR_LEN + k * CM_REPLAY_OUT_LEN, &e);
        cm_replay_unpack_out(b + CM_REPLAY_HDR_LEN + k * CM_REPLAY_OUT_LEN, &o);
        bitwise_ticks +=
            memcmp(a + CM_REPLAY_HDR_LEN + k * CM_REPLAY_OUT_LEN,
                   b + CM_REPLAY_HDR_LEN + k * CM_REPLAY_OUT_LEN, CM_REPLAY_OUT_LEN) == 0;
        const float fe[N_FLOAT] = {e.valve_current_A, e.q_rad,       e.dq_rad_s,
                                   e.tau_meas_Nm,     e.force_des_N, e.force_meas_N};
        const float fo[N_FLOAT] = {o.valve_current_A, o.q_rad,       o.dq_rad_s,
                                   o.tau_meas_Nm,     o.force_des_N, o.force_meas_N};
        for (int f = 0; f < N_FLOAT; ++f) {
            const int64_t d = ulp_dist(fe[f], fo[f]);
            if (d != 0 || memcmp(&fe[f], &fo[f], 4) != 0) {
                nf_diff[f]++;
                if (d > max_ulp[f]) {
                    max_ulp[f] = d;
                }
                if (d > ulp_max) {
                    fail = 1;
                    if (shown++ < 8) {
                        printf("  tick %ld %s: expected %.9g got %.9g (%lld ulp)\n", k,
                               kFloatName[f], (double)fe[f], (double)fo[f], (long long)d);
                    }
                }
            }
        }
        const uint32_t ie[N_INT] = {
            e.faults,      e.flags,       e.active,     (uint32_t)e.status, e.state_sent,
            e.rx_accepted, e.rx_rejected, e.rx_ignored, e.state_id,         0};
        const uint32_t io[N_INT] = {
            o.faults,      o.flags,       o.active,     (uint32_t)o.status, o.state_sent,
            o.rx_accepted, o.rx_rejected, o.rx_ignored, o.state_id,         0};
        for (int f = 0; f < N_INT; ++f) {
            const int differs = f == I_SDATA
                                    ? memcmp(e.state_data, o.state_data, CB_CAN_STATE_LEN) != 0
                                    : ie[f] != io[f];
            if (differs) {
                ni_diff[f]++;
                fail = 1;
                if (shown++ < 8) {
                    printf("  tick %ld %s: expected 0x%x got 0x%x\n", k, kIntName[f], ie[f], io[f]);
                }
            }
        }
    }
    printf("golden %s: %ld ticks (expected %ld), %ld bitwise identical; float bound %ld ulp\n",
           label, nb, na, bitwise_ticks, ulp_max);
    for (int f = 0; f < N_FLOAT; ++f) {
        printf("  %-16s %6ld ticks differ, max %lld ulp\n", kFloatName[f], nf_diff[f],
               (long long)max_ulp[f]);
    }
    for (int f = 0; f < N_INT; ++f) {
        printf("  %-16s %6ld ticks differ\n", kIntName[f], ni_diff[f]);
    }
    printf("golden %s: %s\n", label, fail ? "FAIL" : "ok");
    free(a);
    free(b);
    return fail ? 1 : 0;
}
