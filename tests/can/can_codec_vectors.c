/* Test helper for tests/can/test_can_dbc.py: the C side of the C <-> cantools round trips.
 *
 *   can_codec_vectors encode N   prints N frames per frame type, encoded by the C codec:
 *       C <bus> <hex> <seq> (<mode> <tau> <q> <dq>) x 7      (input values, before quantisation)
 *       S <joint> <hex> <seq> <mode> <faults> <q> <dq> <tau> <force>
 *   can_codec_vectors decode      reads "<id hex> <data hex>" lines, prints the decoded values
 *                                 in the same format (hex = input), or "REJ <reason>".
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "can/cb_can_frames.h"

static uint32_t rng = 2024u;
static float urand(float lo, float hi)
{
    rng = rng * 1664525u + 1013904223u;
    return lo + (hi - lo) * (float)(rng >> 8) / 16777216.0f;
}

static void print_hex(const cb_can_frame_t *f)
{
    for (int i = 0; i < f->len; ++i) {
        printf("%02x", f->data[i]);
    }
}

static void print_cmd(int bus, const cb_can_frame_t *f, const cb_can_cmd_t *c)
{
    printf("C %d ", bus);
    print_hex(f);
    printf(" %u", c->seq);
    for (int k = 0; k < CB_CAN_SLOTS_PER_BUS; ++k) {
        printf(" %d %.9g %.9g %.9g", (int)c->slot[k].mode, (double)c->slot[k].tau_des_Nm,
               (double)c->slot[k].q_des_rad, (double)c->slot[k].dq_des_rad_s);
    }
    printf("\n");
}

static void print_state(int j, const cb_can_frame_t *f, const cb_can_state_t *s)
{
    printf("S %d ", j);
    print_hex(f);
    printf(" %u %d %u %.9g %.9g %.9g %.9g\n", s->seq, (int)s->mode, s->faults, (double)s->q_rad,
           (double)s->dq_rad_s, (double)s->tau_Nm, (double)s->rod_force_N);
}

/* pick an extreme (largest representable magnitude) now and then */
static float val(float lim, int extreme)
{
    switch (extreme) {
    case 1: return lim;
    case 2: return -lim;
    case 3: return 0.0f;
    default: return urand(-lim, lim);
    }
}

static int encode(int n)
{
    for (int i = 0; i < n; ++i) {
        const int ex = i < 8 ? (i % 4) : 0;
        for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
            cb_can_cmd_t c;
            memset(&c, 0, sizeof(c));
            c.seq = (uint8_t)(i * 7 + b);
            for (int k = 0; k < CB_CAN_SLOTS_PER_BUS; ++k) {
                if (cb_can_joint_of_slot(b, k) < 0) {
                    continue;
                }
                c.slot[k].mode = (cb_can_mode_t)((i + k) % CB_CAN_N_MODES);
                c.slot[k].tau_des_Nm = val(1638.35f, ex);
                c.slot[k].q_des_rad = val(3.2767f, ex);
                c.slot[k].dq_des_rad_s = val(32.767f, ex);
            }
            cb_can_frame_t f;
            if (cb_can_encode_cmd(b, &c, &f) != CB_OK) {
                fprintf(stderr, "encode_cmd failed\n");
                return 1;
            }
            print_cmd(b, &f, &c);
        }
        for (int j = 0; j < CB_N_JOINTS; ++j) {
            cb_can_state_t s = {.seq = (uint8_t)(i * 3 + j),
                                .mode = (cb_can_mode_t)((i + j) % CB_CAN_N_MODES),
                                .faults = (uint16_t)(i < 12 ? (1u << i) : (rng & 0xFFFu)),
                                .q_rad = val(8.3886f, ex),
                                .dq_rad_s = val(32.767f, ex),
                                .tau_Nm = val(1638.35f, ex),
                                .rod_force_N = val(32767.0f, ex)};
            cb_can_frame_t f;
            if (cb_can_encode_state(j, &s, &f) != CB_OK) {
                fprintf(stderr, "encode_state failed\n");
                return 1;
            }
            print_state(j, &f, &s);
        }
    }
    return 0;
}

static int decode(void)
{
    char line[512];
    while (fgets(line, sizeof(line), stdin)) {
        unsigned id = 0;
        char hex[256] = {0};
        if (sscanf(line, "%x %255s", &id, hex) != 2) {
            continue;
        }
        cb_can_frame_t f;
        memset(&f, 0, sizeof(f));
        f.can_id = id;
        f.flags = CB_CAN_FL_FDF | CB_CAN_FL_BRS;
        const size_t n = strlen(hex) / 2;
        f.len = (uint8_t)n;
        for (size_t i = 0; i < n && i < CB_CAN_FD_MAX_DLEN; ++i) {
            unsigned v;
            sscanf(hex + 2 * i, "%2x", &v);
            f.data[i] = (uint8_t)v;
        }
        cb_can_reject_t why = CB_CAN_REJ_COUNT;
        if (id >= CB_CAN_STATE_ID_BASE) {
            cb_can_state_t s;
            int j;
            if (cb_can_decode_state(&f, &j, &s, &why) == CB_OK) {
                print_state(j, &f, &s);
            } else {
                printf("REJ %s\n", cb_can_reject_str(why));
            }
        } else {
            cb_can_cmd_t c;
            int b;
            if (cb_can_decode_cmd(&f, &b, &c, &why) == CB_OK) {
                print_cmd(b, &f, &c);
            } else {
                printf("REJ %s\n", cb_can_reject_str(why));
            }
        }
    }
    return 0;
}

int main(int argc, char **argv)
{
    if (argc >= 2 && strcmp(argv[1], "encode") == 0) {
        return encode(argc >= 3 ? atoi(argv[2]) : 20);
    }
    if (argc >= 2 && strcmp(argv[1], "decode") == 0) {
        return decode();
    }
    fprintf(stderr, "usage: %s encode [N] | decode\n", argv[0]);
    return 2;
}
