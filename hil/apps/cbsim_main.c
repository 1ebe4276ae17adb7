/* cbsim: the emulator process of a HIL run and the time master of the lockstep.
 *
 *   cbsim --scenario FILE --shm /NAME --run-dir DIR [--short] [--realtime] [--forever]
 *         [--truth-hz HZ] [--no-lcm] [--sim ode|mujoco]
 *
 * Each 0.2 ms tick: sample sensors -> wiring (shared memory) -> joint boards answer with valve
 * currents -> every 5th tick the WBC runs (in parallel with the physics step) -> step ODE.
 * Writes DIR/truth.bin (float64 records, columns in DIR/truth.json) for the metrics, and
 * prints progress lines "progress t_s=... rtf=..." on stdout. LCM (docs/lcm.md): publishes
 * CB_TRUTH at --truth-hz (default 200, 0 = off) and applies live CB_PUSH messages at the next
 * step boundary (logged to DIR/live_pushes.jsonl); both go through the telemetry side thread's
 * wait-free rings, so the physics never waits for LCM. --forever runs until SIGINT/SIGTERM
 * (interactive sessions). A firmware peer that dies (issue 11: its pid is watched, noticed
 * within 0.5 ms) is marked dead in the segment, reported (a "fault {json}" line on stdout and
 * CB_FAULT) and the run goes on without it: a dead joint-board process leaves every valve at
 * 0 A, a dead WBC leaves the boards to their 3 ms command watchdogs. Exit codes: 0 finished,
 * 2 bad arguments or scenario, 3 a firmware peer failed (message on stderr), 4 emulator error.
 * The physics engine is the scenario's "sim" (ode, the default, or mujoco), or --sim
 * (docs/cross_sim.md); nothing the firmware sees tells them apart.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "cbsim.h"
#include "port/hil/cb_lockstep.h"
#include "port/hil/cb_fault_plan.h"
#include "telemetry/tlm.h"
#include "scenario_cfg.h"
#include "sim_faults.h"

static volatile sig_atomic_t s_stop;
static void on_signal(int sig)
{
    (void)sig;
    s_stop = 1;
}

static double wall_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* ---- truth record: one row of float64 per record_divisor ticks --------------------------- */
typedef struct {
    const char *name;
    int n;
} col_t;
static const col_t s_cols[] = {
    {"t_s", 1},
    {"com_w", 3},
    {"com_vel_w", 3},
    {"cop_w", 3},
    {"sole_force_r_w", 3},
    {"sole_force_l_w", 3},
    {"sole_contact", 2},
    {"base_pos_w", 3},
    {"base_quat_w", 4},
    {"ext_force_w", 3},
    {"fallen", 1},
    {"q_rad", CB_N_JOINTS},
    {"dq_rad_s", CB_N_JOINTS},
    {"tau_Nm", CB_N_JOINTS},
    {"corner_fz_N", CB_N_CONTACTS},
    {"hand_target_w", 3},
    {"hand_point_w", 3},
    {"push_point_w", 3},
    {"valve_current_A", CB_N_JOINTS},
    {"max_joint_error_m", 1},
    {"corner_pos_w", 3 * CB_N_CONTACTS},
    {"sole_center_w", 3 * CB_N_SOLES},
    {"sole_x_w", 3 * CB_N_SOLES},
    {"push_force_w", 3},
    {"hand_force_w", 3},
    {"supply_Pa", 1}, /* hydraulic supply pressure in effect (0: torque mode, no hydraulics) */
    {"sole_ft_r", 6}, /* foot F/T sensors (force, moment about the sole centre; foot frame) */
    {"sole_ft_l", 6},
    {"hyd_power_W", 1}, /* supply power sum(p_s Q_s) (issue 14) */
    {"supply_flow_m3_s", CB_N_JOINTS},
};
/* With sensor faults in the plan: the unfaulted sensor readings (sensor_*) and what the wiring
 * carried to the firmware (wire_*), for the sample the boards got at the start of the row's
 * step (t_s - 0.2 ms). */
static const col_t s_cols_sensor[] = {
    {"sensor_rod_force_N", CB_N_JOINTS},
    {"wire_rod_force_N", CB_N_JOINTS},
    {"sensor_q_rad", CB_N_JOINTS},
    {"wire_q_rad", CB_N_JOINTS},
    {"sensor_gyro_b", 3},
    {"wire_gyro_b", 3},
    {"sensor_acc_b", 3},
    {"wire_acc_b", 3},
};
#define N_COLS_MAX 512

/* the wiring sample of this tick: unfaulted and as sent (sensor-fault runs) */
typedef struct {
    double sensor_f[CB_N_JOINTS], wire_f[CB_N_JOINTS], sensor_q[CB_N_JOINTS], wire_q[CB_N_JOINTS];
    double sensor_g[3], wire_g[3], sensor_a[3], wire_a[3];
} wire_rec_t;

