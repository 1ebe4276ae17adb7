/* wgolden_cmp: compares two wbc_step output traces (cm_wbc_pack_out records of
 * firmware/replay/cm_wbc_replay.h: a replay image's, or the HIL image's --record-golden
 * wbc_hil.bin) field by field.
 *
 *   wgolden_cmp EXPECT_FILE ACTUAL_FILE [--rel R] [--label NAME]
 *   wgolden_cmp --layout     (header and record length, each group's first double and count)
 *
 * Integers (status, flags, mode, active contacts, saturation / pushing / friction bits) must
 * match exactly. Doubles: bitwise (default, R = 0), or with --rel R each value within
 * R * max(|expected|, floor) where floor is the group's RMS magnitude over the run (so values
 * crossing zero are judged on the group's scale); a NaN must meet a NaN. Prints, per field
 * group, the ticks that differ at all and the largest difference: absolute, relative (to
 * max(|expected|, floor)) and in ulps of that same magnitude (= the ulp distance for values
 * at least as large as the floor); per integer field the ticks that differ. Exit 0 within
 * bounds, 1 outside, 2 on bad input. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "replay/cm_wbc_replay.h"

static uint8_t *slurp(const char *path, long *n)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        perror(path);
        exit(2);
    }
    fseek(f, 0, SEEK_END);
    const long len = ftell(f);
    fseek(f, 0, SEEK_SET);
    uint8_t *p = malloc((size_t)len + 1);
    if (p == NULL || fread(p, 1, (size_t)len, f) != (size_t)len || len < CM_WBC_OUT_HDR_LEN ||
        memcmp(p, CM_WBC_MAGIC_OUT, CM_WBC_OUT_HDR_LEN) != 0 ||
        (len - CM_WBC_OUT_HDR_LEN) % CM_WBC_OUT_LEN != 0) {
        fprintf(stderr, "wgolden_cmp: %s is not a WBC output trace (%s)\n", path, CM_WBC_MAGIC_OUT);
        exit(2);
    }
    fclose(f);
    *n = (len - CM_WBC_OUT_HDR_LEN) / CM_WBC_OUT_LEN;
    return p;
}

static double get_d(const uint8_t *rec, int i)
{
    double x;
    memcpy(&x, rec + 8 * i, 8);
    return x;
}

/* one ulp of |v| (binary64) */
static double ulp_of(double v)
{
    v = fabs(v);
    return nextafter(v, INFINITY) - v;
}

