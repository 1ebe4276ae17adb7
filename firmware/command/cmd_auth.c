/**
 * @file cmd_auth.c
 * @brief Command authentication (see cmd_auth.h). SHA-256 per FIPS 180-4 §4.1.2, §4.2.2,
 *        §5.1.1, §6.2; HMAC per RFC 2104 §2. Hand-written for the no-OS, static-allocation
 *        images (no crypto library there); no heap, no I/O, no table larger than K[64].
 */
#include "cmd_auth.h"

#include <string.h>

#include "cb_status.h"

/* ---- SHA-256 ----------------------------------------------------------------------------- */

/* FIPS 180-4 §4.2.2: first 32 bits of the fractional parts of the cube roots of the first 64
 * primes. */
static const uint32_t K[64] = {
    0x428a2f98u, 0x71374491u, 0xb5c0fbcfu, 0xe9b5dba5u, 0x3956c25bu, 0x59f111f1u, 0x923f82a4u,
    0xab1c5ed5u, 0xd807aa98u, 0x12835b01u, 0x243185beu, 0x550c7dc3u, 0x72be5d74u, 0x80deb1feu,
    0x9bdc06a7u, 0xc19bf174u, 0xe49b69c1u, 0xefbe4786u, 0x0fc19dc6u, 0x240ca1ccu, 0x2de92c6fu,
    0x4a7484aau, 0x5cb0a9dcu, 0x76f988dau, 0x983e5152u, 0xa831c66du, 0xb00327c8u, 0xbf597fc7u,
    0xc6e00bf3u, 0xd5a79147u, 0x06ca6351u, 0x14292967u, 0x27b70a85u, 0x2e1b2138u, 0x4d2c6dfcu,
    0x53380d13u, 0x650a7354u, 0x766a0abbu, 0x81c2c92eu, 0x92722c85u, 0xa2bfe8a1u, 0xa81a664bu,
    0xc24b8b70u, 0xc76c51a3u, 0xd192e819u, 0xd6990624u, 0xf40e3585u, 0x106aa070u, 0x19a4c116u,
    0x1e376c08u, 0x2748774cu, 0x34b0bcb5u, 0x391c0cb3u, 0x4ed8aa4au, 0x5b9cca4fu, 0x682e6ff3u,
    0x748f82eeu, 0x78a5636fu, 0x84c87814u, 0x8cc70208u, 0x90befffau, 0xa4506cebu, 0xbef9a3f7u,
    0xc67178f2u};

static uint32_t rotr(uint32_t x, unsigned n)
{
    return (x >> n) | (x << (32u - n));
}

/* §6.2.2: one 512-bit block. The 64-word schedule W is the only sizeable local (256 B). */
static void compress(uint32_t h[8], const uint8_t blk[64])
{
    uint32_t w[64];
    for (int t = 0; t < 16; ++t) {
        w[t] = (uint32_t)blk[4 * t] << 24 | (uint32_t)blk[4 * t + 1] << 16 |
               (uint32_t)blk[4 * t + 2] << 8 | (uint32_t)blk[4 * t + 3];
    }
    for (int t = 16; t < 64; ++t) {
        const uint32_t s0 = rotr(w[t - 15], 7) ^ rotr(w[t - 15], 18) ^ (w[t - 15] >> 3); /* σ0 */
        const uint32_t s1 = rotr(w[t - 2], 17) ^ rotr(w[t - 2], 19) ^ (w[t - 2] >> 10);  /* σ1 */
        w[t] = s1 + w[t - 7] + s0 + w[t - 16];
    }
    uint32_t a = h[0], b = h[1], c = h[2], d = h[3], e = h[4], f = h[5], g = h[6], hh = h[7];
    for (int t = 0; t < 64; ++t) {
        const uint32_t S1 = rotr(e, 6) ^ rotr(e, 11) ^ rotr(e, 25); /* Σ1 */
        const uint32_t ch = (e & f) ^ (~e & g);                     /* Ch */
        const uint32_t t1 = hh + S1 + ch + K[t] + w[t];
        const uint32_t S0 = rotr(a, 2) ^ rotr(a, 13) ^ rotr(a, 22); /* Σ0 */
        const uint32_t maj = (a & b) ^ (a & c) ^ (b & c);           /* Maj */
        const uint32_t t2 = S0 + maj;
        hh = g;
        g = f;
        f = e;
        e = d + t1;
        d = c;
        c = b;
        b = a;
        a = t1 + t2;
    }
    h[0] += a;
    h[1] += b;
    h[2] += c;
    h[3] += d;
    h[4] += e;
    h[5] += f;
    h[6] += g;
    h[7] += hh;
}