static int record_row(const cbsim_truth_t *t, const double *valve, double supply_Pa,
                      const wire_rec_t *w, double *row)
{
    int k = 0;
#define PUT(ptr, n)                                                                                \
    do {                                                                                           \
        for (int i_ = 0; i_ < (n); ++i_) {                                                         \
            row[k++] = (double)(ptr)[i_];                                                          \
        }                                                                                          \
    } while (0)
    row[k++] = t->t_s;
    PUT(t->com_w, 3);
    PUT(t->com_vel_w, 3);
    PUT(t->cop_w, 3);
    PUT(t->sole_force_w[0], 3);
    PUT(t->sole_force_w[1], 3);
    PUT(t->sole_in_contact, 2);
    PUT(t->base_pos_w, 3);
    PUT(t->base_quat_w, 4);
    PUT(t->ext_force_w, 3);
    row[k++] = t->fallen;
    PUT(t->q_rad, CB_N_JOINTS);
    PUT(t->dq_rad_s, CB_N_JOINTS);
    PUT(t->tau_Nm, CB_N_JOINTS);
    PUT(t->corner_normal_force_N, CB_N_CONTACTS);
    PUT(t->hand_target_w[0], 3);
    PUT(t->hand_point_w[0], 3);
    PUT(t->push_point_w[0], 3);
    PUT(valve, CB_N_JOINTS);
    row[k++] = t->max_joint_error_m;
    PUT((const double *)t->corner_pos_w, 3 * CB_N_CONTACTS);
    PUT((const double *)t->sole_center_w, 3 * CB_N_SOLES);
    PUT((const double *)t->sole_x_w, 3 * CB_N_SOLES);
    PUT(t->push_force_w[0], 3);
    PUT(t->hand_force_w[0], 3);
    row[k++] = supply_Pa;
    for (int s = 0; s < CB_N_SOLES; ++s) {
        PUT(t->sole_ft_force_s_N[s], 3);
        PUT(t->sole_ft_moment_s_Nm[s], 3);
    }
    row[k++] = t->hyd_power_W;
    PUT(t->supply_flow_m3_s, CB_N_JOINTS);
    if (w != NULL) {
        PUT(w->sensor_f, CB_N_JOINTS);
        PUT(w->wire_f, CB_N_JOINTS);
        PUT(w->sensor_q, CB_N_JOINTS);
        PUT(w->wire_q, CB_N_JOINTS);
        PUT(w->sensor_g, 3);
        PUT(w->wire_g, 3);
        PUT(w->sensor_a, 3);
        PUT(w->wire_a, 3);
    }
#undef PUT
    return k;
}

static void write_columns(const char *dir, int n_cols, int with_sensor, double mass_scale)
{
    char path[512];
    snprintf(path, sizeof path, "%s/truth.json", dir);
    FILE *f = fopen(path, "w");
    if (f == NULL) {
        return;
    }
    /* the emulated robot's mass (Σ f_z = m g checks use the truth's mass, not the model's) */
    double mass = 0.0;
    for (int l = 0; l < CB_N_LINKS; ++l) {
        mass += cb_links[l].mass_kg * mass_scale; /* with the scenario's model error */
    }
    fprintf(f, "{\"dtype\": \"float64\", \"n_cols\": %d, \"mass_kg\": %.17g, \"columns\": [",
            n_cols, mass);
    for (size_t i = 0; i < sizeof s_cols / sizeof s_cols[0]; ++i) {
        fprintf(f, "%s[\"%s\", %d]", i ? ", " : "", s_cols[i].name, s_cols[i].n);
    }
    for (size_t i = 0; with_sensor && i < sizeof s_cols_sensor / sizeof s_cols_sensor[0]; ++i) {
        fprintf(f, ", [\"%s\", %d]", s_cols_sensor[i].name, s_cols_sensor[i].n);
    }
    fprintf(f, "]}\n");
    fclose(f);
}

/* ---- LCM side (CB_TRUTH out, CB_PUSH in) --------------------------------------------------
 * Only the telemetry rings are touched here: tlm_push / tlm_poll_push never block. Without
 * live pushes nothing below changes the physics, so scripted runs stay bit-for-bit the same. */
static tlm_t s_tlm;
static int s_lcm_on;
static FILE *s_push_log; /* DIR/live_pushes.jsonl, opened on the first live push */
static cbsim_push_t s_slot[CBSIM_MAX_PUSHES]; /* what each push slot holds (scripted + live) */

