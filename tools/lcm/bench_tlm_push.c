/* bench_tlm_push: cost of tlm_push from a 1 kHz loop (4 messages per tick: CB_STATE, CB_WBC,
 * CB_JOINTS, CB_TRUTH, ~4.6 kB) while the LCM side is (a) healthy (memq://), (b) absent
 * (tcpq:// to a closed loopback port: the side thread keeps reconnecting), (c) stuck: a
 * file:// log on a FIFO that nobody reads, so the side thread blocks in write() exactly as it
 * does on a hub that stopped reading. The loop must not notice any of them.
 *   bench_tlm_push [--seconds S] [--url URL ...]   (extra URLs are measured too) */
#define _GNU_SOURCE
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "cb_status.h"
#include "telemetry/tlm.h"

static tlm_t tlm;
static cblcm_robot_state st;
static cblcm_wbc_state w;
static cblcm_joint_status js;
static cblcm_truth tr;
#define MAXS 400000
static int64_t ns[MAXS];

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

static void run(const char *label, const char *url, double seconds, int fifo_rd)
{
    tlm_start(&tlm, url, TLM_QUIET);
    int n = 0;
    const int ticks = (int)(seconds * 1000.0);
    int64_t t0 = now_ns(), worst_tick = 0;
    for (int k = 0; k < ticks; k++) {
        st.t_us = w.t_us = js.t_us = tr.t_us = (int64_t)k * CB_WBC_PERIOD_US;
        int64_t a = now_ns();
        const void *m[4] = {&st, &w, &js, &tr};
        const tlm_kind_t kind[4] = {TLM_STATE, TLM_WBC, TLM_JOINTS, TLM_TRUTH};
        for (int i = 0; i < 4; i++) {
            int64_t b = now_ns();
            tlm_push(&tlm, kind[i], m[i]);
            if (n < MAXS)
                ns[n++] = now_ns() - b;
        }
        int64_t tick_ns = now_ns() - a;
        if (tick_ns > worst_tick)
            worst_tick = tick_ns;
        int64_t due = t0 + (int64_t)(k + 1) * CB_WBC_PERIOD_US * 1000;
        int64_t wait = due - now_ns();
        if (wait > 0) {
            struct timespec ts = {wait / 1000000000LL, wait % 1000000000LL};
            nanosleep(&ts, NULL);
        }
    }
    tlm_stats_t s;
    tlm_stats(&tlm, &s);
    if (fifo_rd >= 0)
        close(fifo_rd); /* unblocks the writer (EPIPE) so stop can join */
    int stop_rc = tlm_stop(&tlm);
    qsort(ns, (size_t)n, sizeof ns[0], cmp);
    printf("bench_tlm_push %-34s pushes=%d p50=%lld ns p99=%lld ns p99.9=%lld ns max=%lld ns "
           "worst_tick(4 pushes)=%lld ns queued=%u dropped=%u published=%u unsent=%u "
           "publish_errors=%u stop=%s\n",
           label, n, (long long)ns[n / 2], (long long)ns[(int)(0.99 * (n - 1))],
           (long long)ns[(int)(0.999 * (n - 1))], (long long)ns[n - 1], (long long)worst_tick,
           s.pushed, s.dropped, s.published, s.unsent, s.publish_errors, cb_status_str(stop_rc));
}

int main(int argc, char **argv)
{
    double seconds = 1.0;
    for (int i = 1; i < argc; i++)
        if (!strcmp(argv[i], "--seconds") && i + 1 < argc)
            seconds = atof(argv[++i]);
    printf(
        "bench_tlm_push: message sizes state=%zu wbc=%zu joints=%zu truth=%zu B, ring %d slots\n",
        sizeof st, sizeof w, sizeof js, sizeof tr, TLM_QUEUE_LEN);
    run("(a) memq:// (healthy)", "memq://", seconds, -1);
    run("(b) tcpq:// no hub", "tcpq://127.0.0.1:9", seconds, -1);

    char dir[] = "/tmp/bench_tlm_XXXXXX";
    if (mkdtemp(dir)) {
        char fifo[128], url[200];
        snprintf(fifo, sizeof fifo, "%s/stuck.fifo", dir);
        if (mkfifo(fifo, 0600) == 0) {
            int rd = open(fifo, O_RDONLY | O_NONBLOCK); /* a reader that never reads */
            snprintf(url, sizeof url, "file://%s?mode=w", fifo);
            run("(c) side thread blocked in write", url, seconds, rd);
            unlink(fifo);
        }
        rmdir(dir);
    }
    for (int i = 1; i < argc; i++)
        if (!strcmp(argv[i], "--url") && i + 1 < argc) {
            run(argv[i + 1], argv[i + 1], seconds, -1);
            i++;
        }
    return 0;
}
