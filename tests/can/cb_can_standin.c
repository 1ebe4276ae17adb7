/* cb_can_standin: stand-in "WBC" and "joint boards" for CAN traffic tests (the integrator swaps
 * in the real firmware images later). Both sides use the real codec, validator and port layer.
 *
 *   cb_can_standin -R wbc|boards [-b BACKEND] [-c CYCLES] [-p PERIOD_US] [-t T0_US] [-T]
 *                  [-i BUSES] [-w TIMEOUT_MS] [-a MAX_AGE_US] [-r READY_FILE] [-x]
 *
 *   -R wbc     sends one command frame per bus per cycle (seq = cycle & 0xff, every joint in
 *              TORQUE mode, tau_des = 0.1 effort sin(2 pi cycle / 500 + joint), q_des = middle
 *              of the joint range), validates the state answers (tau must equal tau_des of the
 *              answered cycle).
 *   -R boards  all 34 boards: each accepted command is answered by one state frame per joint
 *              on that bus (seq = command seq, mode = commanded mode, tau = tau_des,
 *              q = q_des, dq = dq_des, rod force = 20 tau_des), stamped command time + 200 us.
 *   The WBC waits for all 34 answers of a cycle before the next (lockstep; frames stamped
 *              with simulated time t0 + c P on the vbus).
 *   -T         real-time pacing as well (1 kHz tick, clock_nanosleep, for SocketCAN): a cycle
 *              whose answers are not in by the next tick slips the tick (counted: "slipped").
 *   -i         comma-separated interface names (default vcan0,...,vcan4)
 *   -a         max frame age for the validators (us; default CB_CAN_DEFAULT_MAX_AGE_US)
 *   -r FILE    (boards) create FILE once every bus is open: a WBC started after it exists
 *              cannot send a frame the boards miss (a fixed sleep before starting the WBC
 *              raced the boards' start on a loaded machine: cycle 0 unanswered, session 7)
 *   -x         inject bad frames at cycle 100 on bus 0: a duplicate command, an unknown ID
 *              (0x7F0) and a command with a wrong length; the boards must reject exactly these.
 *
 * Prints one JSON summary line on stdout. Exit 0 when every expected frame was accepted and
 * consistent, 1 otherwise. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "can/cb_can_rx.h"
#include "port/cb_can_port.h"

#define INJECT_CYCLE 100
#define BOARD_DELAY_US 200

static int64_t wall_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

static int64_t mono_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

static float tau_des_of(int joint, long cycle)
{
    const float tau = 0.1f * (float)cb_joints[joint].effort_Nm *
                      sinf(2.0f * 3.14159265f * (float)cycle / 500.0f + (float)joint);
    return roundf(tau / CB_CAN_TAU_SCALE_NM) * CB_CAN_TAU_SCALE_NM; /* exactly representable */
}

static float q_des_of(int joint)
{
    const double mid = 0.5 * (cb_joints[joint].lower_rad + cb_joints[joint].upper_rad);
    return roundf((float)mid / CB_CAN_QDES_SCALE_RAD) * CB_CAN_QDES_SCALE_RAD;
}

static void make_cmd(int bus, long cycle, cb_can_cmd_t *c)
{
    memset(c, 0, sizeof(*c));
    c->seq = (uint8_t)(cycle & 0xFF);
    for (int k = 0; k < CB_CAN_SLOTS_PER_BUS; ++k) {
        const int j = cb_can_joint_of_slot(bus, k);
        if (j >= 0) {
            c->slot[k] =
                (cb_can_joint_cmd_t){CB_CAN_MODE_TORQUE, tau_des_of(j, cycle), q_des_of(j), 0.0f};
        }
    }
}

typedef struct {
    const char *backend;
    char ifs[CB_CAN_N_BUSES][CB_CAN_IFNAME_MAX];
    long cycles;
    int64_t period_us, t0_us;
    int realtime, inject;
    long timeout_ms;
    int64_t max_age_us;
    const char *ready_path;
} opts_t;

