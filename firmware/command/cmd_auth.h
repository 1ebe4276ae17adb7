/**
 * @file cmd_auth.h
 * @brief Who may command the robot (issue 11): HMAC-SHA256 authentication and replay
 *        protection of operator commands, checked before cmd_sm (pure C: no I/O, no heap,
 *        time as an argument; STYLE.md #1, #2, #5).
 *
 * SHA-256 (FIPS 180-4) and HMAC (RFC 2104) are written here by hand, not taken from a crypto
 * library, because this code runs in the static-allocation, no-OS images too (docs/mcu.md):
 * no heap, no libc beyond memcpy/memset, no OS entropy or file access (the host port reads the
 * key file and draws the nonce: firmware/apps/robot_key.c). Tested against the NIST
 * FIPS 180-4 example vectors, the RFC 4231 HMAC-SHA256 vectors and Python's hashlib/hmac on
 * random inputs (tests/command/).
 *
 * The signed message (docs/lcm.md "Command authentication"): the LCM encoding of the
 * cblcm.command message without its last field `sig`, that is
 *
 *     bytes 0..7      LCM fingerprint of cblcm.command (CMD_AUTH_LCM_FINGERPRINT), big-endian
 *     bytes 8..692    every field of command.lcm in file order, big-endian (int64 t_us, int32
 *                     seq, int32 arm_key, int8 mode, int32 set_mask, the doubles as IEEE 754
 *                     binary64 bit patterns, int16 task_link[4], ..., int64 nonce)
 *     (bytes 693..724 of the wire message are sig itself, not signed)
 *
 *     sig = HMAC-SHA256(key[32], message[0..692])
 *
 * so a sender signs `encode()[:-32]` of a message whose sig is zero. The nonce inside binds the
 * signature to one boot of the WBC.
 *
 * Checks (cmd_auth_check), in order; the first failure rejects the command whole:
 *   0. a plain stop (mode FAULT, set_mask 0) is never refused: one that passes every check
 *      below is an authenticated stop (CMD_AUTH_OK, cmd_sm's FAULT: the operator's own stop);
 *      one that fails any of them (unsigned, forged, replayed, stale: from anyone) passes as
 *      CMD_AUTH_ESTOP, the keyless stop, which the WBC board turns into a protective stop
 *      that holds the robot up (wbc_board.h, docs/faults.md "Stop policy"; no state changes
 *      here);
 *   1. sig all zero -> CMD_AUTH_UNSIGNED;
 *   2. no key loaded -> CMD_AUTH_NO_KEY (the robot stays stoppable, nothing else);
 *   3. HMAC mismatch (forged, altered, or another key) -> CMD_AUTH_BAD_SIG, compared in
 *      constant time (cmd_auth_ct_equal);
 *   4. nonce != this boot's -> CMD_AUTH_NONCE (a command recorded in an earlier boot);
 *   5. seq not newer than the last authenticated seq -> CMD_AUTH_REPLAY ("newer" in serial-number
 *      arithmetic, RFC 1982: the 32-bit seq wraps, cmd_seq_newer in cmd_sm.h);
 *   6. |t_us - now| > window_us (CMD_AUTH_WINDOW_US = 500 ms) -> CMD_AUTH_STALE.
 * A command that passes advances the last seq whatever cmd_sm then decides: each signed
 * message is good for one use only.
 */
#ifndef CMD_AUTH_H
#define CMD_AUTH_H

#include <stddef.h>
#include <stdint.h>

#include "command/cmd_sm.h"