static void lcm_side_start(const scenario_cfg_t *sc)
{
    memcpy(s_slot, sc->sim.pushes, sizeof s_slot);
    if (tlm_start(&s_tlm, NULL, TLM_RX_PUSH | TLM_QUIET) != CB_OK) {
        fprintf(stderr, "cbsim: LCM telemetry could not start: no CB_TRUTH, no live pushes\n");
        return;
    }
    s_lcm_on = 1;
    for (int i = 0; i < 300; ++i) { /* start once connected: the run's log has every truth */
        tlm_stats_t st;
        tlm_stats(&s_tlm, &st);
        if (st.connected) {
            return;
        }
        struct timespec ts10 = {0, 10000000};
        nanosleep(&ts10, NULL);
    }
    fprintf(stderr, "cbsim: LCM hub %s not reachable yet (CB_TRUTH counted as unsent)\n",
            tlm_default_url());
}

/* Live CB_PUSH messages -> the emulator, at the step boundary before tick `now_us`. */
static void lcm_poll_pushes(cbsim_t *sim, int64_t now_us, const char *run_dir)
{
    cblcm_push m;
    while (s_lcm_on && tlm_poll_push(&s_tlm, &m)) {
        cbsim_push_t u;
        memset(&u, 0, sizeof u);
        u.link = m.link;
        memcpy(u.point_l, m.point_link_m, sizeof u.point_l);
        memcpy(u.force_w, m.force_w_N, sizeof u.force_w);
        u.t_start_s = (m.t_us > now_us ? (double)m.t_us : (double)now_us) * 1e-6;
        u.duration_s = (double)m.duration_us * 1e-6;
        u.profile = m.profile == CBLCM_PUSH_PROFILE_HALF_SINE ? CBSIM_PROFILE_HALF_SINE
                                                              : CBSIM_PROFILE_STEP;
        int slot = -1;
        cb_status_t st =
            m.profile == CBLCM_PUSH_PROFILE_STEP || m.profile == CBLCM_PUSH_PROFILE_HALF_SINE
                ? cbsim_add_push(sim, &u, &slot)
                : CB_ERR_ARG;
        if (st != CB_OK) {
            fprintf(stderr,
                    "cbsim: t=%.4f s CB_PUSH seq %d REJECTED (%s): link %d, duration %lld us, "
                    "profile %d\n",
                    now_us * 1e-6, m.seq, cb_status_str(st), m.link, (long long)m.duration_us,
                    m.profile);
            continue;
        }
        s_slot[slot] = u;
        u.t_start_s = fmax(u.t_start_s, now_us * 1e-6);
        printf("push: seq %d link %s force [%.1f %.1f %.1f] N from t=%.4f s for %.3f s (%s)\n",
               m.seq, cb_links[u.link].name, u.force_w[0], u.force_w[1], u.force_w[2], u.t_start_s,
               u.duration_s, u.profile ? "half-sine" : "step");
        fflush(stdout);
        if (s_push_log == NULL) {
            char path[512];
            snprintf(path, sizeof path, "%s/live_pushes.jsonl", run_dir);
            s_push_log = fopen(path, "w");
        }
        if (s_push_log != NULL) {
            fprintf(s_push_log,
                    "{\"seq\": %d, \"received_t_s\": %.6f, \"link\": %d, \"link_name\": "
                    "\"%s\", \"point_m\": [%.9g, %.9g, %.9g], \"force_N\": [%.9g, %.9g, %.9g], "
                    "\"t_s\": %.6f, \"duration_s\": %.6f, \"profile\": \"%s\", "
                    "\"slot\": %d}\n",
                    m.seq, now_us * 1e-6, u.link, cb_links[u.link].name, u.point_l[0], u.point_l[1],
                    u.point_l[2], u.force_w[0], u.force_w[1], u.force_w[2], u.t_start_s,
                    u.duration_s, u.profile ? "half_sine" : "step", slot);
            fflush(s_push_log);
        }
    }
}

