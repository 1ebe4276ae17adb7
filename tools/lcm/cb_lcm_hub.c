/* cb_lcm_hub: the hub of LCM's tcpq:// transport, with a relay that never waits on a reader.
 *
 * Protocol: exactly lcm.lcm.TCPService / TCPProvider of LCM 1.3.1 (the server sends
 * MAGIC_SERVER and VERSION; a client sends MAGIC_CLIENT and VERSION, then PUBLISH, SUBSCRIBE
 * and UNSUBSCRIBE records of big-endian 32-bit words; a subscription is a regular expression
 * that must match the whole channel name; every client whose subscription matches gets the
 * message, the publisher included). Any LCM client (C, Python, Java, lcm-logger, lcm-spy)
 * talks to it unchanged.
 *
 * Why not the library's hub: TCPService.relay() writes each message to every subscriber
 * synchronously, in the publisher's reader thread, unbuffered (five write calls a message).
 * One reader that is slow to read (a logger or a test starved of CPU on a loaded machine)
 * stalls every publisher behind it. LCM documents tcpq as "NOT suitable for real-time or
 * high-bandwidth traffic", and ships no other hub. Measured here at load 5 on 2 cores: the WBC
 * dropped 5273 of 10504 telemetry messages behind it (docs/dev/fresh.md).
 *
 * This hub is one epoll loop. Each client has its own output queue, written with
 * non-blocking writes whenever its socket takes them. A client whose queue is full (a reader
 * that stopped reading: default 64 MiB behind) loses the messages that do not fit, counted and
 * reported at exit; no other client waits for it. It listens on 127.0.0.1 only.
 *
 * A host tool, not firmware: heap allocation is fine here. */
#define _GNU_SOURCE
#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <regex.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/epoll.h>
#include <sys/signalfd.h>
#include <sys/socket.h>
#include <unistd.h>

enum {
    MAGIC_SERVER = 0x287617fa,
    MAGIC_CLIENT = 0x287617fb,
    VERSION = 0x0100,
    MSG_PUBLISH = 1,
    MSG_SUBSCRIBE = 2,
    MSG_UNSUBSCRIBE = 3,
};

#define MAX_CHANNEL 1024u            /* LCM's own limit is 63; a longer name is malformed */
#define MAX_DATA (64u * 1024 * 1024) /* one message; larger closes the client as malformed */
#define MAX_CLIENTS 256
#define MAX_SUBS 64
#define CACHE_N 64 /* channel -> "subscribed?" cache per client */

typedef struct {
    char *src;
    regex_t re;
} sub_t;

typedef struct {
    char name[MAX_CHANNEL + 1];
    int match;
} cache_t;

typedef struct {
    int fd;
    unsigned id;
    /* input: bytes received, parsed as whole records */
    uint8_t *in;
    size_t in_len, in_cap;
    /* output queue: bytes [out_head, out_len) still to write */
    uint8_t *out;
    size_t out_head, out_len, out_cap;
    int want_out;     /* EPOLLOUT armed */
    const char *dead; /* why it is to be closed; closed after the event batch (see reap) */
    sub_t subs[MAX_SUBS];
    int n_subs;
    cache_t cache[CACHE_N];
    int n_cache;
    unsigned long long relayed, dropped;
} client_t;

static client_t *g_clients[MAX_CLIENTS];
static int g_epoll = -1;
static size_t g_queue_cap = 64u * 1024 * 1024;
static unsigned g_next_id = 1;
static unsigned long long g_published, g_dropped_total;
static int g_verbose;

static uint32_t rd32(const uint8_t *p)
{
    return ((uint32_t)p[0] << 24) | ((uint32_t)p[1] << 16) | ((uint32_t)p[2] << 8) | p[3];
}

static void wr32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v >> 24);
    p[1] = (uint8_t)(v >> 16);
    p[2] = (uint8_t)(v >> 8);
    p[3] = (uint8_t)v;
}

static int grow(uint8_t **buf, size_t *cap, size_t need)
{
    if (need <= *cap)
        return 0;
    size_t n = *cap ? *cap : 65536;
    while (n < need)
        n *= 2;
    uint8_t *p = realloc(*buf, n);
    if (!p)
        return -1;
    *buf = p;
    *cap = n;
    return 0;
}