int main(int argc, char **argv)
{
    if (argc == 2 && !strcmp(argv[1], "--layout")) {
        printf("header %d\nrecord %d\n", CM_WBC_OUT_HDR_LEN, CM_WBC_OUT_LEN);
        for (int g = 0, o = 0; g < CM_WBC_OUT_N_GROUPS; o += cm_wbc_out_groups[g].n, ++g) {
            printf("group %s %d %d\n", cm_wbc_out_groups[g].name, o, cm_wbc_out_groups[g].n);
        }
        return 0;
    }
    if (argc < 3) {
        fprintf(stderr, "usage: wgolden_cmp EXPECT_FILE ACTUAL_FILE [--rel R] [--label NAME]\n");
        return 2;
    }
    double rel = 0.0;
    const char *label = argv[2];
    for (int i = 3; i < argc; ++i) {
        if (!strcmp(argv[i], "--rel") && i + 1 < argc) {
            rel = strtod(argv[++i], NULL);
        } else if (!strcmp(argv[i], "--label") && i + 1 < argc) {
            label = argv[++i];
        } else {
            fprintf(stderr, "wgolden_cmp: unknown argument %s\n", argv[i]);
            return 2;
        }
    }
    enum { NG = CM_WBC_OUT_N_GROUPS, NI = CM_WBC_OUT_INTS };
    long na, nb;
    uint8_t *a = slurp(argv[1], &na), *b = slurp(argv[2], &nb);
    int fail = na != nb;
    const long n = na < nb ? na : nb;
    double rms[NG] = {0};
    long cnt[NG] = {0};
    for (long k = 0; k < n; ++k) {
        const uint8_t *e = a + CM_WBC_OUT_HDR_LEN + k * CM_WBC_OUT_LEN;
        for (int g = 0, o = 0; g < NG; o += cm_wbc_out_groups[g].n, ++g) {
            for (int c = 0; c < cm_wbc_out_groups[g].n; ++c) {
                const double x = get_d(e, o + c);
                if (isfinite(x)) {
                    rms[g] += x * x;
                    cnt[g]++;
                }
            }
        }
    }
    long ndiff[NG] = {0}, nidiff[NI] = {0}, bitwise = 0, shown = 0;
    double maxabs[NG] = {0}, maxrel[NG] = {0};
    double maxulp[NG] = {0};
    for (int g = 0; g < NG; ++g) {
        rms[g] = cnt[g] ? sqrt(rms[g] / (double)cnt[g]) : 0.0;
    }
    for (long k = 0; k < n; ++k) {
        const uint8_t *pe = a + CM_WBC_OUT_HDR_LEN + k * CM_WBC_OUT_LEN;
        const uint8_t *po = b + CM_WBC_OUT_HDR_LEN + k * CM_WBC_OUT_LEN;
        bitwise += memcmp(pe, po, CM_WBC_OUT_LEN) == 0;
        for (int g = 0, o = 0; g < NG; o += cm_wbc_out_groups[g].n, ++g) {
            int differs = 0;
            for (int c = 0; c < cm_wbc_out_groups[g].n; ++c) {
                const double x = get_d(pe, o + c), y = get_d(po, o + c);
                if (memcmp(pe + 8 * (o + c), po + 8 * (o + c), 8) == 0) {
                    continue;
                }
                differs = 1;
                const double d = fabs(x - y);
                const double scale = fmax(fabs(x), rms[g] > 0.0 ? rms[g] : 1.0);
                const double r = isfinite(d) ? d / scale : INFINITY;
                const double u = isfinite(d) ? d / ulp_of(scale) : INFINITY;
                /* +0 / -0 and NaN payloads: equal as numbers, not bitwise */
                const int same_value = (x == y) || (isnan(x) && isnan(y));
                if (rel == 0.0 || !(same_value || r <= rel)) {
                    fail = 1;
                    if (shown++ < 8) {
                        printf("  tick %ld %s[%d]: expected %.17g got %.17g (%.3g ulp, rel "
                               "%.3g)\n",
                               k, cm_wbc_out_groups[g].name, c, x, y, u, r);
                    }
                }
                maxulp[g] = u > maxulp[g] ? u : maxulp[g];
                maxabs[g] = isfinite(d) && d > maxabs[g] ? d : maxabs[g];
                maxrel[g] = r > maxrel[g] ? r : maxrel[g];
            }
            ndiff[g] += differs;
        }
        for (int i = 0; i < NI; ++i) {
            const unsigned off = 8 * CM_WBC_OUT_DOUBLES + 4 * (unsigned)i;
            if (memcmp(pe + off, po + off, 4) != 0) {
                nidiff[i]++;
                fail = 1;
                int32_t x, y;
                memcpy(&x, pe + off, 4);
                memcpy(&y, po + off, 4);
                if (shown++ < 8) {
                    printf("  tick %ld %s: expected %d (0x%x) got %d (0x%x)\n", k,
                           cm_wbc_out_ints[i], (int)x, (unsigned)x, (int)y, (unsigned)y);
                }
            }
        }
    }
    printf("golden %s: %ld ticks (expected %ld), %ld bitwise identical; bound %s", label, nb, na,
           bitwise, rel == 0.0 ? "bitwise" : "rel ");
    if (rel != 0.0) {
        printf("%.3g", rel);
    }
    printf("\n");
    for (int g = 0; g < NG; ++g) {
        printf("  %-12s %5ld ticks differ, max %.3g ulp, abs %.3g, rel %.3g (scale %.3g)\n",
               cm_wbc_out_groups[g].name, ndiff[g], maxulp[g], maxabs[g], maxrel[g], rms[g]);
    }
    for (int i = 0; i < NI; ++i) {
        printf("  %-12s %5ld ticks differ\n", cm_wbc_out_ints[i], nidiff[i]);
    }
    printf("golden %s: %s\n", label, fail ? "FAIL" : "ok");
    free(a);
    free(b);
    return fail;
}
