/* cb_wbc_fw's real-time mode (REALTIME=1, docs/performance.md "Real time"): the Linux WBC runs
 * its own 1 ms tick instead of being driven by the lockstep alone.
 *
 * Per tick: clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME) to the absolute deadline, then the
 * lockstep's inputs (WBC_GO of the emulator, itself paced to wall time), then the tick's
 * compute up to its acknowledgement. Measured, cyclictest-style, into fixed-bin histograms
 * (firmware/port/hil/cb_rt_stats.h, static, nothing allocated on the loop):
 *   wake_latency  actual wake - deadline
 *   input_wait    wake -> the lockstep inputs are there (the emulator's lateness)
 *   compute       inputs -> tick acknowledged (sense, commands, wbc_step, actuate, telemetry)
 * An overrun is a tick whose compute ends after its next deadline. At an overrun the loop does
 * not run the missed ticks back to back: the next tick waits for the first deadline still
 * ahead, and every deadline passed over is counted as skipped. (In this HIL the emulator waits
 * for the WBC's acknowledgement, so a skipped deadline delays the plant's simulated time; on
 * the robot the plant would go on under the previous command.)
 *
 * Set-up, each reported on one line of the WBC's log, the run going on whatever is refused:
 * CPU affinity of the control thread (a stated core), mlockall(MCL_CURRENT | MCL_FUTURE), and
 * SCHED_FIFO at a stated priority for the control thread (EPERM, or a container refusing it:
 * SCHED_OTHER). The other threads of the image (telemetry, recorders) keep SCHED_OTHER and no
 * affinity. */
#define _GNU_SOURCE
#include <errno.h>
#include <sched.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>

#include "apps/wbc_fw.h"

wbc_rt_t g_rt;

static int64_t ts_ns(const struct timespec *t)
{
    return (int64_t)t->tv_sec * 1000000000LL + t->tv_nsec;
}

static struct timespec ns_ts(int64_t ns)
{
    struct timespec t = {(time_t)(ns / 1000000000LL), (long)(ns % 1000000000LL)};
    return t;
}

static void prefault_stack(void)
{
    volatile char buf[64 * 1024]; /* the loop's stack pages, resident before it starts */
    memset((char *)buf, 0, sizeof buf);
}

void wbc_rt_setup(wbc_rt_t *rt, int cpu, int prio)
{
    memset(rt, 0, sizeof *rt); /* also touches the histograms: resident before mlockall */
    rt->on = 1;
    rt->cpu = cpu;
    rt->prio = prio;
    rt->period_ns = (int64_t)CB_WBC_PERIOD_US * 1000;
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    if (sched_setaffinity(0, sizeof set, &set) == 0) {
        rt->affinity_ok = 1;
        fprintf(stderr, "cb_wbc_fw: realtime: control thread pinned to CPU %d\n", cpu);
    } else {
        fprintf(stderr,
                "cb_wbc_fw: realtime: CPU affinity to CPU %d refused (%s): the control thread "
                "may run on any CPU\n",
                cpu, strerror(errno));
    }
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
        rt->mlock_ok = 1;
        fprintf(stderr, "cb_wbc_fw: realtime: mlockall(MCL_CURRENT | MCL_FUTURE): memory locked\n");
    } else {
        fprintf(stderr,
                "cb_wbc_fw: realtime: mlockall refused (%s): pages may fault in on the loop\n",
                strerror(errno));
    }
    prefault_stack();
    struct sched_param sp;
    memset(&sp, 0, sizeof sp);
    sp.sched_priority = prio;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) == 0) {
        rt->fifo_ok = 1;
        fprintf(stderr, "cb_wbc_fw: realtime: control thread SCHED_FIFO priority %d\n", prio);
    } else {
        fprintf(stderr,
                "cb_wbc_fw: realtime: SCHED_FIFO priority %d refused (%s): running under "
                "SCHED_OTHER\n",
                prio, strerror(errno));
    }
    fprintf(stderr,
            "cb_wbc_fw: realtime: own %lld us tick, clock_nanosleep(CLOCK_MONOTONIC, "
            "TIMER_ABSTIME) to absolute deadlines; at an overrun the next tick waits for the "
            "next deadline ahead (skipped deadlines counted)\n",
            (long long)(rt->period_ns / 1000));
}