static void arm_out(client_t *c, int on)
{
    if (c->want_out == on)
        return;
    struct epoll_event ev = {.events = EPOLLIN | (on ? EPOLLOUT : 0u), .data.ptr = c};
    epoll_ctl(g_epoll, EPOLL_CTL_MOD, c->fd, &ev);
    c->want_out = on;
}

/* Write what the socket takes now; never waits. Returns -1 when the peer is gone. */
static int flush_out(client_t *c)
{
    while (c->out_head < c->out_len) {
        ssize_t n = send(c->fd, c->out + c->out_head, c->out_len - c->out_head, MSG_NOSIGNAL);
        if (n > 0) {
            c->out_head += (size_t)n;
            continue;
        }
        if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
            arm_out(c, 1);
            return 0;
        }
        if (n < 0 && errno == EINTR)
            continue;
        return -1;
    }
    c->out_head = c->out_len = 0;
    arm_out(c, 0);
    return 0;
}

/* Queue one whole record (never a part of one: a reader sees whole messages or none). */
static int queue(client_t *c, const uint8_t *rec, size_t n)
{
    size_t pending = c->out_len - c->out_head;
    if (pending + n > g_queue_cap) {
        c->dropped++;
        g_dropped_total++;
        return 0;
    }
    if (c->out_head > 0 && c->out_len + n > c->out_cap) { /* compact before growing */
        memmove(c->out, c->out + c->out_head, pending);
        c->out_head = 0;
        c->out_len = pending;
    }
    if (grow(&c->out, &c->out_cap, c->out_len + n) != 0) {
        c->dropped++;
        g_dropped_total++;
        return 0;
    }
    memcpy(c->out + c->out_len, rec, n);
    c->out_len += n;
    c->relayed++;
    return 0; /* written by flush_all() at the end of the event batch: one send for many */
}

/* Mark a client to close. It is closed by reap() once the current epoll batch is done, so no
 * pointer in that batch (or in a relay loop) refers to freed memory. */
static void kill_client(client_t *c, const char *why)
{
    if (!c->dead)
        c->dead = why ? why : "";
}

static void free_client(client_t *c)
{
    const char *why = *c->dead ? c->dead : NULL;
    if (g_verbose || why)
        fprintf(stderr, "cb_lcm_hub: client %u closed%s%s: relayed %llu, dropped %llu\n", c->id,
                why ? ": " : "", why ? why : "", c->relayed, c->dropped);
    epoll_ctl(g_epoll, EPOLL_CTL_DEL, c->fd, NULL);
    close(c->fd);
    for (int i = 0; i < c->n_subs; i++) {
        regfree(&c->subs[i].re);
        free(c->subs[i].src);
    }
    for (int i = 0; i < MAX_CLIENTS; i++)
        if (g_clients[i] == c)
            g_clients[i] = NULL;
    free(c->in);
    free(c->out);
    free(c);
}

static int subscribed(client_t *c, const char *chan)
{
    for (int i = 0; i < c->n_cache; i++)
        if (strcmp(c->cache[i].name, chan) == 0)
            return c->cache[i].match;
    int m = 0;
    for (int i = 0; i < c->n_subs && !m; i++)
        m = regexec(&c->subs[i].re, chan, 0, NULL, 0) == 0;
    cache_t *e = &c->cache[c->n_cache < CACHE_N ? c->n_cache++ : (int)(rand() % CACHE_N)];
    snprintf(e->name, sizeof e->name, "%s", chan);
    e->match = m;
    return m;
}

static int subscribe(client_t *c, const char *re_src)
{
    if (c->n_subs == MAX_SUBS)
        return -1;
    /* Java's Pattern.matches(): the expression must match the whole channel name */
    size_t n = strlen(re_src) + 5;
    char *anchored = malloc(n);
    if (!anchored)
        return -1;
    snprintf(anchored, n, "^(%s)$", re_src);
    sub_t *s = &c->subs[c->n_subs];
    int rc = regcomp(&s->re, anchored, REG_EXTENDED | REG_NOSUB);
    free(anchored);
    if (rc != 0) {
        fprintf(stderr, "cb_lcm_hub: client %u: bad subscription \"%s\" ignored\n", c->id, re_src);
        return 0;
    }
    s->src = strdup(re_src);
    c->n_subs++;
    c->n_cache = 0;
    return 0;
}

