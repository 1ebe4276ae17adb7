/* cb_tlm_demo: a stand-in for the WBC process on the LCM side. Runs a synthetic 1 kHz loop
 * (a swaying robot: CoM x = 2 cm sin(2 pi 0.5 t), two feet down), pushes CB_STATE, CB_WBC,
 * CB_JOINTS and CB_TRUTH through the telemetry ring every --div ticks, handles CB_CMD with the
 * command state machine (support = the 8 sole corners) and answers on CB_CMD_ACK. Reports
 * the cost of every tlm_push. Used by `make spy-shot`, tests/lcm/test_lcm_tcpq.py, and as
 * the reference wiring for the integrator.
 *
 *   cb_tlm_demo [--url URL] [--seconds S] [--realtime] [--div N] [--no-rx]
 *
 * Exit status 0; the last stdout line is "cb_tlm_demo: key=value ..." (machine readable). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cb_status.h"
#include "command/cmd_sm.h"
#include "telemetry/tlm.h"

static tlm_t tlm;
static cmd_sm_t sm;

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static int cmp_i64(const void *a, const void *b)
{
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

#define MAX_SAMPLES 2000000
static int64_t push_ns[MAX_SAMPLES];
static int n_samples;

static void timed_push(tlm_kind_t k, const void *msg)
{
    int64_t t0 = now_ns();
    tlm_push(&tlm, k, msg);
    int64_t dt = now_ns() - t0;
    if (n_samples < MAX_SAMPLES)
        push_ns[n_samples++] = dt;
}

static void support_two_feet(cmd_support_t *s)
{
    s->n = 0;
    for (int f = 0; f < 2; f++)
        for (int i = 0; i < 2; i++)
            for (int j = 0; j < 2; j++) {
                s->xy_m[s->n][0] = i ? -0.135 : 0.135;
                s->xy_m[s->n][1] = (f ? 0.10 : -0.10) + (j ? -0.06 : 0.06);
                s->n++;
            }
}

int main(int argc, char **argv)
{
    const char *url = NULL;
    double seconds = 2.0;
    int realtime = 0, div = 10;
    unsigned flags = TLM_RX_CMD;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--url") && i + 1 < argc)
            url = argv[++i];
        else if (!strcmp(argv[i], "--seconds") && i + 1 < argc)
            seconds = atof(argv[++i]);
        else if (!strcmp(argv[i], "--div") && i + 1 < argc)
            div = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--realtime"))
            realtime = 1;
        else if (!strcmp(argv[i], "--no-rx"))
            flags = 0;
        else {
            fprintf(stderr,
                    "usage: %s [--url URL] [--seconds S] [--realtime] [--div N] [--no-rx]\n",
                    argv[0]);
            return 2;
        }
    }
    if (div < 1)
        div = 1;
    if (tlm_start(&tlm, url, flags) != CB_OK)
        return 1;
    cmd_sm_init(&sm, NULL, 0);
    cmd_support_t sup;
    support_two_feet(&sup);

    static cblcm_robot_state st;
    static cblcm_wbc_state w;
    static cblcm_joint_status js;
    static cblcm_truth tr;
    const int64_t n_ticks = (int64_t)(seconds * 1e6 / CB_WBC_PERIOD_US);
    int64_t t_start = now_ns();
    int32_t seq = 0;
    int n_cmd = 0;
    for (int64_t tick = 0; n_ticks <= 0 || tick < n_ticks; tick++) {
        int64_t t_us = tick * CB_WBC_PERIOD_US;
        double t = t_us * 1e-6, sway = 0.02 * sin(2.0 * M_PI * 0.5 * t);
        /* commands first, as the WBC would */
        cb_command_t c;
        cmd_result_t r;
        while (tlm_poll_cmd(&tlm, &c)) {
            cmd_sm_handle(&sm, &c, &sup, t_us, &r);
            cblcm_command_ack ack;
            tlm_ack_from_result(&r, t_us, &ack);
            timed_push(TLM_CMD_ACK, &ack);
            n_cmd++;
        }
        if (tick % div == 0) {
            seq++;
            memset(&st, 0, sizeof st);
            st.t_us = t_us;
            st.seq = seq;
            for (int k = 0; k < CB_N_JOINTS; k++) {
                st.q_rad[k] = 0.05 * sin(2.0 * M_PI * 0.5 * t + 0.1 * k);
                st.dq_rad_s[k] = 0.05 * M_PI * cos(2.0 * M_PI * 0.5 * t + 0.1 * k);
                st.tau_meas_Nm[k] = 10.0 * sin(0.3 * k) + sway * 100.0;
            }
            st.base_quat_wb[0] = 1.0;
            st.accel_b_m_s2[2] = CB_GRAVITY_M_S2;

            memset(&w, 0, sizeof w);
            w.t_us = t_us;
            w.seq = seq;
            w.mode = (int8_t)cmd_sm_mode(&sm);
            w.com_w[0] = sway;
            w.com_w[2] = 0.867;
            w.com_des_w[2] = 0.867;
            w.cop_des_w[0] = 1.5 * sway;
            w.cop_act_w[0] = 1.4 * sway;
            w.f_u_N[0] = -100.0 * sway;
            w.f_P_des_N[0] = w.f_u_N[0];
            w.f_P_des_N[2] = -CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2;
            for (int j = 0; j < CB_N_CONTACTS; j++) {
                w.contact_active[j] = 1;
                w.contact_pos_w[j][0] = sup.xy_m[j][0];
                w.contact_pos_w[j][1] = sup.xy_m[j][1];
                w.f_S_des_N[j][2] = w.f_P_des_N[2] / CB_N_CONTACTS;
            }
            for (int k = 0; k < CB_N_JOINTS; k++)
                w.tau_cmd_Nm[k] = st.tau_meas_Nm[k];

            memset(&js, 0, sizeof js);
            js.t_us = t_us;
            js.seq = seq;
            for (int k = 0; k < CB_N_JOINTS; k++) {
                js.state[k] = cmd_mode_actuates(cmd_sm_mode(&sm)) ? 2 : 1;
                js.tau_des_Nm[k] = (float)w.tau_cmd_Nm[k];
                js.tau_meas_Nm[k] = (float)st.tau_meas_Nm[k];
                js.rx_frames[k] = (int32_t)tick;
            }

            memset(&tr, 0, sizeof tr);
            tr.t_us = t_us;
            tr.seq = seq;
            tr.base_pos_w[2] = CB_ZERO_BASE_HEIGHT_M;
            tr.base_quat_wb[0] = 1.0;
            tr.com_w[0] = sway;
            tr.com_w[2] = 0.867;
            tr.cop_w[0] = 1.4 * sway;
            tr.grf_total_N[2] = CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2;
            tr.push_link = -1;
            for (int s = 0; s < 2; s++) {
                tr.sole_contact[s] = 1;
                tr.sole_force_N[s][2] = tr.grf_total_N[2] / 2;
                tr.sole_cop_w[s][1] = s ? 0.10 : -0.10;
            }

            timed_push(TLM_STATE, &st);
            timed_push(TLM_WBC, &w);
            timed_push(TLM_JOINTS, &js);
            timed_push(TLM_TRUTH, &tr);
        }
        if (realtime) {
            int64_t due = t_start + (tick + 1) * (int64_t)CB_WBC_PERIOD_US * 1000;
            int64_t wait = due - now_ns();
            if (wait > 0) {
                struct timespec ts = {wait / 1000000000LL, wait % 1000000000LL};
                nanosleep(&ts, NULL);
            }
        }
    }
    double loop_wall_s = (now_ns() - t_start) * 1e-9;
    int64_t t_stop = now_ns();
    int stop_rc = tlm_stop(&tlm);
    double stop_s = (now_ns() - t_stop) * 1e-9;
    tlm_stats_t s;
    tlm_stats(&tlm, &s);
    qsort(push_ns, (size_t)n_samples, sizeof push_ns[0], cmp_i64);
    int64_t p50 = n_samples ? push_ns[n_samples / 2] : 0;
    int64_t p99 = n_samples ? push_ns[(int)(0.99 * (n_samples - 1))] : 0;
    int64_t mx = n_samples ? push_ns[n_samples - 1] : 0;
    printf("cb_tlm_demo: ticks=%lld seconds_wall=%.3f stop_s=%.3f stop=%s commands=%d mode=%s "
           "pushed=%u dropped=%u "
           "published=%u publish_errors=%u unsent=%u received=%u rx_bad=%u connects=%u "
           "push_samples=%d push_ns_p50=%lld push_ns_p99=%lld push_ns_max=%lld\n",
           (long long)(n_ticks), loop_wall_s, stop_s, cb_status_str(stop_rc), n_cmd,
           cmd_mode_name(cmd_sm_mode(&sm)), s.pushed, s.dropped, s.published, s.publish_errors,
           s.unsent, s.received, s.rx_bad, s.connects, n_samples, (long long)p50, (long long)p99,
           (long long)mx);
    return 0;
}