void wbc_rt_sleep(wbc_rt_t *rt, volatile sig_atomic_t *stop)
{
    struct timespec now;
    if (!rt->anchored) { /* the first tick: its inputs set the phase, no deadline yet */
        return;
    }
    const struct timespec dl = ns_ts(rt->next_ns);
    int r;
    while ((r = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &dl, NULL)) == EINTR && !*stop) {
    }
    if (r != 0 && r != EINTR) {
        rt->sleep_errors++;
    }
    clock_gettime(CLOCK_MONOTONIC, &now);
    rt->t_wake_ns = ts_ns(&now);
    cb_rt_hist_add(&rt->wake, rt->t_wake_ns - rt->next_ns);
    rt->n_sleeps++;
}

void wbc_rt_inputs(wbc_rt_t *rt)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    rt->t_in_ns = ts_ns(&now);
    if (rt->anchored) {
        cb_rt_hist_add(&rt->input_wait, rt->t_in_ns - rt->t_wake_ns);
    } else {
        rt->next_ns = rt->t_in_ns; /* the deadline of this first tick */
    }
}

void wbc_rt_done(wbc_rt_t *rt)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    const int64_t t_end = ts_ns(&now);
    cb_rt_hist_add(&rt->compute, t_end - rt->t_in_ns);
    rt->ticks++;
    const int64_t wait_ns = rt->anchored ? rt->t_in_ns - rt->t_wake_ns : 0;
    rt->anchored = 1;
    rt->next_ns += rt->period_ns; /* the next deadline */
    if (t_end > rt->next_ns) {
        rt->overruns++;
        if (t_end - wait_ns <= rt->next_ns) {
            rt->overruns_input_late++; /* in time but for the wait for the emulator's inputs */
        }
        while (rt->next_ns < t_end) { /* skip to the first deadline still ahead */
            rt->next_ns += rt->period_ns;
            rt->skipped++;
        }
    }
}

void wbc_rt_report(const wbc_rt_t *rt)
{
    char wake[256], wait[256], comp[256];
    if (!rt->on || cb_rt_hist_json(&rt->wake, wake, sizeof wake) < 0 ||
        cb_rt_hist_json(&rt->input_wait, wait, sizeof wait) < 0 ||
        cb_rt_hist_json(&rt->compute, comp, sizeof comp) < 0) {
        return;
    }
    fprintf(stderr,
            "cb_wbc_fw: realtime {\"period_us\": %lld, \"cpu\": %d, \"affinity\": %s, "
            "\"mlockall\": %s, \"sched\": \"%s\", \"priority\": %d, \"ticks\": %llu, "
            "\"sleeps\": %llu, \"overruns\": %llu, \"overruns_input_late\": %llu, "
            "\"skipped_deadlines\": %llu, \"sleep_errors\": %llu, \"overrun_policy\": \"skip "
            "to the next deadline ahead\", \"wake_latency\": %s, \"input_wait\": %s, "
            "\"compute\": %s}\n",
            (long long)(rt->period_ns / 1000), rt->cpu, rt->affinity_ok ? "true" : "false",
            rt->mlock_ok ? "true" : "false", rt->fifo_ok ? "SCHED_FIFO" : "SCHED_OTHER",
            rt->fifo_ok ? rt->prio : 0, (unsigned long long)rt->ticks,
            (unsigned long long)rt->n_sleeps, (unsigned long long)rt->overruns,
            (unsigned long long)rt->overruns_input_late, (unsigned long long)rt->skipped,
            (unsigned long long)rt->sleep_errors, wake, wait, comp);
}