void cmd_sha256_init(cmd_sha256_t *s)
{
    /* §5.3.3: first 32 bits of the fractional parts of the square roots of the first 8 primes */
    static const uint32_t h0[8] = {0x6a09e667u, 0xbb67ae85u, 0x3c6ef372u, 0xa54ff53au,
                                   0x510e527fu, 0x9b05688cu, 0x1f83d9abu, 0x5be0cd19u};
    memcpy(s->h, h0, sizeof s->h);
    s->n_bytes = 0;
    s->n_buf = 0;
}

void cmd_sha256_update(cmd_sha256_t *s, const void *data, size_t len)
{
    const uint8_t *p = data;
    s->n_bytes += len;
    while (len > 0) {
        if (s->n_buf == 0 && len >= 64) { /* whole blocks straight from the input */
            compress(s->h, p);
            p += 64;
            len -= 64;
            continue;
        }
        size_t take = 64u - s->n_buf;
        take = take < len ? take : len;
        memcpy(s->buf + s->n_buf, p, take);
        s->n_buf += (uint32_t)take;
        p += take;
        len -= take;
        if (s->n_buf == 64) {
            compress(s->h, s->buf);
            s->n_buf = 0;
        }
    }
}

void cmd_sha256_final(cmd_sha256_t *s, uint8_t digest[32])
{
    /* §5.1.1: a 1 bit, zeros to 448 mod 512, the 64-bit big-endian message length in bits */
    const uint64_t bits = s->n_bytes * 8u;
    s->buf[s->n_buf++] = 0x80;
    if (s->n_buf > 56) {
        memset(s->buf + s->n_buf, 0, 64u - s->n_buf);
        compress(s->h, s->buf);
        s->n_buf = 0;
    }
    memset(s->buf + s->n_buf, 0, 56u - s->n_buf);
    for (int i = 0; i < 8; ++i) {
        s->buf[56 + i] = (uint8_t)(bits >> (56 - 8 * i));
    }
    compress(s->h, s->buf);
    for (int i = 0; i < 8; ++i) {
        digest[4 * i] = (uint8_t)(s->h[i] >> 24);
        digest[4 * i + 1] = (uint8_t)(s->h[i] >> 16);
        digest[4 * i + 2] = (uint8_t)(s->h[i] >> 8);
        digest[4 * i + 3] = (uint8_t)s->h[i];
    }
    memset(s->buf, 0, sizeof s->buf); /* no message bytes left behind */
}

void cmd_sha256(const void *data, size_t len, uint8_t digest[32])
{
    cmd_sha256_t s;
    cmd_sha256_init(&s);
    cmd_sha256_update(&s, data, len);
    cmd_sha256_final(&s, digest);
}

/* ---- HMAC (RFC 2104) --------------------------------------------------------------------- */

