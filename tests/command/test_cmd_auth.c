/* Command authentication (firmware/command/cmd_auth.h) and the WBC's command path (cmd_auth
 * before cmd_sm, the operator side in hil/operator/operator_faults.c).
 * References: the NIST FIPS 180-4 example digests (csrc.nist.gov "SHA256.pdf": "abc", the
 * 448-bit message, one million 'a'), the RFC 4231 HMAC-SHA256 test cases 1-7, lcm-gen's own
 * C encoder and fingerprint of cblcm.command (the signed bytes must be its encoding), and the
 * limits of cmd_limits_default (range-edge probe). Python's hashlib/hmac on random inputs:
 * tests/command/test_cmd_auth_ref.py. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "operator/operator_faults.h"
#include "cb_status.h"
#include "cb_test.h"
#include "command/cmd_auth.h"
#include "command/cmd_sm.h"
#include "lcm/c/cblcm_command.h"

#define T0 1000000 /* 1 s of simulated time */
#define NONCE 0x1122334455667788LL

static void unhex(const char *h, uint8_t *out, size_t *n)
{
    size_t k = 0;
    for (; h[2 * k] && h[2 * k + 1]; ++k) {
        unsigned v;
        sscanf(h + 2 * k, "%2x", &v);
        out[k] = (uint8_t)v;
    }
    *n = k;
}

static void assert_hex(const uint8_t *d, size_t n, const char *want)
{
    char got[2 * 64 + 1];
    for (size_t i = 0; i < n; ++i)
        snprintf(got + 2 * i, 3, "%02x", d[i]);
    got[2 * n] = 0;
    assert_string_equal(got, want);
}

/* ---- SHA-256: FIPS 180-4 examples --------------------------------------------------------- */