/* cbsim_truth_t -> CB_TRUTH (proto/lcm/truth.lcm). */
static void lcm_publish_truth(const cbsim_truth_t *t, int n_push_slots, int32_t seq)
{
    static cblcm_truth m;
    memset(&m, 0, sizeof m);
    m.t_us = t->t_us;
    m.seq = seq;
    memcpy(m.base_pos_w, t->base_pos_w, sizeof m.base_pos_w);
    memcpy(m.base_quat_wb, t->base_quat_w, sizeof m.base_quat_wb);
    memcpy(m.base_vel_w, t->base_vel_w, sizeof m.base_vel_w);
    memcpy(m.base_omega_w, t->base_omega_w, sizeof m.base_omega_w);
    memcpy(m.q_rad, t->q_rad, sizeof m.q_rad);
    memcpy(m.dq_rad_s, t->dq_rad_s, sizeof m.dq_rad_s);
    memcpy(m.com_w, t->com_w, sizeof m.com_w);
    memcpy(m.dcom_w, t->com_vel_w, sizeof m.dcom_w);
    memcpy(m.grf_total_N, t->total_contact_force_w, sizeof m.grf_total_N);
    const double fz = t->sole_force_w[0][2] + t->sole_force_w[1][2];
    for (int k = 0; k < 3; ++k) {
        m.cop_w[k] = fz > 0.0 ? t->cop_w[k] : NAN;
    }
    for (int s = 0; s < 2; ++s) {
        m.sole_contact[s] = (int8_t)(t->sole_in_contact[s] != 0);
        for (int k = 0; k < 3; ++k) {
            m.sole_force_N[s][k] = t->sole_force_w[s][k];
            m.sole_cop_w[s][k] = t->sole_in_contact[s] ? t->sole_cop_w[s][k] : NAN;
        }
    }
    /* per preset corner: the individual ODE contacts mapped to it (force on the robot) */
    for (int c = 0; c < t->n_contact_rec; ++c) {
        const cbsim_contact_rec_t *r = &t->contacts[c];
        if (r->corner >= 0 && r->corner < CB_N_CONTACTS) {
            for (int k = 0; k < 3; ++k) {
                m.contact_force_N[r->corner][k] += r->force_w[k];
            }
        }
    }
    m.push_link = -1;
    for (int i = 0; i < n_push_slots; ++i) {
        const double *f = t->push_force_w[i];
        if (f[0] != 0.0 || f[1] != 0.0 || f[2] != 0.0) {
            m.push_active = 1;
            if (m.push_link < 0) {
                m.push_link = s_slot[i].link;
                memcpy(m.ext_point_w, t->push_point_w[i], sizeof m.ext_point_w);
            }
            for (int k = 0; k < 3; ++k) {
                m.ext_force_N[k] += f[k];
            }
        }
    }
    tlm_push(&s_tlm, TLM_TRUTH, &m);
}

/* ---- a restarted WBC (issue 21: wbc_die with restart_after_s) ------------------------------
 * When the WBC of a plan's restart is due, the emulator says so on stdout ("rejoin_wait
 * {json}": tools/hil/run.py starts the new cb_wbc_fw), holds the lockstep until it has
 * attached (cb_ls_accept_rejoin: simulated time does not move, so the run stays repeatable
 * whatever the new process's start-up costs), then reports "rejoined {json}". */
static int64_t wbc_restart_us(const cb_fault_plan_t *plan)
{
    for (int i = 0; i < plan->n; ++i) {
        const cb_fault_t *f = &plan->f[i];
        if (f->kind == CB_FAULT_WBC_DIE && f->p[0] > 0.0) {
            return f->t0_us + (int64_t)llround(f->p[0] * 1e6);
        }
    }
    return -1;
}

static cb_status_t wbc_rejoin(cb_ls_t *ls, int64_t t_us, int timeout_ms)
{
    printf("rejoin_wait {\"t_s\": %.6f, \"target\": \"wbc firmware\"}\n", t_us * 1e-6);
    fflush(stdout);
    for (int waited = 0; waited < timeout_ms && !cb_ls_rejoin_pending(ls, CB_LS_ROLE_WBC);
         ++waited) {
        if (s_stop) { /* Ctrl-C / SIGTERM while waiting: end the run as usual */
            return CB_ERR_STATE;
        }
        usleep(1000);
    }
    if (!cb_ls_rejoin_pending(ls, CB_LS_ROLE_WBC)) {
        char msg[96];
        snprintf(msg, sizeof msg, "no restarted wbc firmware attached within %d ms", timeout_ms);
        cb_ls_stop(ls, msg);
    }
    const cb_status_t st = cb_ls_accept_rejoin(ls, CB_LS_ROLE_WBC, 0);
    if (st != CB_OK) {
        fprintf(stderr, "cbsim: t=%.4f s the restarted WBC did not attach: %s\n", t_us * 1e-6,
                ls->shm->fault);
        return st;
    }
    printf("rejoined {\"t_s\": %.6f, \"target\": \"wbc firmware\", \"pid\": %d}\n", t_us * 1e-6,
           (int)ls->shm->pid[CB_LS_ROLE_WBC]);
    fflush(stdout);
    fprintf(stderr, "cbsim: t=%.4f s a restarted wbc firmware (pid %d) joined the run\n",
            t_us * 1e-6, (int)ls->shm->pid[CB_LS_ROLE_WBC]);
    return CB_OK;
}

/* ---- faults the emulator detects (issue 11): a dead firmware peer --------------------------
 * One line "fault {json}" on stdout (tools/hil/run.py collects them into summary.json) and one
 * CB_FAULT message. */
static int32_t s_fault_seq;

