/* jgolden_gen: golden vectors of the joint board image (docs/mcu.md).
 *
 *   jgolden_gen IN_FILE EXPECT_FILE [JOINT]
 *
 * One board (jboard: CAN validation, jctl L1-L4, state frames) in closed loop with the
 * emulator's actuator model (cbhyd) on a 1-DoF joint (subtree inertia, an environment spring
 * and damper), driven by a WBC stand-in that sends command frames every 1 ms through the real
 * codec. 3.2 s = 16000 ticks visit every mode and fault path: no command, torque, position
 * (one stretch into the soft limit), velocity, saturation, command timeout -> safe damping,
 * clear faults, bad frames of every reject reason (duplicate, length, stale, NaN raw, bad
 * mode, extended ID, classic frame, unknown ID) and ignored frames, encoder / load cell /
 * pressure faults, a non-increasing sample time, and no pressure sensors.
 * IN_FILE records what the board received each tick (sensors, frames); EXPECT_FILE what
 * this host build of the board produced, in the call order of firmware/apps/joint_board_main.c.
 * The replays (host and QEMU) must reproduce EXPECT_FILE (tests/mcu/jgolden_cmp.c). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hyd.h"
#include "jl_plant.h"
#include "joint/jboard.h"
#include "replay/cm_replay.h"

#define N_TICKS 16000

static FILE *open_or_die(const char *path)
{
    FILE *f = fopen(path, "wb");
    if (f == NULL) {
        perror(path);
        exit(2);
    }
    return f;
}

static void header(FILE *f, const char *magic, uint32_t joint)
{
    uint8_t h[CM_REPLAY_HDR_LEN] = {0};
    memcpy(h, magic, 8);
    memcpy(h + 8, &joint, 4);
    fwrite(h, 1, sizeof(h), f);
}

typedef struct {
    int send; /* 1: a command frame this period */
    int mode; /* cb_can_mode_t */
    double tau, q, dq;
} phase_cmd_t;

/* The WBC stand-in's command at time t (s). */
static phase_cmd_t command_at(int joint, double t)
{
    const cb_joint_desc_t *jd = &cb_joints[joint];
    const double mid = 0.5 * (jd->lower_rad + jd->upper_rad);
    const double tau_max = jd->effort_Nm;
    phase_cmd_t c = {1, CB_CAN_MODE_TORQUE, 0.0, 0.0, 0.0};
    if (t < 0.1) {
        c.send = 0;
    } else if (t < 0.6) {
        c.tau = 0.15 * tau_max * sin(2.0 * M_PI * 2.0 * t);
    } else if (t < 1.1) {
        c.mode = CB_CAN_MODE_POSITION;
        c.q = mid + 0.3 * sin(2.0 * M_PI * 1.0 * (t - 0.6));
        c.dq = 0.3 * 2.0 * M_PI * cos(2.0 * M_PI * 1.0 * (t - 0.6));
    } else if (t < 1.3) {
        c.tau = 0.35 * tau_max; /* pushes the joint into the soft-limit margin */
    } else if (t < 1.5) {
        c.mode = CB_CAN_MODE_VELOCITY;
        c.dq = -0.8 * sin(2.0 * M_PI * 2.5 * (t - 1.3));
    } else if (t < 1.6) {
        c.tau = (t < 1.55 ? 0.95 : -0.95) * tau_max; /* valve saturation */
    } else if (t < 1.62) {
        c.send = 0; /* 20 ms silence: command timeout, safe damping */
    } else if (t < 1.7) {
        c.tau = 0.05 * tau_max; /* fault still latched */
    } else if (t < 1.702) {
        c.mode = CB_CAN_MODE_CLEAR_FAULTS;
    } else if (t < 2.8) {
        c.tau = 0.1 * tau_max * sin(2.0 * M_PI * 1.5 * t);
        /* clear faults after each injected sensor / time fault */
        if ((t >= 2.1 && t < 2.102) || (t >= 2.3 && t < 2.302) || (t >= 2.5 && t < 2.502) ||
            (t >= 2.7 && t < 2.702)) {
            c.mode = CB_CAN_MODE_CLEAR_FAULTS;
            c.tau = 0.0;
        }
    } else {
        c.tau = -0.1 * tau_max * sin(2.0 * M_PI * 3.0 * t);
    }
    return c;
}

