/**
 * @file cb_can_frames.c
 * @brief Bus map and frame codec (layout: docs/can.md, proto/cb.dbc). Intel (little-endian)
 *        bit numbering as in the DBC: bit b is bit (b % 8) of byte (b / 8).
 */
#include "can/cb_can_frames.h"

#include <math.h>
#include <string.h>

/* Joints of each bus in slot order; -1 = unused slot. One table (generated from
 * tools/can/cb_can_layout.py), everything derives from it. */
static const int8_t bus_joints[CB_CAN_N_BUSES][CB_CAN_SLOTS_PER_BUS] = CB_CAN_BUS_JOINTS_INIT;

static const char *const bus_names[CB_CAN_N_BUSES] = CB_CAN_BUS_NAMES_INIT;

/* Signal positions and scales: build/gen/cb_can_layout.h. Slot k's field F starts at
 * CB_CAN_CMD_SLOT_F_START + k * CB_CAN_CMD_SLOT_F_STRIDE. */
#define SLOT(F, k) (CB_CAN_CMD_SLOT_##F##_START + (k)*CB_CAN_CMD_SLOT_##F##_STRIDE)
#define SIG(F) CB_CAN_STATE_##F##_START, CB_CAN_STATE_##F##_LEN

int cb_can_bus_of_joint(int joint)
{
    for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
        for (int k = 0; k < CB_CAN_SLOTS_PER_BUS; ++k) {
            if (joint >= 0 && bus_joints[b][k] == joint) {
                return b;
            }
        }
    }
    return CB_ERR_ARG;
}

int cb_can_slot_of_joint(int joint)
{
    for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
        for (int k = 0; k < CB_CAN_SLOTS_PER_BUS; ++k) {
            if (joint >= 0 && bus_joints[b][k] == joint) {
                return k;
            }
        }
    }
    return CB_ERR_ARG;
}

int cb_can_joint_of_slot(int bus, int slot)
{
    if (bus < 0 || bus >= CB_CAN_N_BUSES || slot < 0 || slot >= CB_CAN_SLOTS_PER_BUS) {
        return -1;
    }
    return bus_joints[bus][slot];
}

int cb_can_bus_n_joints(int bus)
{
    int n = 0;
    for (int k = 0; k < CB_CAN_SLOTS_PER_BUS; ++k) {
        n += cb_can_joint_of_slot(bus, k) >= 0;
    }
    return n;
}

const char *cb_can_bus_name(int bus)
{
    return (bus >= 0 && bus < CB_CAN_N_BUSES) ? bus_names[bus] : "?";
}

uint32_t cb_can_cmd_id(int bus)
{
    return CB_CAN_CMD_ID_BASE + (uint32_t)bus;
}

uint32_t cb_can_state_id(int joint)
{
    return CB_CAN_STATE_ID_BASE + (uint32_t)joint;
}

const char *cb_can_mode_str(int mode)
{
    static const char *const names[CB_CAN_N_MODES] = {"off", "torque", "position", "velocity",
                                                      "clear_faults"};
    return (mode >= 0 && mode < CB_CAN_N_MODES) ? names[mode] : "?";
}

const char *cb_can_reject_str(int reason)
{
    static const char *const names[CB_CAN_REJ_COUNT] = {"UNKNOWN_ID", "FORMAT",    "LENGTH",
                                                        "STALE",      "DUPLICATE", "OUT_OF_ORDER",
                                                        "NAN",        "RANGE",     "CRC"};
    return (reason >= 0 && reason < CB_CAN_REJ_COUNT) ? names[reason] : "?";
}

/* ---- E2E ------------------------------------------------------------------------------------ */
/* CRC-16/CCITT-FALSE, MSB first, four bits per step: crc_nibble[i] is the remainder of
 * i * x^16 mod 0x11021 (32 B of flash instead of a 512 B byte table). Checked against the
 * standard check value ("123456789" -> 0x29B1) and cantools' Profile 5 CRC in the tests. */