#define CMD_AUTH_KEY_LEN 32 /**< robot key, bytes (64 hex digits in the key file) */
#define CMD_AUTH_SIG_LEN 32 /**< HMAC-SHA256 tag */
/** Length of the signed message: the cblcm.command encoding without sig (8 + 685 bytes). */
#define CMD_AUTH_MSG_LEN 693
/** LCM fingerprint of cblcm.command (lcm-gen's __cblcm_command_get_hash(); tests check it). */
#define CMD_AUTH_LCM_FINGERPRINT 0xde5aa80d1e19b6b6ULL
/** Default freshness window: |t_us - WBC time| <= 500 ms of simulated time. Wide enough for a
 *  CLI that stamps the newest CB_WBC t_us it has seen on a loaded machine (the HIL runs at
 *  ~1-2x real time; on a shared 2-core host the LCM hub was seen delivering CB_WBC 250-500 ms
 *  late), narrow enough that a command held back and released later is refused. Replays are
 *  stopped by seq and nonce, not by this window. */
#define CMD_AUTH_WINDOW_US 500000
/** Authenticated commands handled per WBC tick from the network (and injected operator
 *  faults); the rest of a tick's backlog is shed and counted, an authenticated one shed gets a
 *  CMD_REJ_SHED ack (the tick's first plain stop is never shed). A message that fails its MAC
 *  does not use this budget (issue 21: junk must not starve the operator) but the one below. */
#define CMD_AUTH_MAX_PER_TICK 4
/** Signature checks (HMACs) per WBC tick from the network, whatever their outcome: the CPU
 *  bound of a flood (about 16 x 5 us); beyond it a tick's backlog is dropped unread and
 *  counted as shed. 16 per ms is ~90 Mbit/s of 725-byte commands. */
#define CMD_AUTH_MAX_VERIFY_PER_TICK 16

/* ---- SHA-256 (FIPS 180-4) and HMAC-SHA256 (RFC 2104) -------------------------------------- */

typedef struct {
    uint32_t h[8];
    uint64_t n_bytes; /**< message bytes absorbed */
    uint8_t buf[64];
    uint32_t n_buf;
} cmd_sha256_t;

void cmd_sha256_init(cmd_sha256_t *s);
void cmd_sha256_update(cmd_sha256_t *s, const void *data, size_t len);
void cmd_sha256_final(cmd_sha256_t *s, uint8_t digest[32]);
/** One-shot SHA-256. */
void cmd_sha256(const void *data, size_t len, uint8_t digest[32]);

/** HMAC key schedule: the SHA-256 states after the ipad and opad blocks (RFC 2104), so each
 *  tag costs two compressions less. */
typedef struct {
    cmd_sha256_t inner, outer;
} cmd_hmac_key_t;

/** Prepare a key of any length (longer than 64 bytes: hashed first, RFC 2104). */
void cmd_hmac_key(cmd_hmac_key_t *k, const uint8_t *key, size_t key_len);
/** Tag of msg under a prepared key. */
void cmd_hmac_sha256_k(const cmd_hmac_key_t *k, const void *msg, size_t len, uint8_t tag[32]);
/** One-shot HMAC-SHA256. */
void cmd_hmac_sha256(const uint8_t *key, size_t key_len, const void *msg, size_t len,
                     uint8_t tag[32]);
/** 1 if a[0..n) == b[0..n); time independent of the contents (no early exit). */
int cmd_auth_ct_equal(const uint8_t *a, const uint8_t *b, size_t n);

/* ---- commands ----------------------------------------------------------------------------- */

/** The signed message of a command (layout above). Returns CMD_AUTH_MSG_LEN. */
int cmd_auth_encode(const cb_command_t *c, uint8_t out[CMD_AUTH_MSG_LEN]);
/** 1 for a plain stop (mode FAULT, nothing set): accepted from anyone, unsigned (then as the
 *  keyless protective stop, CMD_AUTH_ESTOP). */
int cmd_auth_is_plain_stop(const cb_command_t *c);
/** Sender side: c->nonce = nonce, c->sig = tag of the rest. */
void cmd_auth_sign(const cmd_hmac_key_t *k, int64_t nonce, cb_command_t *c);

