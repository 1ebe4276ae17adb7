/* cb_vbus_dump: candump -l for the CAN port layer (normally the userspace vbus).
 *
 *   cb_vbus_dump [-b BACKEND] [-d DIR] [-n COUNT] [-i IDLE_MS] [-r READYFILE] IF [IF...]
 *
 * Writes DIR/IF.log per bus in candump's log format ("(sec.usec) IF ID#DATA", CAN FD as
 * "ID##<flags><DATA>"), readable by python-can's can.LogReader and `cantools decode`.
 * Timestamps are the ones the port returns: on the vbus, the sender's (simulated) time, so two
 * identical runs give identical logs. Stops on SIGINT/SIGTERM (after draining), after COUNT
 * frames in total, or after IDLE_MS without frames once at least one was seen. READYFILE is
 * created once every bus is open (start the traffic after it appears). Exit status 1 if the
 * port reported overruns (frames lost). */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "port/cb_can_port.h"

#define MAX_BUSES 16

static volatile sig_atomic_t stop;
static void on_signal(int sig)
{
    (void)sig;
    stop = 1;
}

static void write_line(FILE *out, const char *ifname, const cb_can_frame_t *f, int64_t t)
{
    const long long sec = (long long)(t / 1000000), usec = (long long)(t % 1000000);
    char id[16];
    if (f->can_id & CB_CAN_EFF_FLAG) {
        snprintf(id, sizeof(id), "%08X", f->can_id & (CB_CAN_EFF_MASK | CB_CAN_ERR_FLAG));
    } else if (f->can_id & CB_CAN_ERR_FLAG) {
        snprintf(id, sizeof(id), "%08X", f->can_id & (CB_CAN_ERR_MASK | CB_CAN_ERR_FLAG));
    } else {
        snprintf(id, sizeof(id), "%03X", f->can_id & CB_CAN_SFF_MASK);
    }
    fprintf(out, "(%010lld.%06lld) %s %s", sec, usec, ifname, id);
    if (f->flags & CB_CAN_FL_FDF) {
        fprintf(out, "##%X", f->flags & (CB_CAN_FL_BRS | CB_CAN_FL_ESI));
    } else if (f->can_id & CB_CAN_RTR_FLAG) {
        fprintf(out, "#R\n");
        return;
    } else {
        fputc('#', out);
    }
    for (int i = 0; i < f->len; ++i) {
        fprintf(out, "%02X", f->data[i]);
    }
    fputc('\n', out);
}

static int64_t mono_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000 + ts.tv_nsec / 1000000;
}

int main(int argc, char **argv)
{
    const char *backend = NULL, *dir = ".", *ready = NULL;
    long long count = -1;
    long idle_ms = -1;
    int opt;
    while ((opt = getopt(argc, argv, "b:d:n:i:r:h")) != -1) {
        switch (opt) {
        case 'b': backend = optarg; break;
        case 'd': dir = optarg; break;
        case 'n': count = atoll(optarg); break;
        case 'i': idle_ms = atol(optarg); break;
        case 'r': ready = optarg; break;
        default:
            fprintf(stderr,
                    "usage: %s [-b BACKEND] [-d DIR] [-n COUNT] [-i IDLE_MS] [-r READYFILE] "
                    "IF...\n",
                    argv[0]);
            return 2;
        }
    }
    const int nb = argc - optind;
    if (nb < 1 || nb > MAX_BUSES) {
        fprintf(stderr, "%s: give 1..%d interfaces\n", argv[0], MAX_BUSES);
        return 2;
    }
    static cb_can_port_t ports[MAX_BUSES];
    FILE *logs[MAX_BUSES];
    for (int i = 0; i < nb; ++i) {
        if (cb_can_port_open(&ports[i], backend, argv[optind + i], 0) != CB_OK) {
            return 1;
        }
        char path[4096];
        snprintf(path, sizeof(path), "%s/%s.log", dir, argv[optind + i]);
        logs[i] = fopen(path, "w");
        if (logs[i] == NULL) {
            perror(path);
            return 1;
        }
    }
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    if (ready != NULL) {
        FILE *r = fopen(ready, "w");
        if (r != NULL) {
            fclose(r);
        }
    }
    long long total = 0;
    int64_t last_rx_ms = mono_ms();
    int draining = 0;
    for (;;) {
        int got = 0;
        for (int i = 0; i < nb; ++i) {
            cb_can_frame_t f;
            int64_t t;
            int rc;
            while ((rc = cb_can_port_recv(&ports[i], &f, &t)) == 1) {
                write_line(logs[i], ports[i].ifname, &f, t);
                got++;
                total++;
                if (count >= 0 && total >= count) {
                    goto done;
                }
            }
            if (rc < 0) {
                fprintf(stderr, "cb_vbus_dump: %s\n", ports[i].errmsg);
                goto done;
            }
        }
        if (got) {
            last_rx_ms = mono_ms();
            continue;
        }
        if (draining) {
            break; /* signal seen and nothing left */
        }
        if (stop) {
            draining = 1;
            continue;
        }
        if (idle_ms >= 0 && total > 0 && mono_ms() - last_rx_ms > idle_ms) {
            break;
        }
        const struct timespec ts = {0, 200000};
        nanosleep(&ts, NULL);
    }
done:;
    int lost = 0;
    for (int i = 0; i < nb; ++i) {
        fclose(logs[i]);
        fprintf(stderr, "cb_vbus_dump: %s: %llu frames, %llu overruns\n", ports[i].ifname,
                (unsigned long long)ports[i].stats.rx_frames,
                (unsigned long long)ports[i].stats.rx_overruns);
        lost |= ports[i].stats.rx_overruns != 0;
        cb_can_port_close(&ports[i]);
    }
    return lost ? 1 : 0;
}