static const uint16_t crc_nibble[16] = {0x0000, 0x1021, 0x2042, 0x3063, 0x4084, 0x50A5,
                                        0x60C6, 0x70E7, 0x8108, 0x9129, 0xA14A, 0xB16B,
                                        0xC18C, 0xD1AD, 0xE1CE, 0xF1EF};

uint16_t cb_can_crc16(uint16_t crc, const uint8_t *p, int n)
{
    for (int i = 0; i < n; ++i) {
        crc = (uint16_t)((crc << 4) ^ crc_nibble[((crc >> 12) ^ (p[i] >> 4)) & 0x0Fu]);
        crc = (uint16_t)((crc << 4) ^ crc_nibble[((crc >> 12) ^ (p[i] & 0x0Fu)) & 0x0Fu]);
    }
    return crc;
}

uint16_t cb_can_e2e_crc(const cb_can_frame_t *f)
{
    const int from = CB_CAN_E2E_CRC_BYTE + 2;
    const uint16_t id = CB_CAN_E2E_DATA_ID(f->can_id);
    const uint8_t did[2] = {(uint8_t)(id & 0xFFu), (uint8_t)(id >> 8)};
    const int n = (int)f->len <= CB_CAN_FD_MAX_DLEN ? (int)f->len : CB_CAN_FD_MAX_DLEN;
    const uint16_t crc = cb_can_crc16(0xFFFFu, f->data + from, n - from);
    return cb_can_crc16(crc, did, 2);
}

void cb_can_e2e_seal(cb_can_frame_t *f)
{
    if (f == NULL || f->len < CB_CAN_E2E_CRC_BYTE + 3) {
        return;
    }
    const uint16_t crc = cb_can_e2e_crc(f);
    f->data[CB_CAN_E2E_CRC_BYTE] = (uint8_t)(crc & 0xFFu);
    f->data[CB_CAN_E2E_CRC_BYTE + 1] = (uint8_t)(crc >> 8);
}

int cb_can_e2e_ok(const cb_can_frame_t *f)
{
    if (f == NULL || f->len < CB_CAN_E2E_CRC_BYTE + 3 || f->len > CB_CAN_FD_MAX_DLEN) {
        return 0;
    }
    const uint16_t got = (uint16_t)(f->data[CB_CAN_E2E_CRC_BYTE] |
                                    (uint16_t)(f->data[CB_CAN_E2E_CRC_BYTE + 1] << 8));
    return got == cb_can_e2e_crc(f);
}

/* ---- bit fields ------------------------------------------------------------------------- */
static void put_bits(uint8_t *d, int start, int len, uint32_t v)
{
    for (int i = 0; i < len; ++i) {
        const int b = start + i;
        const uint8_t m = (uint8_t)(1u << (b % 8));
        if ((v >> i) & 1u) {
            d[b / 8] |= m;
        } else {
            d[b / 8] &= (uint8_t)~m;
        }
    }
}

static uint32_t get_bits(const uint8_t *d, int start, int len)
{
    uint32_t v = 0;
    for (int i = 0; i < len; ++i) {
        const int b = start + i;
        v |= (uint32_t)((d[b / 8] >> (b % 8)) & 1u) << i;
    }
    return v;
}

/* Signed field: raw range is [-(2^(len-1)-1), 2^(len-1)-1]; -2^(len-1) means NaN. */
static int32_t get_signed(const uint8_t *d, int start, int len, int *is_nan)
{
    const uint32_t u = get_bits(d, start, len);
    const uint32_t sign = 1u << (len - 1);
    const int32_t v = (int32_t)(u ^ sign) - (int32_t)sign;
    if (u == sign) {
        *is_nan = 1;
    }
    return v;
}