static void report_peer_dead(cb_ls_role_t role, int64_t t_us)
{
    const char *name = cb_ls_role_name(role);
    const char *reaction =
        role == CB_LS_ROLE_JOINT ? "continue, valves 0 A" : "continue, boards' watchdogs";
    printf("fault {\"t_s\": %.6f, \"source\": \"emulator\", \"kind\": \"peer_dead\", "
           "\"target\": \"%s\", \"reaction\": \"%s\", \"latency_ms\": null}\n",
           t_us * 1e-6, name, reaction);
    fflush(stdout);
    fprintf(stderr, "cbsim: t=%.4f s %s died: the run goes on without it (%s)\n", t_us * 1e-6, name,
            reaction);
    if (s_lcm_on) {
        static cblcm_fault m;
        memset(&m, 0, sizeof m);
        m.t_us = t_us;
        m.seq = s_fault_seq++;
        m.source = CBLCM_FAULT_SOURCE_EMULATOR;
        m.kind = CBLCM_FAULT_KIND_PEER_DEAD;
        m.target = (int16_t)role;
        m.reaction = CBLCM_FAULT_REACTION_CONTINUE;
        m.mode = -1;
        m.latency_us = -1;
        snprintf((char *)m.target_name, sizeof m.target_name, "%s", name);
        snprintf((char *)m.text, sizeof m.text, "%s exited; lockstep goes on (%s)", name, reaction);
        tlm_push(&s_tlm, TLM_FAULT, &m);
    }
}

static void lcm_side_stop(void)
{
    if (s_lcm_on) {
        tlm_stats_t st;
        tlm_stop(&s_tlm); /* flushes the ring first */
        tlm_stats(&s_tlm, &st);
        /* stdout (emulator.out): stderr's last line stays the reason of a failed run */
        printf("cbsim: LCM pushed %u dropped %u published %u unsent %u; %u CB_PUSH received\n",
               st.pushed, st.dropped, st.published, st.unsent, st.received);
        fflush(stdout);
    }
    if (s_push_log != NULL) {
        fclose(s_push_log);
    }
}

static void usage(void)
{
    fprintf(stderr, "usage: cbsim --scenario FILE --shm /NAME --run-dir DIR [--short] "
                    "[--realtime] [--forever] [--truth-hz HZ] [--no-lcm] [--peer-timeout-ms N] "
                    "[--sim ode|mujoco]\n");
}