int main(int argc, char **argv)
{
    if (argc < 3 || argc > 4) {
        fprintf(stderr, "usage: jgolden_gen IN_FILE EXPECT_FILE [JOINT]\n");
        return 2;
    }
    const int joint = argc == 4 ? atoi(argv[3]) : 3; /* r_knee */
    if (joint < 0 || joint >= CB_N_JOINTS) {
        fprintf(stderr, "jgolden_gen: joint %d out of range 0..%d\n", joint, CB_N_JOINTS - 1);
        return 2;
    }
    static jboard_t b;
    hyd_actuator_t hyd;
    hyd_output_t ho;
    if (jboard_init(&b, joint) != CB_OK || hyd_init(&hyd, joint, NULL) != CB_OK) {
        fprintf(stderr, "jgolden_gen: init failed\n");
        return 2;
    }
    const cb_joint_desc_t *jd = &cb_joints[joint];
    const double I = jl_subtree_inertia(joint) +
                     hyd_reflected_inertia_kgm2(&hyd.p, 0.5 * (jd->lower_rad + jd->upper_rad));
    double q = 0.5 * (jd->lower_rad + jd->upper_rad), dq = 0.0;
    const double q_anchor = q, k_env = 0.2 * jd->effort_Nm, c_env = 0.02 * jd->effort_Nm;
    hyd_step(&hyd, 1e-6, 0.0, q, 0.0, &ho);
    FILE *fi = open_or_die(argv[1]);
    FILE *fo = open_or_die(argv[2]);
    header(fi, CM_REPLAY_MAGIC_IN, (uint32_t)joint);
    header(fo, CM_REPLAY_MAGIC_OUT, (uint32_t)joint);
    const int bus = b.bus, slot = b.slot;
    uint8_t seq = 0;
    cb_can_frame_t last_cmd;
    int have_last = 0;
    int64_t t_us = 1000, t_prev = 0;
    unsigned n_frames_total = 0, active_seen = 0, faults_seen = 0, flags_seen = 0;
    for (int k = 0; k < N_TICKS; ++k) {
        const double t = k * CB_JOINT_DT_S;
        t_us = 1000 + (int64_t)k * CB_JOINT_PERIOD_US;
        if (k == (int)(2.6 / CB_JOINT_DT_S)) {
            t_us = t_prev; /* sample time not increasing: time fault */
        }
        cm_replay_in_t r;
        memset(&r, 0, sizeof(r));
        r.t_us = t_us;
        /* ---- frames received during the last period ---- */
        const phase_cmd_t pc = command_at(joint, t);
        if (k % CB_WBC_DIVISOR == 2 && pc.send) {
            cb_can_cmd_t cmd;
            memset(&cmd, 0, sizeof(cmd));
            cmd.seq = seq++;
            cmd.slot[slot].mode = (cb_can_mode_t)pc.mode;
            cmd.slot[slot].tau_des_Nm = (float)pc.tau;
            cmd.slot[slot].q_des_rad = (float)pc.q;
            cmd.slot[slot].dq_des_rad_s = (float)pc.dq;
            cb_can_frame_t f;
            if (cb_can_encode_cmd(bus, &cmd, &f) != CB_OK) {
                fprintf(stderr, "jgolden_gen: encode failed at t=%.4f\n", t);
                return 2;
            }
            r.frame[r.n_frames] = f;
            r.frame_t_us[r.n_frames++] = t_us - 60;
            last_cmd = f;
            have_last = 1;
        }
        /* bad and foreign frames, one per WBC period between 1.75 s and 1.95 s */
        const int bad = (k - (int)(1.75 / CB_JOINT_DT_S));
        if (have_last && bad >= 0 && bad % 50 == 0 && bad / 50 < 11) {
            cb_can_frame_t f = last_cmd;
            int64_t tf = t_us - 30;
            uint8_t *sq = &f.data[CB_CAN_E2E_SEQ_BYTE];
            const int mb = CB_CAN_CMD_SLOT_MODE_START + slot * CB_CAN_CMD_SLOT_MODE_STRIDE;
            const int tb =
                (CB_CAN_CMD_SLOT_TAUDES_START + slot * CB_CAN_CMD_SLOT_TAUDES_STRIDE) / 8;
            switch (bad / 50) {
            case 0: break; /* duplicate sequence counter */
            case 1:
                f.len = 40;
                (*sq)++;
                break; /* wrong length */
            case 2:
                *sq = (uint8_t)(*sq + 1);
                cb_can_e2e_seal(&f);
                tf = t_us - 20000;
                break; /* stale */
            case 3:    /* NaN raw value in this slot's tau (int16 0x8000, little-endian) */
                *sq = seq++;
                f.data[tb] = 0x00;
                f.data[tb + 1] = 0x80;
                cb_can_e2e_seal(&f);
                break;
            case 4: /* mode 6: out of range (3-bit field) */
                *sq = seq++;
                for (int i = 0; i < CB_CAN_CMD_SLOT_MODE_LEN; ++i) {
                    const int bit = mb + i;
                    f.data[bit / 8] = (uint8_t)((f.data[bit / 8] & ~(1u << (bit % 8))) |
                                                (((6u >> i) & 1u) << (bit % 8)));
                }
                cb_can_e2e_seal(&f);
                break;
            case 5: f.can_id |= CB_CAN_EFF_FLAG; break; /* extended ID */
            case 6:
                f.flags = 0;
                f.len = 8;
                break;                       /* classic frame */
            case 7: f.can_id = 0x7F0; break; /* unknown ID */
            case 8: {                        /* another board's state frame: ignored */
                cb_can_state_t st = {.seq = 1, .mode = CB_CAN_MODE_TORQUE};
                cb_can_encode_state(cb_can_joint_of_slot(bus, slot == 0 ? 1 : 0), &st, &f);
                break;
            }
            case 9: /* one bit of this slot's tau flipped on the wire: the E2E CRC fails */
                *sq = seq++;
                f.data[tb] ^= 0x01;
                break;
            default: /* a gap in the sequence: lost frames counted */
                *sq = (uint8_t)(*sq + 3);
                cb_can_e2e_seal(&f);
                break;
            }
            r.frame[r.n_frames] = f;
            r.frame_t_us[r.n_frames++] = tf;
        }
        /* ---- sensors ---- */
        r.encoder_counts = (int32_t)lround(q / (2.0 * M_PI) * b.ctl.cfg.encoder_counts_per_rev);
        r.rod_force_N = (float)ho.rod_force_N;
        r.p_a_Pa = (float)ho.p_a_Pa;
        r.p_b_Pa = (float)ho.p_b_Pa;
        r.has_pressure = t < 2.8 ? 1 : 0;
        if (t >= 2.0 && t < 2.004) {
            r.encoder_counts = (int32_t)lround((jd->upper_rad + 0.6) / (2.0 * M_PI) *
                                               b.ctl.cfg.encoder_counts_per_rev);
        } else if (t >= 2.2 && t < 2.203) {
            r.rod_force_N = NAN;
        } else if (t >= 2.4 && t < 2.403) {
            r.p_a_Pa = -1.0e6f;
        }
        /* ---- the board, in the order of joint_board_main.c ---- */
        for (unsigned f = 0; f < r.n_frames; ++f) {
            (void)jboard_on_frame(&b, &r.frame[f], r.frame_t_us[f], t_us);
        }
        const jboard_sensors_t s = {r.encoder_counts, r.rod_force_N, r.p_a_Pa, r.p_b_Pa,
                                    r.has_pressure};
        const cb_status_t st = jboard_step(&b, &s, t_us, NULL);
        cm_replay_out_t o;
        cb_can_frame_t sf;
        const int sent = k % CB_WBC_DIVISOR == 0 && jboard_state_frame(&b, &sf) == CB_OK;
        cm_replay_out_fill(&o, &b, st, sent ? &sf : NULL);
        uint8_t buf[CM_REPLAY_IN_MAX];
        fwrite(buf, 1, cm_replay_pack_in(&r, buf), fi);
        cm_replay_pack_out(&o, buf);
        fwrite(buf, 1, CM_REPLAY_OUT_LEN, fo);
        n_frames_total += r.n_frames;
        active_seen |= 1u << b.out.active;
        faults_seen |= b.out.faults;
        flags_seen |= b.out.flags;
        /* ---- the plant over [t, t + dt] ---- */
        hyd_step(&hyd, CB_JOINT_DT_S, b.out.valve_current_A, q, dq, &ho);
        const double tau = ho.tau_Nm + k_env * (q_anchor - q) - c_env * dq;
        dq += CB_JOINT_DT_S * tau / I;
        q += CB_JOINT_DT_S * dq;
        t_prev = t_us;
    }
    fclose(fi);
    if (fclose(fo) != 0) {
        perror(argv[2]);
        return 2;
    }
    uint32_t rej_kinds = 0;
    for (int r = 0; r < CB_CAN_REJ_COUNT; ++r) {
        rej_kinds |= b.rx.stats.rejected[r] ? 1u << r : 0u;
    }
    printf("jgolden_gen: joint %d (%s), %d ticks, %u frames (%u accepted, %u rejected, %u "
           "ignored, %u lost); active modes 0x%02x, faults 0x%02x, flags 0x%02x, reject reasons "
           "0x%03x\n",
           joint, jd->name, N_TICKS, n_frames_total, b.rx.stats.accepted, b.rx.stats.rejected_total,
           b.rx.stats.ignored, b.rx.stats.lost, active_seen, faults_seen, flags_seen, rej_kinds);
    return 0;
}