/* Physical -> raw, refusing NaN/Inf and unrepresentable values. */
static int to_raw(float v, float scale, int len, int32_t *raw)
{
    if (!isfinite(v)) {
        return CB_ERR_NAN;
    }
    const int32_t maxv = (int32_t)((1u << (len - 1)) - 1u);
    const float r = v / scale;
    if (!(r >= -(float)maxv - 0.5f && r <= (float)maxv + 0.5f)) {
        return CB_ERR_RANGE;
    }
    const long q = lrintf(r);
    if (q > maxv || q < -maxv) {
        return CB_ERR_RANGE;
    }
    *raw = (int32_t)q;
    return CB_OK;
}

static int put_phys(uint8_t *d, int start, int len, float v, float scale)
{
    int32_t raw = 0;
    const int rc = to_raw(v, scale, len, &raw);
    if (rc == CB_OK) {
        put_bits(d, start, len, (uint32_t)raw);
    }
    return rc;
}

static void frame_init(cb_can_frame_t *f, uint32_t id, uint8_t len)
{
    memset(f, 0, sizeof(*f));
    f->can_id = id;
    f->len = len;
    f->flags = CB_CAN_FL_BRS | CB_CAN_FL_FDF;
}

/* ---- encode ----------------------------------------------------------------------------- */
int cb_can_encode_cmd(int bus, const cb_can_cmd_t *cmd, cb_can_frame_t *out)
{
    if (cmd == NULL || out == NULL || bus < 0 || bus >= CB_CAN_N_BUSES) {
        return CB_ERR_ARG;
    }
    cb_can_frame_t f;
    frame_init(&f, cb_can_cmd_id(bus), CB_CAN_CMD_LEN);
    put_bits(f.data, CB_CAN_CMD_SEQ_START, CB_CAN_CMD_SEQ_LEN, cmd->seq);
    for (int k = 0; k < CB_CAN_SLOTS_PER_BUS; ++k) {
        const cb_can_joint_cmd_t *c = &cmd->slot[k];
        if (cb_can_joint_of_slot(bus, k) < 0) {
            if (c->mode != CB_CAN_MODE_OFF || c->tau_des_Nm != 0.0f || c->q_des_rad != 0.0f ||
                c->dq_des_rad_s != 0.0f) {
                return CB_ERR_ARG;
            }
            continue;
        }
        if ((unsigned)c->mode >= (unsigned)CB_CAN_N_MODES) {
            return CB_ERR_ARG;
        }
        put_bits(f.data, SLOT(MODE, k), CB_CAN_CMD_SLOT_MODE_LEN, (uint32_t)c->mode);
        int rc = put_phys(f.data, SLOT(TAUDES, k), CB_CAN_CMD_SLOT_TAUDES_LEN, c->tau_des_Nm,
                          CB_CAN_CMD_SLOT_TAUDES_SCALE);
        if (rc == CB_OK) {
            rc = put_phys(f.data, SLOT(QDES, k), CB_CAN_CMD_SLOT_QDES_LEN, c->q_des_rad,
                          CB_CAN_CMD_SLOT_QDES_SCALE);
        }
        if (rc == CB_OK) {
            rc = put_phys(f.data, SLOT(DQDES, k), CB_CAN_CMD_SLOT_DQDES_LEN, c->dq_des_rad_s,
                          CB_CAN_CMD_SLOT_DQDES_SCALE);
        }
        if (rc != CB_OK) {
            return rc;
        }
    }
    cb_can_e2e_seal(&f);
    *out = f;
    return CB_OK;
}

