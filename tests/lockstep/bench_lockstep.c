/* Cost of one lockstep hand-over (emulator -> peer -> emulator) between two processes, the
 * transport chosen for the 5 kHz wiring. Prints median and p99 round trip in microseconds. */
#include <stdio.h>
#include <stdlib.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "port/hil/cb_lockstep.h"

static double now_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e6 + ts.tv_nsec * 1e-3;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(void)
{
    enum { N = 50000 };
    static double rt[N];
    char name[64];
    snprintf(name, sizeof name, "/cb_bench_ls_%d", (int)getpid());
    cb_ls_t ls;
    if (cb_ls_create(&ls, name) != CB_OK) {
        return 1;
    }
    pid_t pid = fork();
    if (pid == 0) {
        cb_ls_t p;
        cb_ls_attach(&p, name, CB_LS_ROLE_JOINT, 2000);
        uint64_t tick;
        while (cb_ls_wait_go(&p, CB_LS_ROLE_JOINT, &tick, 2000) == CB_OK) {
            for (int j = 0; j < CB_N_JOINTS; ++j) {
                p.shm->valve_current_A[j] = p.shm->joint[j].rod_force_N * 1e-6;
            }
            cb_ls_done(&p, CB_LS_ROLE_JOINT, tick);
        }
        _exit(0);
    }
    cb_ls_wait_attached(&ls, 1, 2000);
    for (int k = 0; k < N; ++k) {
        double t0 = now_us();
        for (int j = 0; j < CB_N_JOINTS; ++j) {
            ls.shm->joint[j].rod_force_N = k;
        }
        cb_ls_go(&ls, CB_LS_ROLE_JOINT, (uint64_t)k);
        if (cb_ls_wait_done(&ls, CB_LS_ROLE_JOINT, (uint64_t)k, 2000) != CB_OK) {
            fprintf(stderr, "bench_lockstep: %s\n", ls.shm->fault);
            return 1;
        }
        rt[k] = now_us() - t0;
    }
    cb_ls_stop(&ls, NULL);
    waitpid(pid, NULL, 0);
    cb_ls_close(&ls);
    qsort(rt, N, sizeof rt[0], cmp);
    printf("lockstep wiring round trip (shm + semaphores, 34 joints, %d ticks): "
           "median %.2f us, p99 %.2f us, max %.1f us\n",
           N, rt[N / 2], rt[N * 99 / 100], rt[N - 1]);
    return 0;
}
