/* Bare-metal known-answer run of firmware/command/cmd_auth on the Cortex-M7 image's processor
 * (QEMU mps2-an500, semihosting; built and checked by tests/command/test_cmd_auth_ref.py):
 * prints SHA-256 / HMAC-SHA256 tags of fixed inputs and the signature of a fixed command, and
 * the verifier's verdicts on it; the test compares them with Python's hashlib / hmac. No libc
 * beyond memcpy/memset, static data only. */
#include <stdint.h>
#include <string.h>

#include "cm_hostio.h"
#include "command/cmd_auth.h"

static void hex(const char *label, const uint8_t *d, int n)
{
    static const char digits[] = "0123456789abcdef";
    char line[80];
    int k = 0;
    while (*label && k < 20)
        line[k++] = *label++;
    line[k++] = ' ';
    for (int i = 0; i < n; ++i) {
        line[k++] = digits[d[i] >> 4];
        line[k++] = digits[d[i] & 15];
    }
    line[k++] = '\n';
    line[k] = 0;
    cm_io_puts(line);
}

static uint8_t s_msg[1000];
static cb_command_t s_cmd;
static cmd_auth_t s_auth;

int main(void)
{
    uint8_t d[32], key[CMD_AUTH_KEY_LEN];
    cmd_sha256("abc", 3, d);
    hex("sha_abc", d, 32);
    for (int i = 0; i < (int)sizeof s_msg; ++i)
        s_msg[i] = (uint8_t)(i * 7 + 3);
    cmd_sha256(s_msg, sizeof s_msg, d);
    hex("sha_1000", d, 32);
    for (int i = 0; i < CMD_AUTH_KEY_LEN; ++i)
        key[i] = (uint8_t)(0xA0 + i);
    cmd_hmac_sha256(key, sizeof key, s_msg, 333, d);
    hex("hmac_333", d, 32);
    cmd_hmac_sha256(s_msg, 131, s_msg + 200, 50, d); /* key longer than a block */
    hex("hmac_longkey", d, 32);
    /* a command: KEEP + SET_GAINS, t_us 1 s, seq 42, nonce 0x0123456789abcdef */
    memset(&s_cmd, 0, sizeof s_cmd);
    s_cmd.t_us = 1000000;
    s_cmd.seq = 42;
    s_cmd.set_mask = CMD_SET_GAINS;
    for (int k = 0; k < 3; ++k) {
        s_cmd.kp_com_N_m[k] = 400.0;
        s_cmd.kd_com_N_s_m[k] = 300.0 + k;
        s_cmd.kp_rot_Nm_rad[k] = 500.0;
        s_cmd.kd_rot_Nm_s_rad[k] = 50.0;
    }
    for (int t = 0; t < CB_MAX_TASKS; ++t)
        s_cmd.task_link[t] = -1;
    cmd_hmac_key_t hk;
    cmd_hmac_key(&hk, key, sizeof key);
    cmd_auth_sign(&hk, 0x0123456789abcdefLL, &s_cmd);
    hex("cmd_sig", s_cmd.sig, 32);
    cmd_auth_init(&s_auth, key, 0x0123456789abcdefLL, 0);
    const int ok = cmd_auth_check(&s_auth, &s_cmd, 1000000, NULL, NULL) == CMD_AUTH_OK;
    const int replay = cmd_auth_check(&s_auth, &s_cmd, 1000000, NULL, NULL) == CMD_AUTH_REPLAY;
    s_cmd.seq = 43;
    const int forged = cmd_auth_check(&s_auth, &s_cmd, 1000000, NULL, NULL) == CMD_AUTH_BAD_SIG;
    cm_io_puts(ok && replay && forged ? "verdicts ok\n" : "verdicts WRONG\n");
    cm_io_exit(ok && replay && forged ? 0 : 1);
}
