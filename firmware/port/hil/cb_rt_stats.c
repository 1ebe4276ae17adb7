/* Fixed-bin loop-time histograms (see cb_rt_stats.h). */
#include "cb_rt_stats.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

void cb_rt_hist_reset(cb_rt_hist_t *h)
{
    memset(h, 0, sizeof *h);
}

void cb_rt_hist_add(cb_rt_hist_t *h, int64_t ns)
{
    if (ns < 0) {
        ns = 0;
    }
    const int64_t i = ns / CB_RT_BIN_NS;
    if (i < CB_RT_BINS) {
        h->bin[i]++;
    } else {
        h->overflow++;
    }
    if (h->n == 0 || ns < h->min_ns) {
        h->min_ns = ns;
    }
    if (h->n == 0 || ns > h->max_ns) {
        h->max_ns = ns;
    }
    h->n++;
    h->sum_ns += (double)ns;
}

int64_t cb_rt_hist_quantile_ns(const cb_rt_hist_t *h, double q)
{
    if (h->n == 0 || !(q > 0.0 && q <= 1.0)) {
        return -1;
    }
    /* nearest rank: the want-th smallest sample (1-based), ceil(q n) (exact in doubles for
     * q = 0.5, 0.99, 0.999 and every n up to 200 000, checked against rational arithmetic) */
    uint64_t want = (uint64_t)ceil(q * (double)h->n);
    want = want < 1 ? 1 : (want > h->n ? h->n : want);
    uint64_t acc = 0;
    for (int i = 0; i < CB_RT_BINS; ++i) {
        acc += h->bin[i];
        if (acc >= want) {
            const int64_t edge = (int64_t)(i + 1) * CB_RT_BIN_NS;
            return edge < h->max_ns ? edge : h->max_ns;
        }
    }
    return h->max_ns; /* in the overflow */
}

static void put_us(char *s, size_t n, int64_t ns)
{
    if (ns < 0) {
        snprintf(s, n, "null");
    } else {
        snprintf(s, n, "%.3f", (double)ns * 1e-3);
    }
}

int cb_rt_hist_json(const cb_rt_hist_t *h, char *buf, size_t len)
{
    char p50[24], p99[24], p999[24], mx[24], mean[24];
    put_us(p50, sizeof p50, cb_rt_hist_quantile_ns(h, 0.5));
    put_us(p99, sizeof p99, cb_rt_hist_quantile_ns(h, 0.99));
    put_us(p999, sizeof p999, cb_rt_hist_quantile_ns(h, 0.999));
    put_us(mx, sizeof mx, h->n ? h->max_ns : -1);
    put_us(mean, sizeof mean, h->n ? (int64_t)llround(h->sum_ns / (double)h->n) : -1);
    const int w = snprintf(buf, len,
                           "{\"n\": %llu, \"mean_us\": %s, \"p50_us\": %s, \"p99_us\": %s, "
                           "\"p999_us\": %s, \"max_us\": %s, \"overflow\": %llu, \"bin_us\": %g}",
                           (unsigned long long)h->n, mean, p50, p99, p999, mx,
                           (unsigned long long)h->overflow, CB_RT_BIN_NS * 1e-3);
    return (w < 0 || (size_t)w >= len) ? -1 : w;
}