int main(int argc, char **argv)
{
    const char *scen_path = NULL, *shm_name = NULL, *run_dir = NULL;
    /* a peer that dies is noticed at once (pidfd / exit status); the timeout is only for a
     * live peer that stops answering: 30 s, because at load 20-30 on the shared 2-core
     * machine a starved but healthy peer was seen silent for 5 s (issue 16) */
    int short_run = 0, realtime = 0, peer_timeout_ms = 30000, forever = 0, use_lcm = 1;
    double truth_hz = 200.0;
    const char *sim_override = NULL; /* --sim: the engine, instead of the scenario's "sim" */
    for (int i = 1; i < argc; ++i) {
        if (!strcmp(argv[i], "--scenario") && i + 1 < argc) {
            scen_path = argv[++i];
        } else if (!strcmp(argv[i], "--shm") && i + 1 < argc) {
            shm_name = argv[++i];
        } else if (!strcmp(argv[i], "--run-dir") && i + 1 < argc) {
            run_dir = argv[++i];
        } else if (!strcmp(argv[i], "--short")) {
            short_run = 1;
        } else if (!strcmp(argv[i], "--realtime")) {
            realtime = 1;
        } else if (!strcmp(argv[i], "--forever")) {
            forever = 1;
        } else if (!strcmp(argv[i], "--sim") && i + 1 < argc) {
            sim_override = argv[++i];
            if (strcmp(sim_override, "ode") != 0 && strcmp(sim_override, "mujoco") != 0) {
                fprintf(stderr, "cbsim: --sim: expected ode or mujoco, got '%s'\n", sim_override);
                return 2;
            }
        } else if (!strcmp(argv[i], "--no-lcm")) {
            use_lcm = 0;
        } else if (!strcmp(argv[i], "--truth-hz") && i + 1 < argc) {
            char *end = NULL;
            truth_hz = strtod(argv[++i], &end);
            if (end == argv[i] || *end != '\0' || !(truth_hz >= 0.0 && truth_hz <= 5000.0)) {
                fprintf(stderr, "cbsim: --truth-hz: expected 0..5000 (Hz), got '%s'\n", argv[i]);
                return 2;
            }
        } else if (!strcmp(argv[i], "--peer-timeout-ms") && i + 1 < argc) {
            peer_timeout_ms = atoi(argv[++i]);
        } else {
            usage();
            return 2;
        }
    }
    if (scen_path == NULL || shm_name == NULL || run_dir == NULL) {
        usage();
        return 2;
    }
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);

    static scenario_cfg_t sc;
    char err[256];
    static cb_fault_plan_t plan; /* the scenario's faults: sensors and hydraulics here */
    static sim_faults_t sf;
    cb_scenario_t doc; /* read once: the emulator's sections and the fault plan */
    cb_status_t lst =
        scen_path != NULL ? cb_scenario_open(&doc, scen_path, err, sizeof err) : CB_ERR_IO;
    if (lst == CB_OK) {
        lst = scenario_cfg_from_scenario(&doc, short_run, &sc, err, sizeof err);
        if (lst == CB_OK) {
            lst = cb_fault_plan_from_scenario(&plan, &doc, err, sizeof err);
        }
        cb_scenario_close(&doc);
    }
    if (lst != CB_OK) {
        fprintf(stderr, "cbsim: scenario error: %s\n", scen_path ? err : "no scenario file");
        return 2;
    }
    sim_faults_init(&sf, &plan);
    if (sim_override != NULL) {
        sc.sim.engine =
            strcmp(sim_override, "mujoco") == 0 ? CBSIM_ENGINE_MUJOCO : CBSIM_ENGINE_ODE;
    }
    /* CB_SIM_PROFILE=1: the physics step's own split too (docs/performance.md "Lockstep") */
    const char *prof_env = getenv("CB_SIM_PROFILE");
    if (prof_env != NULL && strcmp(prof_env, "1") == 0) {
        sc.sim.profile = 1;
    }
    static cbsim_t sim;
    cb_status_t st = cbsim_init(&sim, &sc.sim);
    if (st != CB_OK) {
        fprintf(stderr, "cbsim: cbsim_init failed: %s\n", cb_status_str(st));
        return 4;
    }
    if (sf.has_hyd && sc.sim.actuation != CBSIM_ACT_VALVE) {
        fprintf(stderr, "cbsim: scenario error: hydraulic faults need \"actuation\": \"valve\"\n");
        cbsim_destroy(&sim);
        return 2;
    }
    cb_ls_t ls;
    if (cb_ls_create(&ls, shm_name) != CB_OK) {
        fprintf(stderr, "cbsim: cannot create shared memory %s: %s\n", shm_name, strerror(errno));
        cbsim_destroy(&sim);
        return 4;
    }
    char path[512];
    snprintf(path, sizeof path, "%s/truth.bin", run_dir);
    FILE *rec = fopen(path, "wb");
    if (rec == NULL) {
        fprintf(stderr, "cbsim: cannot write %s\n", path);
        cb_ls_close(&ls);
        cbsim_destroy(&sim);
        return 2;
    }
    printf("cbsim: scenario %s, %.2f s%s, engine %s, mount %s, actuation %s, lockstep shm %s\n",
           sc.name, sc.duration_s, short_run ? " (short)" : "",
           sc.sim.engine == CBSIM_ENGINE_MUJOCO ? "mujoco" : "ode",
           sc.sim.mount == CBSIM_MOUNT_HUNG ? "hung" : "ground",
           sc.sim.actuation == CBSIM_ACT_VALVE ? "hydraulic valves" : "ideal torque", shm_name);
    fflush(stdout);

    if (use_lcm) {
        lcm_side_start(&sc);
    }
    /* CB_TRUTH every truth_div ticks (200 Hz -> 25); 0 = off */
    const uint64_t truth_div =
        truth_hz > 0.0 ? (uint64_t)fmax(1.0, llround(1e6 / (truth_hz * CB_JOINT_PERIOD_US))) : 0;
    int32_t truth_seq = 0;
    int rc = 0;
    if (cb_ls_wait_attached(&ls, (1 << CB_LS_ROLE_JOINT) | (1 << CB_LS_ROLE_WBC), 15000) != CB_OK) {
        fprintf(stderr, "cbsim: %s\n", ls.shm->fault);
        rc = 3;
    }
    cb_ls_watch_peers(&ls, (1 << CB_LS_ROLE_JOINT) | (1 << CB_LS_ROLE_WBC));
    int joint_dead = 0, wbc_dead = 0;
    const int64_t restart_us = wbc_restart_us(&plan); /* issue 21: -1, or a WBC comes back */
    int restarted = 0;
    uint64_t wbc_ticks = 0; /* WBC ticks acknowledged (= records its flight recorder got) */

    static cbsim_sensors_t sens;
    static cbsim_truth_t truth;
    static cbsim_actuation_t act;
    static double row[N_COLS_MAX];
    static wire_rec_t wrec;
    cbsim_observe(&sim, &sens, &truth);
    const uint64_t n_ticks =
        forever ? UINT64_MAX : (uint64_t)llround(sc.duration_s * 1e6 / CB_JOINT_PERIOD_US);
    const double t_wall0 = wall_s();
    double next_progress = 0.0;
    int n_cols = 0;
    /* where the wall time of the lockstep goes (docs/performance.md "Lockstep"): wiring and
     * faults, joint boards (hand-over + their compute), physics step (overlapped with the WBC),
     * waiting for the WBC after the step, recording; clock reads only, results unchanged */
    double ph[5] = {0, 0, 0, 0, 0}, tp = wall_s(), tq;
