/* The WBC computer on the QEMU mps2-an500 board (and the same code on the host for the
 * cross-check, tests/mcu): implements firmware/port/cb_board.h and cb_board_wbc.h for the
 * bare-metal WBC board image (firmware/apps/wbc_board_main.c, docs/mcu.md).
 *
 * The "robot" is a stand-in for the five limb buses: every tick, each bus answers the command
 * frame the image sent in the previous tick with one state frame per joint board (in-memory
 * CAN peripherals, cm_can_mailbox; the joints hold a fixed pose, OFF mode); the IMU reads
 * gravity, the supply 21 MPa. A fixed script of faults exercises the board's supervisor on
 * the target: r_elbow silent for 0.5 s from t = 1 s, l_knee reporting a latched encoder
 * fault from t = 2 s, the supply dropping to 15 MPa from t = 2.5 s. Every report goes to the
 * console as one line of integers ("fault: t_us seq kind target reaction mode latency detail
 * msg"), the same on every target; costs (instructions, QEMU -icount shift=0) as "cost:".
 *
 * Command line: <name> [TICKS] (default 3000 ticks = 3 s). */
#include <string.h>

#include "cm_board_util.h"
#include "cm_can_mailbox.h"
#include "cm_hostio.h"
#include "port/cb_board.h"
#include "port/cb_board_wbc.h"

#define SILENT_JOINT CB_J_R_ELBOW
#define FAULT_JOINT CB_J_L_KNEE

static cm_can_mailbox_t s_mb[CB_CAN_N_BUSES];
static uint8_t s_state_seq[CB_N_JOINTS];
static int64_t s_now_us;
static uint32_t s_tick, s_ticks, s_overruns, s_faults;

int cb_board_init(uint32_t tick_period_us)
{
    static char cmd[256]; /* start-up only: not on the stack */
    s_ticks = 3000;
    if (cm_io_cmdline(cmd, sizeof cmd) == 0) {
        const char *p = cmd;
        while (*p && *p != ' ') { /* program name */
            ++p;
        }
        while (*p == ' ') {
            ++p;
        }
        if (*p >= '0' && *p <= '9') {
            s_ticks = 0;
            while (*p >= '0' && *p <= '9') {
                s_ticks = s_ticks * 10u + (uint32_t)(*p++ - '0');
            }
        }
    }
    for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
        cm_can_mb_init(&s_mb[b]);
    }
    const int rc = cm_timer_start(tick_period_us);
    cm_cost_calibrate(); /* the cost counter's calibration */
    return rc;
}

/* The stand-in boards of bus b answer the command frame on the wire. */
static void boards_answer(int b)
{
    cb_can_frame_t f;
    int64_t t;
    int got = 0;
    while (cm_can_mb_tx_pop(&s_mb[b], &f, &t) == 1) {
        got = 1;
    }
    if (!got) {
        return;
    }
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        if (cb_can_bus_of_joint(j) != b) {
            continue;
        }
        if (j == SILENT_JOINT && s_now_us >= 1000000 && s_now_us < 1500000) {
            continue; /* scripted: silent */
        }
        cb_can_state_t st;
        memset(&st, 0, sizeof st);
        st.seq = s_state_seq[j]++;
        st.mode = CB_CAN_MODE_OFF;
        st.q_rad = (float)(0.01 * (j % 7));
        if (j == FAULT_JOINT && s_now_us >= 2000000) {
            st.faults = CB_CAN_FAULT_LATCHED | CB_CAN_FAULT_ENCODER; /* scripted: latched */
        }
        if (cb_can_encode_state(j, &st, &f) == CB_OK) {
            (void)cm_can_mb_rx_push(&s_mb[b], &f, s_now_us - 200);
        }
    }
}

uint32_t cb_board_wait_tick(void)
{
    if (s_tick >= s_ticks) {
        return 0;
    }
    const uint32_t n = cm_timer_wait();
    if (s_tick > 0 && n > 1) {
        s_overruns += n - 1;
    }
    s_now_us = (int64_t)s_tick * CB_WBC_PERIOD_US;
    for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
        boards_answer(b);
    }
    s_tick++;
    return n;
}

int64_t cb_board_now_us(void)
{
    return s_now_us;
}
uint32_t cb_board_cycles(void)
{
    return cm_timer_cycles();
}
uint32_t cb_board_cycles_since(uint32_t start)
{
    return cm_timer_since(start);
}

int cb_board_wbc_can_recv(int bus, cb_can_frame_t *f, int64_t *t_us)
{
    return cm_can_mb_recv(&s_mb[bus], f, t_us);
}

void cb_board_wbc_can_send(int bus, const cb_can_frame_t *f, int64_t now_us)
{
    (void)cm_can_mb_send(&s_mb[bus], f, now_us);
}

void cb_board_wbc_sample(cb_board_wbc_sensors_t *s)
{
    memset(s, 0, sizeof *s);
    s->accel_m_s2[2] = CB_GRAVITY_M_S2;
    s->supply_Pa = s_now_us >= 2500000 ? 15.0e6 : CB_SUPPLY_PA;
}

void cb_board_wbc_fault(const cb_board_wbc_fault_t *f)
{
    const int64_t v[9] = {f->t_us, f->seq,        f->kind,   f->target,      f->reaction,
                          f->mode, f->latency_us, f->detail, (int64_t)f->msg};
    cm_put_ints("fault:", v, 9);
    s_faults++;
}

void cb_board_halt(int code)
{
    const int64_t t[2] = {s_tick, s_faults};
    cm_put_ints("board: ticks faults", t, 2);
    const int64_t o = s_overruns;
    cm_put_ints("board: overruns", &o, 1);
    cm_cost_report();
    cm_io_exit(code);
}
