/**
 * @file fuzz_common.h
 * @brief Helpers shared by the libFuzzer harnesses (tests/fuzz/fuzz_*.c): a failed property
 *        aborts (libFuzzer reports it as a crash and saves the input), a byte reader over
 *        the fuzz input, and the checks every received CAN frame must pass whichever backend
 *        delivered it (fuzz_can_vbus.c, fuzz_can_socketcan.c).
 */
#ifndef FUZZ_COMMON_H
#define FUZZ_COMMON_H

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "can/cb_can_frames.h"
#include "can/cb_can_rx.h"

#define FUZZ_CHECK(cond, ...)                                                                      \
    do {                                                                                           \
        if (!(cond)) {                                                                             \
            fprintf(stderr, "fuzz property failed at %s:%d: %s: ", __FILE__, __LINE__, #cond);     \
            fprintf(stderr, __VA_ARGS__);                                                          \
            fputc('\n', stderr);                                                                   \
            abort();                                                                               \
        }                                                                                          \
    } while (0)

/** Sequential reader over the fuzz input; reads past the end give zeros. */
typedef struct {
    const uint8_t *p;
    size_t n, at;
} fz_t;

static inline int fz_left(const fz_t *z)
{
    return z->at < z->n;
}
static inline uint8_t fz_u8(fz_t *z)
{
    return z->at < z->n ? z->p[z->at++] : 0;
}
static inline void fz_bytes(fz_t *z, void *dst, size_t k)
{
    uint8_t *d = dst;
    for (size_t i = 0; i < k; ++i) {
        d[i] = fz_u8(z);
    }
}
static inline uint64_t fz_u64(fz_t *z)
{
    uint64_t v = 0;
    fz_bytes(z, &v, sizeof v);
    return v;
}

/* ---- loaders that take a path ------------------------------------------------------------ */
/** The fuzz input as a file the loaders can fopen(): an in-memory file (memfd), rewritten for
 *  every input, opened through /proc/self/fd. Returns its path. */
const char *fz_as_file(const uint8_t *data, size_t size);

/* ---- CAN ---------------------------------------------------------------------------------- */

/** A consumer of received frames, like tools/can/cb_vbus_dump (hex of the payload): reads
 *  every byte the frame claims to carry. */
static inline unsigned fz_can_dump(const cb_can_frame_t *f)
{
    static const char digits[] = "0123456789ABCDEF";
    char hex[2 * CB_CAN_FD_MAX_DLEN + 1];
    unsigned sum = 0;
    int k = 0;
    for (int i = 0; i < f->len; ++i) {
        hex[k++] = digits[f->data[i] >> 4];
        hex[k++] = digits[f->data[i] & 15];
    }
    hex[k] = '\0';
    for (int i = 0; i < k; ++i) {
        sum += (unsigned char)hex[i];
    }
    return sum;
}

static inline int fz_in(float v, float lo, float hi)
{
    return isfinite(v) && v >= lo && v <= hi;
}

/** An accepted command frame: decode -> encode -> decode gives the same command (values to
 *  one wire LSB), every value inside the receiver's limits. */
static inline void fz_check_cmd(const cb_can_rx_config_t *cfg, int bus, const cb_can_cmd_t *c,
                                int check_limits)
{
    FUZZ_CHECK(bus >= 0 && bus < CB_CAN_N_BUSES, "bus %d", bus);
    cb_can_frame_t g;
    int rc = cb_can_encode_cmd(bus, c, &g);
    FUZZ_CHECK(rc == CB_OK, "accepted command does not re-encode: %d", rc);
    cb_can_cmd_t c2;
    int bus2 = -1;
    cb_can_reject_t why = CB_CAN_REJ_COUNT;
    rc = cb_can_decode_cmd(&g, &bus2, &c2, &why);
    FUZZ_CHECK(rc == CB_OK && bus2 == bus, "re-encoded command rejected: %d why %d", rc, why);
    FUZZ_CHECK(c2.seq == c->seq, "seq");
    for (int k = 0; k < CB_CAN_SLOTS_PER_BUS; ++k) {
        const cb_can_joint_cmd_t *a = &c->slot[k], *b = &c2.slot[k];
        FUZZ_CHECK((unsigned)a->mode < CB_CAN_N_MODES && a->mode == b->mode, "slot %d mode", k);
        FUZZ_CHECK(fabsf(a->tau_des_Nm - b->tau_des_Nm) <= CB_CAN_TAU_SCALE_NM &&
                       fabsf(a->q_des_rad - b->q_des_rad) <= CB_CAN_QDES_SCALE_RAD &&
                       fabsf(a->dq_des_rad_s - b->dq_des_rad_s) <= CB_CAN_DQ_SCALE_RAD_S,
                   "slot %d values do not survive a round trip", k);
        const int j = cb_can_joint_of_slot(bus, k);
        if (j < 0) {
            FUZZ_CHECK(a->mode == CB_CAN_MODE_OFF && a->tau_des_Nm == 0.0f &&
                           a->q_des_rad == 0.0f && a->dq_des_rad_s == 0.0f,
                       "unused slot %d not zero", k);
            continue;
        }
        if (check_limits) {
            const cb_can_joint_limits_t *l = &cfg->cmd_limits[j];
            FUZZ_CHECK(fz_in(a->q_des_rad, l->q_min_rad, l->q_max_rad) &&
                           fz_in(a->dq_des_rad_s, -l->dq_max_rad_s, l->dq_max_rad_s) &&
                           fz_in(a->tau_des_Nm, -l->tau_max_Nm, l->tau_max_Nm),
                       "accepted command of joint %d outside its limits", j);
        }
    }
}

static inline void fz_check_state(const cb_can_rx_config_t *cfg, int joint, const cb_can_state_t *s,
                                  int check_limits)
{
    FUZZ_CHECK(joint >= 0 && joint < CB_N_JOINTS, "joint %d", joint);
    FUZZ_CHECK((unsigned)s->mode < CB_CAN_N_MODES && !(s->faults & ~CB_CAN_FAULT_MASK),
               "mode/faults");
    cb_can_frame_t g;
    int rc = cb_can_encode_state(joint, s, &g);
    FUZZ_CHECK(rc == CB_OK, "accepted state does not re-encode: %d", rc);
    cb_can_state_t s2;
    int j2 = -1;
    cb_can_reject_t why = CB_CAN_REJ_COUNT;
    rc = cb_can_decode_state(&g, &j2, &s2, &why);
    FUZZ_CHECK(rc == CB_OK && j2 == joint, "re-encoded state rejected: %d why %d", rc, why);
    FUZZ_CHECK(s2.seq == s->seq && s2.mode == s->mode && s2.faults == s->faults, "state header");
    FUZZ_CHECK(fabsf(s->q_rad - s2.q_rad) <= CB_CAN_Q_SCALE_RAD &&
                   fabsf(s->dq_rad_s - s2.dq_rad_s) <= CB_CAN_DQ_SCALE_RAD_S &&
                   fabsf(s->tau_Nm - s2.tau_Nm) <= CB_CAN_TAU_SCALE_NM &&
                   fabsf(s->rod_force_N - s2.rod_force_N) <= CB_CAN_FORCE_SCALE_N,
               "state values do not survive a round trip");
    if (check_limits) {
        const cb_can_joint_limits_t *l = &cfg->state_limits[joint];
        FUZZ_CHECK(fz_in(s->q_rad, l->q_min_rad, l->q_max_rad) &&
                       fz_in(s->dq_rad_s, -l->dq_max_rad_s, l->dq_max_rad_s) &&
                       fz_in(s->tau_Nm, -l->tau_max_Nm, l->tau_max_Nm) &&
                       fz_in(s->rod_force_N, -l->rod_force_max_N, l->rod_force_max_N),
                   "accepted state of joint %d outside its plausibility limits", joint);
    }
}

/** The receive validators of one bus, both roles (the WBC's and a board's), as the
 *  firmware runs them on the bus a frame arrived on. */
typedef struct {
    int bus;
    cb_can_rx_t rx[2];
    uint32_t fed;
    int seal; /**< re-seal every frame's E2E CRC before the decoders (input flag) */
} fz_can_rx_set_t;

/** seal: the harness's input asked for every frame to be re-sealed (cb_can_e2e_seal) before
 *  the decoders and validators, so the fuzzer also reaches the checks behind the E2E CRC
 *  (a random frame passes a CRC-16 once in 65536). */
static inline void fz_can_rx_init(fz_can_rx_set_t *s, int bus, int seal)
{
    static cb_can_rx_config_t cfg[CB_CAN_N_BUSES][2];
    static int have_cfg;
    if (!have_cfg) {
        for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
            for (int r = 0; r < 2; ++r) {
                FUZZ_CHECK(cb_can_rx_default_config(&cfg[b][r], b, (cb_can_role_t)r) == CB_OK,
                           "cfg");
            }
        }
        have_cfg = 1;
    }
    s->bus = bus;
    s->seal = seal;
    for (int r = 0; r < 2; ++r) {
        FUZZ_CHECK(cb_can_rx_init(&s->rx[r], &cfg[bus][r]) == CB_OK, "rx init");
    }
    s->fed = 0;
}

