/* bench_wbc: wbc_step time (median, p99) for full CB -- 34 joints, 8 sole contacts, 2 hand
 * tasks, BALANCE -- and heap allocations while stepping (malloc/calloc/realloc/free wrapped
 * with ld --wrap, plus glibc mallinfo2 deltas). Run by `make bench`. */
#include <malloc.h>
#include <stdio.h>
#include <stdlib.h>

#include "bench_wbc_common.h"

static long g_allocs;
void *__real_malloc(size_t n);
void *__real_calloc(size_t a, size_t b);
void *__real_realloc(void *p, size_t n);
void __real_free(void *p);
void *__wrap_malloc(size_t n)
{
    ++g_allocs;
    return __real_malloc(n);
}
void *__wrap_calloc(size_t a, size_t b)
{
    ++g_allocs;
    return __real_calloc(a, b);
}
void *__wrap_realloc(void *p, size_t n)
{
    ++g_allocs;
    return __real_realloc(p, n);
}
void __wrap_free(void *p)
{
    if (p) {
        ++g_allocs;
    }
    __real_free(p);
}

enum { N_WARM = 2000, N_RUN = 50000 };
static double g_t[N_RUN];
static wbc_t g_w;

static void run(const char *name, uint32_t flags)
{
    wbc_config_t cfg;
    wbc_input_t in;
    wbc_output_t out;
    bench_setup(&g_w, &cfg, &in, flags);
    for (int i = 0; i < N_WARM; ++i) {
        bench_tick(&in, i);
        wbc_step(&g_w, &in, &out);
    }
    long a0 = g_allocs;
    struct mallinfo2 m0 = mallinfo2();
    int bad = 0;
    for (int i = 0; i < N_RUN; ++i) {
        bench_tick(&in, N_WARM + i);
        double t0 = bench_now_ns();
        cb_status_t st = wbc_step(&g_w, &in, &out);
        g_t[i] = bench_now_ns() - t0;
        bad += st != CB_OK;
    }
    struct mallinfo2 m1 = mallinfo2();
    long allocs = g_allocs - a0;
    double med = bench_quantile(g_t, N_RUN, 0.5), p99 = bench_quantile(g_t, N_RUN, 0.99);
    printf("%-44s median %6.2f us  p99 %6.2f us  max %7.2f us  heap allocs %ld (arena delta %zd B)"
           "  failed steps %d\n",
           name, med * 1e-3, p99 * 1e-3, g_t[N_RUN - 1] * 1e-3, allocs,
           (ssize_t)(m1.uordblks - m0.uordblks), bad);
}

int main(void)
{
    /* the hook counts: one malloc + one free through the wrapped symbols */
    long c0 = g_allocs;
    void *(*volatile m)(size_t) = malloc; /* through the symbol, not a builtin */
    void (*volatile fr)(void *) = free;
    fr(m(16));
    if (g_allocs - c0 != 2) {
        printf("bench_wbc: malloc hook not active\n");
        return 1;
    }
    printf("bench_wbc: wbc_step, full CB (%d joints, %d sole contacts, 2 hand tasks), %d steps\n",
           CB_N_JOINTS, CB_N_CONTACTS, N_RUN);
    run("BALANCE (11) + (35), IMU estimator", 0);
    run("  + yaw (40)/(41) + orientation (42)",
        WBC_CMD_YAW_CONTROL | WBC_CMD_YAW_SWING_COMP | WBC_CMD_ORIENT_CONTROL);
    run("  + task joints without f_u (§III-B)", WBC_CMD_TASK_NO_BALANCE);
    run("  + inertia-corrected (8)-(9)", WBC_CMD_INERTIA_CORRECTION);
    return 0;
}