int cb_can_encode_state(int joint, const cb_can_state_t *st, cb_can_frame_t *out)
{
    if (st == NULL || out == NULL || joint < 0 || joint >= CB_N_JOINTS ||
        (unsigned)st->mode >= (unsigned)CB_CAN_N_MODES || (st->faults & ~CB_CAN_FAULT_MASK)) {
        return CB_ERR_ARG;
    }
    cb_can_frame_t f;
    frame_init(&f, cb_can_state_id(joint), CB_CAN_STATE_LEN);
    put_bits(f.data, SIG(SEQ), st->seq);
    put_bits(f.data, SIG(MODE), (uint32_t)st->mode);
    put_bits(f.data, CB_CAN_STATE_FAULTS_START, CB_CAN_STATE_FAULTS_LEN, st->faults);
    int rc = put_phys(f.data, SIG(Q), st->q_rad, CB_CAN_STATE_Q_SCALE);
    if (rc == CB_OK) {
        rc = put_phys(f.data, SIG(DQ), st->dq_rad_s, CB_CAN_STATE_DQ_SCALE);
    }
    if (rc == CB_OK) {
        rc = put_phys(f.data, SIG(TAU), st->tau_Nm, CB_CAN_STATE_TAU_SCALE);
    }
    if (rc == CB_OK) {
        rc = put_phys(f.data, SIG(RODFORCE), st->rod_force_N, CB_CAN_STATE_RODFORCE_SCALE);
    }
    if (rc != CB_OK) {
        return rc;
    }
    cb_can_e2e_seal(&f);
    *out = f;
    return CB_OK;
}

/* ---- decode ----------------------------------------------------------------------------- */
static int reject(cb_can_reject_t *why, cb_can_reject_t r)
{
    if (why != NULL) {
        *why = r;
    }
    return CB_ERR_FRAME;
}

/* Common header checks; returns the 11-bit ID or -1 with *r set. */
static int check_header(const cb_can_frame_t *f, cb_can_reject_t *r)
{
    /* extended ID, or junk in bits 11..28 of a standard one: not a CB ID */
    if (f->can_id & (CB_CAN_EFF_FLAG | (CB_CAN_EFF_MASK & ~CB_CAN_SFF_MASK))) {
        *r = CB_CAN_REJ_UNKNOWN_ID;
        return -1;
    }
    if ((f->can_id & (CB_CAN_RTR_FLAG | CB_CAN_ERR_FLAG)) || !(f->flags & CB_CAN_FL_FDF)) {
        *r = CB_CAN_REJ_FORMAT;
        return -1;
    }
    return (int)(f->can_id & CB_CAN_SFF_MASK);
}

int cb_can_decode_cmd(const cb_can_frame_t *f, int *bus, cb_can_cmd_t *out, cb_can_reject_t *why)
{
    if (f == NULL || bus == NULL || out == NULL) {
        return CB_ERR_ARG;
    }
    cb_can_reject_t r = CB_CAN_REJ_UNKNOWN_ID;
    const int id = check_header(f, &r);
    if (id < 0) {
        return reject(why, r);
    }
    const int b = id - (int)CB_CAN_CMD_ID_BASE;
    if (b < 0 || b >= CB_CAN_N_BUSES) {
        return reject(why, CB_CAN_REJ_UNKNOWN_ID);
    }
    if (f->len != CB_CAN_CMD_LEN) {
        return reject(why, CB_CAN_REJ_LENGTH);
    }
    if (!cb_can_e2e_ok(f)) {
        return reject(why, CB_CAN_REJ_CRC);
    }
    const uint8_t *d = f->data;
    if (get_bits(d, CB_CAN_CMD_RSV_A_START, CB_CAN_CMD_RSV_A_LEN) != 0 ||
        get_bits(d, CB_CAN_CMD_RSV_B_START, CB_CAN_CMD_RSV_B_LEN) != 0) {
        return reject(why, CB_CAN_REJ_FORMAT);
    }
    cb_can_cmd_t c;
    memset(&c, 0, sizeof(c));
    c.seq = (uint8_t)get_bits(d, CB_CAN_CMD_SEQ_START, CB_CAN_CMD_SEQ_LEN);
    int is_nan = 0;
    int bad_mode = 0;
    for (int k = 0; k < CB_CAN_SLOTS_PER_BUS; ++k) {
        if (cb_can_joint_of_slot(b, k) < 0) { /* unused slot: all zero */
            if (get_bits(d, SLOT(MODE, k), CB_CAN_CMD_SLOT_MODE_LEN) != 0 ||
                get_bits(d, SLOT(TAUDES, k), CB_CAN_CMD_SLOT_TAUDES_LEN) != 0 ||
                get_bits(d, SLOT(QDES, k), CB_CAN_CMD_SLOT_QDES_LEN) != 0 ||
                get_bits(d, SLOT(DQDES, k), CB_CAN_CMD_SLOT_DQDES_LEN) != 0) {
                return reject(why, CB_CAN_REJ_FORMAT);
            }
            continue;
        }
        const uint32_t mode = get_bits(d, SLOT(MODE, k), CB_CAN_CMD_SLOT_MODE_LEN);
        bad_mode |= mode >= CB_CAN_N_MODES;
        c.slot[k].mode = (cb_can_mode_t)mode;
        c.slot[k].tau_des_Nm =
            (float)get_signed(d, SLOT(TAUDES, k), CB_CAN_CMD_SLOT_TAUDES_LEN, &is_nan) *
            CB_CAN_CMD_SLOT_TAUDES_SCALE;
        c.slot[k].q_des_rad =
            (float)get_signed(d, SLOT(QDES, k), CB_CAN_CMD_SLOT_QDES_LEN, &is_nan) *
            CB_CAN_CMD_SLOT_QDES_SCALE;
        c.slot[k].dq_des_rad_s =
            (float)get_signed(d, SLOT(DQDES, k), CB_CAN_CMD_SLOT_DQDES_LEN, &is_nan) *
            CB_CAN_CMD_SLOT_DQDES_SCALE;
    }
    if (is_nan) {
        return reject(why, CB_CAN_REJ_NAN);
    }
    if (bad_mode) {
        return reject(why, CB_CAN_REJ_RANGE);
    }
    *bus = b;
    *out = c;
    return CB_OK;
}