static void unsubscribe(client_t *c, const char *re_src)
{
    for (int i = 0; i < c->n_subs; i++) {
        if (strcmp(c->subs[i].src, re_src) == 0) {
            regfree(&c->subs[i].re);
            free(c->subs[i].src);
            c->subs[i] = c->subs[--c->n_subs];
            c->n_cache = 0;
            return;
        }
    }
}

static void relay(const uint8_t *rec, size_t n, const char *chan)
{
    g_published++;
    for (int i = 0; i < MAX_CLIENTS; i++) {
        client_t *c = g_clients[i];
        if (c && !c->dead && subscribed(c, chan) && queue(c, rec, n) != 0)
            kill_client(c, "write failed");
    }
}

/* Parse every whole record in c->in. Returns -1 on a malformed stream. A record is handled
 * only once it is complete: nothing of a half-received message is relayed. */
static int parse(client_t *c)
{
    size_t off = 0;
    char chan[MAX_CHANNEL + 1];
    while (c->in_len - off >= 4) {
        const uint8_t *p = c->in + off;
        size_t avail = c->in_len - off;
        uint32_t type = rd32(p);
        if (type != MSG_PUBLISH && type != MSG_SUBSCRIBE && type != MSG_UNSUBSCRIBE) {
            off += 4; /* MAGIC_CLIENT, VERSION: TCPService skips any other word the same way */
            continue;
        }
        if (avail < 8)
            break;
        uint32_t clen = rd32(p + 4);
        if (clen > MAX_CHANNEL)
            return -1;
        if (type != MSG_PUBLISH) {
            if (avail < 8 + clen)
                break;
            memcpy(chan, p + 8, clen);
            chan[clen] = 0;
            if (type == MSG_SUBSCRIBE) {
                if (subscribe(c, chan) != 0)
                    return -1;
            } else {
                unsubscribe(c, chan);
            }
            off += 8 + clen;
            continue;
        }
        if (avail < 12 + clen)
            break;
        uint32_t dlen = rd32(p + 8 + clen);
        if (dlen > MAX_DATA)
            return -1;
        if (avail < 12 + clen + dlen)
            break;
        memcpy(chan, p + 8, clen);
        chan[clen] = 0;
        relay(p, 12 + clen + dlen, chan); /* the record goes out exactly as it came in */
        off += 12 + clen + dlen;
    }
    memmove(c->in, c->in + off, c->in_len - off);
    c->in_len -= off;
    return 0;
}

static void on_readable(client_t *c)
{
    for (;;) {
        if (grow(&c->in, &c->in_cap, c->in_len + 65536) != 0) {
            kill_client(c, "out of memory");
            return;
        }
        ssize_t n = recv(c->fd, c->in + c->in_len, c->in_cap - c->in_len, 0);
        if (n > 0) {
            c->in_len += (size_t)n;
            if (parse(c) != 0) {
                kill_client(c, "malformed record");
                return;
            }
            if (c->dead) /* relay() failed a write to this very client */
                return;
            continue;
        }
        if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK))
            return;
        if (n < 0 && errno == EINTR)
            continue;
        kill_client(c, NULL);
        return;
    }
}

static void flush_all(void)
{
    for (int i = 0; i < MAX_CLIENTS; i++) {
        client_t *c = g_clients[i];
        if (c && !c->dead && !c->want_out && c->out_len > c->out_head && flush_out(c) != 0)
            kill_client(c, NULL);
    }
}

static void reap(void)
{
    for (int i = 0; i < MAX_CLIENTS; i++)
        if (g_clients[i] && g_clients[i]->dead)
            free_client(g_clients[i]);
}

static void on_accept(int lfd)
{
    for (;;) {
        int fd = accept4(lfd, NULL, NULL, SOCK_NONBLOCK | SOCK_CLOEXEC);
        if (fd < 0)
            return;
        int slot = -1;
        for (int i = 0; i < MAX_CLIENTS && slot < 0; i++)
            if (!g_clients[i])
                slot = i;
        client_t *c = slot < 0 ? NULL : calloc(1, sizeof *c);
        if (!c) {
            fprintf(stderr, "cb_lcm_hub: refusing a client (%d clients)\n", MAX_CLIENTS);
            close(fd);
            continue;
        }
        int one = 1;
        setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
        c->fd = fd;
        c->id = g_next_id++;
        g_clients[slot] = c;
        struct epoll_event ev = {.events = EPOLLIN, .data.ptr = c};
        epoll_ctl(g_epoll, EPOLL_CTL_ADD, fd, &ev);
        uint8_t hello[8];
        wr32(hello, MAGIC_SERVER);
        wr32(hello + 4, VERSION);
        queue(c, hello, sizeof hello);
        c->relayed = 0; /* the greeting is not a relayed message */
        if (g_verbose)
            fprintf(stderr, "cb_lcm_hub: client %u connected\n", c->id);
    }
}