void cmd_hmac_key(cmd_hmac_key_t *k, const uint8_t *key, size_t key_len)
{
    uint8_t k0[64], pad[64];
    memset(k0, 0, sizeof k0);
    if (key_len > 64) {
        cmd_sha256(key, key_len, k0); /* K0 = H(K) padded with zeros */
    } else if (key_len > 0) {
        memcpy(k0, key, key_len);
    }
    for (int i = 0; i < 64; ++i) {
        pad[i] = (uint8_t)(k0[i] ^ 0x36u); /* ipad */
    }
    cmd_sha256_init(&k->inner);
    cmd_sha256_update(&k->inner, pad, 64);
    for (int i = 0; i < 64; ++i) {
        pad[i] = (uint8_t)(k0[i] ^ 0x5cu); /* opad */
    }
    cmd_sha256_init(&k->outer);
    cmd_sha256_update(&k->outer, pad, 64);
    memset(k0, 0, sizeof k0);
    memset(pad, 0, sizeof pad);
}

void cmd_hmac_sha256_k(const cmd_hmac_key_t *k, const void *msg, size_t len, uint8_t tag[32])
{
    uint8_t ih[32];
    cmd_sha256_t s = k->inner; /* H((K0 ^ ipad) || text) */
    cmd_sha256_update(&s, msg, len);
    cmd_sha256_final(&s, ih);
    s = k->outer; /* H((K0 ^ opad) || inner hash) */
    cmd_sha256_update(&s, ih, sizeof ih);
    cmd_sha256_final(&s, tag);
}

void cmd_hmac_sha256(const uint8_t *key, size_t key_len, const void *msg, size_t len,
                     uint8_t tag[32])
{
    cmd_hmac_key_t k;
    cmd_hmac_key(&k, key, key_len);
    cmd_hmac_sha256_k(&k, msg, len, tag);
    memset(&k, 0, sizeof k);
}

int cmd_auth_ct_equal(const uint8_t *a, const uint8_t *b, size_t n)
{
    /* accumulate every difference, branch once at the end: the time does not depend on where
     * (or whether) the tags differ */
    volatile uint8_t acc = 0;
    for (size_t i = 0; i < n; ++i) {
        acc |= (uint8_t)(a[i] ^ b[i]);
    }
    return acc == 0;
}

/* ---- the signed message: the LCM encoding of cblcm.command without sig ------------------- */

/* The encoding goes either into a buffer or straight into a SHA-256 state (the verifier and
 * signer: no 693-byte buffer on the stack, the joint image allows 512 B per frame). */
typedef struct {
    uint8_t *p;      /**< buffer, or NULL */
    cmd_sha256_t *s; /**< else: hash state */
    int n;
} wr_t;

static void be(wr_t *w, uint64_t v, int bytes)
{
    uint8_t b[8];
    for (int i = 0; i < bytes; ++i) {
        b[i] = (uint8_t)(v >> (8 * (bytes - 1 - i)));
    }
    if (w->p) {
        memcpy(w->p + w->n, b, (size_t)bytes);
    } else {
        cmd_sha256_update(w->s, b, (size_t)bytes);
    }
    w->n += bytes;
}

static void be_f64(wr_t *w, const double *x, int n)
{
    for (int i = 0; i < n; ++i) {
        uint64_t u;
        memcpy(&u, &x[i], sizeof u); /* LCM sends the IEEE 754 bit pattern */
        be(w, u, 8);
    }
}

static int encode(wr_t *wp, const cb_command_t *c)
{
    wr_t w = *wp;
    be(&w, CMD_AUTH_LCM_FINGERPRINT, 8);
    be(&w, (uint64_t)c->t_us, 8);
    be(&w, (uint32_t)c->seq, 4);
    be(&w, (uint32_t)c->arm_key, 4);
    be(&w, (uint8_t)c->mode, 1);
    be(&w, (uint32_t)c->set_mask, 4);
    be_f64(&w, c->com_target_w, 3);
    be_f64(&w, c->kp_com_N_m, 3);
    be_f64(&w, c->kd_com_N_s_m, 3);
    be_f64(&w, c->kp_rot_Nm_rad, 3);
    be_f64(&w, c->kd_rot_Nm_s_rad, 3);
    be_f64(&w, c->damping_Nm_s_rad, CB_N_JOINTS);
    for (int j = 0; j < CB_MAX_TASKS; ++j) {
        be(&w, (uint16_t)c->task_link[j], 2);
    }
    be_f64(&w, &c->task_pos_w[0][0], 3 * CB_MAX_TASKS);
    be_f64(&w, c->task_kp_N_m, CB_MAX_TASKS);
    be_f64(&w, c->task_kd_N_s_m, CB_MAX_TASKS);
    be_f64(&w, &c->task_force_N[0][0], 3 * CB_MAX_TASKS);
    be(&w, (uint64_t)c->nonce, 8);
    return w.n; /* == CMD_AUTH_MSG_LEN (tests/command checks against lcm-gen) */
}