int cb_can_decode_state(const cb_can_frame_t *f, int *joint, cb_can_state_t *out,
                        cb_can_reject_t *why)
{
    if (f == NULL || joint == NULL || out == NULL) {
        return CB_ERR_ARG;
    }
    cb_can_reject_t r = CB_CAN_REJ_UNKNOWN_ID;
    const int id = check_header(f, &r);
    if (id < 0) {
        return reject(why, r);
    }
    const int j = id - (int)CB_CAN_STATE_ID_BASE;
    if (j < 0 || j >= CB_N_JOINTS) {
        return reject(why, CB_CAN_REJ_UNKNOWN_ID);
    }
    if (f->len != CB_CAN_STATE_LEN) {
        return reject(why, CB_CAN_REJ_LENGTH);
    }
    if (!cb_can_e2e_ok(f)) {
        return reject(why, CB_CAN_REJ_CRC);
    }
    const uint8_t *d = f->data;
    if (get_bits(d, CB_CAN_STATE_RSV_START, CB_CAN_STATE_RSV_LEN) != 0) {
        return reject(why, CB_CAN_REJ_FORMAT);
    }
    cb_can_state_t s;
    memset(&s, 0, sizeof(s));
    int is_nan = 0;
    s.seq = (uint8_t)get_bits(d, SIG(SEQ));
    const uint32_t mode = get_bits(d, SIG(MODE));
    s.mode = (cb_can_mode_t)mode;
    s.faults = (uint16_t)get_bits(d, CB_CAN_STATE_FAULTS_START, CB_CAN_STATE_FAULTS_LEN);
    s.q_rad = (float)get_signed(d, SIG(Q), &is_nan) * CB_CAN_STATE_Q_SCALE;
    s.dq_rad_s = (float)get_signed(d, SIG(DQ), &is_nan) * CB_CAN_STATE_DQ_SCALE;
    s.tau_Nm = (float)get_signed(d, SIG(TAU), &is_nan) * CB_CAN_STATE_TAU_SCALE;
    s.rod_force_N = (float)get_signed(d, SIG(RODFORCE), &is_nan) * CB_CAN_STATE_RODFORCE_SCALE;
    if (is_nan) {
        return reject(why, CB_CAN_REJ_NAN);
    }
    if (mode >= CB_CAN_N_MODES) {
        return reject(why, CB_CAN_REJ_RANGE);
    }
    *joint = j;
    *out = s;
    return CB_OK;
}
