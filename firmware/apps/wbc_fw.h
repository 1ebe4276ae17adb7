/**
 * @file wbc_fw.h
 * @brief cb_wbc_fw, the Linux/HIL port of the WBC board (firmware/wbc_board): the state the
 *        port's files share. wbc_fw_main.c (start-up, the lockstep loop), wbc_fw_port.c
 *        (cb_board_wbc.h on the HIL target: CAN ports, the scripted WBC overrun, the fault
 *        log; operator commands), wbc_fw_tlm.c (LCM telemetry, flight recorder, loop timing,
 *        --record-golden).
 */
#ifndef WBC_FW_H
#define WBC_FW_H

#include <signal.h>
#include <stdint.h>

#include "operator/operator_faults.h"
#include "operator/operator_script.h"
#include "port/cb_can_port.h"
#include "port/hil/cb_fault_plan.h"
#include "port/hil/cb_lockstep.h"
#include "port/hil/cb_rt_stats.h"
#include "telemetry/cb_rawrec.h"
#include "telemetry/cb_recorder.h"
#include "telemetry/tlm.h"
#include "replay/cm_wbc_replay.h"
#include "wbc_board/wbc_board.h"

/** Longest wait for a full flight-recorder ring (us) before a record is dropped. */
#define CB_WBC_REC_WAIT_US 200000
/** --record-golden: longest wait for a full ring (us) before a record is lost (counted). */
#define CB_WBC_GOLDEN_WAIT_US 2000000

/** Histogram of a loop time, 1 us bins up to TIMING_BINS us (the rest counted as overflow). */
#define TIMING_BINS 20000
typedef struct {
    uint32_t bin[TIMING_BINS];
    uint64_t n, overflow, overruns;
    int64_t max_ns;
    double sum_ns;
} timing_hist_t;

/** Real-time mode (--realtime, wbc_fw_rt.c): the loop's own clock and its statistics. */
typedef struct {
    int on, cpu, prio, affinity_ok, mlock_ok, fifo_ok, anchored;
    int64_t period_ns, next_ns; /**< tick period; the next absolute deadline (MONOTONIC) */
    int64_t t_wake_ns, t_in_ns; /**< this tick's wake and inputs */
    uint64_t ticks, n_sleeps, overruns, overruns_input_late, skipped, sleep_errors;
    cb_rt_hist_t wake, input_wait, compute;
} wbc_rt_t;

/* Static allocation: every object of the image lives in this one struct (g_fw). */
typedef struct {
    wbc_board_t b;
    tlm_t tlm;
    op_script_t script;
    op_faults_t opf;
    cb_fault_plan_t plan;
    cb_can_port_t port[CB_CAN_N_BUSES];
    cb_rec_t rec;       /**< flight recorder (wbc.rec): writer thread, started if --run-dir */
    cb_rawrec_t golden; /**< --record-golden: wbc_step inputs and outputs, writer thread */
    int fault_fd;       /**< DIR/faults_wbc.jsonl, -1: none */
    /* WBC overrun (scripted): the command frames of the late tick, sent when it "finishes" */
    int hold;
    cb_can_frame_t held[CB_CAN_N_BUSES];
    int held_n;
    const cb_ls_t *ls;    /**< the lockstep wiring (sensor sample) */
    timing_hist_t t_step; /**< wbc_step alone */
    timing_hist_t t_tick; /**< whole tick: go -> done */
} wbc_fw_t;
_Static_assert(CM_WBC_IN_REC_LEN + CM_WBC_OUT_LEN <= CB_RAWREC_MAX_LEN, "golden record size");

extern wbc_fw_t g_fw;
extern wbc_rt_t g_rt; /**< --realtime (wbc_fw_rt.c; .bss, apart from g_fw's initialised data) */

/* wbc_fw_port.c */
/** One operator command through the board, its ack on CB_CMD_ACK and the log line. */
/** @return the cmd_auth verdict. */
int wbc_fw_handle(const cb_command_t *c, int64_t t_us);
/** A handled command's ack on CB_CMD_ACK and its log line (rate-limited). @return 1 when a
 *  rejection is to be reported on CB_FAULT too (the first 20, then one per 1000). */
int wbc_fw_ack(int32_t seq, int verdict, const cmd_result_t *r, int64_t t_us);
/** The ack of an authenticated command over the tick's budget (CMD_REJ_SHED). */
void wbc_fw_shed_ack(const cb_command_t *c, int64_t now_us);
/** The tick's operator commands: scripted timeline, injected operator faults, live LCM. */
void wbc_fw_commands(int64_t now_us);

/* wbc_fw_tlm.c */
int64_t wbc_fw_mono_ns(void);
void wbc_fw_timing_add(timing_hist_t *h, int64_t ns);
void wbc_fw_timing_write(const char *run_dir);
/** CB_WBC (+ flight recorder) and CB_STATE of this tick. */
void wbc_fw_publish(int64_t t_us, uint32_t seq, int32_t cycle_time_ns);
/** CB_JOINTS: what the WBC knows of each board (+ valve current, pressures of the wiring). */
void wbc_fw_publish_joints(const cb_ls_t *ls, int64_t now_us, int32_t seq);
int wbc_fw_golden_start(const char *run_dir);
void wbc_fw_golden_record(const cm_wbc_tick_t *t);

/* wbc_fw_rt.c (--realtime) */
/** Affinity to `cpu`, mlockall, SCHED_FIFO at `prio`: each reported, none fatal. */
void wbc_rt_setup(wbc_rt_t *rt, int cpu, int prio);
/** Sleep to the tick's absolute deadline (not before the first tick); wake latency. */
void wbc_rt_sleep(wbc_rt_t *rt, volatile sig_atomic_t *stop);
/** The lockstep inputs are there (after cb_ls_wait_go). */
void wbc_rt_inputs(wbc_rt_t *rt);
/** The tick is acknowledged: compute time, overrun and skip to the next deadline ahead. */
void wbc_rt_done(wbc_rt_t *rt);
/** The exit log line "cb_wbc_fw: realtime {json}" (tools/hil/run.py -> summary.json). */
void wbc_rt_report(const wbc_rt_t *rt);

#endif /* WBC_FW_H */