int cmd_auth_encode(const cb_command_t *c, uint8_t out[CMD_AUTH_MSG_LEN])
{
    wr_t w = {out, NULL, 0};
    return encode(&w, c);
}

/* HMAC-SHA256 of the command's signed message, encoded straight into the inner hash. */
static void tag_of(const cmd_hmac_key_t *k, const cb_command_t *c, uint8_t tag[32])
{
    uint8_t ih[32];
    cmd_sha256_t s = k->inner;
    wr_t w = {NULL, &s, 0};
    encode(&w, c);
    cmd_sha256_final(&s, ih);
    s = k->outer;
    cmd_sha256_update(&s, ih, sizeof ih);
    cmd_sha256_final(&s, tag);
}

int cmd_auth_is_plain_stop(const cb_command_t *c)
{
    return c->mode == CMD_MODE_FAULT && c->set_mask == 0;
}

void cmd_auth_sign(const cmd_hmac_key_t *k, int64_t nonce, cb_command_t *c)
{
    c->nonce = nonce;
    tag_of(k, c, c->sig);
}

/* ---- verifier ---------------------------------------------------------------------------- */

static const char *const verdict_names[CMD_AUTH_VERDICT_COUNT] = {
    "CMD_AUTH_OK",      "CMD_AUTH_ESTOP", "CMD_AUTH_UNSIGNED", "CMD_AUTH_NO_KEY",
    "CMD_AUTH_BAD_SIG", "CMD_AUTH_NONCE", "CMD_AUTH_REPLAY",   "CMD_AUTH_STALE"};
static const char *const verdict_text[CMD_AUTH_VERDICT_COUNT] = {
    "authenticated",
    "plain stop (accepted unsigned)",
    "unsigned (only a plain stop may be)",
    "no robot key loaded (only a plain stop is accepted)",
    "bad signature",
    "signed for another boot (nonce)",
    "replayed (seq not newer)",
    "stale t_us (outside the freshness window)"};
static const cmd_field_t verdict_field[CMD_AUTH_VERDICT_COUNT] = {
    CMD_F_NONE, CMD_F_NONE, CMD_F_SIG, CMD_F_SIG, CMD_F_SIG, CMD_F_NONCE, CMD_F_SEQ, CMD_F_T_US};

const char *cmd_auth_verdict_name(int v)
{
    return (v >= 0 && v < CMD_AUTH_VERDICT_COUNT) ? verdict_names[v] : "CMD_AUTH_UNKNOWN";
}

const char *cmd_auth_verdict_text(int v)
{
    return (v >= 0 && v < CMD_AUTH_VERDICT_COUNT) ? verdict_text[v] : "unknown";
}

int cmd_auth_init(cmd_auth_t *self, const uint8_t key[CMD_AUTH_KEY_LEN], int64_t nonce,
                  int64_t window_us)
{
    if (!self)
        return CB_ERR_ARG;
    memset(self, 0, sizeof *self);
    if (key) {
        cmd_hmac_key(&self->key, key, CMD_AUTH_KEY_LEN);
        self->have_key = 1;
    }
    self->nonce = nonce;
    self->window_us = window_us > 0 ? window_us : CMD_AUTH_WINDOW_US;
    return CB_OK;
}

