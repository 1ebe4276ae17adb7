/* Robot key file and boot nonce (robot_key.h). Host port code: POSIX file I/O, getrandom(). */
#include "apps/robot_key.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

const char *robot_key_path(char *buf, int len)
{
    const char *env = getenv("CB_ROBOT_KEY");
    const char *xdg = getenv("XDG_CONFIG_HOME");
    const char *home = getenv("HOME");
    if (env != NULL && *env) {
        snprintf(buf, (size_t)len, "%s", env);
    } else if (xdg != NULL && *xdg) {
        snprintf(buf, (size_t)len, "%s/cb-balance/robot.key", xdg);
    } else if (home != NULL && *home) {
        snprintf(buf, (size_t)len, "%s/.config/cb-balance/robot.key", home);
    } else {
        buf[0] = '\0';
    }
    return buf;
}

static int hexval(char c)
{
    if (c >= '0' && c <= '9')
        return c - '0';
    if (c >= 'a' && c <= 'f')
        return c - 'a' + 10;
    if (c >= 'A' && c <= 'F')
        return c - 'A' + 10;
    return -1;
}

cb_status_t robot_key_load(const char *path, uint8_t key[CMD_AUTH_KEY_LEN], char *err, int err_len)
{
    if (path == NULL || !*path) {
        snprintf(err, (size_t)err_len, "no key path (set CB_ROBOT_KEY or HOME)");
        return CB_ERR_IO;
    }
    /* O_NOFOLLOW: not through a symbolic link; O_NONBLOCK: a FIFO put in its place does not
     * block the start (it is refused below as not a regular file) */
    int fd = open(path, O_RDONLY | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK);
    if (fd < 0) {
        if (errno == ELOOP) {
            snprintf(err, (size_t)err_len, "%s is a symbolic link: refused (use the file itself)",
                     path);
        } else {
            snprintf(err, (size_t)err_len, "cannot read %s: %s (create it with `make key`)", path,
                     strerror(errno));
        }
        return CB_ERR_IO;
    }
    struct stat st;
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        close(fd);
        snprintf(err, (size_t)err_len, "%s is not a regular file", path);
        return CB_ERR_IO;
    }
    if (st.st_uid != geteuid()) {
        close(fd);
        snprintf(err, (size_t)err_len, "%s is owned by uid %u, not by this user (uid %u): refused",
                 path, (unsigned)st.st_uid, (unsigned)geteuid());
        return CB_ERR_STATE;
    }
    if (st.st_mode & (S_IRWXG | S_IRWXO)) {
        close(fd);
        snprintf(err, (size_t)err_len, "%s may be read by others (mode %03o): chmod 600 it", path,
                 (unsigned)(st.st_mode & 0777));
        return CB_ERR_STATE;
    }
    char text[2 * CMD_AUTH_KEY_LEN + 4];
    ssize_t n = read(fd, text, sizeof text);
    close(fd);
    while (n > 0 && (text[n - 1] == '\n' || text[n - 1] == '\r')) {
        n--;
    }
    cb_status_t rc = CB_OK;
    if (n != 2 * CMD_AUTH_KEY_LEN) {
        rc = CB_ERR_RANGE;
    }
    for (int i = 0; rc == CB_OK && i < CMD_AUTH_KEY_LEN; ++i) {
        int hi = hexval(text[2 * i]), lo = hexval(text[2 * i + 1]);
        if (hi < 0 || lo < 0) {
            rc = CB_ERR_RANGE;
        } else {
            key[i] = (uint8_t)(hi << 4 | lo);
        }
    }
    memset(text, 0, sizeof text);
    if (rc != CB_OK) {
        memset(key, 0, CMD_AUTH_KEY_LEN);
        snprintf(err, (size_t)err_len, "%s: expected 64 hex digits (32 bytes)", path);
    }
    return rc;
}

cb_status_t robot_nonce_draw(int64_t *nonce)
{
    uint64_t v = 0;
    while (v == 0) {
        ssize_t n = getrandom(&v, sizeof v, 0);
        if (n != (ssize_t)sizeof v) {
            if (n < 0 && errno == EINTR) {
                continue;
            }
            return CB_ERR_IO;
        }
    }
    memcpy(nonce, &v, sizeof *nonce);
    return CB_OK;
}