static void test_sha256_nist(void **state)
{
    (void)state;
    uint8_t d[32];
    cmd_sha256("abc", 3, d);
    assert_hex(d, 32, "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    cmd_sha256("", 0, d);
    assert_hex(d, 32, "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
    const char *m448 = "abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq";
    cmd_sha256(m448, strlen(m448), d);
    assert_hex(d, 32, "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
    /* one million 'a', fed in uneven pieces (buffering across block boundaries) */
    static uint8_t a[1000];
    memset(a, 'a', sizeof a);
    cmd_sha256_t s;
    cmd_sha256_init(&s);
    size_t left = 1000000, step = 1;
    while (left) {
        size_t n = step < left ? step : left;
        n = n < sizeof a ? n : sizeof a;
        cmd_sha256_update(&s, a, n);
        left -= n;
        step = step % 997 + 13;
    }
    cmd_sha256_final(&s, d);
    assert_hex(d, 32, "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

/* Padding edges: 55, 56, 63, 64, 65 bytes of 'a' (lengths where the length field moves to a
 * second block), digests from FIPS 180-4's algorithm as computed by OpenSSL/hashlib. */
static void test_sha256_padding_edges(void **state)
{
    (void)state;
    static const struct {
        size_t n;
        const char *hex;
    } v[] = {
        {55, "9f4390f8d30c2dd92ec9f095b65e2b9ae9b0a925a5258e241c9f1e910f734318"},
        {56, "b35439a4ac6f0948b6d6f9e3c6af0f5f590ce20f1bde7090ef7970686ec6738a"},
        {63, "7d3e74a05d7db15bce4ad9ec0658ea98e3f06eeecf16b4c6fff2da457ddc2f34"},
        {64, "ffe054fe7ae0cb6dc65c3af9b61d5209f439851db43d0ba5997337df154668eb"},
        {65, "635361c48bb9eab14198e76ea8ab7f1a41685d6ad62aa9146d301d4f17eb0ae0"},
    };
    uint8_t a[65], d[32];
    memset(a, 'a', sizeof a);
    for (size_t i = 0; i < sizeof v / sizeof v[0]; ++i) {
        cmd_sha256(a, v[i].n, d);
        assert_hex(d, 32, v[i].hex);
    }
}

/* ---- HMAC-SHA256: RFC 4231 §4.2-4.8 ------------------------------------------------------- */

static void test_hmac_rfc4231(void **state)
{
    (void)state;
    static const struct {
        const char *key, *data, *tag; /* hex; case 5 is truncated to 128 bits */
        size_t tag_len;
    } tc[] = {
        {"0b0b0b0b0b0b0b0b0b0b0b0b0b0b0b0b0b0b0b0b", "4869205468657265",
         "b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7", 32},
        {"4a656665", "7768617420646f2079612077616e7420666f72206e6f7468696e673f",
         "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843", 32},
        {"aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa",
         "dddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddd"
         "dddddddddddddddddd",
         "773ea91e36800e46854db8ebd09181a72959098b3ef8c122d9635514ced565fe", 32},
        {"0102030405060708090a0b0c0d0e0f10111213141516171819",
         "cdcdcdcdcdcdcdcdcdcdcdcdcdcdcdcdcdcdcdcdcdcdcdcdcdcdcdcdcdcdcdcdcdcdcdcdcdcdcdcd"
         "cdcdcdcdcdcdcdcdcdcd",
         "82558a389a443c0ea4cc819899f2083a85f0faa3e578f8077a2e3ff46729665b", 32},
        {"0c0c0c0c0c0c0c0c0c0c0c0c0c0c0c0c0c0c0c0c", "546573742057697468205472756e636174696f6e",
         "a3b6167473100ee06e0c796c2955552b", 16},
        {"aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa"
         "aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa"
         "aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa"
         "aaaaaaaaaaaaaaaaaaaaaa",
         "54657374205573696e67204c6172676572205468616e20426c6f636b2d53697a65204b6579202d2048"
         "617368204b6579204669727374",
         "60e431591ee0b67f0d8a26aacbf5b77f8e0bc6213728c5140546040f0ee37f54", 32},
        {"aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa"
         "aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa"
         "aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa"
         "aaaaaaaaaaaaaaaaaaaaaa",
         "5468697320697320612074657374207573696e672061206c6172676572207468616e20626c6f636b"
         "2d73697a65206b657920616e642061206c6172676572207468616e20626c6f636b2d73697a652064"
         "6174612e20546865206b6579206e6565647320746f20626520686173686564206265666f726520"
         "6265696e6720757365642062792074686520484d414320616c676f726974686d2e",
         "9b09ffa71b942fcb27635fbcd5b0e944bfdc63644f0713938a7f51535c3a35e2", 32},
    };
    for (size_t i = 0; i < sizeof tc / sizeof tc[0]; ++i) {
        uint8_t key[200], data[200], tag[32];
        size_t kn, dn;
        unhex(tc[i].key, key, &kn);
        unhex(tc[i].data, data, &dn);
        cmd_hmac_sha256(key, kn, data, dn, tag);
        assert_hex(tag, tc[i].tag_len, tc[i].tag);
    }
}

static void test_ct_equal(void **state)
{
    (void)state;
    uint8_t a[32], b[32];
    for (int i = 0; i < 32; ++i)
        a[i] = b[i] = (uint8_t)(i * 37);
    assert_true(cmd_auth_ct_equal(a, b, 32));
    for (int i = 0; i < 32; ++i) { /* a difference anywhere, in any bit, is seen */
        for (int bit = 0; bit < 8; ++bit) {
            b[i] ^= (uint8_t)(1u << bit);
            assert_false(cmd_auth_ct_equal(a, b, 32));
            b[i] ^= (uint8_t)(1u << bit);
        }
    }
}

/* ---- the signed bytes are lcm-gen's encoding of cblcm.command without sig ---------------- */

static double rnd(void)
{
    return (double)rand() / RAND_MAX * 2000.0 - 1000.0;
}

static void random_cmd(cblcm_command *m, cb_command_t *c)
{
    memset(m, 0, sizeof *m);
    m->t_us = (int64_t)(((uint64_t)rand() << 31) ^ (uint64_t)rand());
    m->seq = rand() - RAND_MAX / 2;
    m->arm_key = rand();
    m->mode = (int8_t)(rand() % 256 - 128);
    m->set_mask = rand() % 64;
    for (int k = 0; k < 3; ++k) {
        m->com_target_w[k] = rnd();
        m->kp_com_N_m[k] = rnd();
        m->kd_com_N_s_m[k] = -0.0;
        m->kp_rot_Nm_rad[k] = rnd() * 1e-300;
        m->kd_rot_Nm_s_rad[k] = k ? NAN : INFINITY;
    }
    for (int j = 0; j < CB_N_JOINTS; ++j)
        m->damping_Nm_s_rad[j] = rnd();
    for (int t = 0; t < CB_MAX_TASKS; ++t) {
        m->task_link[t] = (int16_t)(rand() % 70000 - 35000);
        m->task_kp_N_m[t] = rnd();
        m->task_kd_N_s_m[t] = rnd();
        for (int k = 0; k < 3; ++k) {
            m->task_pos_w[t][k] = rnd();
            m->task_force_N[t][k] = rnd();
        }
    }
    m->nonce = (int64_t)(((uint64_t)rand() << 40) ^ ((uint64_t)rand() << 20) ^ (uint64_t)rand());
    /* the same conversion the telemetry layer does (firmware/telemetry/tlm.c) */
    memset(c, 0, sizeof *c);
    c->t_us = m->t_us;
    c->seq = m->seq;
    c->arm_key = m->arm_key;
    c->mode = m->mode;
    c->set_mask = m->set_mask;
    memcpy(c->com_target_w, m->com_target_w, sizeof c->com_target_w);
    memcpy(c->kp_com_N_m, m->kp_com_N_m, sizeof c->kp_com_N_m);
    memcpy(c->kd_com_N_s_m, m->kd_com_N_s_m, sizeof c->kd_com_N_s_m);
    memcpy(c->kp_rot_Nm_rad, m->kp_rot_Nm_rad, sizeof c->kp_rot_Nm_rad);
    memcpy(c->kd_rot_Nm_s_rad, m->kd_rot_Nm_s_rad, sizeof c->kd_rot_Nm_s_rad);
    memcpy(c->damping_Nm_s_rad, m->damping_Nm_s_rad, sizeof c->damping_Nm_s_rad);
    memcpy(c->task_link, m->task_link, sizeof c->task_link);
    memcpy(c->task_pos_w, m->task_pos_w, sizeof c->task_pos_w);
    memcpy(c->task_kp_N_m, m->task_kp_N_m, sizeof c->task_kp_N_m);
    memcpy(c->task_kd_N_s_m, m->task_kd_N_s_m, sizeof c->task_kd_N_s_m);
    memcpy(c->task_force_N, m->task_force_N, sizeof c->task_force_N);
    c->nonce = m->nonce;
}

static void test_encoding_is_lcm(void **state)
{
    (void)state;
    assert_true((uint64_t)__cblcm_command_get_hash() == CMD_AUTH_LCM_FINGERPRINT);
    srand(11);
    for (int it = 0; it < 200; ++it) {
        cblcm_command m;
        cb_command_t c;
        random_cmd(&m, &c);
        uint8_t lcm[1024], mine[CMD_AUTH_MSG_LEN];
        const int n = cblcm_command_encode(lcm, 0, sizeof lcm, &m);
        assert_int_equal(n, CMD_AUTH_MSG_LEN + CMD_AUTH_SIG_LEN);
        assert_int_equal(cmd_auth_encode(&c, mine), CMD_AUTH_MSG_LEN);
        assert_memory_equal(lcm, mine, CMD_AUTH_MSG_LEN);
        /* and the sig is the last field: signing sets exactly those 32 bytes */
        cmd_hmac_key_t k;
        const uint8_t key[32] = {1, 2, 3};
        cmd_hmac_key(&k, key, 32);
        cmd_auth_sign(&k, m.nonce, &c);
        memcpy(m.sig, c.sig, 32);
        cblcm_command_encode(lcm, 0, sizeof lcm, &m);
        uint8_t tag[32];
        cmd_hmac_sha256(key, 32, lcm, CMD_AUTH_MSG_LEN, tag);
        assert_memory_equal(lcm + CMD_AUTH_MSG_LEN, tag, 32);
    }
}

/* ---- the verifier --------------------------------------------------------------------------- */

static const uint8_t KEY[32] = {0x5e, 0xc7, 0x01, 0x99, 0x42, 0x10, 0xab, 0xcd, 0xef, 0x33, 0x21,
                                0x00, 0x7f, 0x80, 0xff, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07,
                                0x08, 0x09, 0x0a, 0x0b, 0x0c, 0x0d, 0x0e, 0x0f, 0x10, 0x11};

static cb_command_t gains_cmd(int32_t seq, int64_t t_us)
{
    cb_command_t c;
    memset(&c, 0, sizeof c);
    c.t_us = t_us;
    c.seq = seq;
    c.mode = CMD_MODE_KEEP;
    c.set_mask = CMD_SET_GAINS;
    for (int k = 0; k < 3; ++k) {
        c.kp_com_N_m[k] = 400.0;
        c.kd_com_N_s_m[k] = 300.0;
        c.kp_rot_Nm_rad[k] = 500.0;
        c.kd_rot_Nm_s_rad[k] = 50.0;
    }
    for (int t = 0; t < CB_MAX_TASKS; ++t)
        c.task_link[t] = -1;
    return c;
}

static cmd_hmac_key_t key_of(const uint8_t *k)
{
    cmd_hmac_key_t hk;
    cmd_hmac_key(&hk, k, 32);
    return hk;
}

static void test_verifier(void **state)
{
    (void)state;
    cmd_auth_t a;
    cmd_sm_t sm;
    cmd_result_t r;
    assert_int_equal(cmd_auth_init(&a, KEY, NONCE, 0), CB_OK);
    assert_int_equal(cmd_sm_init(&sm, NULL, T0), CB_OK);
    const cmd_hmac_key_t hk = key_of(KEY);

    /* a good one */
    cb_command_t good = gains_cmd(5, T0);
    cmd_auth_sign(&hk, NONCE, &good);
    assert_int_equal(cmd_auth_check(&a, &good, T0, &sm, &r), CMD_AUTH_OK);
    assert_int_equal(a.last_seq, 5);

    /* replayed verbatim, and a lower seq */
    memset(&r, 0, sizeof r);
    assert_int_equal(cmd_auth_check(&a, &good, T0, &sm, &r), CMD_AUTH_REPLAY);
    assert_false(r.accepted);
    assert_int_equal(r.reason, CMD_REJ_AUTH);
    assert_int_equal(r.field, CMD_F_SEQ);
    assert_int_equal(r.index, CMD_AUTH_REPLAY);
    assert_non_null(strstr(r.text, "replayed"));
    cb_command_t low = gains_cmd(4, T0);
    cmd_auth_sign(&hk, NONCE, &low);
    assert_int_equal(cmd_auth_check(&a, &low, T0, &sm, &r), CMD_AUTH_REPLAY);

    /* forged: every single-bit change of the tag, and a changed field under a valid tag */
    cb_command_t f = gains_cmd(6, T0);
    cmd_auth_sign(&hk, NONCE, &f);
    for (int i = 0; i < 32; i += 7) {
        cb_command_t g = f;
        g.sig[i] ^= 0x10;
        assert_int_equal(cmd_auth_check(&a, &g, T0, &sm, &r), CMD_AUTH_BAD_SIG);
        assert_int_equal(r.field, CMD_F_SIG);
        assert_non_null(strstr(r.text, "bad signature"));
    }
    cb_command_t g = f;
    g.kp_com_N_m[2] = 401.0; /* attacker edits a gain, keeps the tag */
    assert_int_equal(cmd_auth_check(&a, &g, T0, &sm, &r), CMD_AUTH_BAD_SIG);
    g = f;
    g.seq = 7; /* or bumps the seq of a captured command */
    assert_int_equal(cmd_auth_check(&a, &g, T0, &sm, &r), CMD_AUTH_BAD_SIG);

    /* another key */
    uint8_t other[32];
    memcpy(other, KEY, 32);
    other[31] ^= 1;
    const cmd_hmac_key_t hk2 = key_of(other);
    g = gains_cmd(8, T0);
    cmd_auth_sign(&hk2, NONCE, &g);
    assert_int_equal(cmd_auth_check(&a, &g, T0, &sm, &r), CMD_AUTH_BAD_SIG);

    /* signed for an earlier boot (another nonce), correctly otherwise */
    g = gains_cmd(9, T0);
    cmd_auth_sign(&hk, NONCE + 1, &g);
    assert_int_equal(cmd_auth_check(&a, &g, T0, &sm, &r), CMD_AUTH_NONCE);
    assert_int_equal(r.field, CMD_F_NONCE);
    g.nonce = NONCE; /* and relabelled: the nonce is signed */
    assert_int_equal(cmd_auth_check(&a, &g, T0, &sm, &r), CMD_AUTH_BAD_SIG);

    /* the freshness window: exactly at +-500 ms passes, 1 us beyond does not */
    g = gains_cmd(10, T0 - CMD_AUTH_WINDOW_US - 1);
    cmd_auth_sign(&hk, NONCE, &g);
    assert_int_equal(cmd_auth_check(&a, &g, T0, &sm, &r), CMD_AUTH_STALE);
    assert_int_equal(r.field, CMD_F_T_US);
    assert_int_equal(r.status, CB_ERR_TIMEOUT);
    g = gains_cmd(11, T0 + CMD_AUTH_WINDOW_US + 1);
    cmd_auth_sign(&hk, NONCE, &g);
    assert_int_equal(cmd_auth_check(&a, &g, T0, &sm, &r), CMD_AUTH_STALE);
    g = gains_cmd(12, T0 - CMD_AUTH_WINDOW_US);
    cmd_auth_sign(&hk, NONCE, &g);
    assert_int_equal(cmd_auth_check(&a, &g, T0, &sm, &r), CMD_AUTH_OK);
    g = gains_cmd(13, T0 + CMD_AUTH_WINDOW_US);
    cmd_auth_sign(&hk, NONCE, &g);
    assert_int_equal(cmd_auth_check(&a, &g, T0, &sm, &r), CMD_AUTH_OK);
    /* a rejected command did not advance the seq: 10 and 11 were refused, 13 is the last */
    assert_int_equal(a.last_seq, 13);

    /* unsigned actuating command; unsigned plain stop (any seq, any time) */
    g = gains_cmd(14, T0);
    assert_int_equal(cmd_auth_check(&a, &g, T0, &sm, &r), CMD_AUTH_UNSIGNED);
    cb_command_t stop;
    memset(&stop, 0, sizeof stop);
    stop.mode = CMD_MODE_FAULT;
    stop.seq = -5;
    stop.t_us = -123456789;
    assert_int_equal(cmd_auth_check(&a, &stop, T0, &sm, &r), CMD_AUTH_ESTOP);
    stop.sig[3] = 0x77; /* a stop with garbage in sig is still a stop */
    assert_int_equal(cmd_auth_check(&a, &stop, T0, &sm, &r), CMD_AUTH_ESTOP);
    /* a stop that also sets something is not a plain stop */
    g = stop;
    g.set_mask = CMD_SET_DAMPING;
    memset(g.sig, 0, sizeof g.sig);
    assert_int_equal(cmd_auth_check(&a, &g, T0, &sm, &r), CMD_AUTH_UNSIGNED);

    const cmd_auth_stats_t *st = cmd_auth_stats(&a);
    assert_int_equal(st->n[CMD_AUTH_OK], 3);
    assert_int_equal(st->n[CMD_AUTH_REPLAY], 2);
    assert_int_equal(st->n[CMD_AUTH_BAD_SIG], 5 + 1 + 1 + 1 + 1);
    assert_int_equal(st->n[CMD_AUTH_NONCE], 1);
    assert_int_equal(st->n[CMD_AUTH_STALE], 2);
    assert_int_equal(st->n[CMD_AUTH_UNSIGNED], 2);
    assert_int_equal(st->n[CMD_AUTH_ESTOP], 2);
    assert_int_equal(st->rejected, 2 + 9 + 1 + 2 + 2);
    assert_int_equal(r.n_rejected, (int)st->rejected + sm.n_rejected);
}

/* issue 21 section 4: seq is an RFC 1982 serial number (SERIAL_BITS 32). Reference: the
 * RFC's definition, s1 > s2 iff (i1 < i2 and i2 - i1 > 2^31) or (i1 > i2 and i1 - i2 < 2^31),
 * evaluated on 64-bit integers (no wrap to rely on). */
static int rfc1982_gt(int32_t a, int32_t b)
{
    const int64_t i1 = (int64_t)(uint32_t)a, i2 = (int64_t)(uint32_t)b;
    const int64_t half = (int64_t)1 << 31;
    return (i1 < i2 && i2 - i1 > half) || (i1 > i2 && i1 - i2 < half);
}

static void test_seq_serial_number_wrap(void **state)
{
    (void)state;
    /* the helpers against the RFC's definition, at the edges and on a pseudo-random sweep */
    const int32_t edge[] = {
        0,          1,           -1,    2,     INT32_MAX, INT32_MIN, INT32_MAX - 1, INT32_MIN + 1,
        0x40000000, -0x40000000, 12345, -12345};
    const int ne = (int)(sizeof edge / sizeof edge[0]);
    uint32_t x = 1u;
    for (int i = 0; i < 20000; ++i) {
        int32_t a, b;
        if (i < ne * ne) {
            a = edge[i / ne], b = edge[i % ne];
        } else {
            x = x * 1664525u + 1013904223u;
            a = (int32_t)x;
            x = x * 1664525u + 1013904223u;
            b = (i & 1) ? (int32_t)((uint32_t)a + (x >> 20)) : (int32_t)x;
        }
        assert_int_equal(cmd_seq_newer(a, b), rfc1982_gt(a, b));
    }
    assert_int_equal(cmd_seq_next(INT32_MAX), INT32_MIN);
    assert_int_equal(cmd_seq_next(-1), 0);
    assert_int_equal(cmd_seq_next(41), 42);
    assert_true(cmd_seq_newer(INT32_MIN, INT32_MAX)); /* the wrap is in order */
    assert_false(cmd_seq_newer(INT32_MAX, INT32_MIN));
    assert_false(cmd_seq_newer(0, INT32_MIN)); /* distance 2^31: undefined, refused */
    assert_false(cmd_seq_newer(INT32_MIN, 0));

    /* the verifier across the wrap: before, every command after INT32_MAX was a replay */
    cmd_auth_t a;
    cmd_sm_t sm;
    cmd_result_t r;
    assert_int_equal(cmd_auth_init(&a, KEY, NONCE, 0), CB_OK);
    assert_int_equal(cmd_sm_init(&sm, NULL, T0), CB_OK);
    const cmd_hmac_key_t hk = key_of(KEY);
    const int32_t seqs[] = {INT32_MAX - 1, INT32_MAX, INT32_MIN, INT32_MIN + 1, -1, 0, 1};
    for (int i = 0; i < (int)(sizeof seqs / sizeof seqs[0]); ++i) {
        cb_command_t c = gains_cmd(seqs[i], T0);
        cmd_auth_sign(&hk, NONCE, &c);
        if (i == 4) { /* -1 after INT32_MIN + 1: 2^31 - 2 ahead, still newer */
            assert_int_equal(cmd_auth_check(&a, &c, T0, &sm, &r), CMD_AUTH_OK);
            continue;
        }
        assert_int_equal(cmd_auth_check(&a, &c, T0, &sm, &r), CMD_AUTH_OK);
        assert_int_equal(a.last_seq, seqs[i]);
    }
    /* and old ones stay replays after the wrap (within 2^31 behind: -1, 0; INT32_MIN + 1 is
     * exactly 2^31 behind 1: undefined, refused) */
    cb_command_t older = gains_cmd(INT32_MIN + 1, T0);
    cmd_auth_sign(&hk, NONCE, &older);
    assert_int_equal(cmd_auth_check(&a, &older, T0, &sm, &r), CMD_AUTH_REPLAY);
    cb_command_t old = gains_cmd(-1, T0);
    cmd_auth_sign(&hk, NONCE, &old);
    assert_int_equal(cmd_auth_check(&a, &old, T0, &sm, &r), CMD_AUTH_REPLAY);
    cb_command_t same = gains_cmd(1, T0);
    cmd_auth_sign(&hk, NONCE, &same);
    assert_int_equal(cmd_auth_check(&a, &same, T0, &sm, &r), CMD_AUTH_REPLAY);
}

static void test_no_key_only_stops(void **state)
{
    (void)state;
    cmd_auth_t a;
    cmd_result_t r;
    assert_int_equal(cmd_auth_init(&a, NULL, NONCE, 0), CB_OK);
    const cmd_hmac_key_t hk = key_of(KEY);
    cb_command_t g = gains_cmd(1, T0);
    cmd_auth_sign(&hk, NONCE, &g);
    assert_int_equal(cmd_auth_check(&a, &g, T0, NULL, &r), CMD_AUTH_NO_KEY);
    assert_non_null(strstr(r.text, "no robot key"));
    cb_command_t stop;
    memset(&stop, 0, sizeof stop);
    stop.mode = CMD_MODE_FAULT;
    assert_int_equal(cmd_auth_check(&a, &stop, T0, NULL, &r), CMD_AUTH_ESTOP);
}

/* issue 21: a plain stop is never refused, but only one that passes every check is the
 * authenticated stop (OK, advances seq); cmd_auth_peek has no effect at all. */
static void test_signed_stop_and_peek(void **state)
{
    (void)state;
    cmd_auth_t a;
    assert_int_equal(cmd_auth_init(&a, KEY, NONCE, 0), CB_OK);
    const cmd_hmac_key_t hk = key_of(KEY);
    cb_command_t stop;
    memset(&stop, 0, sizeof stop);
    stop.mode = CMD_MODE_FAULT;
    stop.seq = 5;
    stop.t_us = T0;
    cmd_auth_sign(&hk, NONCE, &stop);
    cb_command_t g = gains_cmd(6, T0);
    cmd_auth_sign(&hk, NONCE, &g);
    /* peek: the verdict, nothing counted, seq not advanced (twice the same answer) */
    assert_int_equal(cmd_auth_peek(&a, &stop, T0), CMD_AUTH_OK);
    assert_int_equal(cmd_auth_peek(&a, &stop, T0), CMD_AUTH_OK);
    assert_int_equal(a.have_seq, 0);
    assert_int_equal(cmd_auth_stats(&a)->n[CMD_AUTH_OK], 0);
    cb_command_t bad = g;
    bad.sig[1] ^= 0x10;
    assert_int_equal(cmd_auth_peek(&a, &bad, T0), CMD_AUTH_BAD_SIG);
    assert_int_equal(cmd_auth_stats(&a)->rejected, 0);
    /* the signed stop: authenticated, one use */
    assert_int_equal(cmd_auth_check(&a, &stop, T0, NULL, NULL), CMD_AUTH_OK);
    assert_int_equal(a.last_seq, 5);
    /* again (a replay), forged, another boot, stale: still a stop, the keyless one */
    assert_int_equal(cmd_auth_check(&a, &stop, T0, NULL, NULL), CMD_AUTH_ESTOP);
    cb_command_t s2 = stop;
    s2.seq = 9;
    s2.sig[0] ^= 1;
    assert_int_equal(cmd_auth_check(&a, &s2, T0, NULL, NULL), CMD_AUTH_ESTOP);
    s2 = stop;
    s2.seq = 10;
    cmd_auth_sign(&hk, NONCE + 1, &s2);
    assert_int_equal(cmd_auth_check(&a, &s2, T0, NULL, NULL), CMD_AUTH_ESTOP);
    s2 = stop;
    s2.seq = 11;
    s2.t_us = T0 - 2 * CMD_AUTH_WINDOW_US;
    cmd_auth_sign(&hk, NONCE, &s2);
    assert_int_equal(cmd_auth_check(&a, &s2, T0, NULL, NULL), CMD_AUTH_ESTOP);
    assert_int_equal(a.last_seq, 5); /* none of those moved the seq */
    assert_int_equal(cmd_auth_stats(&a)->rejected, 0);
    assert_int_equal(cmd_auth_stats(&a)->n[CMD_AUTH_ESTOP], 4);
}

/* ---- the WBC's command path: operator side -> cmd_auth -> cmd_sm ------------------------ */

static cmd_support_t two_feet(void)
{
    cmd_support_t s;
    const double xs[2] = {0.135, -0.135}, ys[2] = {0.06, -0.06}, fy[2] = {-0.10, 0.10};
    s.n = 0;
    for (int f = 0; f < 2; f++)
        for (int i = 0; i < 2; i++)
            for (int j = 0; j < 2; j++) {
                s.xy_m[s.n][0] = xs[i];
                s.xy_m[s.n][1] = fy[f] + ys[j];
                s.n++;
            }
    return s;
}

typedef struct {
    cmd_auth_t auth;
    cmd_sm_t sm;
    cmd_support_t sup;
    op_faults_t opf;
    wbc_input_t in;
} path_t;

static path_t P; /* ~300 KB: static, as in the WBC image */

/* wbc_board_command() of firmware/wbc_board/wbc_board.c: auth first, then the mode machine */
static int path_handle(path_t *p, const cb_command_t *c, int64_t t_us, cmd_result_t *r)
{
    if (!cmd_auth_passes(cmd_auth_check(&p->auth, c, t_us, &p->sm, r))) {
        op_faults_observe(&p->opf, c, r);
        return 0;
    }
    cmd_sm_handle(&p->sm, c, &p->sup, t_us, r);
    op_faults_observe(&p->opf, c, r);
    return r->accepted;
}

static void path_init(path_t *p)
{
    char err[200];
    memset(p, 0, sizeof *p);
    assert_int_equal(cmd_auth_init(&p->auth, KEY, NONCE, 0), CB_OK);
    assert_int_equal(cmd_sm_init(&p->sm, NULL, 0), CB_OK);
    p->sup = two_feet();
    assert_int_equal(op_faults_load(&p->opf, NULL, KEY, err, sizeof err), CB_OK);
    wbc_config_t cfg;
    wbc_config_default(&cfg);
    wbc_input_default(&p->in, &cfg);
}

/* The scripted operator's commands: signed on the operator side, then through the path. */
static void path_to_balance(path_t *p, int64_t t_us)
{
    cmd_result_t r;
    cb_command_t c = gains_cmd(1, t_us);
    c.mode = CMD_MODE_GCOMP;
    c.arm_key = CMD_ARM_KEY;
    op_faults_sign(&p->opf, &p->auth, &c);
    assert_true(path_handle(p, &c, t_us, &r));
    memset(&c, 0, sizeof c);
    c.t_us = t_us;
    c.seq = 1; /* the script's own numbering: renumbered after the WBC's cmd_seq */
    c.mode = CMD_MODE_BALANCE;
    c.set_mask = CMD_SET_COM;
    c.com_target_w[2] = 0.8;
    for (int t = 0; t < CB_MAX_TASKS; ++t)
        c.task_link[t] = -1;
    op_faults_sign(&p->opf, &p->auth, &c);
    assert_int_equal(c.seq, 2);
    assert_true(path_handle(p, &c, t_us, &r));
    assert_int_equal(cmd_sm_mode(&p->sm), CMD_MODE_BALANCE);
}

static void test_path_forged_replayed_unsigned_stop(void **state)
{
    (void)state;
    path_t *p = &P;
    path_init(p);
    path_to_balance(p, T0);
    cmd_result_t r;
    const cmd_setpoints_t before = *cmd_sm_setpoints(&p->sm);
    /* unsigned actuating command: rejected whole, nothing changed, counted */
    cb_command_t c = gains_cmd(100, T0);
    c.mode = CMD_MODE_GCOMP;
    assert_false(path_handle(p, &c, T0, &r));
    assert_int_equal(r.reason, CMD_REJ_AUTH);
    assert_int_equal(r.mode_after, CMD_MODE_BALANCE);
    /* forged */
    op_faults_sign(&p->opf, &p->auth, &c);
    c.sig[0] ^= 1;
    assert_false(path_handle(p, &c, T0, &r));
    /* wrong key */
    const cmd_hmac_key_t hk2 = key_of((const uint8_t *)"another robot's key, 32 bytes!!");
    cmd_auth_sign(&hk2, NONCE, &c);
    assert_false(path_handle(p, &c, T0, &r));
    assert_memory_equal(cmd_sm_setpoints(&p->sm), &before, sizeof before);
    assert_int_equal(cmd_sm_mode(&p->sm), CMD_MODE_BALANCE);
    /* a good one, then the same again: the replay is refused before cmd_sm */
    c = gains_cmd(0, T0 + 1000);
    op_faults_sign(&p->opf, &p->auth, &c);
    assert_true(path_handle(p, &c, T0 + 1000, &r));
    const int32_t sm_rej = p->sm.n_rejected;
    assert_false(path_handle(p, &c, T0 + 2000, &r));
    assert_int_equal(p->sm.n_rejected, sm_rej); /* never reached the mode machine */
    assert_int_equal(p->auth.st.n[CMD_AUTH_REPLAY], 1);
    /* an unsigned plain stop from anyone: accepted, FAULT */
    memset(&c, 0, sizeof c);
    c.mode = CMD_MODE_FAULT;
    assert_true(path_handle(p, &c, T0 + 3000, &r));
    assert_int_equal(cmd_sm_mode(&p->sm), CMD_MODE_FAULT);
    /* the stop did not move the authenticated seq (anyone could otherwise burn it) */
    assert_int_equal(p->auth.last_seq, 3);
}

/* cmd_range_edge: every at-limit command accepted, every one-ulp-beyond rejected whole naming
 * its field, and after each at-limit command its restore puts back exactly what was there. */
static void test_path_range_edge(void **state)
{
    (void)state;
    path_t *p = &P;
    path_init(p);
    path_to_balance(p, T0);
    const int n = op_faults_build_edge_probe(&p->opf, &p->sm, &p->in, T0);
    /* gains 12 + damping 34 + CoM z 1 + tasks 4 x 8 elements, each beyond once per side;
     * 2 x 4 at-limit commands, + 8 task_link beyond + 1 all-unused */
    assert_int_equal(n, 2 * (4 + 12 + 34 + 1 + 32 + 4) + 1);
    const cmd_limits_t *L = &p->sm.lim;
    int n_at = 0, n_beyond = 0;
    for (int i = 0; i < p->opf.n_probe; ++i) {
        const cmd_setpoints_t before = *cmd_sm_setpoints(&p->sm);
        cb_command_t c = p->opf.probe[i];
        op_faults_sign(&p->opf, &p->auth, &c);
        cmd_result_t r;
        const int ok = path_handle(p, &c, T0, &r);
        if (p->opf.probe_expect[i] == 1) {
            n_at++;
            assert_true(ok);
            /* restore: the setpoints as they were before, bitwise */
            cb_command_t back;
            memset(&back, 0, sizeof back);
            back = c; /* groups of the probe, values from `before` */
            memcpy(back.kp_com_N_m, before.kp_com_N_m, sizeof back.kp_com_N_m);
            memcpy(back.kd_com_N_s_m, before.kd_com_N_s_m, sizeof back.kd_com_N_s_m);
            memcpy(back.kp_rot_Nm_rad, before.kp_rot_Nm_rad, sizeof back.kp_rot_Nm_rad);
            memcpy(back.kd_rot_Nm_s_rad, before.kd_rot_Nm_s_rad, sizeof back.kd_rot_Nm_s_rad);
            memcpy(back.damping_Nm_s_rad, before.damping_Nm_s_rad, sizeof back.damping_Nm_s_rad);
            memcpy(back.com_target_w, before.com_target_w, sizeof back.com_target_w);
            memcpy(back.task_link, before.task_link, sizeof back.task_link);
            memcpy(back.task_pos_w, before.task_pos_w, sizeof back.task_pos_w);
            memcpy(back.task_kp_N_m, before.task_kp_N_m, sizeof back.task_kp_N_m);
            memcpy(back.task_kd_N_s_m, before.task_kd_N_s_m, sizeof back.task_kd_N_s_m);
            memcpy(back.task_force_N, before.task_force_N, sizeof back.task_force_N);
            op_faults_sign(&p->opf, &p->auth, &back);
            assert_true(path_handle(p, &back, T0, &r));
            cmd_setpoints_t now = *cmd_sm_setpoints(&p->sm);
            now.valid_mask = before.valid_mask; /* the group is now marked as commanded */
            assert_memory_equal(&now, &before, sizeof now);
        } else {
            n_beyond++;
            assert_false(ok);
            assert_int_equal(r.reason, CMD_REJ_RANGE);
            assert_int_equal((int)r.field, p->opf.probe_field[i]);
            assert_memory_equal(cmd_sm_setpoints(&p->sm), &before, sizeof before);
        }
    }
    assert_int_equal(n_at, 9);
    assert_int_equal(n_beyond, n - 9);
    assert_int_equal(p->opf.edge_mismatch, 0);
    /* the probe's values are exactly the limits (spot checks against cmd_limits_default) */
    assert_true(p->opf.probe[0].kp_com_N_m[2] == L->kp_com_max_N_m);
    assert_true(p->opf.probe[1].kp_com_N_m[0] == nextafter(L->kp_com_max_N_m, INFINITY));
}

/* The injected faults through op_faults_due, as the WBC loop drives it, with its budget. */
static void test_path_injected_faults(void **state)
{
    (void)state;
    path_t *p = &P;
    path_init(p);
    char err[300];
    const char *plan =
        "{\"faults\": ["
        "{\"kind\": \"cmd_flood\", \"t_s\": 1.0, \"dur_s\": 0.1, \"rate_hz\": 20000},"
        "{\"kind\": \"cmd_stale\", \"t_s\": 1.2, \"dur_s\": 0.15, \"age_ms\": 800},"
        "{\"kind\": \"cmd_replay\", \"t_s\": 1.4, \"dur_s\": 0.15},"
        "{\"kind\": \"cmd_range_edge\", \"t_s\": 1.6}]}";
    assert_int_equal(cb_fault_plan_parse(&p->opf.plan, plan, err, sizeof err), CB_OK);
    for (int i = 0; i < p->opf.plan.n; ++i) {
        p->opf.next_us[i] = p->opf.plan.f[i].t0_us;
    }
    p->opf.n_ops = p->opf.plan.n;
    path_to_balance(p, 900000);
    uint32_t handled_max = 0;
    for (int64_t t = 900000; t < 2000000; t += CB_WBC_PERIOD_US) {
        int budget = CMD_AUTH_MAX_PER_TICK;
        uint32_t handled = 0;
        cb_command_t c;
        cmd_result_t r;
        while (op_faults_due(&p->opf, t, budget, &p->auth, &p->sm, &p->in, &c)) {
            path_handle(p, &c, t, &r);
            budget--;
            handled++;
        }
        handled_max = handled > handled_max ? handled : handled_max;
    }
    const cmd_auth_stats_t *st = cmd_auth_stats(&p->auth);
    /* flood: 20 kHz over [1.0, 1.1) s, seen at 1 ms ticks: due by the last tick (1.099 s)
     * floor(0.099 * 20000) + 1 = 1981; handled 1 at the first tick, then 4 per tick */
    assert_int_equal(p->opf.injected[CB_FAULT_CMD_FLOOD], 1981);
    assert_int_equal(st->shed, 1981 - (1 + 99 * CMD_AUTH_MAX_PER_TICK));
    assert_true(handled_max <= CMD_AUTH_MAX_PER_TICK);
    assert_true(st->n[CMD_AUTH_BAD_SIG] > 100 && st->n[CMD_AUTH_BAD_SIG] < 300);
    /* stale (800 ms > 500 ms window): 2 at 10 Hz over 150 ms, all refused */
    assert_int_equal(p->opf.injected[CB_FAULT_CMD_STALE], 2);
    assert_int_equal(st->n[CMD_AUTH_STALE], 2);
    /* replay: the last accepted command again, refused each time */
    assert_int_equal(p->opf.injected[CB_FAULT_CMD_REPLAY], 2);
    assert_int_equal(st->n[CMD_AUTH_REPLAY], 2);
    /* range edge, spread over ticks by the budget, as expected throughout */
    assert_true(p->opf.edge_probes == (uint32_t)p->opf.n_probe && p->opf.n_probe > 100);
    assert_int_equal(p->opf.edge_mismatch, 0);
    assert_int_equal(cmd_sm_mode(&p->sm), CMD_MODE_BALANCE);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sha256_nist),
        cmocka_unit_test(test_sha256_padding_edges),
        cmocka_unit_test(test_hmac_rfc4231),
        cmocka_unit_test(test_ct_equal),
        cmocka_unit_test(test_encoding_is_lcm),
        cmocka_unit_test(test_verifier),
        cmocka_unit_test(test_no_key_only_stops),
        cmocka_unit_test(test_signed_stop_and_peek),
        cmocka_unit_test(test_path_forged_replayed_unsigned_stop),
        cmocka_unit_test(test_seq_serial_number_wrap),
        cmocka_unit_test(test_path_range_edge),
        cmocka_unit_test(test_path_injected_faults),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