typedef enum {
    CMD_AUTH_OK = 0,   /**< authenticated and fresh */
    CMD_AUTH_ESTOP,    /**< a plain stop not authenticated: the keyless (protective) stop */
    CMD_AUTH_UNSIGNED, /**< sig all zero on a command that needs one */
    CMD_AUTH_NO_KEY,   /**< the WBC has no key: only a plain stop is accepted */
    CMD_AUTH_BAD_SIG,  /**< tag mismatch: forged, altered or signed with another key */
    CMD_AUTH_NONCE,    /**< signed for another boot of the WBC */
    CMD_AUTH_REPLAY,   /**< seq not newer than the last authenticated one */
    CMD_AUTH_STALE,    /**< t_us outside the freshness window */
    CMD_AUTH_VERDICT_COUNT
} cmd_auth_verdict_t;

/** Counters (cmd_auth_stats(); the WBC prints them at exit and writes them to timing.json). */
typedef struct {
    uint32_t n[CMD_AUTH_VERDICT_COUNT]; /**< per verdict */
    uint32_t rejected;                  /**< sum of the rejecting verdicts */
    uint32_t shed;                      /**< beyond CMD_AUTH_MAX_PER_TICK in a tick (caller) */
} cmd_auth_stats_t;

/** Verifier (caller-owned, one per WBC boot). */
typedef struct {
    cmd_hmac_key_t key;
    int have_key;
    int64_t nonce; /**< this boot's nonce (published on CB_WBC) */
    int64_t window_us;
    int have_seq;
    int32_t last_seq; /**< last authenticated seq (published on CB_WBC as cmd_seq) */
    cmd_auth_stats_t st;
} cmd_auth_t;

/** key NULL: no key (only plain stops pass). window_us <= 0: CMD_AUTH_WINDOW_US. The key
 *  bytes are not kept, only their HMAC schedule. CB_ERR_ARG on NULL self. */
int cmd_auth_init(cmd_auth_t *self, const uint8_t key[CMD_AUTH_KEY_LEN], int64_t nonce,
                  int64_t window_us);

/** Check one command at WBC time now_us (order and rules above). On a rejection *rej is filled
 *  as cmd_sm would fill it for the caller's CB_CMD_ACK: accepted 0, reason CMD_REJ_AUTH,
 *  index = the verdict, field (CMD_F_SIG, CMD_F_NONCE, CMD_F_SEQ, CMD_F_T_US), text
 *  "rejected: auth: ...", mode before = after = sm's mode, n_accepted = sm's, n_rejected =
 *  sm's + this verifier's. On CMD_AUTH_OK / CMD_AUTH_ESTOP *rej is untouched and the caller
 *  passes the command on to cmd_sm_handle. sm, rej may be NULL. O(message length). */
cmd_auth_verdict_t cmd_auth_check(cmd_auth_t *self, const cb_command_t *c, int64_t now_us,
                                  const cmd_sm_t *sm, cmd_result_t *rej);

/** The verdict cmd_auth_check would give, with no effect at all (no seq advanced, nothing
 *  counted): for a caller that must tell an authenticated command it sheds (CMD_REJ_SHED ack)
 *  from junk. Same cost as a check (one HMAC). */
cmd_auth_verdict_t cmd_auth_peek(const cmd_auth_t *self, const cb_command_t *c, int64_t now_us);

/** 1 if the verdict lets the command through to cmd_sm. */
static inline int cmd_auth_passes(cmd_auth_verdict_t v)
{
    return v == CMD_AUTH_OK || v == CMD_AUTH_ESTOP;
}

/** Hook for the fault reporter (CB_FAULT, "respond"): the counters so far. */
const cmd_auth_stats_t *cmd_auth_stats(const cmd_auth_t *self);

/** "CMD_AUTH_BAD_SIG" etc.; never NULL. */
const char *cmd_auth_verdict_name(int v);
/** Human text ("bad signature"); never NULL. */
const char *cmd_auth_verdict_text(int v);

#endif /* CMD_AUTH_H */