static cb_can_port_t ports[CB_CAN_N_BUSES];
static cb_can_port_t *const port_list[CB_CAN_N_BUSES] = {&ports[0], &ports[1], &ports[2], &ports[3],
                                                         &ports[4]};
static cb_can_rx_t rxs[CB_CAN_N_BUSES];

static int open_all(const opts_t *o, cb_can_role_t role)
{
    for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
        if (cb_can_port_open(&ports[b], o->backend, o->ifs[b], b == 0 ? 0 : CB_CAN_PORT_QUIET) !=
            CB_OK) {
            if (b > 0) {
                fprintf(stderr, "CAN backend: ERROR: %s\n", ports[b].errmsg);
            }
            return -1;
        }
        cb_can_rx_config_t cfg;
        cb_can_rx_default_config(&cfg, b, role);
        if (o->max_age_us >= 0) {
            cfg.max_age_us = o->max_age_us;
        }
        cb_can_rx_init(&rxs[b], &cfg);
    }
    return 0;
}

static void print_stats(const char *role, long cycles, long expected, long accepted,
                        long mismatches, long slipped, int ok)
{
    printf("{\"role\": \"%s\", \"cycles\": %ld, \"expected\": %ld, \"accepted\": %ld, "
           "\"mismatches\": %ld, \"slipped\": %ld, \"ok\": %s, \"buses\": [",
           role, cycles, expected, accepted, mismatches, slipped, ok ? "true" : "false");
    for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
        const cb_can_rx_stats_t *s = &rxs[b].stats;
        printf("%s{\"if\": \"%s\", \"accepted\": %u, \"ignored\": %u, \"lost\": %u, "
               "\"overruns\": %llu, \"rejected\": {",
               b ? ", " : "", ports[b].ifname, s->accepted, s->ignored, s->lost,
               (unsigned long long)ports[b].stats.rx_overruns);
        int first = 1;
        for (int r = 0; r < CB_CAN_REJ_COUNT; ++r) {
            if (s->rejected[r]) {
                printf("%s\"%s\": %u", first ? "" : ", ", cb_can_reject_str(r), s->rejected[r]);
                first = 0;
            }
        }
        printf("}}");
    }
    printf("]}\n");
    fflush(stdout);
}

/* Receives and validates everything pending on all buses (WBC side). */
static void wbc_poll(const opts_t *o, long cycle_now, long *accepted, long *mismatches,
                     long got_for[256])
{
    for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
        cb_can_frame_t f;
        int64_t t;
        while (cb_can_port_recv(&ports[b], &f, &t) == 1) {
            const int64_t now = (cb_can_port_caps(&ports[b]) & CB_CAN_CAP_SENDER_TIME)
                                    ? o->t0_us + cycle_now * o->period_us + BOARD_DELAY_US
                                    : wall_us();
            cb_can_msg_t m;
            if (cb_can_rx_process(&rxs[b], &f, t, now, &m, NULL) != CB_CAN_RX_ACCEPTED ||
                m.kind != CB_CAN_MSG_STATE) {
                continue;
            }
            (*accepted)++;
            const long cyc = cycle_now - (long)(uint8_t)((uint8_t)cycle_now - m.state.seq);
            got_for[m.state.seq]++;
            const float want = tau_des_of(m.joint, cyc);
            if (fabsf(m.state.tau_Nm - want) > 1e-3f ||
                fabsf(m.state.q_rad - q_des_of(m.joint)) > 2e-6f ||
                m.state.mode != CB_CAN_MODE_TORQUE) {
                (*mismatches)++;
            }
        }
    }
}

