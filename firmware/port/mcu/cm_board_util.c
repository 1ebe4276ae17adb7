/* What the QEMU boards share (cm_board_util.h). */
#include "port/mcu/cm_board_util.h"

#include <string.h>

#include "port/cb_board.h"
#include "port/mcu/cm_hostio.h"

#define N_COST 4

static struct {
    const char *name;
    uint32_t n, max;
    uint64_t sum;
} s_cost[N_COST];

void cm_put_ints(const char *key, const int64_t *v, int n)
{
    char buf[240];
    size_t len = strlen(key);
    if (len > sizeof(buf) - 24 * (size_t)(n > 0 ? n : 1) - 2) {
        len = sizeof(buf) - 24 * (size_t)(n > 0 ? n : 1) - 2;
    }
    memcpy(buf, key, len);
    for (int i = 0; i < n; ++i) {
        buf[len++] = ' ';
        uint64_t u = v[i] < 0 ? (uint64_t)(-(v[i] + 1)) + 1u : (uint64_t)v[i];
        if (v[i] < 0) {
            buf[len++] = '-';
        }
        char digits[21];
        int k = 0;
        do {
            digits[k++] = (char)('0' + (int)(u % 10u));
            u /= 10u;
        } while (u != 0u);
        while (k > 0) {
            buf[len++] = digits[--k];
        }
    }
    buf[len++] = '\n';
    buf[len] = '\0';
    cm_io_puts(buf);
}

void cm_put_kv(const char *key, int64_t value)
{
    cm_put_ints(key, &value, 1);
}

int cm_io_read_all(int fd, void *buf, uint32_t n)
{
    uint8_t *p = (uint8_t *)buf;
    while (n > 0) {
        const int32_t k = cm_io_read(fd, p, n);
        if (k <= 0) {
            return -1;
        }
        p += k;
        n -= (uint32_t)k;
    }
    return 0;
}

char *cm_next_word(char **p)
{
    while (**p == ' ') {
        ++*p;
    }
    char *w = *p;
    while (**p && **p != ' ') {
        ++*p;
    }
    if (**p) {
        *(*p)++ = '\0';
    }
    return w;
}

void cm_cost_calibrate(void)
{
#if defined(__arm__)
    /* a loop of exactly 2 x 50000 instructions */
    const uint32_t c0 = cm_timer_cycles();
    uint32_t n = 50000u;
    __asm__ volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(n) : : "cc");
    cm_put_kv("calib: insn_loop_100000", (int64_t)cm_timer_since(c0));
#endif
}

void cb_board_cost(const char *section, uint32_t cycles)
{
    for (int k = 0; k < N_COST; ++k) {
        if (s_cost[k].name == NULL) {
            s_cost[k].name = section;
        }
        if (s_cost[k].name == section) {
            s_cost[k].n++;
            s_cost[k].sum += cycles;
            s_cost[k].max = cycles > s_cost[k].max ? cycles : s_cost[k].max;
            return;
        }
    }
}

void cm_cost_report(void)
{
    for (int k = 0; k < N_COST && s_cost[k].name != NULL; ++k) {
        char key[80] = "cost: ";
        strncat(key, s_cost[k].name, sizeof(key) - 20);
        const size_t n = strlen(key);
        memcpy(key + n, " max", 5);
        cm_put_kv(key, s_cost[k].max);
        memcpy(key + n, " mean", 6);
        cm_put_kv(key, (int64_t)(s_cost[k].sum / (s_cost[k].n ? s_cost[k].n : 1u)));
    }
}

void cb_board_log(const char *line)
{
    cm_io_puts(line);
    cm_io_puts("\n");
}
