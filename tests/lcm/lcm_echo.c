/* Test fixture: decode one LCM message of a named type from stdin with the C bindings
 * (Debian lcm-gen 1.3.1), re-encode it and write the bytes to stdout. `--hash TYPE` prints
 * the type's fingerprint in hex, `--size TYPE` its encoded size. Used by
 * tests/lcm/test_lcm_types.py to check C <-> Python (lcm-gen 1.5.3) interoperability. */
#include <inttypes.h>
#include <stdio.h>
#include <string.h>

#include "lcm/c/cblcm_command.h"
#include "lcm/c/cblcm_command_ack.h"
#include "lcm/c/cblcm_fault.h"
#include "lcm/c/cblcm_joint_status.h"
#include "lcm/c/cblcm_push.h"
#include "lcm/c/cblcm_robot_state.h"
#include "lcm/c/cblcm_truth.h"
#include "lcm/c/cblcm_wbc_state.h"

#define MAXBUF 65536
static uint8_t in_buf[MAXBUF], out_buf[MAXBUF];

#define ECHO_FN(T)                                                                                 \
    static int echo_##T(int n, int *out_n)                                                         \
    {                                                                                              \
        static cblcm_##T msg;                                                                      \
        memset(&msg, 0, sizeof msg);                                                               \
        if (cblcm_##T##_decode(in_buf, 0, n, &msg) != n)                                           \
            return -1;                                                                             \
        *out_n = cblcm_##T##_encode(out_buf, 0, MAXBUF, &msg);                                     \
        return *out_n == cblcm_##T##_encoded_size(&msg) ? 0 : -1;                                  \
    }                                                                                              \
    static int64_t hash_##T(void)                                                                  \
    {                                                                                              \
        return __cblcm_##T##_get_hash();                                                           \
    }                                                                                              \
    static int size_##T(void)                                                                      \
    {                                                                                              \
        static cblcm_##T msg;                                                                      \
        return cblcm_##T##_encoded_size(&msg);                                                     \
    }

ECHO_FN(command)
ECHO_FN(command_ack)
ECHO_FN(fault)
ECHO_FN(joint_status)
ECHO_FN(push)
ECHO_FN(robot_state)
ECHO_FN(truth)
ECHO_FN(wbc_state)

typedef struct {
    const char *name;
    int (*echo)(int, int *);
    int64_t (*hash)(void);
    int (*size)(void);
} type_entry_t;

#define ENTRY(T)                                                                                   \
    {                                                                                              \
#T, echo_##T, hash_##T, size_##T                                                           \
    }
static const type_entry_t types[] = {ENTRY(command),      ENTRY(command_ack), ENTRY(fault),
                                     ENTRY(joint_status), ENTRY(push),        ENTRY(robot_state),
                                     ENTRY(truth),        ENTRY(wbc_state)};

int main(int argc, char **argv)
{
    const char *mode = argc == 3 ? argv[1] : "--echo";
    const char *name = argv[argc - 1];
    if (argc < 2 || argc > 3) {
        fprintf(stderr, "usage: %s [--echo|--hash|--size] TYPE < msg > msg\n", argv[0]);
        return 2;
    }
    for (size_t i = 0; i < sizeof types / sizeof types[0]; i++) {
        if (strcmp(types[i].name, name) != 0)
            continue;
        if (strcmp(mode, "--hash") == 0) {
            printf("%016" PRIx64 "\n", (uint64_t)types[i].hash());
            return 0;
        }
        if (strcmp(mode, "--size") == 0) {
            printf("%d\n", types[i].size());
            return 0;
        }
        int n = (int)fread(in_buf, 1, MAXBUF, stdin);
        int out_n = 0;
        if (types[i].echo(n, &out_n) != 0) {
            fprintf(stderr, "decode/encode of %s failed (%d bytes in)\n", name, n);
            return 1;
        }
        fwrite(out_buf, 1, (size_t)out_n, stdout);
        return 0;
    }
    fprintf(stderr, "unknown type %s\n", name);
    return 2;
}
