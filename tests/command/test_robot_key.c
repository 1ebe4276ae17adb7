/* The robot key file (firmware/apps/robot_key.c, issue 21 section 4): a regular file of this
 * user, mode 0600 / 0400, read without following a symlink and without blocking on a FIFO. */
#include "cb_test.h"

#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "apps/robot_key.h"

static char dir[64], path[96];
static const char *HEX = "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f";

static void write_key(const char *p, mode_t mode)
{
    FILE *f = fopen(p, "w");
    assert_non_null(f);
    fprintf(f, "%s\n", HEX);
    fclose(f);
    assert_int_equal(chmod(p, mode), 0);
}

static int setup(void **state)
{
    (void)state;
    snprintf(dir, sizeof dir, "/tmp/cb_key_test.XXXXXX");
    assert_non_null(mkdtemp(dir));
    snprintf(path, sizeof path, "%s/robot.key", dir);
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    return system(cmd) == 0 ? 0 : -1;
}

static void on_alarm(int sig)
{
    (void)sig;
    fail_msg("robot_key_load blocked (a FIFO in place of the key?)");
}

static void test_key_file_checks(void **state)
{
    (void)state;
    uint8_t key[CMD_AUTH_KEY_LEN];
    char err[256];
    write_key(path, 0600);
    assert_int_equal(robot_key_load(path, key, err, sizeof err), CB_OK);
    assert_int_equal(key[0], 0x00);
    assert_int_equal(key[31], 0x1f);
    /* readable by the group */
    assert_int_equal(chmod(path, 0640), 0);
    assert_int_equal(robot_key_load(path, key, err, sizeof err), CB_ERR_STATE);
    assert_non_null(strstr(err, "may be read by others"));
    assert_int_equal(chmod(path, 0400), 0);
    assert_int_equal(robot_key_load(path, key, err, sizeof err), CB_OK);
    /* a symbolic link to a good key is refused (not followed) */
    char link[128];
    snprintf(link, sizeof link, "%s/link.key", dir);
    assert_int_equal(symlink(path, link), 0);
    assert_int_equal(robot_key_load(link, key, err, sizeof err), CB_ERR_IO);
    assert_non_null(strstr(err, "symbolic link"));
    /* a FIFO: refused at once, not a blocked start */
    char fifo[128];
    snprintf(fifo, sizeof fifo, "%s/fifo.key", dir);
    assert_int_equal(mkfifo(fifo, 0600), 0);
    signal(SIGALRM, on_alarm);
    alarm(5);
    assert_int_equal(robot_key_load(fifo, key, err, sizeof err), CB_ERR_IO);
    alarm(0);
    assert_non_null(strstr(err, "not a regular file"));
    /* another user's key (0600, but not ours): live as root (chown), the rule holds for all */
    if (geteuid() == 0) {
        char other[128];
        snprintf(other, sizeof other, "%s/other.key", dir);
        write_key(other, 0600);
        assert_int_equal(chown(other, 65534, 65534), 0);
        assert_int_equal(robot_key_load(other, key, err, sizeof err), CB_ERR_STATE);
        assert_non_null(strstr(err, "owned by uid 65534"));
    }
    /* wrong content */
    assert_int_equal(chmod(path, 0600), 0);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs("abcd\n", f);
    fclose(f);
    assert_int_equal(chmod(path, 0600), 0);
    memset(key, 0x55, sizeof key);
    assert_int_equal(robot_key_load(path, key, err, sizeof err), CB_ERR_RANGE);
    assert_int_equal(key[0], 0); /* nothing half-applied */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_key_file_checks, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
