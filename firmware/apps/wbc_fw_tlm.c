/* cb_wbc_fw telemetry (wbc_fw.h): CB_WBC, CB_STATE, CB_JOINTS, the flight recorder wbc.rec,
 * the loop-timing histograms (DIR/timing.json) and --record-golden (docs/mcu.md). App layer,
 * separate from the control path: everything here reads the board, never changes it. */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "apps/wbc_fw.h"

void wbc_fw_publish(int64_t t_us, uint32_t seq, int32_t cycle_time_ns)
{
    static cblcm_wbc_state w;
    memset(&w, 0, sizeof w);
    w.t_us = t_us;
    w.seq = (int32_t)seq;
    w.mode = (int8_t)cmd_sm_mode(&g_fw.b.sm);
    w.status = g_fw.b.out.status;
    w.flags = (int32_t)g_fw.b.out.flags;
    for (int k = 0; k < 3; ++k) {
        w.com_w[k] = g_fw.b.out.com_w_m[k];
        w.dcom_w[k] = g_fw.b.out.com_vel_w_m_s[k];
        w.com_des_w[k] = g_fw.b.in.cmd.com_target_w_m[k];
        w.cop_des_w[k] = g_fw.b.out.cop_w_m[k];
        w.f_u_N[k] = g_fw.b.out.f_u_N[k];
        w.f_P_des_N[k] = g_fw.b.out.f_P_N[k];
    }
    for (int i = 0; i < CB_N_CONTACTS; ++i) {
        w.contact_active[i] = (int8_t)(g_fw.b.in.contact_active[i] != 0);
        for (int k = 0; k < 3; ++k) {
            w.f_S_des_N[i][k] = g_fw.b.out.f_S_N[i][k];
            w.contact_pos_w[i][k] = g_fw.b.out.contact_w_m[i][k];
        }
    }
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        w.tau_cmd_Nm[j] = g_fw.b.out.tau_Nm[j];
    }
    for (int t = 0; t < CB_MAX_TASKS && t < 4; ++t) {
        w.task_active[t] = (int8_t)g_fw.b.in.cmd.task[t].active;
        for (int k = 0; k < 3; ++k) {
            w.task_pos_w[t][k] = g_fw.b.out.task_w_m[t][k];
            w.task_des_w[t][k] = /* Σ_W, also if CoM-relative */
                g_fw.b.in.cmd.task[t].target_w_m[k] +
                (g_fw.b.in.cmd.task[t].com_relative ? g_fw.b.out.com_w_m[k] : 0.0);
        }
    }
    /* the flight recorder keeps cycle_time_ns = 0: wbc.rec stays bit-for-bit reproducible */
    w.cycle_time_ns = cycle_time_ns;
    w.boot_nonce = g_fw.b.auth.nonce; /* issue 11: what a signed command must carry (public) */
    w.cmd_seq = g_fw.b.auth.last_seq;
    tlm_push(&g_fw.tlm, TLM_WBC, &w);
    w.cycle_time_ns = 0;
    w.boot_nonce = 0; /* random per boot: kept out of the reproducible wbc.rec */
    w.cmd_seq = 0;
    if (g_fw.rec.started) {
        /* wait-free while the writer thread keeps up (the file write is on that thread). A
         * full ring means the writer is starved (a loaded machine): the HIL port waits for it,
         * bounded (CB_WBC_REC_WAIT_US), so a run loses no record (issue 11: "logs are never
         * lost"; lockstep time does not move meanwhile); only then is a record dropped and
         * counted. */
        int ok = tlm_queue_push(&g_fw.rec.q, TLM_WBC, &w) == CB_OK;
        for (int i = 0; !ok && i < CB_WBC_REC_WAIT_US / 100; ++i) {
            struct timespec ts100 = {0, 100000};
            nanosleep(&ts100, NULL);
            ok = tlm_queue_push(&g_fw.rec.q, TLM_WBC, &w) == CB_OK;
        }
        if (!ok) {
            cb_rec_push(&g_fw.rec, TLM_WBC, &w); /* counts the drop */
        }
    }
    static cblcm_robot_state rs;
    rs.t_us = t_us;
    rs.seq = (int32_t)seq;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        rs.q_rad[j] = g_fw.b.in.q_rad[j];
        rs.dq_rad_s[j] = g_fw.b.in.dq_rad_s[j];
        rs.tau_meas_Nm[j] = g_fw.b.joint[j].st.tau_Nm;
    }
    memcpy(rs.base_quat_wb, g_fw.b.out.quat_wb, sizeof rs.base_quat_wb);
    memcpy(rs.gyro_b_rad_s, g_fw.b.in.gyro_rad_s, sizeof rs.gyro_b_rad_s);
    memcpy(rs.accel_b_m_s2, g_fw.b.in.accel_m_s2, sizeof rs.accel_b_m_s2);
    tlm_push(&g_fw.tlm, TLM_STATE, &rs);
}

