/* Line-oriented driver of firmware/command/cmd_auth for tests/command/test_cmd_auth_ref.py,
 * which checks it against Python's hashlib/hmac and python-lcm. One request per stdin line,
 * one hex answer per line:
 *   sha HEX                    -> SHA-256(HEX)
 *   hmac KEYHEX HEX            -> HMAC-SHA256(KEYHEX, HEX)
 *   sign KEYHEX NONCE LCMHEX   -> sig of the decoded cblcm.command (as the WBC converts it)
 *   check KEYHEX NONCE NOW_US LCMHEX -> cmd_auth_verdict_name of a fresh verifier
 * ("-" stands for empty hex). */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "command/cmd_auth.h"
#include "lcm/c/cblcm_command.h"
#include "telemetry/tlm.h"

static uint8_t s_a[1 << 16], s_b[1 << 16];
static char s_line[1 << 18];

static size_t unhex(const char *h, uint8_t *out)
{
    size_t n = 0;
    if (strcmp(h, "-") == 0)
        return 0;
    while (h[2 * n] && h[2 * n + 1]) {
        unsigned v;
        if (sscanf(h + 2 * n, "%2x", &v) != 1)
            break;
        out[n] = (uint8_t)v;
        n++;
    }
    return n;
}

static void put(const uint8_t *d, size_t n)
{
    for (size_t i = 0; i < n; ++i)
        printf("%02x", d[i]);
    printf("\n");
}

static int decode(const char *hex, cb_command_t *c)
{
    static cblcm_command m;
    size_t n = unhex(hex, s_b);
    if (cblcm_command_decode(s_b, 0, (int)n, &m) < 0)
        return -1;
    tlm_cmd_from_lcm(&m, c);
    return 0;
}

int main(void)
{
    while (fgets(s_line, sizeof s_line, stdin)) {
        char *tok[6] = {0};
        int nt = 0;
        for (char *t = strtok(s_line, " \n"); t && nt < 6; t = strtok(NULL, " \n"))
            tok[nt++] = t;
        uint8_t out[32];
        cb_command_t c;
        if (nt == 2 && !strcmp(tok[0], "sha")) {
            size_t n = unhex(tok[1], s_a);
            cmd_sha256(s_a, n, out);
            put(out, 32);
        } else if (nt == 3 && !strcmp(tok[0], "hmac")) {
            size_t kn = unhex(tok[1], s_a), n = unhex(tok[2], s_b);
            cmd_hmac_sha256(s_a, kn, s_b, n, out);
            put(out, 32);
        } else if (nt == 4 && !strcmp(tok[0], "sign") && decode(tok[3], &c) == 0) {
            cmd_hmac_key_t k;
            cmd_hmac_key(&k, s_a, unhex(tok[1], s_a));
            cmd_auth_sign(&k, strtoll(tok[2], NULL, 10), &c);
            put(c.sig, 32);
        } else if (nt == 5 && !strcmp(tok[0], "check") && decode(tok[4], &c) == 0) {
            static cmd_auth_t a;
            uint8_t key[CMD_AUTH_KEY_LEN];
            int have = unhex(tok[1], key) == CMD_AUTH_KEY_LEN;
            cmd_auth_init(&a, have ? key : NULL, strtoll(tok[2], NULL, 10), 0);
            printf("%s\n", cmd_auth_verdict_name(
                               cmd_auth_check(&a, &c, strtoll(tok[3], NULL, 10), NULL, NULL)));
        } else {
            printf("error\n");
        }
        fflush(stdout);
    }
    return 0;
}