static int run_wbc(const opts_t *o)
{
    if (open_all(o, CB_CAN_ROLE_WBC) != 0) {
        return 1;
    }
    long accepted = 0, mismatches = 0, missing_cycles = 0;
    long got_for[256] = {0};
    const int64_t t_start = mono_us();
    int64_t next = t_start + o->period_us;
    long slipped = 0;
    for (long c = 0; c < o->cycles; ++c) {
        const int64_t t = o->t0_us + c * o->period_us;
        if (o->realtime) {
            /* like a 1 kHz loop: sleep to the tick */
            const struct timespec ts = {(time_t)(next / 1000000), (long)(next % 1000000) * 1000L};
            while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) != 0) {
            }
        }
        got_for[c & 0xFF] = 0;
        for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
            cb_can_cmd_t cmd;
            make_cmd(b, c, &cmd);
            cb_can_frame_t f;
            cb_can_encode_cmd(b, &cmd, &f);
            if (cb_can_port_send(&ports[b], &f, t) != CB_OK) {
                fprintf(stderr, "wbc: send: %s\n", ports[b].errmsg);
            }
            if (o->inject && c == INJECT_CYCLE && b == 0) {
                cb_can_port_send(&ports[b], &f, t); /* duplicate */
                cb_can_frame_t u = f;
                u.can_id = 0x7F0; /* unknown */
                cb_can_port_send(&ports[b], &u, t);
                cb_can_frame_t l = f;
                l.len = 32; /* wrong length */
                l.data[CB_CAN_E2E_SEQ_BYTE] = (uint8_t)(f.data[CB_CAN_E2E_SEQ_BYTE] + 1);
                cb_can_port_send(&ports[b], &l, t);
            }
        }
        /* lockstep: all 34 answers of this cycle before the next one. Real-time: sleep to the
         * next tick and take what arrived (one wake-up per cycle, like a 1 kHz loop); answers
         * still missing then are waited for: the cycle slips (counted) and the tick is
         * re-based, so a slow machine stretches the period instead of dropping frames. */
        if (o->realtime) {
            const int64_t tick = next + o->period_us;
            const struct timespec ts = {(time_t)(tick / 1000000), (long)(tick % 1000000) * 1000L};
            while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) != 0) {
            }
            wbc_poll(o, c, &accepted, &mismatches, got_for);
        }
        const long deadline = (long)(wall_us() / 1000) + o->timeout_ms;
        while (got_for[c & 0xFF] < CB_N_JOINTS && wall_us() / 1000 < deadline) {
            wbc_poll(o, c, &accepted, &mismatches, got_for);
            if (got_for[c & 0xFF] < CB_N_JOINTS) {
                cb_can_port_wait(port_list, CB_CAN_N_BUSES, 1000);
            }
        }
        missing_cycles += got_for[c & 0xFF] < CB_N_JOINTS;
        if (o->realtime) {
            next += o->period_us;
            const int64_t now = mono_us();
            if (now > next + o->period_us / 10) {
                slipped++;
                next = now;
            }
        }
    }
    const long expected = o->cycles * CB_N_JOINTS;
    const int ok = accepted == expected && mismatches == 0 && missing_cycles == 0;
    fprintf(stderr, "wbc: %ld cycles in %.3f s, %ld slipped, %ld incomplete\n", o->cycles,
            1e-6 * (double)(mono_us() - t_start), slipped, missing_cycles);
    print_stats("wbc", o->cycles, expected, accepted, mismatches, slipped, ok);
    return ok ? 0 : 1;
}