/* ---- telemetry: CB_JOINTS and loop timing (app layer; separate from the control path) ---- */

/** CB_JOINTS: what the WBC knows of each board. HIL port: valve current and chamber pressures
 *  are not in the CAN state frame, so they come from the lockstep wiring (the emulator's
 *  sensor values / the boards' outputs), as a board's diagnostic frame would carry them. */
void wbc_fw_publish_joints(const cb_ls_t *ls, int64_t now_us, int32_t seq)
{
    static cblcm_joint_status m;
    memset(&m, 0, sizeof m);
    m.t_us = now_us;
    m.seq = seq;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        const wbc_board_joint_t *r = &g_fw.b.joint[j];
        const int seen = r->t_us >= 0;
        const int run = r->st.mode == CB_CAN_MODE_TORQUE || r->st.mode == CB_CAN_MODE_POSITION ||
                        r->st.mode == CB_CAN_MODE_VELOCITY;
        m.state[j] = !seen                                   ? CBLCM_JOINT_STATUS_STATE_OFF
                     : (r->st.faults & CB_CAN_FAULT_LATCHED) ? CBLCM_JOINT_STATUS_STATE_FAULT
                     : run                                   ? CBLCM_JOINT_STATUS_STATE_RUN
                                                             : CBLCM_JOINT_STATUS_STATE_IDLE;
        m.fault_flags[j] = (int32_t)r->st.faults;
        m.tau_des_Nm[j] = r->tau_sent_Nm;
        m.tau_meas_Nm[j] = r->st.tau_Nm;
        m.valve_current_A[j] = (float)ls->shm->valve_current_A[j];
        m.p_a_Pa[j] = (float)ls->shm->joint[j].p_a_Pa;
        m.p_b_Pa[j] = (float)ls->shm->joint[j].p_b_Pa;
        m.rx_frames[j] = r->rx_frames;
        const int b = cb_can_bus_of_joint(j);
        m.bad_frames[j] = b >= 0 ? (int32_t)g_fw.b.rx[b].stats.rejected_total : 0;
        m.age_us[j] = seen ? (int32_t)(now_us - r->t_us) : -1;
    }
    tlm_push(&g_fw.tlm, TLM_JOINTS, &m);
}

int64_t wbc_fw_mono_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

void wbc_fw_timing_add(timing_hist_t *h, int64_t ns)
{
    const int64_t us = ns / 1000;
    if (us < TIMING_BINS) {
        h->bin[us]++;
    } else {
        h->overflow++;
    }
    h->n++;
    h->overruns += ns > (int64_t)CB_WBC_PERIOD_US * 1000;
    h->max_ns = ns > h->max_ns ? ns : h->max_ns;
    h->sum_ns += (double)ns;
}

/* upper edge (us) of the bin holding quantile q */
static double timing_quantile_us(const timing_hist_t *h, double q)
{
    const uint64_t want = (uint64_t)ceil(q * (double)h->n);
    uint64_t acc = 0;
    for (int i = 0; i < TIMING_BINS; ++i) {
        acc += h->bin[i];
        if (acc >= want && want > 0) {
            return i + 1.0;
        }
    }
    return h->max_ns * 1e-3;
}

static void timing_json(FILE *f, const char *name, const timing_hist_t *h, int last)
{
    fprintf(f,
            "  \"%s\": {\"n\": %llu, \"mean_us\": %.3f, \"p50_us\": %.0f, \"p99_us\": %.0f, "
            "\"p999_us\": %.0f, \"max_us\": %.3f, \"overruns\": %llu, \"budget_us\": %d}%s\n",
            name, (unsigned long long)h->n, h->n ? h->sum_ns * 1e-3 / (double)h->n : 0.0,
            timing_quantile_us(h, 0.5), timing_quantile_us(h, 0.99), timing_quantile_us(h, 0.999),
            h->max_ns * 1e-3, (unsigned long long)h->overruns, CB_WBC_PERIOD_US, last ? "" : ",");
}

