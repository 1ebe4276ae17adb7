/* rt_stats_tool: samples (ns, one integer per line) on stdin -> the cb_rt_stats histogram's
 * quantiles in ns, one JSON object on stdout. For tests/lockstep/test_rt_stats.py, which
 * checks them against numpy on the same samples. */
#include <stdio.h>
#include <stdlib.h>

#include "port/hil/cb_rt_stats.h"

static cb_rt_hist_t s_h;

int main(void)
{
    cb_rt_hist_reset(&s_h);
    long long v;
    while (scanf("%lld", &v) == 1) {
        cb_rt_hist_add(&s_h, (int64_t)v);
    }
    char js[512];
    if (cb_rt_hist_json(&s_h, js, sizeof js) < 0) {
        return 1;
    }
    printf("{\"n\": %llu, \"overflow\": %llu, \"min_ns\": %lld, \"max_ns\": %lld, \"p50_ns\": "
           "%lld, \"p99_ns\": %lld, \"p999_ns\": %lld, \"p100_ns\": %lld, \"json\": %s}\n",
           (unsigned long long)s_h.n, (unsigned long long)s_h.overflow, (long long)s_h.min_ns,
           (long long)s_h.max_ns, (long long)cb_rt_hist_quantile_ns(&s_h, 0.5),
           (long long)cb_rt_hist_quantile_ns(&s_h, 0.99),
           (long long)cb_rt_hist_quantile_ns(&s_h, 0.999),
           (long long)cb_rt_hist_quantile_ns(&s_h, 1.0), js);
    return 0;
}
