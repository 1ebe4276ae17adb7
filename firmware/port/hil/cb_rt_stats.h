/**
 * @file cb_rt_stats.h
 * @brief Cyclictest-style loop statistics for the Linux WBC's real-time mode (REALTIME=1,
 *        docs/performance.md "Real time"): fixed-bin histograms in static storage, so adding a
 *        sample on the loop is a few integer operations, no allocation, no OS call.
 *
 * A histogram has CB_RT_BINS bins of CB_RT_BIN_NS each (1 us, 0 .. 50 ms); a sample beyond the
 * last bin is counted as overflow (its value still reaches max). A quantile q is the
 * nearest-rank one (the smallest sample s with at least ceil(q n) samples <= s) rounded up to
 * its bin's upper edge, and never above the exact max: so p50 <= p99 <= p99.9 <= max always,
 * and a quantile is within one bin above the exact nearest-rank sample (numpy's
 * percentile(method="inverted_cdf"); tests/lockstep/test_rt_stats.py checks it against numpy).
 */
#ifndef CB_RT_STATS_H
#define CB_RT_STATS_H

#include <stddef.h>
#include <stdint.h>

#define CB_RT_BIN_NS 1000
#define CB_RT_BINS 50000

typedef struct {
    uint32_t bin[CB_RT_BINS];
    uint64_t n, overflow;
    int64_t min_ns, max_ns; /**< exact extremes (valid when n > 0) */
    double sum_ns;
} cb_rt_hist_t;

/** Empty histogram. */
void cb_rt_hist_reset(cb_rt_hist_t *h);
/** One sample (ns); a negative one counts as 0 (a clock cannot wake before its deadline). */
void cb_rt_hist_add(cb_rt_hist_t *h, int64_t ns);
/** The q-quantile (0 < q <= 1) in ns as described above; -1 if the histogram is empty or q is
 *  out of range. In the overflow: the exact max. */
int64_t cb_rt_hist_quantile_ns(const cb_rt_hist_t *h, double q);
/** {"n":..,"mean_us":..,"p50_us":..,"p99_us":..,"p999_us":..,"max_us":..,"overflow":..} into
 *  buf (values in us; null for an empty histogram). @return the length, or -1 if it did not
 *  fit. */
int cb_rt_hist_json(const cb_rt_hist_t *h, char *buf, size_t len);

#endif /* CB_RT_STATS_H */