void wbc_fw_timing_write(const char *run_dir)
{
    if (run_dir == NULL) {
        return;
    }
    char path[512];
    snprintf(path, sizeof path, "%s/timing.json", run_dir);
    FILE *f = fopen(path, "w");
    if (f == NULL) {
        fprintf(stderr, "cb_wbc_fw: cannot write %s\n", path);
        return;
    }
    fprintf(f, "{\n  \"clock\": \"CLOCK_MONOTONIC, 1 us bins (p = upper bin edge)\",\n");
    timing_json(f, "wbc_step", &g_fw.t_step, 0);
    timing_json(f, "wbc_tick", &g_fw.t_tick, 0);
    /* issue 11: command authentication and operator-fault counters (never the key) */
    const cmd_auth_stats_t *as = cmd_auth_stats(&g_fw.b.auth);
    fprintf(f, "  \"commands\": {\"key\": %s, \"max_per_tick\": %d, \"window_us\": %lld, ",
            g_fw.b.auth.have_key ? "true" : "false", CMD_AUTH_MAX_PER_TICK,
            (long long)g_fw.b.auth.window_us);
    for (int v = 0; v < CMD_AUTH_VERDICT_COUNT; ++v) {
        fprintf(f, "\"%s\": %u, ", cmd_auth_verdict_name(v), as->n[v]);
    }
    fprintf(f, "\"auth_rejected\": %u, \"shed\": %u, \"accepted\": %d, \"rejected\": %d, ",
            as->rejected, as->shed, g_fw.b.sm.n_accepted, g_fw.b.sm.n_rejected);
    fprintf(f,
            "\"injected\": {\"cmd_flood\": %u, \"cmd_stale\": %u, \"cmd_replay\": %u, "
            "\"cmd_range_edge\": %u}, \"edge_probes\": %u, \"edge_mismatch\": %u}\n",
            g_fw.opf.injected[CB_FAULT_CMD_FLOOD], g_fw.opf.injected[CB_FAULT_CMD_STALE],
            g_fw.opf.injected[CB_FAULT_CMD_REPLAY], g_fw.opf.injected[CB_FAULT_CMD_RANGE_EDGE],
            g_fw.opf.edge_probes, g_fw.opf.edge_mismatch);
    fprintf(f, "}\n");
    fclose(f);
}

/* ---- --record-golden: wbc_step's inputs and outputs every tick (docs/mcu.md) ---- */
int wbc_fw_golden_start(const char *run_dir)
{
    static uint8_t hdr_in[CM_WBC_IN_HDR_LEN], hdr_out[CM_WBC_OUT_HDR_LEN];
    if (cm_wbc_pack_in_hdr(&g_fw.b.cfg, hdr_in) != 0) {
        fprintf(stderr, "cb_wbc_fw: golden record format: packed config length mismatch\n");
        return CB_ERR_STATE;
    }
    memcpy(hdr_out, CM_WBC_MAGIC_OUT, CM_WBC_OUT_HDR_LEN);
    char p_in[512], p_out[512];
    snprintf(p_in, sizeof p_in, "%s/wbc_in.bin", run_dir);
    snprintf(p_out, sizeof p_out, "%s/wbc_hil.bin", run_dir);
    return cb_rawrec_start(&g_fw.golden, p_in, hdr_in, sizeof hdr_in, CM_WBC_IN_REC_LEN, p_out,
                           hdr_out, sizeof hdr_out, CM_WBC_OUT_LEN);
}

/** One record: what wbc_step received (s_in: const in the step) and returned (s_out). Packed
 *  into the ring slot; no file I/O here. */
void wbc_fw_golden_record(const cm_wbc_tick_t *t)
{
    if (!g_fw.golden.started) {
        return;
    }
    uint8_t *p = cb_rawrec_reserve(&g_fw.golden);
    for (int i = 0; p == NULL && i < CB_WBC_GOLDEN_WAIT_US / 100; ++i) {
        struct timespec ts100 = {0, 100000}; /* the writer is starved: hold the tick */
        nanosleep(&ts100, NULL);
        p = cb_rawrec_reserve(&g_fw.golden);
    }
    if (p == NULL) {
        cb_rawrec_drop(&g_fw.golden);
        return;
    }
    (void)cm_wbc_pack_tick(t, &g_fw.b.in, p);
    cm_wbc_pack_out(&g_fw.b.out, p + CM_WBC_IN_REC_LEN);
    cb_rawrec_commit(&g_fw.golden);
}