static void usage(void)
{
    fprintf(stderr, "usage: cb_lcm_hub [--queue-mib N] [-v] [PORT]\n"
                    "  the LCM tcpq:// hub on 127.0.0.1:PORT (default 7700); clients use\n"
                    "  tcpq://127.0.0.1:PORT. Per-client output queue N MiB (default 64).\n");
}

int main(int argc, char **argv)
{
    long port = 7700;
    for (int i = 1; i < argc; i++) {
        char *end = NULL;
        if (strcmp(argv[i], "-v") == 0) {
            g_verbose = 1;
        } else if (strcmp(argv[i], "--queue-mib") == 0 && i + 1 < argc) {
            long q = strtol(argv[++i], &end, 10);
            if (*end || q < 1 || q > 4096) {
                fprintf(stderr, "cb_lcm_hub: --queue-mib must be 1..4096, got \"%s\"\n", argv[i]);
                return 2;
            }
            g_queue_cap = (size_t)q * 1024 * 1024;
        } else if (argv[i][0] != '-') {
            port = strtol(argv[i], &end, 10);
            if (*end || port < 1 || port > 65535) {
                fprintf(stderr, "cb_lcm_hub: PORT must be 1..65535, got \"%s\"\n", argv[i]);
                return 2;
            }
        } else {
            usage();
            return 2;
        }
    }

    int lfd = socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    int one = 1;
    setsockopt(lfd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons((uint16_t)port)};
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK); /* loopback only */
    if (bind(lfd, (struct sockaddr *)&a, sizeof a) != 0 || listen(lfd, 64) != 0) {
        fprintf(stderr, "cb_lcm_hub: cannot listen on 127.0.0.1:%ld: %s\n", port, strerror(errno));
        return 1;
    }

    sigset_t mask;
    sigemptyset(&mask);
    sigaddset(&mask, SIGTERM);
    sigaddset(&mask, SIGINT);
    sigaddset(&mask, SIGHUP);
    sigprocmask(SIG_BLOCK, &mask, NULL);
    int sfd = signalfd(-1, &mask, SFD_CLOEXEC);

    g_epoll = epoll_create1(EPOLL_CLOEXEC);
    struct epoll_event ev = {.events = EPOLLIN, .data.ptr = &lfd};
    epoll_ctl(g_epoll, EPOLL_CTL_ADD, lfd, &ev);
    struct epoll_event sev = {.events = EPOLLIN, .data.ptr = &sfd};
    epoll_ctl(g_epoll, EPOLL_CTL_ADD, sfd, &sev);
    printf("cb_lcm_hub: listening on tcpq://127.0.0.1:%ld (queue %zu MiB a client)\n", port,
           g_queue_cap >> 20);
    fflush(stdout);

    for (;;) {
        struct epoll_event evs[64];
        int n = epoll_wait(g_epoll, evs, 64, -1);
        if (n < 0 && errno == EINTR)
            continue;
        for (int i = 0; i < n; i++) {
            void *p = evs[i].data.ptr;
            if (p == &lfd) {
                on_accept(lfd);
                continue;
            }
            if (p == &sfd)
                goto done;
            client_t *c = p;
            if (c->dead)
                continue;
            if ((evs[i].events & EPOLLOUT) && flush_out(c) != 0) {
                kill_client(c, NULL);
                continue;
            }
            if (evs[i].events & (EPOLLIN | EPOLLHUP | EPOLLERR))
                on_readable(c);
        }
        flush_all();
        reap();
    }
done:
    for (int i = 0; i < MAX_CLIENTS; i++)
        if (g_clients[i] && g_clients[i]->dropped)
            fprintf(stderr, "cb_lcm_hub: client %u dropped %llu messages (queue full)\n",
                    g_clients[i]->id, g_clients[i]->dropped);
    printf("cb_lcm_hub: stopped: %llu messages published, %llu deliveries dropped\n", g_published,
           g_dropped_total);
    return 0;
}
