/* The host side of a processor-in-the-loop channel (pil_host.h). */
#include "apps/pil_host.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

double pil_mono_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

int pil_chan_open(pil_chan_t *c, const char *dir, const char *who, const char *image,
                  const char *log)
{
    c->to_fd = c->from_fd = -1;
    c->timeout_s = 20.0;
    c->who = who;
    c->image = image;
    c->log = log;
    const char *to = getenv("CB_PIL_TIMEOUT_S");
    if (to != NULL && *to) {
        const double v = strtod(to, NULL);
        c->timeout_s = v > 0.0 && v < 3600.0 ? v : c->timeout_s;
    }
    char p_to[600], p_from[600];
    snprintf(p_to, sizeof p_to, "%s/pil_to_image", dir);
    snprintf(p_from, sizeof p_from, "%s/pil_from_image", dir);
    c->from_fd = open(p_from, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (c->from_fd < 0) {
        fprintf(stderr, "%s: --pil: cannot open %s: %s\n", who, p_from, strerror(errno));
        return -1;
    }
    const double t_end = pil_mono_s() + c->timeout_s;
    while ((c->to_fd = open(p_to, O_WRONLY | O_NONBLOCK | O_CLOEXEC)) < 0) {
        if (errno != ENXIO || pil_mono_s() > t_end) {
            fprintf(stderr, "%s: --pil: %s did not open %s within %.0f s: %s\n", who, image, p_to,
                    c->timeout_s, errno == ENXIO ? "no reader" : strerror(errno));
            return -1;
        }
        struct timespec ts = {0, 5000000};
        nanosleep(&ts, NULL);
    }
    (void)fcntl(c->to_fd, F_SETFL, 0); /* blocking writes (a message fits the pipe) */
    return 0;
}

int pil_chan_read(pil_chan_t *c, void *buf, size_t n, const char *what)
{
    uint8_t *p = (uint8_t *)buf;
    const size_t want = n;
    const double t_end = pil_mono_s() + c->timeout_s;
    while (n > 0) {
        const double left = t_end - pil_mono_s();
        struct pollfd pf = {c->from_fd, POLLIN, 0};
        const int pr = left > 0 ? poll(&pf, 1, (int)(left * 1000.0) + 1) : 0;
        if (pr < 0 && errno == EINTR) {
            continue;
        }
        if (pr == 0) {
            fprintf(stderr,
                    "%s: --pil: %s did not answer %s within %.0f s (CB_PIL_TIMEOUT_S; %zu of "
                    "%zu bytes came): see %s\n",
                    c->who, c->image, what, c->timeout_s, want - n, want, c->log);
            return -1;
        }
        const ssize_t k = read(c->from_fd, p, n);
        if (k < 0 && (errno == EAGAIN || errno == EINTR)) {
            continue;
        }
        if (k <= 0) {
            fprintf(stderr, "%s: --pil: %s closed its channel at %s: it stopped (see %s)\n", c->who,
                    c->image, what, c->log);
            return -1;
        }
        p += k;
        n -= (size_t)k;
    }
    return 0;
}

int pil_chan_write(pil_chan_t *c, const void *buf, size_t n)
{
    const uint8_t *p = (const uint8_t *)buf;
    while (n > 0) {
        const ssize_t k = write(c->to_fd, p, n);
        if (k < 0 && errno == EINTR) {
            continue;
        }
        if (k <= 0) {
            fprintf(stderr, "%s: --pil: cannot write to %s: %s\n", c->who, c->image,
                    strerror(errno));
            return -1;
        }
        p += k;
        n -= (size_t)k;
    }
    return 0;
}

void pil_chan_close(pil_chan_t *c, uint32_t stop_magic)
{
    if (c->to_fd >= 0) {
        const uint32_t stop[2] = {stop_magic, 8};
        (void)pil_chan_write(c, stop, sizeof stop);
        close(c->to_fd);
        c->to_fd = -1;
    }
    if (c->from_fd >= 0) {
        close(c->from_fd);
        c->from_fd = -1;
    }
}

void pil_hist_add(pil_hist_t *h, double v)
{
    const double b = v / h->bin_w;
    if (b >= PIL_HIST_BINS || b < 0) {
        h->over++;
    } else {
        h->bin[(int)b]++;
    }
    h->n++;
    h->max = v > h->max ? v : h->max;
}

double pil_hist_q(const pil_hist_t *h, double q)
{
    if (h->n == 0) {
        return -1.0;
    }
    const uint64_t want = (uint64_t)(q * (double)h->n + 0.5);
    uint64_t acc = 0;
    for (int i = 0; i < PIL_HIST_BINS; ++i) {
        acc += h->bin[i];
        if (acc >= want && acc > 0) {
            const double edge = (i + 1) * h->bin_w; /* not above the largest sample */
            return edge < h->max ? edge : h->max;
        }
    }
    return -1.0;
}

void pil_hist_json(const pil_hist_t *h, char *buf, size_t len)
{
    const double v[3] = {pil_hist_q(h, 0.5), pil_hist_q(h, 0.99), h->n ? h->max : -1.0};
    char s[3][24];
    for (int m = 0; m < 3; ++m) {
        if (v[m] < 0) {
            snprintf(s[m], sizeof s[m], "null");
        } else {
            snprintf(s[m], sizeof s[m], "%.0f", v[m]);
        }
    }
    snprintf(buf, len, "{\"p50\": %s, \"p99\": %s, \"max\": %s, \"bin\": %.0f}", s[0], s[1], s[2],
             h->bin_w);
}