const cmd_auth_stats_t *cmd_auth_stats(const cmd_auth_t *self)
{
    return &self->st;
}

static cmd_auth_verdict_t verdict(const cmd_auth_t *self, const cb_command_t *c, int64_t now_us)
{
    /* a plain stop is never refused (check 0): one that fails any check below is still a
     * stop, the keyless (protective) one; one that passes them all is an authenticated stop */
    const int stop = cmd_auth_is_plain_stop(c);
#define CMD_AUTH_DENY(v) return stop ? CMD_AUTH_ESTOP : (v)
    uint8_t any = 0;
    for (int i = 0; i < CMD_AUTH_SIG_LEN; ++i)
        any |= c->sig[i];
    if (!any)
        CMD_AUTH_DENY(CMD_AUTH_UNSIGNED);
    if (!self->have_key)
        CMD_AUTH_DENY(CMD_AUTH_NO_KEY);
    uint8_t tag[CMD_AUTH_SIG_LEN];
    tag_of(&self->key, c, tag);
    /* the signature first: nothing about the nonce or seq is told to an unauthenticated sender */
    if (!cmd_auth_ct_equal(tag, c->sig, CMD_AUTH_SIG_LEN))
        CMD_AUTH_DENY(CMD_AUTH_BAD_SIG);
    if (c->nonce != self->nonce)
        CMD_AUTH_DENY(CMD_AUTH_NONCE);
    if (self->have_seq && !cmd_seq_newer(c->seq, self->last_seq)) /* RFC 1982, cmd_sm.h */
        CMD_AUTH_DENY(CMD_AUTH_REPLAY);
    /* |t_us - now| > window, without overflow for any pair of int64 */
    const uint64_t age = c->t_us < now_us ? (uint64_t)now_us - (uint64_t)c->t_us
                                          : (uint64_t)c->t_us - (uint64_t)now_us;
    if (age > (uint64_t)self->window_us)
        CMD_AUTH_DENY(CMD_AUTH_STALE);
#undef CMD_AUTH_DENY
    return CMD_AUTH_OK;
}

cmd_auth_verdict_t cmd_auth_peek(const cmd_auth_t *self, const cb_command_t *c, int64_t now_us)
{
    return (self && c) ? verdict(self, c, now_us) : CMD_AUTH_NO_KEY;
}

static void put(char *buf, int *len, const char *s)
{
    while (*s && *len < CMD_TEXT_LEN - 1)
        buf[(*len)++] = *s++;
    buf[*len] = '\0';
}

cmd_auth_verdict_t cmd_auth_check(cmd_auth_t *self, const cb_command_t *c, int64_t now_us,
                                  const cmd_sm_t *sm, cmd_result_t *rej)
{
    if (!self || !c)
        return CMD_AUTH_NO_KEY;
    const cmd_auth_verdict_t v = verdict(self, c, now_us);
    if (v == CMD_AUTH_OK) { /* good for one use only */
        self->have_seq = 1;
        self->last_seq = c->seq;
    }
    self->st.n[v]++;
    if (cmd_auth_passes(v))
        return v;
    self->st.rejected++;
    if (rej) {
        memset(rej, 0, sizeof *rej);
        rej->accepted = 0;
        rej->status = v == CMD_AUTH_STALE ? CB_ERR_TIMEOUT : CB_ERR_STATE;
        rej->reason = CMD_REJ_AUTH;
        rej->field = verdict_field[v];
        rej->index = (int)v;
        rej->seq = c->seq;
        rej->mode_before = rej->mode_after = sm ? sm->mode : CMD_MODE_IDLE;
        rej->n_accepted = sm ? sm->n_accepted : 0;
        rej->n_rejected = (int32_t)self->st.rejected + (sm ? sm->n_rejected : 0);
        int n = 0;
        put(rej->text, &n, "rejected: auth: ");
        put(rej->text, &n, verdict_text[v]);
    }
    return v;
}
