/* wgolden_cmp: compares two wbc_step golden runs (tests/mcu/wbc_replay.c) field by field.
 *
 *   wgolden_cmp EXPECT_FILE ACTUAL_FILE [--rel R] [--label NAME]
 *
 * Integers (status, flags, mode, active contacts) must match exactly. Doubles: bitwise, or
 * with --rel R each value within R * max(|expected|, floor) where floor is the group's RMS
 * magnitude over the run (so values crossing zero are judged on the group's scale). Prints,
 * per group, the ticks that differ at all, the largest absolute and relative difference.
 * Exit 0 within bounds, 1 outside, 2 on bad input. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "wgolden.h"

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
    if (p == NULL || fread(p, 1, (size_t)len, f) != (size_t)len || len < 16 ||
        memcmp(p, WG_MAGIC, 16) != 0 || (len - 16) % WG_REC_LEN != 0) {
        fprintf(stderr, "wgolden_cmp: %s is not a WBC golden run\n", path);
        exit(2);
    }
    fclose(f);
    *n = (len - 16) / WG_REC_LEN;
    return p;
}

int main(int argc, char **argv)
{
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
    long na, nb;
    uint8_t *a = slurp(argv[1], &na), *b = slurp(argv[2], &nb);
    int fail = na != nb;
    const long n = na < nb ? na : nb;
    double rms[WG_N_GROUPS] = {0};
    long cnt[WG_N_GROUPS] = {0};
    for (long k = 0; k < n; ++k) {
        const double *e = (const double *)(a + 16 + k * WG_REC_LEN);
        for (int g = 0, o = 0; g < WG_N_GROUPS; o += wg_groups[g].n, ++g) {
            for (int c = 0; c < wg_groups[g].n; ++c) {
                double x;
                memcpy(&x, e + o + c, 8);
                if (isfinite(x)) {
                    rms[g] += x * x;
                    cnt[g]++;
                }
            }
        }
    }
    long ndiff[WG_N_GROUPS] = {0}, idiff = 0, bitwise = 0, shown = 0;
    double maxabs[WG_N_GROUPS] = {0}, maxrel[WG_N_GROUPS] = {0};
    for (int g = 0; g < WG_N_GROUPS; ++g) {
        rms[g] = cnt[g] ? sqrt(rms[g] / cnt[g]) : 0.0;
    }
    for (long k = 0; k < n; ++k) {
        const uint8_t *pe = a + 16 + k * WG_REC_LEN, *po = b + 16 + k * WG_REC_LEN;
        bitwise += memcmp(pe, po, WG_REC_LEN) == 0;
        for (int g = 0, o = 0; g < WG_N_GROUPS; o += wg_groups[g].n, ++g) {
            int differs = 0;
            for (int c = 0; c < wg_groups[g].n; ++c) {
                double x, y;
                memcpy(&x, pe + 8 * (o + c), 8);
                memcpy(&y, po + 8 * (o + c), 8);
                if (memcmp(&x, &y, 8) == 0) {
                    continue;
                }
                differs = 1;
                const double d = fabs(x - y);
                const double scale = fmax(fabs(x), rms[g] > 0.0 ? rms[g] : 1.0);
                const double r = isfinite(d) ? d / scale : INFINITY;
                if (isnan(x) != isnan(y) || !(r <= rel)) {
                    fail = 1;
                    if (shown++ < 8) {
                        printf("  tick %ld %s[%d]: expected %.17g got %.17g (rel %.3g)\n", k,
                               wg_groups[g].name, c, x, y, r);
                    }
                }
                maxabs[g] = isfinite(d) && d > maxabs[g] ? d : maxabs[g];
                maxrel[g] = r > maxrel[g] ? r : maxrel[g];
            }
            ndiff[g] += differs;
        }
        if (memcmp(pe + 8 * WG_REC_DOUBLES, po + 8 * WG_REC_DOUBLES, 4 * WG_REC_INTS) != 0) {
            idiff++;
            fail = 1;
            if (shown++ < 8) {
                printf("  tick %ld: status/flags/mode/contacts differ\n", k);
            }
        }
    }
    printf("golden %s: %ld ticks (expected %ld), %ld bitwise identical; bound rel %.3g\n", label,
           nb, na, bitwise, rel);
    for (int g = 0; g < WG_N_GROUPS; ++g) {
        printf("  %-12s %5ld ticks differ, max abs %.3g, max rel %.3g (scale %.3g)\n",
               wg_groups[g].name, ndiff[g], maxabs[g], maxrel[g], rms[g]);
    }
    printf("  %-12s %5ld ticks differ\n", "status/flags", idiff);
    printf("golden %s: %s\n", label, fail ? "FAIL" : "ok");
    free(a);
    free(b);
    return fail;
}