/** Everything a received frame goes through: the frame contract of the port layer, a payload
 *  consumer, both decoders, and the validators of every bus and role. */
static inline void fz_can_receive(fz_can_rx_set_t *s, const cb_can_frame_t *f, int64_t frame_t_us,
                                  int64_t now_us)
{
    /* port contract (cb_can_port.h): a CAN / CAN FD payload length, FD frames flagged */
    FUZZ_CHECK(f->len <= CB_CAN_FD_MAX_DLEN, "port returned len %u", f->len);
    FUZZ_CHECK((f->flags & CB_CAN_FL_FDF) || f->len <= CB_CAN_MAX_DLEN, "classic frame with len %u",
               f->len);
    (void)fz_can_dump(f);
    cb_can_frame_t sealed;
    if (s->seal) {
        sealed = *f;
        cb_can_e2e_seal(&sealed);
        f = &sealed;
    } else if (f->len >= 3) {
        /* an unsealed frame is accepted by a decoder only with a matching CRC */
        int bb = -1;
        cb_can_cmd_t cc;
        cb_can_state_t ss;
        if (cb_can_decode_cmd(f, &bb, &cc, NULL) == CB_OK ||
            cb_can_decode_state(f, &bb, &ss, NULL) == CB_OK) {
            FUZZ_CHECK(cb_can_e2e_ok(f), "frame 0x%x accepted with a bad E2E CRC",
                       (unsigned)f->can_id);
        }
    }

    int bus = -1, joint = -1;
    cb_can_cmd_t c;
    cb_can_state_t st;
    cb_can_reject_t why = CB_CAN_REJ_COUNT;
    if (cb_can_decode_cmd(f, &bus, &c, &why) == CB_OK) {
        FUZZ_CHECK(f->can_id == cb_can_cmd_id(bus), "command accepted with can_id 0x%08x",
                   (unsigned)f->can_id);
        fz_check_cmd(&s->rx[CB_CAN_ROLE_BOARD].cfg, bus, &c, 0);
    } else {
        FUZZ_CHECK((unsigned)why < CB_CAN_REJ_COUNT, "reject reason %d", why);
    }
    why = CB_CAN_REJ_COUNT;
    if (cb_can_decode_state(f, &joint, &st, &why) == CB_OK) {
        FUZZ_CHECK(f->can_id == cb_can_state_id(joint), "state accepted with can_id 0x%08x",
                   (unsigned)f->can_id);
        fz_check_state(&s->rx[CB_CAN_ROLE_WBC].cfg, joint, &st, 0);
    } else {
        FUZZ_CHECK((unsigned)why < CB_CAN_REJ_COUNT, "reject reason %d", why);
    }

    s->fed++;
    const int b = s->bus;
    {
        for (int r = 0; r < 2; ++r) {
            cb_can_rx_t *rx = &s->rx[r];
            cb_can_msg_t m;
            cb_can_msg_t m0;
            memset(&m, 0xA5, sizeof m);
            memcpy(&m0, &m, sizeof m0);
            why = CB_CAN_REJ_COUNT;
            const int rc = cb_can_rx_process(rx, f, frame_t_us, now_us, &m, &why);
            FUZZ_CHECK(rc == CB_CAN_RX_ACCEPTED || rc == CB_CAN_RX_IGNORED || rc == CB_ERR_FRAME,
                       "rx_process returned %d", rc);
            if (rc == CB_ERR_FRAME) {
                FUZZ_CHECK((unsigned)why < CB_CAN_REJ_COUNT && why == rx->stats.last_reason,
                           "reason");
                FUZZ_CHECK(memcmp(&m, &m0, sizeof m) == 0, "rejected frame wrote *out");
            }
            if (rc == CB_CAN_RX_ACCEPTED) {
                FUZZ_CHECK(m.bus == b && m.t_us == frame_t_us, "msg header");
                if (r == CB_CAN_ROLE_BOARD) {
                    FUZZ_CHECK(m.kind == CB_CAN_MSG_CMD && f->can_id == cb_can_cmd_id(b), "kind");
                    fz_check_cmd(&rx->cfg, b, &m.cmd, 1);
                } else {
                    FUZZ_CHECK(m.kind == CB_CAN_MSG_STATE && cb_can_bus_of_joint(m.joint) == b &&
                                   f->can_id == cb_can_state_id(m.joint),
                               "kind");
                    fz_check_state(&rx->cfg, m.joint, &m.state, 1);
                }
            }
            const cb_can_rx_stats_t *t = &rx->stats;
            uint32_t sum = 0;
            for (int k = 0; k < CB_CAN_REJ_COUNT; ++k) {
                sum += t->rejected[k];
            }
            FUZZ_CHECK(sum == t->rejected_total &&
                           t->accepted + t->ignored + t->rejected_total == s->fed,
                       "rx counters: %u + %u + %u != %u", t->accepted, t->ignored,
                       t->rejected_total, s->fed);
        }
    }
}

#endif /* FUZZ_COMMON_H */