static int run_boards(const opts_t *o)
{
    if (open_all(o, CB_CAN_ROLE_BOARD) != 0) {
        return 1;
    }
    if (o->ready_path != NULL) {
        FILE *rf = fopen(o->ready_path, "w");
        if (rf == NULL || fclose(rf) != 0) {
            fprintf(stderr, "boards: cannot create the ready file %s\n", o->ready_path);
            return 1;
        }
    }
    long answered[CB_CAN_N_BUSES] = {0};
    long accepted = 0;
    int64_t last_rx = wall_us();
    int started = 0;
    uint8_t seen_mode_err = 0;
    for (;;) {
        int got = 0, done = 1;
        for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
            cb_can_frame_t f;
            int64_t t;
            while (cb_can_port_recv(&ports[b], &f, &t) == 1) {
                got = 1;
                const int64_t now =
                    (cb_can_port_caps(&ports[b]) & CB_CAN_CAP_SENDER_TIME) ? t : wall_us();
                cb_can_msg_t m;
                if (cb_can_rx_process(&rxs[b], &f, t, now, &m, NULL) != CB_CAN_RX_ACCEPTED) {
                    continue;
                }
                accepted++;
                answered[b]++;
                for (int k = 0; k < CB_CAN_SLOTS_PER_BUS; ++k) {
                    const int j = cb_can_joint_of_slot(b, k);
                    if (j < 0) {
                        continue;
                    }
                    const cb_can_joint_cmd_t *c = &m.cmd.slot[k];
                    const cb_can_state_t s = {.seq = m.cmd.seq,
                                              .mode = c->mode,
                                              .faults = 0,
                                              .q_rad = c->q_des_rad,
                                              .dq_rad_s = c->dq_des_rad_s,
                                              .tau_Nm = c->tau_des_Nm,
                                              .rod_force_N = 20.0f * c->tau_des_Nm};
                    cb_can_frame_t out;
                    if (cb_can_encode_state(j, &s, &out) != CB_OK ||
                        cb_can_port_send(&ports[b], &out, t + BOARD_DELAY_US) != CB_OK) {
                        seen_mode_err = 1;
                    }
                }
            }
            done &= answered[b] >= o->cycles;
        }
        if (got) {
            last_rx = wall_us();
            started = 1;
        }
        if (done) {
            break;
        }
        if (wall_us() - last_rx > (started ? o->timeout_ms : 10 * o->timeout_ms) * 1000) {
            break;
        }
        if (!got) {
            cb_can_port_wait(port_list, CB_CAN_N_BUSES, 10000);
        }
    }
    const long expected = o->cycles * CB_CAN_N_BUSES;
    const int ok = accepted == expected && !seen_mode_err;
    print_stats("boards", o->cycles, expected, accepted, 0, 0, ok);
    return ok ? 0 : 1;
}

int main(int argc, char **argv)
{
    opts_t o = {.backend = NULL,
                .cycles = 1000,
                .period_us = CB_WBC_PERIOD_US,
                .t0_us = 0,
                .realtime = 0,
                .inject = 0,
                .timeout_ms = 2000,
                .max_age_us = -1,
                .ready_path = NULL};
    for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
        snprintf(o.ifs[b], sizeof(o.ifs[b]), "vcan%d", b);
    }
    const char *role = NULL;
    int opt;
    while ((opt = getopt(argc, argv, "R:b:c:p:t:Ti:w:xa:r:")) != -1) {
        switch (opt) {
        case 'R': role = optarg; break;
        case 'b': o.backend = optarg; break;
        case 'c': o.cycles = atol(optarg); break;
        case 'p': o.period_us = atoll(optarg); break;
        case 't': o.t0_us = atoll(optarg); break;
        case 'T': o.realtime = 1; break;
        case 'w': o.timeout_ms = atol(optarg); break;
        case 'x': o.inject = 1; break;
        case 'a': o.max_age_us = atoll(optarg); break;
        case 'r': o.ready_path = optarg; break;
        case 'i': {
            char buf[256];
            snprintf(buf, sizeof(buf), "%s", optarg);
            int b = 0;
            for (char *s = strtok(buf, ","); s && b < CB_CAN_N_BUSES; s = strtok(NULL, ","), ++b) {
                snprintf(o.ifs[b], sizeof(o.ifs[b]), "%s", s);
            }
            if (b != CB_CAN_N_BUSES) {
                fprintf(stderr, "-i needs %d interfaces\n", CB_CAN_N_BUSES);
                return 2;
            }
            break;
        }
        default:
            role = NULL;
            optind = argc;
            break;
        }
    }
    if (role && strcmp(role, "wbc") == 0) {
        return run_wbc(&o);
    }
    if (role && strcmp(role, "boards") == 0) {
        return run_boards(&o);
    }
    fprintf(stderr,
            "usage: %s -R wbc|boards [-b BACKEND] [-c CYCLES] [-p PERIOD_US] "
            "[-t T0_US] [-T] [-i IF0,..,IF4] [-w TIMEOUT_MS] [-a MAX_AGE_US] "
            "[-r READY_FILE] [-x]\n",
            argv[0]);
    return 2;
}
