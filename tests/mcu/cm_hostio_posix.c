/* Host (Linux) implementation of cm_hostio.h, so the replay board and the joint board app
 * build and run on the host exactly as in the Cortex-M image (tests/mcu). The app's main is
 * compiled as cb_app_main (-Dmain=cb_app_main); this main stores argv and calls it. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "port/mcu/cm_hostio.h"

#undef main /* builds that compile everything with -Dmain=cb_app_main in one command */

int cb_app_main(void);

#define MAX_FILES 8
static FILE *s_files[MAX_FILES];
static int s_fifo[MAX_FILES]; /* a named pipe (the PIL channel): every write flushed */
static int s_argc;
static char **s_argv;

void cm_io_puts(const char *s)
{
    fputs(s, stdout);
}

int cm_io_open(const char *path, const char *mode)
{
    for (int k = 0; k < MAX_FILES; ++k) {
        if (s_files[k] == NULL) {
            s_files[k] = fopen(path, mode);
            struct stat st;
            s_fifo[k] =
                s_files[k] != NULL && fstat(fileno(s_files[k]), &st) == 0 && S_ISFIFO(st.st_mode);
            return s_files[k] ? k : -1;
        }
    }
    return -1;
}

int32_t cm_io_read(int fd, void *buf, uint32_t len)
{
    if (fd < 0 || fd >= MAX_FILES || s_files[fd] == NULL) {
        return -1;
    }
    const size_t n = fread(buf, 1, len, s_files[fd]);
    return ferror(s_files[fd]) ? -1 : (int32_t)n;
}

int cm_io_write(int fd, const void *buf, uint32_t len)
{
    if (fd < 0 || fd >= MAX_FILES || s_files[fd] == NULL) {
        return -1;
    }
    const int ok = fwrite(buf, 1, len, s_files[fd]) == len;
    return ok && (!s_fifo[fd] || fflush(s_files[fd]) == 0) ? 0 : -1;
}

void cm_io_close(int fd)
{
    if (fd >= 0 && fd < MAX_FILES && s_files[fd] != NULL) {
        fclose(s_files[fd]);
        s_files[fd] = NULL;
    }
}

int cm_io_cmdline(char *buf, uint32_t len)
{
    size_t n = 0;
    buf[0] = '\0';
    for (int k = 0; k < s_argc; ++k) {
        const size_t m = strlen(s_argv[k]);
        if (n + m + 2 > len) {
            return -1;
        }
        if (k > 0) {
            buf[n++] = ' ';
        }
        memcpy(buf + n, s_argv[k], m + 1);
        n += m;
    }
    return 0;
}

void cm_io_exit(int code)
{
    fflush(stdout);
    exit(code);
}

int cm_timer_start(uint32_t period_us)
{
    (void)period_us;
    return 0;
}
uint32_t cm_timer_wait(void)
{
    return 1u;
}
uint32_t cm_timer_cycles(void)
{
    return 0u;
}
uint32_t cm_timer_since(uint32_t start)
{
    (void)start;
    return 0u;
}

int main(int argc, char **argv)
{
    s_argc = argc;
    s_argv = argv;
    return cb_app_main();
}