#define PHASE(i) (tq = wall_s(), ph[i] += tq - tp, tp = tq)
    for (uint64_t k = 0; rc == 0 && k < n_ticks && !s_stop; ++k) {
        /* 0. step boundary: live pushes (LCM) act from this tick on */
        lcm_poll_pushes(&sim, (int64_t)(k * CB_JOINT_PERIOD_US), run_dir);
        /* hydraulic faults of this step (the model is only touched when they change) */
        const int64_t t_k_us = (int64_t)(k * CB_JOINT_PERIOD_US);
        if (sim_faults_hydraulics(&sf, t_k_us, &sim) != CB_OK) {
            fprintf(stderr, "cbsim: hydraulic fault injection failed at t=%.4f s\n", t_k_us * 1e-6);
            rc = 4;
            break;
        }
        /* 1. the wiring: sensors of tick k to the boards and the IMU to the WBC */
        for (int j = 0; j < CB_N_JOINTS; ++j) {
            ls.shm->joint[j].encoder_counts =
                (int32_t)lround(sens.q_rad[j] * CB_LS_ENCODER_COUNTS_PER_REV / (2.0 * M_PI));
            ls.shm->joint[j].rod_force_N = sens.rod_force_N[j];
            ls.shm->joint[j].p_a_Pa = sens.p_a_Pa[j];
            ls.shm->joint[j].p_b_Pa = sens.p_b_Pa[j];
        }
        memcpy(ls.shm->gyro_rad_s, sens.gyro_b, sizeof sens.gyro_b);
        memcpy(ls.shm->accel_m_s2, sens.acc_b, sizeof sens.acc_b);
        /* foot F/T sensors (issue 14): the truth's sole wrench stands in for the sensor */
        memcpy(ls.shm->sole_ft_force_N, truth.sole_ft_force_s_N, sizeof ls.shm->sole_ft_force_N);
        memcpy(ls.shm->sole_ft_moment_Nm, truth.sole_ft_moment_s_Nm,
               sizeof ls.shm->sole_ft_moment_Nm);
        ls.shm->supply_Pa = cbsim_supply_Pa(&sim);
        if (sf.has_sensor) { /* sensor faults: on the wiring only, the truth keeps the truth */
            for (int j = 0; j < CB_N_JOINTS; ++j) {
                wrec.sensor_f[j] = sens.rod_force_N[j];
                wrec.sensor_q[j] = sens.q_rad[j];
            }
            memcpy(wrec.sensor_g, sens.gyro_b, sizeof wrec.sensor_g);
            memcpy(wrec.sensor_a, sens.acc_b, sizeof wrec.sensor_a);
            sim_faults_sensors(&sf, t_k_us, k, ls.shm->joint, ls.shm->gyro_rad_s,
                               ls.shm->accel_m_s2);
            for (int j = 0; j < CB_N_JOINTS; ++j) {
                wrec.wire_f[j] = ls.shm->joint[j].rod_force_N;
                wrec.wire_q[j] =
                    ls.shm->joint[j].encoder_counts * (2.0 * M_PI) / CB_LS_ENCODER_COUNTS_PER_REV;
            }
            memcpy(wrec.wire_g, ls.shm->gyro_rad_s, sizeof wrec.wire_g);
            memcpy(wrec.wire_a, ls.shm->accel_m_s2, sizeof wrec.wire_a);
        }
        /* 2. joint boards (a dead joint-board process: every valve at 0 A from now on) */
        PHASE(0);
        if (!joint_dead) {
            if (cb_ls_go(&ls, CB_LS_ROLE_JOINT, k) != CB_OK) {
                rc = 3;
                break;
            }
            st = cb_ls_wait_done(&ls, CB_LS_ROLE_JOINT, k, peer_timeout_ms);
            if (st == CB_ERR_FAULT) {
                joint_dead = 1;
                report_peer_dead(CB_LS_ROLE_JOINT, (int64_t)(k * CB_JOINT_PERIOD_US));
            } else if (st != CB_OK) {
                rc = 3;
                break;
            }
        }
        for (int j = 0; j < CB_N_JOINTS; ++j) {
            act.valve_current_A[j] = joint_dead ? 0.0 : ls.shm->valve_current_A[j];
            act.tau_Nm[j] = joint_dead ? 0.0 : ls.shm->tau_ideal_Nm[j];
        }
        /* 3. WBC every CB_WBC_DIVISOR ticks, overlapped with the physics step; a dead WBC's
         * restart (issue 21) is taken in at the first WBC tick from its time on */
        if (wbc_dead && !restarted && restart_us >= 0 && t_k_us >= restart_us &&
            (k % CB_WBC_DIVISOR) == 0) {
            if (wbc_rejoin(&ls, t_k_us, peer_timeout_ms) != CB_OK) {
                rc = s_stop ? 0 : 3;
                break;
            }
            wbc_dead = 0;
            restarted = 1;
        }
        const int wbc_tick = !wbc_dead && (k % CB_WBC_DIVISOR) == 0;
        if (wbc_tick && cb_ls_go(&ls, CB_LS_ROLE_WBC, k) != CB_OK) {
            rc = 3;
            break;
        }
        PHASE(1);
        st = cbsim_step(&sim, &act, &sens, &truth);
        PHASE(2);
        if (st != CB_OK) {
            fprintf(stderr, "cbsim: physics step failed at t=%.4f s: %s\n", truth.t_s,
                    cb_status_str(st));
            cb_ls_stop(&ls, "emulator physics failure");
            rc = 4;
            break;
        }
        if (wbc_tick) {
            st = cb_ls_wait_done(&ls, CB_LS_ROLE_WBC, k, peer_timeout_ms);
            wbc_ticks += st == CB_OK;
            if (st == CB_ERR_FAULT) {
                wbc_dead = 1;
                report_peer_dead(CB_LS_ROLE_WBC, (int64_t)(k * CB_JOINT_PERIOD_US));
            } else if (st != CB_OK) {
                rc = 3;
                break;
            }
        }
        PHASE(3);
        if (s_lcm_on && truth_div > 0 && (k + 1) % truth_div == 0) {
            lcm_publish_truth(&truth, CBSIM_MAX_PUSHES, truth_seq++);
        }
        if (k % (uint64_t)sc.record_divisor == 0) {
            n_cols = record_row(&truth, act.valve_current_A, cbsim_supply_Pa(&sim),
                                sf.has_sensor ? &wrec : NULL, row);
            fwrite(row, sizeof row[0], (size_t)n_cols, rec);
        }
        /* progress + optional real-time pacing */
        double el = wall_s() - t_wall0;
        if (truth.t_s >= next_progress) {
            printf("progress t_s=%.3f rtf=%.2f fallen=%d com_z=%.3f mode=%d com_err_xy=%.4f "
                   "com_err_z=%.4f z_ctrl=%d\n",
                   truth.t_s, el > 0 ? truth.t_s / el : 0.0, truth.fallen, truth.com_w[2],
                   (int)ls.shm->wbc_mode, ls.shm->wbc_com_err_xy_m, ls.shm->wbc_com_err_z_m,
                   (int)ls.shm->wbc_height_ctrl);
            fflush(stdout);
            next_progress += 0.25;
        }
        if (realtime && truth.t_s > el) {
            usleep((useconds_t)((truth.t_s - el) * 1e6));
        }
        PHASE(4);
    }
