/* Cost of one lockstep hand-over (emulator -> peer -> emulator) between two processes, the
 * transport chosen for the 5 kHz wiring. Prints median and p99 round trip in microseconds. */
#include <stdio.h>
#include <stdlib.h>
#include <sys/socket.h>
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

/* The alternative transport for the wiring: an AF_UNIX socketpair carrying the same
 * payload (sensors out, valve currents back) as one datagram each way per tick. */
static void bench_unix(double *rt, int n)
{
    int sv[2];
    if (socketpair(AF_UNIX, SOCK_SEQPACKET, 0, sv) != 0) {
        perror("socketpair");
        exit(1);
    }
    static cb_wire_joint_sensor_t sens[CB_N_JOINTS];
    static double valve[CB_N_JOINTS];
    pid_t pid = fork();
    if (pid == 0) {
        close(sv[0]);
        static cb_wire_joint_sensor_t in[CB_N_JOINTS];
        static double out[CB_N_JOINTS];
        while (read(sv[1], in, sizeof in) == (ssize_t)sizeof in) {
            for (int j = 0; j < CB_N_JOINTS; ++j) {
                out[j] = in[j].rod_force_N * 1e-6;
            }
            if (write(sv[1], out, sizeof out) != (ssize_t)sizeof out) {
                break;
            }
        }
        _exit(0);
    }
    close(sv[1]);
    for (int k = 0; k < n; ++k) {
        double t0 = now_us();
        for (int j = 0; j < CB_N_JOINTS; ++j) {
            sens[j].rod_force_N = k;
        }
        if (write(sv[0], sens, sizeof sens) != (ssize_t)sizeof sens ||
            read(sv[0], valve, sizeof valve) != (ssize_t)sizeof valve) {
            perror("bench_lockstep: AF_UNIX");
            exit(1);
        }
        rt[k] = now_us() - t0;
    }
    close(sv[0]);
    waitpid(pid, NULL, 0);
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
    const double shm_median = rt[N / 2];
    bench_unix(rt, N);
    qsort(rt, N, sizeof rt[0], cmp);
    printf("AF_UNIX socketpair round trip (same payload, blocking read):  "
           "median %.2f us, p99 %.2f us, max %.1f us\n",
           rt[N / 2], rt[N * 99 / 100], rt[N - 1]);
    printf("ratio AF_UNIX / shared memory (median): %.1fx\n", rt[N / 2] / shm_median);
    return 0;
}
