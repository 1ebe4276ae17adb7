/* ARM semihosting calls (ARM "Semihosting for AArch32 and AArch64", v2.0): operation in r0,
 * pointer to the argument block in r1, result in r0. */
#include "cm_hostio.h"

#include <string.h>

enum {
    SYS_OPEN = 0x01,
    SYS_CLOSE = 0x02,
    SYS_WRITE0 = 0x04,
    SYS_WRITE = 0x05,
    SYS_READ = 0x06,
    SYS_GET_CMDLINE = 0x15,
    SYS_EXIT_EXTENDED = 0x20,
};
#define ADP_STOPPED_APPLICATION_EXIT 0x20026u

static int32_t sh_call(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return (int32_t)r0;
}

void cm_io_puts(const char *s)
{
    (void)sh_call(SYS_WRITE0, s);
}

int cm_io_open(const char *path, const char *mode)
{
    /* ISO C fopen mode index: "r" 0, "rb" 1, "w" 4, "wb" 5 */
    const uint32_t m = strcmp(mode, "wb") == 0 ? 5u : strcmp(mode, "w") == 0 ? 4u : 1u;
    const uint32_t args[3] = {(uint32_t)(uintptr_t)path, m, (uint32_t)strlen(path)};
    return sh_call(SYS_OPEN, args);
}

int32_t cm_io_read(int fd, void *buf, uint32_t len)
{
    const uint32_t args[3] = {(uint32_t)fd, (uint32_t)(uintptr_t)buf, len};
    const int32_t left = sh_call(SYS_READ, args); /* bytes NOT read */
    if (left < 0 || (uint32_t)left > len) {
        return -1;
    }
    return (int32_t)(len - (uint32_t)left);
}

int cm_io_write(int fd, const void *buf, uint32_t len)
{
    const uint32_t args[3] = {(uint32_t)fd, (uint32_t)(uintptr_t)buf, len};
    return sh_call(SYS_WRITE, args) == 0 ? 0 : -1; /* returns the bytes NOT written */
}

void cm_io_close(int fd)
{
    const uint32_t args[1] = {(uint32_t)fd};
    (void)sh_call(SYS_CLOSE, args);
}

int cm_io_cmdline(char *buf, uint32_t len)
{
    uint32_t args[2] = {(uint32_t)(uintptr_t)buf, len};
    return sh_call(SYS_GET_CMDLINE, args) == 0 ? 0 : -1;
}

void cm_io_exit(int code)
{
    const uint32_t args[2] = {ADP_STOPPED_APPLICATION_EXIT, (uint32_t)code};
    (void)sh_call(SYS_EXIT_EXTENDED, args);
    for (;;) {
    }
}