#undef PHASE
    double el = wall_s() - t_wall0;
    if (rc == 3) {
        fprintf(stderr, "cbsim: lockstep fault: %s\n", ls.shm->fault);
    }
    printf("done t_s=%.3f wall_s=%.3f rtf=%.3f fallen=%d rc=%d cpu_s=%.3f wbc_ticks=%llu "
           "dead=%d\n",
           truth.t_s, el, el > 0 ? truth.t_s / el : 0.0, truth.fallen, rc, cb_ls_cpu_s(),
           (unsigned long long)wbc_ticks, (int)ls.shm->dead);
    printf("lockstep_wall_s wiring=%.3f joints=%.3f physics=%.3f wbc_wait=%.3f record=%.3f\n",
           ph[0], ph[1], ph[2], ph[3], ph[4]);
    cbsim_profile_t pr;
    if (sc.sim.profile && cbsim_get_profile(&sim, &pr) == CB_OK) {
        printf("physics_split_s hydraulics=%.3f solve=%.3f kinematics_collision=%.3f "
               "other=%.3f\n",
               pr.hydraulics_s, pr.ode_step_s, pr.collision_s, pr.other_s);
    }
    fflush(stdout);
    fclose(rec);
    write_columns(run_dir, n_cols, sf.has_sensor, sc.sim.model_error.mass_scale);
    if (sf.has_sensor || sf.has_hyd) {
        sim_faults_print(&sf, stdout);
    }
    cb_ls_stop(&ls, rc == 0 ? (s_stop ? "emulator interrupted" : "run complete") : NULL);
    cb_ls_close(&ls);
    lcm_side_stop();
    cbsim_destroy(&sim);
    return rc ? rc : (s_stop ? 130 : 0);
}
